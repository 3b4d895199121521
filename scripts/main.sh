#!/usr/bin/env bash
# The main job from a fresh machine: install missing packages, build into build/, then
#   1. train the default compound model on bandai-10 fold take-6 (takes 1-5 train),
#   2. synthesise the fold's noisy held-out test sequences (virtual sensors + ground truth),
#   3. track one of them with manitrack-track (per-frame CSV and the motion as BVH),
#   4. evaluate default and temporal against the baselines on the whole fold and print the table,
#   5. write the HTML report of the tracked sequence (with the evaluation).
# Outputs go to out/main/ (MANITRACK_OUT to change). Data: ../shared/data or $MANITRACK_DATA.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/deps.sh
manitrack_ensure_packages
manitrack_build "$@"

bin="$MANITRACK_BUILD_DIR/bin"
out="${MANITRACK_OUT:-$MANITRACK_ROOT/out/main}"
fold="bandai-10/take-6"
config="share/configs/default.ini"
mkdir -p "$out"

echo "== 1/5 train: $config on $fold"
"$bin/manitrack-train" --config "$config" --split "$fold" --out "$out/model.mtm"

echo "== 2/5 synthesise the held-out test sequences of $fold (noisy sensors)"
"$bin/manitrack-synth" --fold "$fold" --noise --seed 1 --truth-bvh --out "$out/test" --force
sequence=$(find "$out/test" -name sensors.csv -printf '%h\n' | sort | head -n 1)

echo "== 3/5 track $(basename "$sequence")"
"$bin/manitrack-track" --model "$out/model.mtm" --sensors "$sequence/sensors.csv" --out "$out/estimate.csv" \
  --bvh "$out/estimate.bvh" --mass "$out/mass.csv"

echo "== 4/5 evaluate default and temporal against the baselines on $fold (noisy)"
# temporal = default + observation history + activity HMM (share/configs/temporal.ini); the
# causal lookup: kNN on [s_t, s_t-4, s_t-8] with an activity HMM; the same lookup self-calibrating
# as the tracker does; and the strongest causal baseline, that lookup with its pose fitted to the
# sensors as default.ini fits the tracker's (docs/evaluation.md). Baselines named without a config
# take default.ini's [sensor_fit] (on), so the plain ones say sensor_fit.fraction=0.
lookup="temporal_lookup[temporal_lookup.offsets=0,-4,-8;temporal_lookup.activity=hmm"
"$bin/manitrack-evaluate" --config "$config" --split "$fold" --noise on --out "$out/evaluation" \
  --methods "default,temporal,nearest_neighbour[sensor_fit.fraction=0],direct_regression[sensor_fit.fraction=0],$lookup;sensor_fit.fraction=0],$lookup;temporal_lookup.self_calibration=neighbours;sensor_fit.fraction=0],$lookup;temporal_lookup.self_calibration=neighbours]"

echo "== 5/5 report of $(basename "$sequence")"
"$bin/manitrack-report" --model "$out/model.mtm" --estimate "$out/estimate.csv" --truth "$sequence" --mass "$out/mass.csv" \
  --evaluation "$out/evaluation" --prior-contours --title "manitrack: $(basename "$sequence") ($fold, noisy sensors)" \
  --out "$out/report.html"

echo
cat "$out/evaluation/table.md"
cat <<MSG

Outputs:
  model              $out/model.mtm
  test sequences     $out/test/   (sensors.csv + ground truth per sequence; docs/formats.md)
  tracked sequence   $out/estimate.csv   (from $sequence/sensors.csv; particle mass per activity: $out/mass.csv)
  evaluation         $out/evaluation/   (table.md, activities.csv, confusion.csv, report.json)
  report             $out/report.html   (open in any browser, no network needed)
  motion (BVH)       $out/estimate.bvh   estimate, and $sequence/truth.bvh   truth
                     (Blender: File > Import > Motion Capture (.bvh), Scale 0.01: the files are in cm)
MSG
