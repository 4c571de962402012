#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Speed/accuracy frontier of the SCNN pipeline (issue 10): for each model and keypoint count,
#  1. whole spherenet_register processes on the full-resolution 3dmatch-mini pair, every model interleaved
#     with the FPFH pipeline (A B FPFH, 5 runs, medians; spherenet_microbench --compare fpfh);
#  2. registration recall on 3dmatch-mini (3DMatch + 3DLoMatch) and on the synthetic validation set
#     (spherenet_synth seed 999, never used for training), all models in one spherenet_benchmark run.
# usage: tools/frontier.sh [OUT_DIR=out/frontier] [SYNTH_VAL=data_gen/synth_val]
#   MODELS='A.pt B.pt'   models to compare (default: the bundled default and models/spherenet_w4.pt)
#   KEYPOINTS=5000,2500,1000
#   STEPS='time mini synth'   which parts to run
# Prints the medians and the RR summaries; the raw outputs stay in OUT_DIR.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/out/frontier}
synth_val=${2:-$root/data_gen/synth_val}
build=${SPHERENET_BUILD_DIR:-$root/build}
shared=${SPHERENET_SHARED_DIR:-$root/../shared}
mini=$shared/benchmarks/3dmatch-mini
frag=$mini/fragments/7-scenes-redkitchen
read -r -a models <<<"${MODELS:-$root/models/spherenet_default.pt $root/models/spherenet_w4.pt}"
keypoints=${KEYPOINTS:-5000,2500,1000}
steps=${STEPS:-time mini synth}
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE}  # spinning OpenMP threads distort every time on a shared machine
mkdir -p "$out"

variants=""
methods=""
for m in "${models[@]}"; do
  [ -f "$m" ] || { echo "frontier.sh: no model file $m" >&2; exit 2; }
  variants+="${variants:+;}--model $m"
  methods+="${methods:+,}scnn:$m"
done

if [[ " $steps " == *" time "* ]]; then
  for kp in ${keypoints//,/ }; do
    "$build/spherenet_microbench" --compare fpfh "$frag/cloud_bin_1.ply" "$frag/cloud_bin_0.ply" --runs 5 \
      --keypoints "$kp" --scnn-variants "$variants" >"$out/compare_$kp.txt" 2>&1
    echo "== $kp keypoints"
    grep "median" "$out/compare_$kp.txt"
  done
fi
bench=(--keypoints "$keypoints" --benchmark both --seed 42 --no-progress)
if [[ " $steps " == *" mini "* ]]; then
  "$build/spherenet_benchmark" --dataset "$mini" --methods "$methods" "${bench[@]}" --out "$out/mini" \
    >"$out/mini.log" 2>&1
  grep " RR " "$out/mini.log"
fi
if [[ " $steps " == *" synth "* ]]; then
  "$build/spherenet_benchmark" --dataset "$synth_val" --methods "$methods" "${bench[@]}" \
    --cache "$out/cache_synth" --out "$out/synth_val" >"$out/synth_val.log" 2>&1
  grep " RR " "$out/synth_val.log"
fi
