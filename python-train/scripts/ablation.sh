#!/usr/bin/env bash
# One row of the ablation in docs/TRAINING.md: trains NAME with the given switches on the
# default 2,500-vertex set (one thread), exports it, evaluates it (48 pairs per split, and from a
# shuffled half of the pose source), and appends its training time to runs/ablation/times.txt.
#
#   python-train/scripts/ablation.sh NAME [train switches...]
#   python-train/scripts/ablation.sh teacher --teacher --no-gan --no-geodesic --stages 1000 0 0
set -euo pipefail
cd "$(dirname "$0")/../.."
export OMP_NUM_THREADS=1
data=${DATA:-runs/data/wide2500}
name=$1
shift
out=runs/ablation/$name
mkdir -p runs/ablation
start=$(date +%s)
.venv/bin/python -m iep_train.train --data "$data" --out "$out" "$@" >"$out.train.log" 2>&1
echo "$name train_s $(($(date +%s) - start))" >>runs/ablation/times.txt
.venv/bin/python -m iep_train.export "$out" -o "$out.pt" >/dev/null
.venv/bin/python -m iep_train.evaluate "$out.pt" --name "$name" --data "$data" --pairs 48 \
    --shuffled-half --out "$out.eval" >"$out.eval.log" 2>&1
