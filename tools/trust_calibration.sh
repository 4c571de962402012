#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Calibrates / checks the trust rule on held-out synthetic data (never on test scenes): positive pairs of a
# spherenet_synth validation set (3DMatch and 3DLoMatch ranges) and negative pairs (fragments of different
# scenes, tools/make_negative_pairs.py), both descriptors, at the default RANSAC threshold and 3 others.
# Prints precision / recall of `trusted` (tools/trust_table.py).
# usage: tools/trust_calibration.sh VAL_DATASET OUT_DIR [MAX_PAIRS=40] [NEGATIVES=40]
#   MODEL=FILE (default models/spherenet_default.pt), EXTRA='ARGS' (more spherenet_benchmark arguments)
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
val=$1 out=$2 max_pairs=${3:-40} negatives=${4:-40}
bench=${SPHERENET_BUILD_DIR:-$root/build}/spherenet_benchmark
mkdir -p "$out"
/usr/bin/python3 "$root/tools/make_negative_pairs.py" "$val" "$out/negatives" "$negatives"
model=${MODEL:-$root/models/spherenet_default.pt}
# shellcheck disable=SC2206  # EXTRA is a list of arguments
common=(--methods "scnn:$model,fpfh" --seed 42 --no-progress --cache "$out/cache" ${EXTRA:-})
for threshold in 0.05 0.03 0.1 0.3; do
  "$bench" "${common[@]}" --dataset "$val" --benchmark both --max-pairs "$max_pairs" --threshold "$threshold" \
    --out "$out/positives_$threshold" >"$out/positives_$threshold.log"
  "$bench" "${common[@]}" --dataset "$out/negatives" --benchmark 3DMatch --threshold "$threshold" \
    --out "$out/negatives_$threshold" >"$out/negatives_$threshold.log"
done
/usr/bin/python3 "$root/tools/trust_table.py" "$out"
