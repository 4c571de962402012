#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Speed evidence (issue 10), everything from this build in one go, on the full-resolution 3dmatch-mini pair:
#  1. stages (spherenet_microbench, best of 2): both patch front ends; the network in its training form
#     (the v0.1 file, taken from git history) and in the bundled inference form; matching and RANSAC;
#  2. whole spherenet_register processes, interleaved with FPFH (A B C D FPFH, 5 runs, medians):
#     v0.1 (--front-end reference, training-form network, keypoints from the full cloud), reference front end
#     + bundled network, the fast front end (issue 10's defaults, still the full cloud), and the defaults
#     (keypoints from the R/6 voxel copy); at 5000 keypoints, then the defaults at 2500 and 1000.
# usage: tools/speed_report.sh [OUT_DIR=out/speed]
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/out/speed}
build=${SPHERENET_BUILD_DIR:-$root/build}
frag=${SPHERENET_SHARED_DIR:-$root/../shared}/benchmarks/3dmatch-mini/fragments/7-scenes-redkitchen
mkdir -p "$out"
# The default model as v0.1 shipped it (Conv3d training form): the last commit before its re-export.
v01_model=$out/spherenet_default_training_form.pt
git -C "$root" show b993731:models/spherenet_default.pt >"$v01_model"
bundled=${MODEL:-$root/models/spherenet_default.pt}  # MODEL=FILE: another inference-form model
mb=$build/spherenet_microbench
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE}  # spinning OpenMP threads distort every time on a shared machine

"$mb" --cloud "$frag/cloud_bin_0.ply" --repeat 2 --model "$v01_model,$bundled" >"$out/stages.txt" 2>&1
# Explicit flags (what the defaults are), so that the output says what ran.
"$mb" --compare fpfh "$frag/cloud_bin_1.ply" "$frag/cloud_bin_0.ply" --runs 5 \
  --scnn-variants "--front-end reference --model $v01_model --voxel 0;--front-end reference --model $bundled --voxel 0;--front-end fast --model $bundled --voxel 0;--front-end fast --model $bundled" \
  >"$out/compare_5000.txt" 2>&1
for kp in 2500 1000; do
  "$mb" --compare fpfh "$frag/cloud_bin_1.ply" "$frag/cloud_bin_0.ply" --runs 5 --keypoints "$kp" \
    --scnn-variants "--front-end fast --model $bundled" >"$out/compare_$kp.txt" 2>&1
done
# One process's own stage times (what a program embedding the library pays per pair, start-up excluded).
"$build/spherenet_register" "$frag/cloud_bin_1.ply" "$frag/cloud_bin_0.ply" --front-end fast --model "$bundled" \
  >"$out/register_times.txt" 2>&1
grep "times" "$out/register_times.txt"
grep -H "median" "$out"/compare_*.txt
