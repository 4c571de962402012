#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# The measurements of docs/results/multiway.md: spherenet_multiway on 3dmatch-mini's 7 redkitchen fragments
# (every gt pair scored from the global poses and from its own pairwise edge), on the 10 Stanford bunny scans
# (--preset object, RRE / RTE against bun.conf), each with and without --icp, and on synthetic sequences of 10, 50 and 200 fragments
# (window 5 + 5 loop candidates, SCNN with 1000 keypoints; ATE, wall time, peak memory).
# usage: tools/multiway_eval.sh [BUILD_DIR] [OUT_DIR]     (defaults: build, out/multiway_eval)
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build} out=${2:-$root/out/multiway_eval}
shared=$root/../shared
mw=$build/spherenet_multiway syn=$build/spherenet_synth score=$root/tools/multiway_eval.py
mkdir -p "$out"
timed() { /usr/bin/time -f "%e s wall, %U s user, %M KB peak" "$@"; }

echo "## 3dmatch-mini, 7-scenes-redkitchen (SCNN, defaults)"
for refine in "" --icp; do
  echo "### ${refine:-default}"
  timed "$mw" "$shared/benchmarks/3dmatch-mini/fragments/7-scenes-redkitchen" --out "$out/kitchen$refine" \
    --cache "$out/cache" --quiet $refine
  /usr/bin/python3 "$score" 3dmatch --poses "$out/kitchen$refine/poses.json" \
    --gt-root "$shared/benchmarks/3dmatch-mini/gt_result"
done

echo "## Stanford bunny, 10 scans (SCNN, --preset object)"
b=$shared/data/stanford_bunny/data
for refine in "" --icp; do
  echo "### ${refine:-default}"
  timed "$mw" "$b"/bun000.ply "$b"/bun045.ply "$b"/bun090.ply "$b"/bun180.ply "$b"/bun270.ply "$b"/bun315.ply \
    "$b"/chin.ply "$b"/ear_back.ply "$b"/top2.ply "$b"/top3.ply --preset object --out "$out/bunny$refine" \
    --cache "$out/cache" --quiet $refine
  /usr/bin/python3 "$score" bunny --poses "$out/bunny$refine/poses.json" --conf "$b/bun.conf"
done

for n in 10 50 200; do
  echo "## synthetic sequence, $n fragments (seed $((7200 + n)); SCNN --keypoints 1000, --sequential 5 --loop-candidates 5)"
  "$syn" --out "$out/seq$n" --scenes 1 --fragments "$n" --seed $((7200 + n)) --width 160 --height 120 --fx 120 --fy 120 \
    --cx 80 --cy 60 --frames 20 --no-meshes --prefix seq --quiet --threads 2
  timed "$mw" "$out/seq$n/fragments/seq-000" --out "$out/seq$n/run" --keypoints 1000 --all-pairs 2 --sequential 5 \
    --loop-candidates 5 --quiet
  /usr/bin/python3 "$score" log --poses "$out/seq$n/run/poses.json" --gt-log "$out/seq$n/poses/seq-000.log"
done
