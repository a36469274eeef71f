#!/usr/bin/env bash
# Thesis §6.2-6.6 (Tables 6.2, 6.3; Figs. 6.15-6.18): simulate the controlled bottle-grasping
# experiment, preprocess the recordings into samples, then leave-one-object-out and
# leave-one-subject-out cross-validation of the hand image, gaze and combined networks.
# Env: SCALE (fraction of the thesis-sized protocol), BIN; optional SEED, EPOCHS, JOBS.
set -euo pipefail
here="$(dirname "$0")"
source "$here/grasp-common.inc"
data=datasets/generated/bottles
"$BIN/handpose-synth" grasp --experiment bottles --seed "$seed" --scale "$SCALE" --out "$data"
"$BIN/handpose-analyze" prepare "$data" --out "$data/samples.h5"
for table in 6.2 6.3; do
  "$BIN/handpose-crossval" grasp --config "experiments/configs/table-$table.toml" --seed "$seed" \
    --data "$data/samples.h5" --epochs "$epochs" --jobs "$jobs" --threads "$threads" --report "reports/table-$table"
done
