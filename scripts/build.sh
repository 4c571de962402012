#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Configures and builds spherenet (Release) into ./build (or $SPHERENET_BUILD_DIR).
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${SPHERENET_BUILD_DIR:-$root/build}
generator=()
command -v ninja >/dev/null && generator=(-G Ninja)
[ -f "$build/CMakeCache.txt" ] || cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"$(nproc)"
