#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Builds the libFuzzer targets (clang-14, ASan + UBSan, a core without libtorch) into build-fuzz/ and runs each
# for SECONDS (default 60) from the seed corpus tests/fuzz/corpus/<target>/. New inputs go to
# build-fuzz/corpus/<target>/, crashes to build-fuzz/crashes/<target>/. Exit 1 if any target crashed.
# SPHERENET_FUZZ_NO_BUILD=1 runs what is built (e.g. two lanes of targets in parallel).
# usage: scripts/fuzz.sh [SECONDS] [TARGET...]
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=${1:-60}
shift || true
build=${SPHERENET_FUZZ_BUILD_DIR:-$root/build-fuzz}
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(fuzz_pcd fuzz_ply fuzz_las fuzz_xyz fuzz_kitti_bin fuzz_matrix4 fuzz_3dmatch_gt
                                      fuzz_kitti_poses fuzz_model_metadata fuzz_cli)
if [ ! -f "$build/CMakeCache.txt" ]; then
  CC=clang-14 CXX=clang++-14 cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DSPHERENET_WITH_TORCH=OFF -DSPHERENET_BUILD_TESTS=OFF -DSPHERENET_BUILD_FUZZERS=ON >/dev/null
fi
[ -n "${SPHERENET_FUZZ_NO_BUILD:-}" ] || cmake --build "$build" -j"$(nproc)" --target "${targets[@]}"
status=0
for t in "${targets[@]}"; do
  corpus=$build/corpus/$t crashes=$build/crashes/$t
  mkdir -p "$corpus" "$crashes"
  seeds=$root/tests/fuzz/corpus/$t
  [ -d "$seeds" ] || seeds=""
  start=$(date +%s)
  if ASAN_OPTIONS=detect_leaks=0:allocator_may_return_null=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
     "$build/tests/fuzz/$t" "$corpus" $seeds -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 -max_len=65536 \
     -artifact_prefix="$crashes/" -print_final_stats=1 >"$build/$t.log" 2>&1; then
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$build/$t.log" | grep -o '[0-9]*$' || echo "?")
    echo "fuzz: $t ran $(( $(date +%s) - start )) s clean ($runs inputs)"
  else
    echo "fuzz: $t FAILED after $(( $(date +%s) - start )) s: see $build/$t.log and $crashes"
    status=1
  fi
done
exit "$status"
