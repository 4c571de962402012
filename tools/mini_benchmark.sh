#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Re-measures every 3dmatch-mini number of docs/results/real_pairs.md (its first two tables): main
# 3DMatch/3DLoMatch at 5000 keypoints with the keypoint sweep, 3DMatch-noise 1-4 and the rotated
# benchmark, SCNN (default model) and FPFH through the same keypoints, matching and RANSAC.
# usage: tools/mini_benchmark.sh [OUT_DIR] [SHARED_DIR]     (prints one summary table at the end)
#   MODEL=FILE     the SCNN model (default: models/spherenet_default.pt)
#   EXTRA='ARGS'   more spherenet_benchmark arguments for every run (e.g. '--front-end reference')
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/out/readme}
shared=${2:-$root/../shared}
build=${SPHERENET_BUILD_DIR:-$root/build}
bench=$build/spherenet_benchmark
data=$shared/benchmarks/3dmatch-mini
model=${MODEL:-$root/models/spherenet_default.pt}
# shellcheck disable=SC2206  # EXTRA is a list of arguments
common=(--dataset "$data" --methods "scnn:$model,fpfh" --seed 42 --no-progress ${EXTRA:-})
mkdir -p "$out"
"$bench" "${common[@]}" --benchmark both --keypoints 5000,2500,1000,500,250 --out "$out/kp" >"$out/kp.log"
for n in 1 2 3 4; do
  "$bench" "${common[@]}" --benchmark 3DMatch --noise "$n" --out "$out/noise$n" >"$out/noise$n.log"
done
"$bench" "${common[@]}" --benchmark both --rotated --out "$out/rot" >"$out/rot.log"
/usr/bin/python3 "$root/tools/mini_tables.py" "$out"
