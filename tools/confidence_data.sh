#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Registers every pair of a synthetic spherenet_synth set (3DMatch and 3DLoMatch ranges), clean and under
# the four 3DMatch noise types (n1-n4), at 1000 keypoints (k1000), plus negative pairs (fragments of different scenes), with SCNN and FPFH, so
# that tools/fit_confidence.py can fit or check the confidence model on the cf_* columns of the pairs.csv
# files. Descriptors are cached per fragment in OUT/cache; a run that already has its pairs.csv is skipped,
# so an interrupted call resumes.
# usage: tools/confidence_data.sh DATASET OUT [CONDITIONS="clean n1 n2 n3 n4 k1000 neg"] (also: rot, the rotated benchmark)
#   MODEL=FILE (default: the bundled model), CACHE=DIR (descriptor cache; default OUT/cache), EXTRA='ARGS' (more
#   spherenet_benchmark arguments)
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
dataset=$1 out=$2
conditions=${3:-clean n1 n2 n3 n4 k1000 neg}
bench=${SPHERENET_BUILD_DIR:-$root/build}/spherenet_benchmark
mkdir -p "$out"
scnn=scnn${MODEL:+:$MODEL}
# shellcheck disable=SC2206  # EXTRA is a list of arguments
common=(--methods "$scnn,fpfh" --seed 42 --no-progress --cache "${CACHE:-$out/cache}" ${EXTRA:-})
for c in $conditions; do
  [ -f "$out/$c/pairs.csv" ] && continue
  args=(--dataset "$dataset" --benchmark both)
  case $c in
    clean) ;;
    n[1-4]) args+=(--noise "${c#n}") ;;
    k*) args+=(--keypoints "${c#k}") ;;
    rot) args+=(--rotated) ;;
    neg)
      /usr/bin/python3 "$root/tools/make_negative_pairs.py" "$dataset" "$out/negatives" 60 8
      args=(--dataset "$out/negatives" --benchmark 3DMatch) ;;
    *) echo "unknown condition $c" >&2; exit 2 ;;
  esac
  echo "$(date +%T) $c" >&2
  "$bench" "${common[@]}" "${args[@]}" --out "$out/$c" >"$out/$c.log" 2>&1
done
