#!/usr/bin/env bash
# Rewrites the generated block of docs/metrics.md from the metric registry (`rig metrics
# --markdown`); tests/core/test_metric_registry.cpp fails until the two agree. Usage:
#   scripts/update-metrics-doc.sh [build/bin/rig]
set -euo pipefail
cd "$(dirname "$0")/.."
rig=${1:-build/bin/rig}
doc=docs/metrics.md
begin='<!-- BEGIN GENERATED: rig metrics --markdown -->'
end='<!-- END GENERATED -->'
grep -qF "$begin" "$doc" && grep -qF "$end" "$doc" || { echo "$doc: generated block markers missing" >&2; exit 2; }
table=$(mktemp)
trap 'rm -f "$table"' EXIT
"$rig" metrics --markdown > "$table"
awk -v b="$begin" -v e="$end" -v t="$table" '
  $0 == b { print; while ((getline line < t) > 0) print line; skip = 1; next }
  $0 == e { skip = 0 }
  !skip { print }' "$doc" > "$doc.new"
mv "$doc.new" "$doc"
echo "updated $doc"
