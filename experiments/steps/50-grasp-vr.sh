#!/usr/bin/env bash
# Thesis ch. 7-8 (Table 7.2, Fig. 8.3, touch accuracy): simulated VR recordings (Leap hand +
# 3-D gaze), one sample file per recording, leave-one-subject-out of the VR networks.
# Env: SCALE, BIN; optional SEED, EPOCHS, JOBS.
set -euo pipefail
here="$(dirname "$0")"
source "$here/grasp-common.inc"
data=datasets/generated/vr
"$BIN/handpose-synth" grasp --experiment vr --seed "$seed" --scale "$SCALE" --out "$data"
files=()
for rec in "$data"/*/recording.toml; do
  dir="$(dirname "$rec")"
  name="$(basename "$dir")"
  subject="$(sed -n 's/^subject *= *"\(.*\)"/\1/p' "$rec" | head -n 1)"
  object="$(sed -n 's/^object *= *"\(.*\)"/\1/p' "$rec" | head -n 1)"
  "$BIN/handpose-analyze" prepare-vr --leap "$dir/leap.json" --gaze3d "$dir/gaze.csv" --annotations "$dir/annotations.csv" \
    --trial "$name" --subject "${subject:-$name}" --object "${object:-object}" --out "$data/samples-$name.h5"
  files+=("$data/samples-$name.h5")
done
"$BIN/handpose-crossval" grasp --config experiments/configs/table-7.2.toml --seed "$seed" \
  --data "${files[@]}" --epochs "$epochs" --jobs "$jobs" --threads "$threads" --report reports/table-7.2
