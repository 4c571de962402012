#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# scripts/tidy.sh [BASE]: clang-tidy (checks in .clang-tidy) on the C++ files changed since BASE (default
# HEAD~1; uncommitted changes count too), each compiled as build/compile_commands.json says (run
# scripts/build.sh first). A changed header is checked through the source file of the same name and only
# its own warnings are shown. Fails on any warning. Without BASE in the history: a shallow clone skips
# with a note (its one commit looks like the whole tree), a repository of one commit checks that commit.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${SPHERENET_BUILD_DIR:-$root/build}
base=${1:-HEAD~1}
cd "$root"
command -v clang-tidy >/dev/null || { echo "tidy: clang-tidy is not installed (scripts/setup.sh)"; exit 1; }
db=$build/compile_commands.json
[ -f "$db" ] || { echo "tidy: $db is missing (scripts/build.sh makes it)"; exit 1; }

if git rev-parse -q --verify "$base^{commit}" >/dev/null; then
  mapfile -t changed < <(git diff --name-only --diff-filter=d "$base" -- '*.cpp' '*.hpp')
  since="since $base"
elif [ "$(git rev-parse --is-shallow-repository)" = true ]; then
  # A depth-1 clone shows its commit as adding the whole tree: nothing tells what the commit changed.
  echo "tidy: $base is not in this shallow clone, so the changed files are unknown: skipped"
  exit 0
else
  mapfile -t changed < <(git show --name-only --diff-filter=d --format= HEAD -- '*.cpp' '*.hpp')
  since="in the last commit ($base does not exist)"
fi

# Sources to compile: changed .cpp files the build compiles; for a changed header its .cpp namesake, else
# a .cpp that includes it.
sources=() headers=()
for f in "${changed[@]}"; do
  case "$f" in
    *.hpp)
      headers+=("$f")
      name=$(basename "$f")
      f=$(git ls-files "src/*/${name%.hpp}.cpp" "${f%.hpp}.cpp" | head -n1)
      [ -n "$f" ] || f=$(git grep -l -F "$name" -- '*.cpp' | head -n1)
      ;;
  esac
  [ -n "$f" ] && grep -qF "\"$root/$f\"" "$db" && sources+=("$f")
done
mapfile -t sources < <(printf '%s\n' "${sources[@]}" | sort -u | sed '/^$/d')
if [ ${#sources[@]} -eq 0 ]; then
  echo "tidy: no C++ file the build compiles changed $since"
  exit 0
fi
header_filter='^$'
if [ ${#headers[@]} -gt 0 ]; then
  header_filter=$(printf '%s\n' "${headers[@]}" | sed 's/[.]/[.]/g; s|^|/|; s/$/$/' | paste -sd'|')
fi
echo "tidy: ${#sources[@]} files changed $since: ${sources[*]}"
# --warnings-as-errors: clang-tidy's exit status then says whether any file had a warning.
if printf '%s\n' "${sources[@]}" | xargs -P "$(nproc)" -n 1 clang-tidy -p "$build" --quiet \
     --header-filter="$header_filter" --warnings-as-errors='*' 2> >(grep -v "warnings generated" >&2); then
  echo "tidy: clean"
else
  echo "tidy: warnings above (fix them, or NOLINT(check) with a reason where the check is wrong)"
  exit 1
fi
