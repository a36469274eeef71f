# Shared settings of the grasp steps (sourced; not a .sh, so run-all does not run it).
# Epochs scale with SCALE (40 at --scale 1, the thesis setting; at least 3).
seed="${SEED:-1}"
epochs="${EPOCHS:-$(awk -v s="$SCALE" 'BEGIN { e = int(40 * s + 0.5); if (e < 3) e = 3; if (e > 40) e = 40; print e }')}"
cores="$(nproc 2>/dev/null || echo 2)"
jobs="${JOBS:-$cores}"
threads="$cores"
