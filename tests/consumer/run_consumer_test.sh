#!/usr/bin/env bash
# Installs the build tree into a temporary prefix, builds tests/consumer against it with
# find_package(spherenet), and runs it on the bundled example pair.
set -eu
build=$1 consumer=$2
prefix=$(mktemp -d)
trap 'rm -rf "$prefix"' EXIT
cmake --install "$build" --prefix "$prefix" >/dev/null
test -f "$prefix/include/spherenet/spherenet.hpp"
test -x "$prefix/bin/spherenet_register"
cmake -S "$consumer" -B "$prefix/consumer-build" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$prefix/consumer-build" -j2 >/dev/null
ex=$(cd "$consumer/../../examples/redkitchen" && pwd)
"$prefix/consumer-build/consumer" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply"
# The installed app runs from the prefix too.
"$prefix/bin/spherenet_register" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --quiet >/dev/null
echo "install consumer: ok"
