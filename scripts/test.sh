#!/usr/bin/env bash
# Builds spherenet with its tests and runs the whole suite with CTest.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/build.sh"
build=${SPHERENET_BUILD_DIR:-$root/build}
cd "$build"
ctest --output-on-failure -j2 --timeout 900
