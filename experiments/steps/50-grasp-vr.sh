#!/usr/bin/env bash
# Thesis ch. 7-8 (Table 7.2, Fig. 8.3, touch accuracy): simulated VR recordings (Leap hand +
# 3-D gaze), one sample file per recording, leave-one-subject-out of the VR networks over five
# of the subjects (§7.3: "for five of the subjects recruited"; VR_SUBJECTS, default the first
# five of the simulated fifteen). Env: SCALE, BIN; optional SEED, EPOCHS, JOBS, VR_SUBJECTS.
set -euo pipefail
here="$(dirname "$0")"
source "$here/grasp-common.inc"
data=datasets/generated/vr
subjects="${VR_SUBJECTS:-V1 V2 V3 V4 V5}"
# Scale 0.05 gives one recording per subject for the first 15 recordings; the five subjects
# need at least 5 of them, which every SCALE >= 0.014 gives (docs/synth-grasp.md: diagonal order).
"$BIN/handpose-synth" grasp --experiment vr --seed "$seed" --scale "$SCALE" --out "$data"
files=()
for rec in "$data"/*/recording.toml; do
  dir="$(dirname "$rec")"
  name="$(basename "$dir")"
  subject="$(sed -n 's/^subject *= *"\(.*\)"/\1/p' "$rec" | head -n 1)"
  object="$(sed -n 's/^object *= *"\(.*\)"/\1/p' "$rec" | head -n 1)"
  case " $subjects " in *" ${subject:-$name} "*) ;; *) continue ;; esac
  "$BIN/handpose-analyze" prepare-vr --leap "$dir/leap.json" --gaze3d "$dir/gaze.csv" --annotations "$dir/annotations.csv" \
    --trial "$name" --subject "${subject:-$name}" --object "${object:-object}" --out "$data/samples-$name.h5"
  files+=("$data/samples-$name.h5")
done
[ "${#files[@]}" -ge 2 ] || { echo "50-grasp-vr: only ${#files[@]} recordings of subjects $subjects at SCALE $SCALE; need >= 2" >&2; exit 1; }
"$BIN/handpose-crossval" grasp --config experiments/configs/table-7.2.toml --seed "$seed" \
  --data "${files[@]}" --epochs "$epochs" --frame-stride "$frame_stride" --jobs "$jobs" --threads "$threads" --report reports/table-7.2
