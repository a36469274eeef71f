#!/usr/bin/env bash
# Thesis §6.7 (Table 6.4): stick grasping at five marked locations, leave-one-subject-out.
# Env: SCALE, BIN; optional SEED, EPOCHS, JOBS, SEG_FRAMES.
set -euo pipefail
here="$(dirname "$0")"
source "$here/grasp-common.inc"
data=datasets/generated/stick
# The protocol is 5 subjects x 5 sets (one recording per subject); below 5 sets (SCALE < 0.2)
# there would be fewer than five subjects to leave out (at 0.05 only one, which cannot be
# cross-validated), so the stick data is simulated at no less than one set per subject.
stick_scale=$(awk -v s="$SCALE" 'BEGIN { print (s < 0.2 ? 0.2 : s) }')
[ "$stick_scale" = "$SCALE" ] || echo "30-grasp-stick: SCALE $SCALE gives fewer than 5 subjects; simulating the stick experiment at scale $stick_scale (one set per subject)" >&2
"$BIN/handpose-synth" grasp --experiment stick --seed "$seed" --scale "$stick_scale" --out "$data"
train_segmenter stick "$data/segmenter.yml"
"$BIN/handpose-analyze" prepare "$data" --image-size "$image_size" --segmenter "$data/segmenter.yml" --out "$data/samples.h5"
"$BIN/handpose-crossval" grasp --config experiments/configs/table-6.4.toml --seed "$seed" \
  --data "$data/samples.h5" --epochs "$epochs" --frame-stride "$frame_stride" --jobs "$jobs" --threads "$threads" --report reports/table-6.4
