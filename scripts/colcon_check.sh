#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Builds the checkout as a colcon package (package.xml) in a temporary workspace, as a ROS 2 user would
# drop it into src/: a reduced Release build (libspherenet and the SCNN plugin, no apps or tests) that
# reuses build/'s objects through ccache, then checks the install. CI runs it once (.ci/run).
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
command -v colcon >/dev/null || { echo "colcon_check: colcon is not installed (scripts/setup.sh)"; exit 1; }
cmake_version=$(sed -n 's/^project(spherenet VERSION \([0-9.]*\).*/\1/p' "$root/CMakeLists.txt")
xml_version=$(sed -n 's|.*<version>\([0-9.]*\)</version>.*|\1|p' "$root/package.xml")
if [ "$cmake_version" != "$xml_version" ]; then
  echo "colcon_check: package.xml has version $xml_version, CMakeLists.txt $cmake_version"
  exit 1
fi
ws=$(mktemp -d)
trap 'rm -rf "$ws"' EXIT
mkdir -p "$ws/src" "$ws/build"
ln -s "$root" "$ws/src/spherenet"
# The package's build folder is build-colcon/ in the checkout, one level down like build/: with a ccache
# base_dir, the compile commands are then the same relative paths as build/'s, and hit its cache.
mkdir -p "$root/build-colcon"
# Each run installs into a new temporary workspace; colcon configures only when its arguments change, so a
# cache of an earlier run would install into that run's (deleted) workspace. The objects stay.
rm -f "$root/build-colcon/CMakeCache.txt"
ln -s "$root/build-colcon" "$ws/build/spherenet"
cd "$ws"
# Crawled through the link's target: CMake would keep the link's path in every compile command.
colcon --log-base "$ws/log" build --base-paths "$(readlink -f src/spherenet)" --build-base build \
  --install-base install --event-handlers console_cohesion- summary- \
  --cmake-args -G Ninja -DCMAKE_BUILD_TYPE=Release -DSPHERENET_BUILD_APPS=OFF -DSPHERENET_BUILD_TESTS=OFF
lib=install/spherenet/lib/libspherenet.so.0
for f in "$lib" install/spherenet/lib/cmake/spherenet/spherenetConfig.cmake \
         install/spherenet/share/spherenet/models/spherenet_default.pt install/spherenet/share/spherenet/package.xml; do
  [ -e "$f" ] || { echo "colcon_check: $f is missing from the install"; exit 1; }
done
echo "colcon_check: colcon build of package spherenet $xml_version passed"
