#!/usr/bin/env bash
# Thesis §6.2-6.6 (Tables 6.2, 6.3; Figs. 6.15-6.18): simulate the controlled bottle-grasping
# experiment, train the hand segmenter on a few labelled frames of a separate session, preprocess
# the recordings into samples (gaze, frames, hand crops), then leave-one-object-out and
# leave-one-subject-out cross-validation of the hand image, gaze and combined networks.
# Env: SCALE (fraction of the thesis-sized protocol), BIN; optional SEED, EPOCHS, JOBS, SEG_FRAMES.
set -euo pipefail
here="$(dirname "$0")"
source "$here/grasp-common.inc"
data=datasets/generated/bottles
"$BIN/handpose-synth" grasp --experiment bottles --seed "$seed" --scale "$SCALE" --out "$data"
train_segmenter bottles "$data/segmenter.yml"
"$BIN/handpose-analyze" prepare "$data" --image-size "$image_size" --segmenter "$data/segmenter.yml" --out "$data/samples.h5"
for table in 6.2 6.3; do
  "$BIN/handpose-crossval" grasp --config "experiments/configs/table-$table.toml" --seed "$seed" \
    --data "$data/samples.h5" --epochs "$epochs" --frame-stride "$frame_stride" --jobs "$jobs" --threads "$threads" --report "reports/table-$table"
done
