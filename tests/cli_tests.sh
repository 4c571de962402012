#!/usr/bin/env bash
# CLI behaviour of the apps: --help, exit codes, clear errors for bad input, JSON/PLY outputs.
# usage: cli_tests.sh BIN_DIR SOURCE_DIR SHARED_DIR FIXTURE_DIR
set -u
bin=$1 src=$2 shared=$3 fixtures=$4
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
pass=0 fail=0
check() {  # check NAME EXPECTED_RC CMD... ; stdout+stderr in $tmp/out
  local name=$1 want=$2
  shift 2
  "$@" >"$tmp/out" 2>&1
  local rc=$?
  if [ "$rc" -eq "$want" ]; then pass=$((pass + 1)); else
    fail=$((fail + 1)); echo "FAIL: $name: exit $rc, expected $want"; sed 's/^/    /' "$tmp/out" | head -20
  fi
}
contains() {  # contains NAME TEXT
  if grep -qi -- "$2" "$tmp/out"; then pass=$((pass + 1)); else
    fail=$((fail + 1)); echo "FAIL: $1: output lacks '$2'"; sed 's/^/    /' "$tmp/out" | head -20
  fi
}
reg=$bin/spherenet_register
ex=$src/examples/redkitchen

for app in "$bin"/spherenet_*; do
  [ -x "$app" ] || continue
  check "$(basename "$app") --help" 0 "$app" --help
  contains "$(basename "$app") --help" "usage"
done

check "no arguments" 2 "$reg"
contains "no arguments" "expected SOURCE and TARGET"
check "unknown flag" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --frobnicate
contains "unknown flag" "unknown flag --frobnicate"
check "missing file" 2 "$reg" "$tmp/nope.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh
contains "missing file" "nope.ply"
: >"$tmp/empty.pcd"
check "empty file" 2 "$reg" "$tmp/empty.pcd" "$ex/cloud_bin_5.ply" --descriptor fpfh
contains "empty file" "empty file"
printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n2\n' >"$tmp/bad.ply"
check "malformed ply" 2 "$reg" "$tmp/bad.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh
printf 'nan nan nan\n' >"$tmp/nan.xyz"
check "all-NaN cloud" 2 "$reg" "$tmp/nan.xyz" "$ex/cloud_bin_5.ply" --descriptor fpfh
contains "all-NaN cloud" "non-finite"
check "bad number" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --keypoints many
check "bad descriptor" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor shot
echo "not a model" >"$tmp/model.pt"
check "corrupt model" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --model "$tmp/model.pt"
contains "corrupt model" "model.pt"
check "bad gt file" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --gt "$tmp/bad.ply"

# The demo pair: a trusted result, JSON and aligned cloud written, RRE/RTE printed.
check "fpfh demo" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --gt "$ex/T_5_6.txt" \
  --output "$tmp/r.json" --aligned "$tmp/aligned.ply" --strict
contains "fpfh demo" "trusted: yes"
contains "fpfh demo" "RRE:"
if grep -q '"T_target_source"' "$tmp/r.json" && [ -s "$tmp/aligned.ply" ]; then pass=$((pass + 1)); else
  fail=$((fail + 1)); echo "FAIL: JSON or aligned cloud missing"; fi
# An impossible trust rule: --strict turns the untrusted result into exit code 3.
check "strict untrusted" 3 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --strict \
  --min-inliers 1000000
check "quiet" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --quiet
if [ "$(wc -l <"$tmp/out")" -eq 4 ]; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: --quiet prints 4 lines"; fi
if [ -f "$fixtures/tiny_scnn.pt" ]; then
  check "scnn fixture" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --model "$fixtures/tiny_scnn.pt" --keypoints 200
  contains "scnn fixture" "descriptor: scnn"
fi

echo "cli: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
