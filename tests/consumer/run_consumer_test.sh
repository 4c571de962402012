#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Installs the build tree into a temporary prefix, MOVES the installed tree elsewhere, then builds
# tests/consumer and examples/cpp against the moved copy (find_package(spherenet COMPONENTS core)) and
# runs them and the installed spherenet_register (default SCNN model through the installed SCNN plugin,
# bundled example) from there. Checks that no path of the source or build tree is compiled into the
# installed binaries.
set -eu
build=$(cd "$1" && pwd) consumer=$(cd "$2" && pwd)
source_dir=$(cd "$consumer/../.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/first" >/dev/null
mv "$work/first" "$work/moved"
prefix=$work/moved
test -f "$prefix/include/spherenet/spherenet.hpp"
test -x "$prefix/bin/spherenet_register"
if [ -f "$build/libspherenet_scnn.so" ]; then test -f "$prefix/lib/libspherenet_scnn.so"; fi
for f in "$prefix"/lib/*.so* "$prefix"/bin/*; do
  if grep -q -a -F -e "$source_dir" -e "$build" "$f"; then
    echo "FAIL: $f contains a source or build tree path"
    exit 1
  fi
done
cmake -S "$consumer" -B "$work/consumer-build" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$work/consumer-build" -j2 >/dev/null
ex=$prefix/share/spherenet/examples/redkitchen
"$work/consumer-build/consumer" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply"
cmake -S "$prefix/share/spherenet/examples/cpp" -B "$work/example-build" -DCMAKE_PREFIX_PATH="$prefix" \
  -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$work/example-build" -j2 >/dev/null
"$work/example-build/register_pair" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" | tee "$work/example.txt"
grep -q "trusted: yes" "$work/example.txt"
# The moved app finds its default model and the bundled example without any path from the build, from
# another working directory and with no spherenet variables set.
(cd "$work" && env -u SPHERENET_MODEL_DIR -u SPHERENET_DATA_DIR "$prefix/bin/spherenet_register" \
   "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --gt "$ex/T_5_6.txt" --keypoints 1000 --strict) | tee "$work/out.txt"
# (then the engine, which depends on the CPU: "native avx2-fma" or "native portable")
grep -q -F "descriptor: scnn (scnn-w8, $prefix/share/spherenet/models/spherenet_default.pt, " "$work/out.txt"
grep -q "trusted: yes" "$work/out.txt"
echo "install consumer (moved prefix): ok"
