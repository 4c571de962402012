#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Builds spherenet with its tests and runs the whole suite with CTest.
#   scripts/test.sh               Release build in build/ (or $SPHERENET_BUILD_DIR), every test, then the
#                                 Python module: pip install . into build/py-venv (build-py/, objects from
#                                 ccache) and its pytest suite, tests/python/
#   scripts/test.sh --sanitize    ASan + UBSan build in build-sanitize/, the fast tests (not the slow
#                                 real-data benchmark floors), must be clean
#   scripts/test.sh --no-torch    a build without libtorch (SPHERENET_WITH_TORCH=OFF) in build-no-torch/:
#                                 core + spherenet_register, registers the bundled pair with FPFH and with
#                                 SCNN on the native engine, and checks that --engine libtorch fails with a
#                                 clear message
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
generator=()
command -v ninja >/dev/null && generator=(-G Ninja)

# The module in a venv that sees Debian's numpy and pytest; scikit-build-core (PyPI) is installed once.
python_tests() {
  local build=$1 venv=$1/py-venv python=/usr/bin/python3
  [ -x "$python" ] || python=python3
  if [ ! -x "$venv/bin/python" ]; then
    "$python" -m venv --system-site-packages "$venv"
    "$venv/bin/pip" install -q "scikit-build-core>=1.2.1"
  fi
  (cd "$root" && "$venv/bin/pip" install -q --no-build-isolation .)
  SPHERENET_REGISTER="$build/spherenet_register" "$venv/bin/python" -m pytest -q -p no:cacheprovider \
    "$root/tests/python"
}

case "${1:-}" in
  "")
    "$root/scripts/build.sh"
    build=${SPHERENET_BUILD_DIR:-$root/build}
    (cd "$build" && ctest --output-on-failure -j2 --timeout 900)
    python_tests "$build"
    ;;
  --sanitize)
    build=$root/build-sanitize
    [ -f "$build/CMakeCache.txt" ] || cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DSPHERENET_SANITIZE=ON >/dev/null
    cmake --build "$build" -j"$(nproc)"
    cd "$build"
    # Leak checking stays on; halt on the first UBSan report so that it fails the test.
    export ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
    ctest --output-on-failure -j2 --timeout 1800 -E "test_benchmark|install_consumer|training_unittests"
    ;;
  --no-torch)
    build=$root/build-no-torch
    [ -f "$build/CMakeCache.txt" ] || cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release \
      -DSPHERENET_WITH_TORCH=OFF -DSPHERENET_BUILD_TESTS=OFF >/dev/null
    cmake --build "$build" -j"$(nproc)" --target spherenet spherenet_register
    ex=$root/examples/redkitchen
    passed=0
    for d in fpfh scnn; do  # scnn: the bundled model's native form, no libtorch anywhere
      "$build/spherenet_register" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor $d --gt "$ex/T_5_6.txt" --strict
      passed=$((passed + 1))
    done
    set +e
    "$build/spherenet_register" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --engine libtorch >"$build/torch.out" 2>&1
    rc=$?
    set -e
    if [ "$rc" -ne 2 ] || ! grep -q "built without libtorch" "$build/torch.out"; then
      echo "no-torch: expected exit 2 and 'built without libtorch' for --engine libtorch, got $rc:"
      cat "$build/torch.out"
      exit 1
    fi
    if ldd "$build/libspherenet.so" | grep -q torch; then echo "no-torch: libspherenet links libtorch"; exit 1; fi
    echo "build without libtorch: $((passed + 2)) passed, 0 failed"
    ;;
  *)
    echo "usage: scripts/test.sh [--sanitize | --no-torch]" >&2
    exit 2
    ;;
esac
