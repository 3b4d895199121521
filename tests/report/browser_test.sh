#!/usr/bin/env bash
# The report in a real browser: trains a small two-activity model on real Bandai files,
# tracks a 1,500-frame sequence of held-out takes, writes the report and opens it in
# headless Chromium (browser_check.mjs): no console errors, skeleton drawn, scrubbing shows
# the right activity, playback frame times. Skips (exit 77) with a message when Chromium,
# Node or the data are missing. Artefacts: <build>/tests/artefacts/report-browser/.
# Usage: browser_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build="$1"; source_dir="$2"
bin="$build/bin"
chromium="${CHROMIUM:-/usr/bin/chromium}"
if [ ! -x "$chromium" ]; then
  echo "SKIPPED: no Chromium at $chromium (install the Debian package 'chromium', as .ci/run does, or set CHROMIUM)"
  exit 77
fi
if ! command -v node >/dev/null; then
  echo "SKIPPED: needs Node.js to drive Chromium (Debian package 'nodejs', as .ci/run installs)"
  exit 77
fi
data="${MANITRACK_DATA:-$source_dir/../shared/data}"
bandai="$data/bandai-namco/dataset-2/data"
if [ ! -d "$bandai" ]; then
  echo "SKIPPED: no Bandai dataset-2 under $data (set MANITRACK_DATA)"
  exit 77
fi
work=$(mktemp -d "${TMPDIR:-/tmp}/manitrack-report-browser.XXXXXX")
trap 'rm -rf "$work"' EXIT
artefacts="$build/tests/artefacts/report-browser"
mkdir -p "$artefacts"

# Model: wave-right-hand and raise-up-right-hand, normal style, takes 1-2.
{
  echo "file,subject,activity,take"
  for a in wave-right-hand raise-up-right-hand; do
    for t in 001 002; do echo "$bandai/dataset-2_${a}_normal_${t}.bvh,normal,$a,$t"; done
  done
} > "$work/train.csv"
"$bin/manitrack-train" --config "$source_dir/share/configs/default.ini" --manifest "$work/train.csv" \
  --set tracker.particles=200 --set embedder.k=10 --set embedder.subsample=1 --set embedder.temporal_exclusion=3 \
  --out "$work/model.mtm" 2> "$work/train.log" || { cat "$work/train.log"; exit 1; }

# Test sequence: held-out takes of both activities in several styles, played one after the
# other until 1,500 frames (sensors and ground truth concatenated, frames renumbered).
{
  echo "file,subject,activity,take"
  for s in normal active; do
    for t in 003 004 005 006; do
      for a in wave-right-hand raise-up-right-hand; do
        f="$bandai/dataset-2_${a}_${s}_${t}.bvh"
        [ -f "$f" ] && echo "$f,$s,$a,$t"
      done
    done
  done
} > "$work/test.csv"
"$bin/manitrack-synth" --manifest "$work/test.csv" --noise --out "$work/synth" 2> "$work/synth.log" || { cat "$work/synth.log"; exit 1; }
mkdir -p "$work/seq"
for name in sensors.csv activity.csv rotations.csv positions.csv; do
  tail -n +2 "$work/synth/sequences.csv" | cut -d, -f1 | while read -r seq; do echo "$work/synth/$seq/$name"; done |
    xargs awk -F, -v OFS=, -v limit=1500 'FNR == 1 { if (NR == 1) print; next } n < limit { $1 = n++; print }' \
    > "$work/seq/$name"
done
frames=$(( $(wc -l < "$work/seq/sensors.csv") - 1 ))
echo "test sequence: $frames frames"
[ "$frames" -eq 1500 ] || { echo "FAIL: expected 1500 frames of held-out takes, found $frames"; exit 1; }

"$bin/manitrack-track" --model "$work/model.mtm" --sensors "$work/seq/sensors.csv" --out "$work/estimate.csv" \
  --mass "$work/mass.csv" --quiet
"$bin/manitrack-report" --model "$work/model.mtm" --estimate "$work/estimate.csv" --truth "$work/seq" --mass "$work/mass.csv" \
  --title "browser test: 1,500 frames" --out "$artefacts/report.html" 2> "$work/report.log" || { cat "$work/report.log"; exit 1; }
cat "$work/report.log"
bytes=$(stat -c %s "$artefacts/report.html")
echo "report: $bytes bytes"
[ "$bytes" -lt 10000000 ] || { echo "FAIL: the report of 1,500 frames is $bytes bytes, expected under 10 MB"; exit 1; }

# Frames to seek to and the activity the estimate has there (column 2 of estimate.csv).
expect=()
# Two frames on either side of the first switch of the estimate, so an off-by-one shows.
switch=$(awk -F, 'NR > 2 && $2 != prev { print NR - 2; exit } { prev = $2 }' "$work/estimate.csv")
for k in 0 377 750 1123 1499 $((switch - 1)) "$switch"; do
  expect+=(--expect "$k=$(awk -F, -v row=$((k + 2)) 'NR == row { print $2 }' "$work/estimate.csv")")
done
node "$source_dir/tests/report/browser_check.mjs" --chromium "$chromium" \
  --report "$artefacts/report.html" --artefacts "$artefacts" --truth yes --bench 1500 "${expect[@]}"
