#!/usr/bin/env bash
# experiments/time-thesis-folds.sh [FOLD]: what one thesis-sized fold costs per network, measured
# through Slurm, so that a cluster's arrays can be sized (--time, --mem) before the full run.
#
# Thesis-sized: SCALE 1 bottles data, 64 px frames and hand crops, every frame, 40 epochs, the
# repository's thesis training configs (configs/train), as experiments/README's cluster job.
# FOLD (default 0) is a fold of Table 6.2's leave-one-object-out plan (0 = the fold holding out
# O1). Each network (gaze, hand, combined) is its own one-network run submitted with
# `--submit slurm --dry-run` and then only that fold's array index, so the three run as
# separate one-core tasks side by side. Prints, per network, training and test frames, wall and
# CPU seconds (fold.json's `seconds` and `cpu_seconds`) and the fold's error rates; sacct is not
# needed (scripts/slurm-local has no accounting).
#
# Env: BIN (default build/release/bin), DATA (default datasets/generated/thesis-bottles: made
# here when it has no samples.h5, the commands of experiments/steps/20-grasp-bottles.sh at SCALE
# 1), OUT (default reports/thesis-fold-timing), SBATCH_ARGS (e.g. "--partition=batch").
# Needs sbatch and squeue in PATH (on this machine: eval "$(scripts/slurm-local env)").
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-build/release/bin}
fold=${1:-0}
data=${DATA:-datasets/generated/thesis-bottles}
out=${OUT:-reports/thesis-fold-timing}
command -v sbatch > /dev/null || { echo "time-thesis-folds: no sbatch in PATH (a cluster, or: eval \"\$(scripts/slurm-local env)\")" >&2; exit 2; }

if [ ! -f "$data/samples.h5" ]; then
  echo "time-thesis-folds: making the SCALE 1 bottles data in $data ($(date -u +%T))"
  start=$(date +%s)
  "$BIN/handpose-synth" grasp --experiment bottles --seed 1 --scale 1 --out "$data"
  "$BIN/handpose-synth" grasp --experiment bottles --seed 1001 --scale 0.02 --out "$data-labelling"
  "$BIN/handpose-analyze" train-segmenter "$data-labelling" --frames 6 --trees 20 --depth 12 --work-width 80 \
    --seed 1 --out "$data/segmenter.yml"
  "$BIN/handpose-analyze" prepare "$data" --image-size 64 --segmenter "$data/segmenter.yml" --out "$data/samples.h5"
  echo "time-thesis-folds: data ready in $(( $(date +%s) - start )) s"
fi

sbatch_args=()
for a in ${SBATCH_ARGS:-}; do sbatch_args+=("--sbatch-arg=$a"); done
ids=()
for network in gaze hand combined; do
  report=$out/$network
  "$BIN/handpose-crossval" grasp --config experiments/configs/table-6.2.toml --data "$data/samples.h5" \
    --networks "$network" --seed 1 --epochs 40 --frame-stride 1 --train-configs configs/train \
    --report "$report" --submit slurm --dry-run --cpus-per-task 1 --mem 12G "${sbatch_args[@]}" > /dev/null
  ids+=("$(sbatch --parsable --array="$fold" "$report/slurm/folds.sbatch")")
  echo "time-thesis-folds: $network: fold $fold submitted as job ${ids[-1]%%;*}"
done
while [ -n "$(squeue -h -r -j "$(IFS=,; echo "${ids[*]%%;*}")" 2> /dev/null)" ]; do sleep 30; done

/usr/bin/python3 - "$out" "$fold" <<'EOF'
import glob, json, sys
out, fold = sys.argv[1], int(sys.argv[2])
print(f"| network | fold | train frames | test frames | wall s | CPU s | CPU ms / train frame | error | grasp error |")
print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
failed = False
for network in ["gaze", "hand", "combined"]:
    found = glob.glob(f"{out}/{network}/folds/fold-{fold:02d}-*/fold.json")
    if not found:
        print(f"| {network} | {fold} | (no fold.json: see {out}/{network}/slurm/logs/fold-{fold:02d}.out) |")
        failed = True
        continue
    j = json.load(open(found[0]))
    info, net = j["info"], j["info"]["networks"][network]
    errors = ""
    results = glob.glob(f"{out}/{network}/folds/fold-{fold:02d}-*/log.txt")
    for line in open(results[0]) if results else []:
        if f") {network}: error" in line:
            errors = line.split(": error ")[1].split(" (")[0].replace(", grasp error ", " | ")
    print(f"| {network} | {j['name']} | {info['train_frames']} | {info['test_frames']} | {net['seconds']:.0f} | "
          f"{net.get('cpu_seconds', float('nan')):.0f} | {1000 * net.get('cpu_seconds', float('nan')) / info['train_frames']:.1f} | {errors} |")
sys.exit(1 if failed else 0)
EOF
