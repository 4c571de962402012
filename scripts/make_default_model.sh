#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Reproduces models/spherenet_default.pt from nothing but this repository and ../shared/data (meshes):
# synthetic scans -> patch-pair shards -> training -> TorchScript export. Every step is one command with
# its seed; each can be rerun alone (training resumes from its last checkpoint).
#   scripts/make_default_model.sh [WORK_DIR]     (default WORK_DIR: ./data_gen; needs ~4 GB of disk)
#   NET=scnn-w4 MODEL_OUT=models/spherenet_w4.pt scripts/make_default_model.sh   (the compact w4 model)
# Steps 1-2 take ~10-15 min and step 3 ~40 min on a 2-core machine (w8; w4 about the same, data-bound).
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
work=${1:-$root/data_gen}
build=${SPHERENET_BUILD_DIR:-$root/build}
py=/usr/bin/python3
net=${NET:-scnn-w8}                                   # registry name (training/spherenet_models.py)
run=$work/runs/${net#scnn-}                           # runs/w8, runs/w4, ...
model_out=${MODEL_OUT:-$root/models/spherenet_default.pt}
"$root/scripts/build.sh" >/dev/null
mkdir -p "$work"

# 1. Synthetic indoor scans with exact GT (training scenes and held-out validation scenes, other seed).
[ -f "$work/synth_train/manifest.json" ] || \
  "$build/spherenet_synth" --out "$work/synth_train" --scenes 8 --fragments 30 --seed 100 --prefix synth-train
[ -f "$work/synth_val/manifest.json" ] || \
  "$build/spherenet_synth" --out "$work/synth_val" --scenes 2 --fragments 20 --seed 999 --prefix synth-val

# 2. Patch pairs voxelised by the library's own spheroid generator (augmentation: noise, outliers, density).
[ -f "$work/shards_train/index.json" ] || \
  "$build/spherenet_patches" --dataset "$work/synth_train" --out "$work/shards_train" --patches-per-pair 32 --augment 0.5 --seed 1
[ -f "$work/shards_val/index.json" ] || \
  "$build/spherenet_patches" --dataset "$work/synth_val" --out "$work/shards_val" --patches-per-pair 32 --augment 0.5 --seed 2

# 3. Training (bf16 autocast on CPU; checkpoints every epoch; rerunning resumes).
if [ -f "$run/last.pth" ]; then
  $py "$root/training/train.py" --resume "$run/last.pth"
else
  $py "$root/training/train.py" --train "$work/shards_train" --val "$work/shards_val" --model "$net" \
    --out "$run" --epochs 24 --lr-step-epochs 6 --bf16 --val-samples 2048 --seed 1 \
    --trained-on "spherenet_synth indoor: 8 scenes x 30 fragments seed 100 (train), 2 x 20 seed 999 (val); spherenet_patches 32/pair, augment 0.5"
fi

# 4. Export the best checkpoint (by held-out top-1) with its metadata.
$py "$root/training/train.py" --export "$run/best.pth" --to "$model_out"
