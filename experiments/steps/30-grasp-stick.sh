#!/usr/bin/env bash
# Thesis §6.7 (Table 6.4): stick grasping at five marked locations, leave-one-subject-out.
# Env: SCALE, BIN; optional SEED, EPOCHS, JOBS.
set -euo pipefail
here="$(dirname "$0")"
source "$here/grasp-common.inc"
data=datasets/generated/stick
"$BIN/handpose-synth" grasp --experiment stick --seed "$seed" --scale "$SCALE" --out "$data"
"$BIN/handpose-analyze" prepare "$data" --out "$data/samples.h5"
"$BIN/handpose-crossval" grasp --config experiments/configs/table-6.4.toml --seed "$seed" \
  --data "$data/samples.h5" --epochs "$epochs" --jobs "$jobs" --threads "$threads" --report reports/table-6.4
