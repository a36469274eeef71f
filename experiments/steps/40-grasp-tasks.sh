#!/usr/bin/env bash
# Thesis §6.8 (Table 6.5, Fig. 6.21): tasks that require grasping; rare grasps dropped, the rest
# co-clustered into four groups, networks rerun on the groups. Env: SCALE, BIN; optional SEED,
# EPOCHS, JOBS, SEG_FRAMES.
set -euo pipefail
here="$(dirname "$0")"
source "$here/grasp-common.inc"
data=datasets/generated/tasks
"$BIN/handpose-synth" grasp --experiment tasks --seed "$seed" --scale "$SCALE" --out "$data"
train_segmenter tasks "$data/segmenter.yml"
"$BIN/handpose-analyze" prepare "$data" --image-size "$image_size" --segmenter "$data/segmenter.yml" --out "$data/samples.h5"
# At small scales a class may not reach the thesis's 75 frames although it is common; scale it.
min_frames=$(awk -v s="$SCALE" 'BEGIN { m = int(75 * s + 0.5); if (m < 10) m = 10; if (m > 75) m = 75; print m }')
"$BIN/handpose-crossval" grasp --config experiments/configs/table-6.5.toml --seed "$seed" \
  --data "$data/samples.h5" --min-class-frames "$min_frames" --epochs "$epochs" --frame-stride "$frame_stride" --jobs "$jobs" --threads "$threads" \
  --report reports/table-6.5
