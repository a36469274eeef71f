# Shared settings of the grasp steps (sourced; not a .sh, so run-all does not run it).
# Epochs scale with SCALE (40 at --scale 1, the thesis setting; at least 3).
seed="${SEED:-1}"
epochs="${EPOCHS:-$(awk -v s="$SCALE" 'BEGIN { e = int(40 * s + 0.5); if (e < 3) e = 3; if (e > 40) e = 40; print e }')}"
cores="$(nproc 2>/dev/null || echo 2)"
jobs="${JOBS:-$cores}"
threads="$cores"
# Every FRAME_STRIDE-th video frame is used (24 fps / 4 = 6 fps; LSTM windows L / 4 frames, the
# same 2.1 s): training on every frame of 24 fps video does not fit the main job's hour on 2
# cores (measured: the gaze LSTM alone ran at ~160 samples/s on a loaded core).
frame_stride="${FRAME_STRIDE:-4}"
# Frame and hand-crop side for the image networks (experiments/configs/train/*.toml match it).
image_size="${IMAGE_SIZE:-32}"

# Hand segmenter for the image networks' hand crops (thesis §6.3: a random forest trained on a
# few hand-labelled frames). A user labels a handful of frames; we stand in for that with the
# simulator's masks of SEG_FRAMES frames of each of two recordings of a separate, small
# labelling session (its own seed), so that no mask of the evaluated recordings is used.
# Usage: train_segmenter EXPERIMENT OUT.yml
seg_frames="${SEG_FRAMES:-6}"
train_segmenter() {
  local experiment="$1" out="$2" label_dir="datasets/generated/$1-labelling"
  # Scale 0.02: two recordings of bottles (100 grasp sets), a few short ones of stick / tasks.
  "$BIN/handpose-synth" grasp --experiment "$experiment" --seed "$((seed + 1000))" --scale 0.02 --out "$label_dir"
  # 20 trees of depth 12 at 80 px work width: the crop only needs the hand's centroid, and
  # this keeps prepare at ~100 frames/s on one core (40 trees at 160 px: ~18 frames/s).
  "$BIN/handpose-analyze" train-segmenter "$label_dir" --frames "$seg_frames" --trees 20 --depth 12 --work-width 80 \
    --seed "$seed" --out "$out"
}
