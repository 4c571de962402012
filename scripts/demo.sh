#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Builds spherenet and registers the bundled real 3DMatch pair, printing the transform and its
# error against the ground truth. Uses the default SphereNet model when one is installed in models/,
# otherwise FPFH (say so).
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/build.sh" >/dev/null
build=${SPHERENET_BUILD_DIR:-$root/build}
ex=$root/examples/redkitchen
descriptor=()
if [ ! -f "$root/models/spherenet_default.pt" ]; then
  echo "(no default SphereNet model in models/: using the FPFH descriptor)"
  descriptor=(--descriptor fpfh)
fi
"$build/spherenet_register" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --gt "$ex/T_5_6.txt" "${descriptor[@]}" "$@"
