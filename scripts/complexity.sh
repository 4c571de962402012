#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Function size and branching limits (issue 25): no function in src/, apps/ or python/src/ longer than 80
# lines or with a cyclomatic complexity above 25. Runs lizard (PyPI), installed on first use into a venv under the
# build folder; prints every violation and exits non-zero if there is any.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${SPHERENET_BUILD_DIR:-$root/build}
venv=$build/lizard-venv
lizard_version=1.26.2
if [ ! -x "$venv/bin/lizard" ]; then
  echo "complexity: installing lizard $lizard_version into $venv"
  mkdir -p "$build"
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q "lizard==$lizard_version"
fi
cd "$root"
# -w: only the functions over a limit, one line each (file:line: warning: name has N NLOC, N CCN, ...).
if "$venv/bin/lizard" -L 80 -C 25 -w src apps python/src; then
  echo "complexity: every function of src/, apps/ and python/src/ within 80 lines and CCN 25"
else
  echo "complexity: the functions above exceed 80 lines or CCN 25 (split them into named helpers)"
  exit 1
fi
