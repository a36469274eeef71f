#!/usr/bin/env bash
# Thesis §6.8 (Table 6.5, Fig. 6.21): tasks that require grasping; rare grasps dropped, the rest
# co-clustered into four groups, networks rerun on the groups. Env: SCALE, BIN; optional SEED,
# EPOCHS, JOBS, SEG_FRAMES.
set -euo pipefail
here="$(dirname "$0")"
source "$here/grasp-common.inc"
data=datasets/generated/tasks
# 40 epochs (the thesis's) at every SCALE: measured at SCALE 0.25 with 10 epochs, every network's
# training accuracy stayed at the idle share for all 10 epochs and each answered idle on every
# test frame; the image networks train on cached features (~1.4 s an epoch), so 40 cost little.
epochs="${EPOCHS:-40}"
"$BIN/handpose-synth" grasp --experiment tasks --seed "$seed" --scale "$SCALE" --out "$data"
train_segmenter tasks "$data/segmenter.yml"
"$BIN/handpose-analyze" prepare "$data" --image-size "$image_size" --segmenter "$data/segmenter.yml" --out "$data/samples.h5"
# At small scales a class may not reach the thesis's 75 frames although it is common; scale it.
min_frames=$(awk -v s="$SCALE" 'BEGIN { m = int(75 * s + 0.5); if (m < 10) m = 10; if (m > 75) m = 75; print m }')
"$BIN/handpose-crossval" grasp --config experiments/configs/table-6.5.toml --seed "$seed" \
  --data "$data/samples.h5" --min-class-frames "$min_frames" --epochs "$epochs" --frame-stride "$frame_stride" --jobs "$jobs" --threads "$threads" \
  --report reports/table-6.5
# Evaluation only (the method never reads the truth): the found groups against the simulator's
# grasp families, appended to the report.
truth_file="$(ls "$data"/truth/*.h5 | head -n 1)"
/usr/bin/python3 experiments/tools/grouping-vs-truth.py reports/table-6.5/grouping.json "$truth_file" > reports/table-6.5/grouping-vs-truth.md.tmp
mv reports/table-6.5/grouping-vs-truth.md.tmp reports/table-6.5/grouping-vs-truth.md
cat reports/table-6.5/report.md <(echo) reports/table-6.5/grouping-vs-truth.md > reports/table-6.5/report.md.tmp
mv reports/table-6.5/report.md.tmp reports/table-6.5/report.md
