#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Reproduces models/spherenet_outdoor.pt (street LiDAR, R = 2.0 m) from nothing but this repository:
# synthetic LiDAR sequences (KITTI layout) -> patch-pair shards -> training -> TorchScript export. Every step is
# one command with its seed; each can be rerun alone (training resumes from its last checkpoint).
#   scripts/make_outdoor_model.sh [WORK_DIR] [--msf]   (default WORK_DIR: ./data_gen; ~4 GB of disk)
# --msf makes the multiscale-fusion variant (3 x 5 x 20 x 40 grids, scnn-w8-msf) into
# models/spherenet_outdoor_msf.pt instead. On a 2-core machine: steps 1-2 ~6 min, step 3 ~60 min.
# Test sequences (seeds 777, 778; tools/outdoor_eval.sh) are never used here.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
work=${1:-$root/data_gen}
variant=${2:-}
build=${SPHERENET_BUILD_DIR:-$root/build}
py=/usr/bin/python3
"$root/scripts/build.sh" >/dev/null
mkdir -p "$work"
msf=() suffix="" model=scnn-w8
if [ "$variant" = "--msf" ]; then msf=(--msf) suffix=_msf model=scnn-w8-msf; fi

# 1. Synthetic streets scanned by a 64-beam LiDAR at 2 Hz (~4 m between scans): 16 training sequences, and
#    2 validation sequences of another seed.
[ -f "$work/outdoor_train_300/manifest.json" ] || "$build/spherenet_synth" --mode outdoor \
  --out "$work/outdoor_train_300" --sequences 16 --scans 60 --scan-rate 2 --seed 300 --quiet
[ -f "$work/outdoor_val_301/manifest.json" ] || "$build/spherenet_synth" --mode outdoor \
  --out "$work/outdoor_val_301" --sequences 2 --first-sequence 20 --scans 60 --scan-rate 2 --seed 301 --quiet

# 2. Patch pairs of every scan with each later scan 5-15 m away, cut at R = 2.0 m (every distance of the cut
#    and of the augmentation scales with R: spherenet_patches --help).
cut=(--radius 2.0 --pair-distance 5,15 --patches-per-pair 32 --augment 0.5 "${msf[@]}")
[ -f "$work/shards_outdoor_train$suffix/index.json" ] || "$build/spherenet_patches" \
  --dataset "$work/outdoor_train_300" --out "$work/shards_outdoor_train$suffix" "${cut[@]}" --seed 1
[ -f "$work/shards_outdoor_val$suffix/index.json" ] || "$build/spherenet_patches" \
  --dataset "$work/outdoor_val_301" --out "$work/shards_outdoor_val$suffix" "${cut[@]}" --seed 2

# 3. Training (bf16 on CPU; checkpoints every epoch; rerunning resumes).
run=$work/runs/outdoor_w8$suffix
if [ -f "$run/last.pth" ]; then
  $py "$root/training/train.py" --resume "$run/last.pth"
else
  $py "$root/training/train.py" --train "$work/shards_outdoor_train$suffix" --val "$work/shards_outdoor_val$suffix" \
    --model $model --out "$run" --epochs 12 --lr-step-epochs 4 --bf16 --val-samples 2048 --seed 1 \
    --trained-on "spherenet_synth --mode outdoor seed 300, 16 sequences x 60 scans (2 Hz), pairs 5-15 m: 2110 pairs, 67,520 patch pairs at R = 2.0 m${suffix:+, MSF grids}"
fi

# 4. Export the best checkpoint (by held-out top-1) with its metadata.
$py "$root/training/train.py" --export "$run/best.pth" --to "$root/models/spherenet_outdoor$suffix.pt"
