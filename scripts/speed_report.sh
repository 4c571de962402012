#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Speed evidence (issue 10): per-stage microbenchmarks and whole-pipeline SCNN-vs-FPFH ratios on the
# full-resolution 3dmatch-mini pair, at 5000 / 2500 / 1000 keypoints. With OLD_BUILD=DIR (a build of an
# earlier commit) the stage tables and the 5000-keypoint ratio of that build are measured interleaved with
# this one (old, new, old, new), so before/after come from one run.
# usage: [OLD_BUILD=DIR] scripts/speed_report.sh [OUT_DIR=out/speed]
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/out/speed}
new=${SPHERENET_BUILD_DIR:-$root/build}
frag=${SPHERENET_SHARED_DIR:-$root/../shared}/benchmarks/3dmatch-mini/fragments/7-scenes-redkitchen
mkdir -p "$out"
builds=("$new")
[ -n "${OLD_BUILD:-}" ] && builds=("$OLD_BUILD" "$new")
for round in 1 2; do
  for b in "${builds[@]}"; do
    tag=$([ "$b" = "$new" ] && echo new || echo old)
    "$b/spherenet_microbench" --cloud "$frag/cloud_bin_0.ply" --repeat 2 >"$out/stages_${tag}_$round.txt" 2>&1
    "$b/spherenet_microbench" --compare fpfh "$frag/cloud_bin_1.ply" "$frag/cloud_bin_0.ply" --runs 5 \
      >"$out/compare_${tag}_5000_$round.txt" 2>&1
  done
done
for kp in 2500 1000; do
  "$new/spherenet_microbench" --compare fpfh "$frag/cloud_bin_1.ply" "$frag/cloud_bin_0.ply" --runs 5 --keypoints "$kp" \
    >"$out/compare_new_${kp}.txt" 2>&1
done
"$new/spherenet_microbench" --matching-only --repeat 3 >"$out/matching_new.txt" 2>&1
grep -H "median" "$out"/compare_*.txt
