#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Installs the Debian 12 packages spherenet needs, if any is missing (idempotent; needs root or sudo).
set -eu
packages=(build-essential cmake ninja-build ccache clang-14 libclang-rt-14-dev clang-format clang-tidy libpcl-dev libflann-dev
          libeigen3-dev libtorch-dev python3-torch libcli11-dev nlohmann-json3-dev libstb-dev
          python3-numpy python3-venv libgtest-dev libomp-dev zlib1g-dev
          python3-dev pybind11-dev python3-pytest colcon python3-colcon-cmake python3-colcon-ros
          libceres-dev libopenmpi-dev openmpi-bin)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all packages present"
  exit 0
fi
echo "setup: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO=sudo
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
echo "setup: done"
