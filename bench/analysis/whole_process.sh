#!/usr/bin/env bash
# Issue #11 item 6: the three whole-process speed figures side by side in one run
# (docs/performance.md, "Analysis: whole process"). From the repository root, after a release
# build (scripts/build.sh):
#   bench/analysis/whole_process.sh [RECORD.csv]
# RECORD defaults to ../shared/data/adis16405-static-100hz.csv (1e6 samples).
set -euo pipefail
cd "$(dirname "$0")/../.."
rig=build/bin/rig
record=${1:-../shared/data/adis16405-static-100hz.csv}
[ -f "$record" ] || { echo "whole_process: $record not found" >&2; exit 2; }
best() {  # best wall and CPU seconds of 5 runs of "$@" (output discarded)
  local bw=999 bc=999
  local tf
  tf=$(mktemp)
  for _ in 1 2 3 4 5; do
    /usr/bin/time -o "$tf" -f "%e %U %S" "$@" >/dev/null 2>&1
    read -r w u s <"$tf"
    bw=$(awk -v a="$bw" -v b="$w" 'BEGIN{print (b<a)?b:a}')
    bc=$(awk -v a="$bc" -v b="$u" -v c="$s" 'BEGIN{x=b+c; print (x<a)?x:a}')
  done
  rm -f "$tf"
  echo "$bw $bc"
}
echo "== rig analyze $record --rate 100 (all five models, checks, residual tests; target < 0.5 s)"
read -r w c <<<"$(best "$rig" analyze "$record" --rate 100)"
echo "   wall ${w} s, cpu ${c} s"
echo "== bench_arma: BM_FitArma21/1000000 (target < 0.2 s)"
build/bin/bench_arma --benchmark_filter='BM_FitArma21/1000000' --benchmark_min_time=1 2>/dev/null | grep BM_
echo "== rig allan on 1e7 f64 samples against numpy's cumulative-sum ADEV (target >= 5x)"
/usr/bin/python3 bench/allan/allan_vs_numpy.py --rig "$rig" --repeat 5
