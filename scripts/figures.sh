#!/usr/bin/env bash
# The docs' figures (docs/figures/*.png), regenerated from the main job's measured outputs:
# opens out/main/report.html (bash scripts/main.sh writes it) in headless Chromium and
# captures the playback, the timeline, the per-frame errors, the manifolds, the evaluation
# bars and the confusion matrix. Needs Debian's chromium and nodejs (no downloads).
# Usage: bash scripts/figures.sh [REPORT.html] [FRAME]   (FRAME: the frame shown, default 300)
set -euo pipefail
cd "$(dirname "$0")/.."
report="${1:-out/main/report.html}"
frame="${2:-300}"
chromium="${CHROMIUM:-/usr/bin/chromium}"
[ -f "$report" ] || { echo "figures: no report at $report; run bash scripts/main.sh first" >&2; exit 1; }
[ -x "$chromium" ] || { echo "figures: no Chromium at $chromium (apt-get install chromium)" >&2; exit 1; }
command -v node >/dev/null || { echo "figures: needs Node.js (apt-get install nodejs)" >&2; exit 1; }
artefacts=$(mktemp -d)
trap 'rm -rf "$artefacts"' EXIT
node tests/report/browser_check.mjs --chromium "$chromium" --report "$report" --artefacts "$artefacts" \
  --truth yes --expect 0="$(awk -F, 'NR == 2 { print $2 }' "$(dirname "$report")/estimate.csv")" \
  --expect "$frame=$(awk -F, -v row=$((frame + 2)) 'NR == row { print $2 }' "$(dirname "$report")/estimate.csv")" \
  --figures docs/figures
