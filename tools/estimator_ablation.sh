#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# The estimator ablation of README "Low overlap: estimator ablation" (issue 11): {ransac, sc2, both, sc2 top-k}
# x {SCNN default model, FPFH} on a synthetic 3DLoMatch-range set and on 3dmatch-mini (clean + noise 1-4,
# 5000/1000/500 keypoints). Descriptors are cached (--cache), so each estimator re-run only re-estimates.
#   scripts/estimator_ablation.sh BUILD_DIR OUT_DIR [tune|synth|mini|vtune|vsynth|vsynthkp|vmini|vnoise|ctune|csynth|csynthkp|
#                                                    mtune|msynth|msynthkp|mmini]...
# v*: the cloud-level verification (--verify-top-k) against the same estimators without it, on the same
# sets (THREADS=1 for the runs of README's verification tables; the default 2 for the older ones).
# tune: seed-5151 synthetic set (constants are chosen here); synth: seed-4242 set (reported; first 100 of its 139
# 3DLoMatch-range pairs); mini: 3dmatch-mini. The data sets:
#   spherenet_synth --out data_gen/h11_tune_5151 --seed 5151 --scenes 2 --fragments 20 --prefix synth-tune
#   spherenet_synth --out data_gen/h11_lomatch_4242 --seed 4242 --scenes 4 --fragments 20 --prefix synth-rep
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
variants=("ransac:--estimator ransac" "sc2:--estimator sc2" "both:--estimator both"
          "sc2topk:--estimator sc2 --sc2-input topk --sc2-k 3")
# Verification runs: baselines re-run in the same session (timings comparable), then each estimator with
# --verify-top-k (RANSAC: its best 10 distinct sampled models; SC2 and both: 5 per estimator).
vvariants=("v_ransac:--estimator ransac" "v_sc2:--estimator sc2" "v_both:--estimator both"
           "v_ransacv10:--estimator ransac --verify-top-k 10" "v_sc2v5:--estimator sc2 --verify-top-k 5"
           "v_bothv5:--estimator both --verify-top-k 5")
# Inliers re-counted over the top-3 candidates of both directions (a second matching pass).
cvariants=("v_sc2v10c3i:--estimator sc2 --verify-top-k 10 --verify-candidates 3 --verify-inliers-only"
           "v_bothv10c3i:--estimator both --verify-top-k 10 --verify-candidates 3 --verify-inliers-only")
# Maximal cliques (MAC) and all three estimators, without and with the best verification; baselines re-run in
# the same session (m* parts, THREADS=1).
mvariants=("m_ransac:--estimator ransac" "m_bothv10c3i:--estimator both --verify-top-k 10 --verify-candidates 3 --verify-inliers-only"
           "m_mac:--estimator mac --mac-verify-candidates 0" "m_macv10c3i:--estimator mac --mac-verify-candidates 0 --verify-top-k 10 --verify-candidates 3 --verify-inliers-only"
           "m_all:--estimator all --mac-verify-candidates 0" "m_allv10c3i:--estimator all --mac-verify-candidates 0 --verify-top-k 10 --verify-candidates 3 --verify-inliers-only"
           "m_macc3:--estimator mac --mac-verify-candidates 3"
           "m_macc3cov:--estimator mac --mac-verify-candidates 3 --mac-coverage-cell 0.1")
# MONLY="m_mac m_macv10c3i": only these of mvariants (the machine is shared; a full m* part is ~1 h per set).
# m_macc3cov: the clique fit whose inliers over the top-3 candidates occupy the most 10 cm source cells.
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
      for v in "ransac:--estimator ransac" "sc2:--estimator sc2" "sc2tau1.5:--estimator sc2 --sc2-tau-ratio 1.5" \
               "sc2tau3:--estimator sc2 --sc2-tau-ratio 3" "sc2topk:--estimator sc2 --sc2-input topk --sc2-k 3" \
               "sc2lo:--estimator sc2 --sc2-local-refit"; do
        # shellcheck disable=SC2086
        run "tune_${v%%:*}" "$d" "$out/cache_tune" --benchmark 3DLoMatch --keypoints 5000 ${v#*:}
      done
      # Diagnostic: IR at the RANSAC threshold, so num_gt_inliers = mutual matches within 5 cm of the GT pose.
      run diag_tune_sc2_tau005 "$d" "$out/cache_tune" --benchmark 3DLoMatch --keypoints 5000 --estimator sc2 --tau1 0.05 ;;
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
      for v in "${vvariants[@]}" "v_sc2v10:--estimator sc2 --verify-top-k 10" "v_sc2v20:--estimator sc2 --verify-top-k 20" \
               "v_sc2v5ov:--estimator sc2 --verify-top-k 5 --verify-overlap-only" \
               "v_sc2v5all:--estimator sc2 --verify-top-k 5 --verify-min-variation 0" \
               "v_sc2v10c3i:--estimator sc2 --verify-top-k 10 --verify-candidates 3 --verify-inliers-only" \
               "v_bothv10c3i:--estimator both --verify-top-k 10 --verify-candidates 3 --verify-inliers-only" \
               "v_ransacv10c3i:--estimator ransac --verify-top-k 10 --verify-candidates 3 --verify-inliers-only"; do
        # shellcheck disable=SC2086
        run "tune_${v%%:*}" "$d" "$out/cache_tune" --benchmark 3DLoMatch --keypoints 5000 ${v#*:}
      done ;;
    csynthkp)  # the candidate-count variants at 1000 / 500 keypoints on the report set
      d=$root/data_gen/h11_lomatch_4242
      for v in "${cvariants[@]}"; do
        # shellcheck disable=SC2086
        run "synthkp_${v%%:*}" "$d" "$out/cache_synth" --benchmark 3DLoMatch --max-pairs 100 --keypoints 1000,500 ${v#*:}
      done ;;
    ctune)  # the candidate-count variants alone on the tuning set
      d=$root/data_gen/h11_tune_5151
      for v in "${cvariants[@]}" "v_ransacv10c3i:--estimator ransac --verify-top-k 10 --verify-candidates 3 --verify-inliers-only"; do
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
    csynth)  # the candidate-count variants on the report set and 3dmatch-mini (clean, noise 1-4)
      d=$root/data_gen/h11_lomatch_4242
      for v in "${cvariants[@]}"; do
        # shellcheck disable=SC2086
        run "synth_${v%%:*}" "$d" "$out/cache_synth" --benchmark 3DLoMatch --max-pairs 100 --keypoints 5000 ${v#*:}
      done
      d=$root/../shared/benchmarks/3dmatch-mini
      for v in "${cvariants[@]}"; do
        # shellcheck disable=SC2086
        run "mini_${v%%:*}_clean" "$d" "$out/cache_mini" --benchmark both --keypoints 5000,1000,500 ${v#*:}
        for n in 1 2 3 4; do
          # shellcheck disable=SC2086
          run "mini_${v%%:*}_noise$n" "$d" "$out/cache_mini" --benchmark 3DMatch --keypoints 5000 --noise $n ${v#*:}
        done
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
