#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Street LiDAR evaluation of docs/results/scale.md and the model card (issue 12): the bundled models and FPFH on
# synthetic outdoor test sequences never used for training, KITTI protocol (RTE < 2 m, RRE < 5 deg), all
# methods in one spherenet_benchmark run per setting, 5000 keypoints, seed 42.
#   tools/outdoor_eval.sh BUILD_DIR OUT_DIR [MODEL.pt ...]
# Test data (made once; seeds 777/778 are used for nothing else):
#   spherenet_synth --mode outdoor --out data_gen/outdoor_test_777 --scans 180 --seed 777
#   spherenet_synth --mode outdoor --out data_gen/outdoor_test_778 --sequences 3 --scans 180 --seed 778
# Default models: models/spherenet_default.pt (indoor) and models/spherenet_outdoor.pt.
# EXTRA='ARGS': more spherenet_benchmark arguments for every run (e.g. '--front-end reference'); THREADS=N
# threads per run (default 2).
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:?build dir}
out=${2:?out dir}
shift 2
models=("$@")
[ ${#models[@]} -gt 0 ] || models=("$root/models/spherenet_default.pt" "$root/models/spherenet_outdoor.pt")
methods=""
for m in "${models[@]}"; do methods+="scnn:$m,"; done
methods+="fpfh"
mkdir -p "$out"
run() {  # name dataset sequences args...
  local name=$1 dataset=$2 seqs=$3
  shift 3
  echo "== $name" >&2
  "$build/spherenet_benchmark" --dataset "$dataset" --dataset-type kitti --kitti-sequences "$seqs" --no-kitti-icp \
    --methods "$methods" --keypoints 5000 --seed 42 --threads "${THREADS:-2}" --no-progress --cache "$out/cache" \
    --out "$out/$name" ${EXTRA:-} "$@" >"$out/$name.log" 2>&1 || { echo "FAILED $name" >&2; tail -5 "$out/$name.log" >&2; }
  grep -E "KITTI +kp=" "$out/$name.log" >&2 || true
}
# R = 2.0 m (the outdoor preset): RANSAC threshold and FPFH voxel R / 6 = 0.33 m, and at street scale the
# cloud-level verification of the best 10 poses (kStreetVerifyTopK); the same without it.
run r2_777 "$root/data_gen/outdoor_test_777" 0 --radius 2.0
run r2_778 "$root/data_gen/outdoor_test_778" 0,1,2 --radius 2.0
run r2_noverify_777 "$root/data_gen/outdoor_test_777" 0 --radius 2.0 --verify-top-k 0
run r2_noverify_778 "$root/data_gen/outdoor_test_778" 0,1,2 --radius 2.0 --verify-top-k 0
# FPFH at issue 12's outdoor setting (0.3 m voxel, 0.6 m threshold) for the FPFH row
methods=fpfh
run fpfh_03_06_777 "$root/data_gen/outdoor_test_777" 0 --fpfh-voxel 0.3 --threshold 0.6
run fpfh_03_06_778 "$root/data_gen/outdoor_test_778" 0,1,2 --fpfh-voxel 0.3 --threshold 0.6
