#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# The estimator ablation of docs/results/estimator_ablation.md (issue 11): RANSAC, RANSAC with the
# cloud-level verification and the MAC variants
# x {SCNN default model, FPFH} on synthetic 3DLoMatch-range sets and on 3dmatch-mini (clean + noise 1-4,
# 5000/1000/500 keypoints). Descriptors are cached (--cache), so each estimator re-run only re-estimates.
#   tools/estimator_ablation.sh BUILD_DIR OUT_DIR [tune|synth|mini|vtune|vsynth|vsynthkp|vmini|vnoise|
#                                                  mtune|msynth|msynthkp|mmini]...
# v*: the cloud-level verification (--verify-top-k) against the same estimator without it, on the same sets.
# tune: seed-5151 synthetic set (constants are chosen here); synth: seed-4242 set (reported; first 100 of its 139
# 3DLoMatch-range pairs); mini: 3dmatch-mini. The data sets:
#   spherenet_synth --out data_gen/h11_tune_5151 --seed 5151 --scenes 2 --fragments 20 --prefix synth-tune
#   spherenet_synth --out data_gen/h11_lomatch_4242 --seed 4242 --scenes 4 --fragments 20 --prefix synth-rep
# The SC2, `both` and `all` variants (and the c* parts) were removed with those estimators; the script at
# commit 5fe9ff0 (then in scripts/) reproduces their historical numbers.
# (The reported runs were made one method at a time, out/h11/synth_<estimator>_<method>; each method's numbers
# do not depend on the other's, so this script's two-method runs give the same tables.)
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:?build dir}
out=${2:?out dir}
shift 2
bench="$build/spherenet_benchmark"
methods="scnn,fpfh"
common=(--methods "$methods" --seed 42 --threads "${THREADS:-2}" --no-progress)
variants=("ransac:--estimator ransac")
# Verification runs: the baseline re-run in the same session (timings comparable), then RANSAC with
# --verify-top-k (its best 10 distinct sampled models).
vvariants=("v_ransac:--estimator ransac" "v_ransacv10:--estimator ransac --verify-top-k 10")
# Maximal cliques (MAC), without and with the verification; the baseline re-run in the same session
# (m* parts, THREADS=1).
mvariants=("m_ransac:--estimator ransac"
           "m_mac:--estimator mac --mac-verify-candidates 0"
           "m_macc3:--estimator mac --mac-verify-candidates 3")
# MONLY="m_mac m_macc3": only these of mvariants (the machine is shared; a full m* part is ~1 h per set).
mselected() {
  local v
  for v in "${mvariants[@]}"; do
    if [ -z "${MONLY:-}" ] || [[ " $MONLY " == *" ${v%%:*} "* ]]; then printf '%s\n' "$v"; fi
  done
}
run() {  # name dataset cache args...
  local name=$1 dataset=$2 cache=$3
  shift 3
  echo "== $name" >&2
  "$bench" --dataset "$dataset" --cache "$cache" --out "$out/$name" "${common[@]}" "$@" >"$out/$name.log" 2>&1 ||
    { echo "FAILED $name" >&2; tail -5 "$out/$name.log" >&2; }
}
mkdir -p "$out"
for part in "$@"; do
  case $part in
    tune)
      d=$root/data_gen/h11_tune_5151
      for v in "${variants[@]}"; do
        # shellcheck disable=SC2086
        run "tune_${v%%:*}" "$d" "$out/cache_tune" --benchmark 3DLoMatch --keypoints 5000 ${v#*:}
      done ;;
    synth)
      d=$root/data_gen/h11_lomatch_4242
      for v in "${variants[@]}"; do
        # shellcheck disable=SC2086
        run "synth_${v%%:*}" "$d" "$out/cache_synth" --benchmark 3DLoMatch --max-pairs 100 --keypoints 5000 ${v#*:}
        # shellcheck disable=SC2086
        run "synthkp_${v%%:*}" "$d" "$out/cache_synth" --benchmark 3DLoMatch --max-pairs 100 --keypoints 1000,500 ${v#*:}
      done ;;
    mini)
      d=$root/../shared/benchmarks/3dmatch-mini
      for v in "${variants[@]}"; do
        # shellcheck disable=SC2086
        run "mini_${v%%:*}_clean" "$d" "$out/cache_mini" --benchmark both --keypoints 5000,1000,500 ${v#*:}
        for n in 1 2 3 4; do
          # shellcheck disable=SC2086
          run "mini_${v%%:*}_noise$n" "$d" "$out/cache_mini" --benchmark 3DMatch --keypoints 5000 --noise $n ${v#*:}
        done
      done ;;
    vtune)
      d=$root/data_gen/h11_tune_5151
      for v in "${vvariants[@]}"; do
        # shellcheck disable=SC2086
        run "tune_${v%%:*}" "$d" "$out/cache_tune" --benchmark 3DLoMatch --keypoints 5000 ${v#*:}
      done ;;
    vsynth)
      d=$root/data_gen/h11_lomatch_4242
      for v in "${vvariants[@]}"; do
        # shellcheck disable=SC2086
        run "synth_${v%%:*}" "$d" "$out/cache_synth" --benchmark 3DLoMatch --max-pairs 100 --keypoints 5000 ${v#*:}
      done ;;
    vsynthkp)
      d=$root/data_gen/h11_lomatch_4242
      for v in "${vvariants[@]}"; do
        # shellcheck disable=SC2086
        run "synthkp_${v%%:*}" "$d" "$out/cache_synth" --benchmark 3DLoMatch --max-pairs 100 --keypoints 1000,500 ${v#*:}
      done ;;
    vmini)
      d=$root/../shared/benchmarks/3dmatch-mini
      for v in "${vvariants[@]}"; do
        # shellcheck disable=SC2086
        run "mini_${v%%:*}_clean" "$d" "$out/cache_mini" --benchmark both --keypoints 5000,1000,500 ${v#*:}
      done ;;
    vnoise)
      d=$root/../shared/benchmarks/3dmatch-mini
      for v in "${vvariants[@]}"; do
        for n in 1 2 3 4; do
          # shellcheck disable=SC2086
          run "mini_${v%%:*}_noise$n" "$d" "$out/cache_mini" --benchmark 3DMatch --keypoints 5000 --noise $n ${v#*:}
        done
      done ;;
    mtune)
      d=$root/data_gen/h11_tune_5151
      mapfile -t sel < <(mselected)
      for v in "${sel[@]}"; do
        # shellcheck disable=SC2086
        run "tune_${v%%:*}" "$d" "$out/cache_tune" --benchmark 3DLoMatch --keypoints 5000 ${v#*:}
      done ;;
    msynth)
      d=$root/data_gen/h11_lomatch_4242
      mapfile -t sel < <(mselected)
      for v in "${sel[@]}"; do
        # shellcheck disable=SC2086
        run "synth_${v%%:*}" "$d" "$out/cache_synth" --benchmark 3DLoMatch --max-pairs 100 --keypoints 5000 ${v#*:}
      done ;;
    msynthkp)
      d=$root/data_gen/h11_lomatch_4242
      mapfile -t sel < <(mselected)
      for v in "${sel[@]}"; do
        # shellcheck disable=SC2086
        run "synthkp_${v%%:*}" "$d" "$out/cache_synth" --benchmark 3DLoMatch --max-pairs 100 --keypoints 1000,500 ${v#*:}
      done ;;
    mmini)
      d=$root/../shared/benchmarks/3dmatch-mini
      mapfile -t sel < <(mselected)
      for v in "${sel[@]}"; do
        # shellcheck disable=SC2086
        run "mini_${v%%:*}_clean" "$d" "$out/cache_mini" --benchmark both --keypoints 5000,1000,500 ${v#*:}
        for n in 1 2 3 4; do
          # shellcheck disable=SC2086
          run "mini_${v%%:*}_noise$n" "$d" "$out/cache_mini" --benchmark 3DMatch --keypoints 5000 --noise $n ${v#*:}
        done
      done ;;
    *) echo "unknown part $part" >&2; exit 2 ;;
  esac
done
