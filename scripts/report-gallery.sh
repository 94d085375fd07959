#!/usr/bin/env bash
# Regenerates the report gallery in docs/img/ (docs/reports.md shows it, the README the first):
#   report-passing.png  the paper reproduction, PASSED: verdict, identity, grouped criteria
#   report-failing.png  the same scenario against `vc33-emu --defect stale`, FAILED
#   report-dynamic.png  rate-fidelity's dynamics figures: the rate signals through the filter
# Real runs of the shipped scenarios against the built emulator, rendered by `rig report` and
# photographed by headless Chromium at 1000 px wide. Usage: scripts/report-gallery.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-build}/bin
chromium=${RIG_CHROMIUM:-$(command -v chromium || command -v chromium-browser || command -v google-chrome || true)}
[ -n "$chromium" ] || { echo "report-gallery: headless Chromium not found (scripts/setup.sh installs it)" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
db=$tmp/gallery.sqlite

run() {  # run NAME SCENARIO [rig run options]: the run id it printed
  local name=$1 scenario=$2
  shift 2
  "$bin/rig" run "$scenario" --db "$db" --operator "A. Tester" "$@" > "$tmp/$name.txt" || true
  sed -n 's/.*  run \([0-9]*\)  .*/\1/p' "$tmp/$name.txt" | head -1
}
passing=$(run passing scenarios/paper.toml)
failing=$(run failing scenarios/paper.toml --port "emulator:--defect stale")
dynamic=$(run dynamic scenarios/rate-fidelity.toml)

# shot NAME RUN FRAGMENT HEIGHT: a 1000 px wide slice of the report from its element #FRAGMENT
# (empty: the top), through a frame page so the slice starts where the section does.
shot() {
  local name=$1 run=$2 fragment=$3 height=$4
  "$bin/rig" report "$run" --db "$db" --out "$tmp/$name.html" > /dev/null
  printf '<!DOCTYPE html><html><body style="margin:0;overflow:hidden"><iframe src="%s" style="border:0;width:1000px;height:%spx"></iframe></body></html>\n' \
    "$name.html${fragment:+#$fragment}" "$height" > "$tmp/$name-frame.html"
  "$chromium" --headless --no-sandbox --disable-gpu --no-first-run --disable-extensions --hide-scrollbars \
    --user-data-dir="$tmp/profile-$name" --window-size=1000,"$height" --screenshot="$tmp/$name.png" \
    "file://$tmp/$name-frame.html" > /dev/null 2>&1
  cp "$tmp/$name.png" "docs/img/report-$name.png"
  echo "docs/img/report-$name.png (run $run)"
}
shot passing "$passing" "" 1500
shot failing "$failing" "" 1500
shot dynamic "$dynamic" dynamics 1000
