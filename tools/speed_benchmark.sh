#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Speed of the default pipeline against FPFH on full-resolution real pairs, everything from one build in one
# run (issue 26), printed as Markdown for docs/results/speed.md:
#  1. the CPU: model, cores, the instruction sets the code paths are chosen by;
#  2. start-up: process start -> first cloud opened (FPFH, SCNN) and -> model read (SCNN), from strace;
#  3. the network: the native engine and libtorch fp32 on the same 5000 real patches (spherenet_microbench):
#     time, patches/s, GFLOP/s, smallest cosine to libtorch fp32;
#  4. whole spherenet_register processes, interleaved per pair (default, --descriptor fpfh, fixed
#     --keypoints 5000, fixed 5000 on libtorch: the default before the native engine, and the default with
#     its kernels capped at AVX2), RUNS rounds, medians per pair and the ratio to FPFH;
#  5. one default and one fixed-5000 process's own stage times per pair.
# usage: tools/speed_benchmark.sh [OUT_DIR=out/speed_benchmark]   (RUNS=7, PAIRS='s:t s:t' fragment ids)
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/out/speed_benchmark}
build=${SPHERENET_BUILD_DIR:-$root/build}
frag=${SPHERENET_SHARED_DIR:-$root/../shared}/benchmarks/3dmatch-mini/fragments/7-scenes-redkitchen
runs=${RUNS:-7}
pairs=${PAIRS:-1:0 5:4 7:6 59:7}
reg=$build/spherenet_register
mkdir -p "$out"
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE}  # spinning OpenMP threads distort every time on a shared machine

echo "## CPU"
echo
echo "$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs) (family $(grep -m1 'cpu family' /proc/cpuinfo | cut -d: -f2 | xargs), model $(grep -m1 '^model\s*:' /proc/cpuinfo | cut -d: -f2 | xargs)), $(nproc) cores; instruction sets found:" \
  "$(grep -m1 '^flags' /proc/cpuinfo | tr ' ' '\n' | grep -xE 'avx|avx2|fma|avx512f|avx512_bf16|amx_bf16|amx_tile' | xargs)"
echo "commit $(git -C "$root" rev-parse --short HEAD), $(date -u +%F\ %H:%M) UTC"
echo

# Seconds from execve to the first openat of `file` (and to the first close after it) in an strace log.
since_exec() {  # log file
  awk -v f="$2" '
    function t(s) { split(s, a, ":"); return a[1] * 3600 + a[2] * 60 + a[3] }
    /execve\(/ && !start { start = t($2) }
    index($0, f) && /openat/ && !opened { opened = t($2); fd = $NF }
    opened && !closed && $3 ~ "^close\\(" fd "\\)" { closed = t($2) }
    END { printf "%.3f %.3f\n", opened - start, (closed ? closed : opened) - start }' "$1"
}
echo "## Start-up (strace, one run each)"
echo
echo "| | process start -> first cloud opened (s) | -> model file read (s) |"
echo "|---|---|---|"
src=$frag/cloud_bin_1.ply tgt=$frag/cloud_bin_0.ply
for mode in fpfh scnn; do
  strace -f -tt -e trace=execve,openat,close -o "$out/strace_$mode.txt" "$reg" "$src" "$tgt" --descriptor "$mode" \
    --keypoints 1000 >/dev/null 2>&1
  read -r cloud _ < <(since_exec "$out/strace_$mode.txt" cloud_bin_1.ply)
  model="-"
  [ "$mode" = scnn ] && read -r _ model < <(since_exec "$out/strace_$mode.txt" spherenet_default.pt)
  echo "| $mode | $cloud | $model |"
done
echo

echo "## Network (spherenet_microbench, 5000 patches of cloud_bin_0, best of 3)"
echo
"$build/spherenet_microbench" --cloud "$tgt" --target none --keypoints 5000 --repeat 3 | grep -E "^\|" \
  | grep -vE "spheroid generator|patch extraction|LRF"
echo
if grep -qw avx512f /proc/cpuinfo; then
  echo "The same with the kernels capped at AVX2 (SPHERENET_MAX_CPU_ISA=avx2), native rows only:"
  echo
  SPHERENET_MAX_CPU_ISA=avx2 "$build/spherenet_microbench" --cloud "$tgt" --target none --keypoints 5000 --repeat 3 |
    grep -E "^\|" | sed -n '1,2p;/native/,$p'
  echo
fi

echo "## Whole process, $runs interleaved rounds per pair (medians, s)"
echo
variants=("" "--descriptor fpfh" "--keypoints 5000" "--keypoints 5000 --engine libtorch" "")
names=("default" "fpfh" "fixed 5000" "fixed 5000, libtorch fp32" "default, AVX2 kernels")
# The last variant caps the kernels at AVX2 (SPHERENET_MAX_CPU_ISA): on a CPU with AVX-512 it times the
# path of most CPUs in the same run; elsewhere it is the default again.
envs=("" "" "" "" "SPHERENET_MAX_CPU_ISA=avx2")
echo "| pair | default | fpfh | fixed 5000 | fixed 5000, libtorch fp32 | default, AVX2 kernels | default / fpfh | its range over the rounds | fixed 5000 / fpfh | libtorch / native (fixed 5000) | default, AVX2 kernels / fpfh |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
for pair in $pairs; do
  s=${pair%:*} t=${pair#*:}
  args=("$frag/cloud_bin_$s.ply" "$frag/cloud_bin_$t.ply")
  for ((v = 0; v < ${#variants[@]}; ++v)); do : >"$out/times_${s}_${t}_$v.txt"; done
  for ((r = 0; r < runs; ++r)); do
    for ((v = 0; v < ${#variants[@]}; ++v)); do
      # shellcheck disable=SC2086  # a variant is a list of flags
      if ! env ${envs[$v]} /usr/bin/time -f "%e" -a -o "$out/times_${s}_${t}_$v.txt" "$reg" "${args[@]}" ${variants[$v]} \
        >"$out/register_${s}_${t}_$v.txt" 2>&1; then
        echo "speed_benchmark: spherenet_register failed:" >&2
        tail -3 "$out/register_${s}_${t}_$v.txt" >&2
        exit 1
      fi
    done
  done
  med=()
  for ((v = 0; v < ${#variants[@]}; ++v)); do
    med+=("$(sort -g "$out/times_${s}_${t}_$v.txt" | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}')")
  done
  ratio() { awk -v a="$1" -v b="$2" 'BEGIN {printf "%.2f", a / b}'; }
  # Each round's default / fpfh, from the two processes run next to each other: how far the machine's
  # noise moves the ratio.
  range=$(paste "$out/times_${s}_${t}_0.txt" "$out/times_${s}_${t}_1.txt" |
    awk '{r = $1 / $2; lo = NR == 1 || r < lo ? r : lo; hi = NR == 1 || r > hi ? r : hi} END {printf "%.2f-%.2f", lo, hi}')
  echo "| $s -> $t | ${med[0]} | ${med[1]} | ${med[2]} | ${med[3]} | ${med[4]} | $(ratio "${med[0]}" "${med[1]}") |" \
    "$range | $(ratio "${med[2]}" "${med[1]}") | $(ratio "${med[3]}" "${med[2]}") | $(ratio "${med[4]}" "${med[1]}") |"
done
echo
echo "## Stage times of the last run of each pair (s; spherenet_register's own 'times' line)"
echo
for pair in $pairs; do
  s=${pair%:*} t=${pair#*:}
  for v in 0 2; do
    echo "* $s -> $t, ${names[$v]}: $(grep -h '^keypoints:' "$out/register_${s}_${t}_$v.txt" | head -1);" \
      "$(grep -h '^times' "$out/register_${s}_${t}_$v.txt" | sed 's/times (s): //')"
  done
done
