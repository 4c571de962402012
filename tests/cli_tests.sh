#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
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

# spherenet_synth: a bad value is an error naming the flag (exit 2) before anything is written; both modes' --help.
syn=$bin/spherenet_synth
check "synth outdoor help" 0 "$syn" --mode outdoor --help
contains "synth outdoor help" "--azimuth-steps"
contains "synth outdoor help" "^exit codes: 0 ok"  # the epilog, after the flags
check "synth negative count" 2 "$syn" --out "$tmp/syn" --scenes -1
contains "synth negative count" "--scenes"
check "synth NaN" 2 "$syn" --out "$tmp/syn" --voxel nan
contains "synth NaN" "--voxel"
check "synth huge scans" 2 "$syn" --mode outdoor --out "$tmp/syn" --scans 1e300
contains "synth huge scans" "--scans"
check "synth fov without beams" 2 "$syn" --mode outdoor --out "$tmp/syn" --fov-up 3
contains "synth fov without beams" "need --beams"
check "synth mesh dir" 2 "$syn" --out "$tmp/syn" --mesh-dir "$tmp/nope"
contains "synth mesh dir" "not a directory"
if [ ! -e "$tmp/syn" ]; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: synth wrote output on bad input"; fi

# --version, --help-all (the expert sections plain --help leaves out), --write-config / --config.
check "synth version" 0 "$syn" --version
contains "synth version" "^spherenet_synth [0-9][0-9.]*$"
check "synth help-all" 0 "$syn" --help-all
contains "synth help-all" "--sigma-1m"
check "synth help" 0 "$syn" --help
if grep -q -- "--sigma-1m" "$tmp/out"; then fail=$((fail + 1)); echo "FAIL: --help shows an expert flag"; else
  pass=$((pass + 1)); fi
# The settings file is written right after parsing (here the run then stops at the missing --mesh-dir).
check "synth write-config" 2 "$syn" --out "$tmp/syn" --seed 7 --rooms 1,2 --mesh "a b.ply" --quiet --sigma-1m 0.002 \
  --mesh-dir "$tmp/nope" --write-config "$tmp/synth.toml"
contains "synth write-config" "not a directory"
check "synth config read back" 2 "$syn" --config "$tmp/synth.toml" --write-config "$tmp/synth2.toml"
if grep -q '^sigma-1m = 0.002$' "$tmp/synth.toml" && grep -q '^mesh = \["a b.ply"\]$' "$tmp/synth.toml" &&
  cmp -s "$tmp/synth.toml" "$tmp/synth2.toml"; then pass=$((pass + 1)); else
  fail=$((fail + 1)); echo "FAIL: --write-config / --config round trip"; diff "$tmp/synth.toml" "$tmp/synth2.toml"; fi
check "synth config: the command line wins" 2 "$syn" --config "$tmp/synth.toml" --seed 8 --write-config "$tmp/synth3.toml"
if grep -q '^seed = 8$' "$tmp/synth3.toml"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: --seed over --config"; fi
printf 'frobnicate = 1\n' >"$tmp/unknown.toml"
check "synth config unknown key" 2 "$syn" --out "$tmp/syn" --config "$tmp/unknown.toml"
contains "synth config unknown key" "unknown key 'frobnicate'"
printf 'voxel = nan\n' >"$tmp/nan.toml"
check "synth config NaN" 2 "$syn" --out "$tmp/syn" --config "$tmp/nan.toml"
contains "synth config NaN" "--voxel: 'nan' is not a finite number"
check "synth missing config" 2 "$syn" --out "$tmp/syn" --config "$tmp/none.toml"
contains "synth missing config" "--config"
printf 'mode = "outdoor"\nbeams = 16\n' >"$tmp/outdoor.toml"
check "synth mode from config" 0 "$syn" --config "$tmp/outdoor.toml" --help
contains "synth mode from config" "--azimuth-steps"
if [ ! -e "$tmp/syn" ]; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: synth wrote output on bad config"; fi

check "no arguments" 2 "$reg"
contains "no arguments" "expected SOURCE and TARGET"
check "unknown flag" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --frobnicate
contains "unknown flag" "unknown flag '--frobnicate'"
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
# Keypoint rounds: --keypoints alone means exactly that many; rounds must be positive and increasing.
check "fixed keypoints" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --keypoints 1200
contains "fixed keypoints" "^keypoints: 1200 / 1200   "
check "rounds with keypoints" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --keypoints 1200 \
  --keypoint-rounds 300 --output "$tmp/rounds.json"
cp "$tmp/rounds.json" "$tmp/out"
contains "keypoint rounds in the JSON" '"keypoint_rounds": [12]'
check "rounds not increasing" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --keypoint-rounds 300,200
contains "rounds not increasing" "positive and increasing"
check "unknown engine" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --engine cuda
check "bad descriptor" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor shot
echo "not a model" >"$tmp/model.pt"
check "corrupt model" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --model "$tmp/model.pt"
contains "corrupt model" "model.pt"
check "bad gt file" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --gt "$tmp/bad.ply"

# The demo pair: a trusted result, JSON and aligned cloud written, RRE/RTE printed. At 5000 keypoints (the
# default's rounds may stop at 1000, where the free-space re-ranking below does not run).
check "fpfh demo" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --gt "$ex/T_5_6.txt" \
  --output "$tmp/r.json" --aligned "$tmp/aligned.ply" --strict --keypoints 5000
contains "fpfh demo" "trusted: yes"
contains "fpfh demo" "RRE:"
if grep -q '"T_target_source"' "$tmp/r.json" && [ -s "$tmp/aligned.ply" ]; then pass=$((pass + 1)); else
  fail=$((fail + 1)); echo "FAIL: JSON or aligned cloud missing"; fi
# The verdict's surface evidence is in the JSON (scored: both clouds have surfaces and a sensor at the origin).
if /usr/bin/python3 -c 'import json, sys; t = json.load(open(sys.argv[1]))["diagnostics"]["trust"]
s = t["surface"]; assert isinstance(t["far_rival_inliers"], int)
assert all(0.0 <= s[k] <= 1.0 for k in ("on", "tight", "free_space_share")) and s["constraint"] >= 0.0
assert s["spread"] > 0.0' "$tmp/r.json"
then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: surface evidence in the JSON"; fi
contains "fpfh demo" "% of the surface on the other"
# Indoors the best hypotheses are re-ranked by free space (the JSON's evidence); --free-space-top-k 0 turns it off.
contains "fpfh demo" "free-space check of the best 10 poses"
check "free space off" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --free-space-top-k 0 \
  --output "$tmp/nofs.json" --keypoints 5000
if /usr/bin/python3 -c 'import json, sys; d = json.load(open(sys.argv[1]))["diagnostics"]["verification"]
assert d["method"] == "free_space" and d["candidates"] > 0' "$tmp/r.json" &&
  ! grep -q '"verification"' "$tmp/nofs.json" && ! grep -q "free-space check" "$tmp/out"; then pass=$((pass + 1)); else
  fail=$((fail + 1)); echo "FAIL: free-space evidence in the JSON / --free-space-top-k 0"; fi
check "bad free-space margin" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --free-space-margin 0
# No evidence counted (a trust distance of 0.1 mm): --strict turns the untrusted result into exit code 3.
check "strict untrusted" 3 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --strict \
  --trust-distance 0.0001
check "quiet" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --quiet
if [ "$(wc -l <"$tmp/out")" -eq 4 ]; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: --quiet prints 4 lines"; fi
# The source as a LAS 1.4 file (point format 6, 0.1 mm integers about a header offset, as LiDAR tools write it):
# the same registration as from the PLY.
/usr/bin/python3 - "$ex/cloud_bin_6.ply" "$tmp/src.las" <<'PY'
import struct, sys
data = open(sys.argv[1], "rb").read()
body = data[data.index(b"end_header\n") + 11:]
n = len(body) // 12
pts = struct.unpack("<%df" % (3 * n), body[:12 * n])
offset, scale = (-1.0, 2.0, 0.5), 0.0001
h = bytearray(375)
h[0:4] = b"LASF"; h[24] = 1; h[25] = 4
struct.pack_into("<HIIBHI", h, 94, 375, 375, 0, 6, 30, 0)
struct.pack_into("<3d3d", h, 131, scale, scale, scale, *offset)
struct.pack_into("<Q", h, 247, n)
rec = bytearray(30 * n)
for i in range(n):
    struct.pack_into("<3i", rec, 30 * i, *(round((pts[3 * i + k] - offset[k]) / scale) for k in range(3)))
open(sys.argv[2], "wb").write(bytes(h) + bytes(rec))
PY
check "las source" 0 "$reg" "$tmp/src.las" "$ex/cloud_bin_5.ply" --descriptor fpfh --gt "$ex/T_5_6.txt" --strict
contains "las source" "15953 points"
contains "las source" "trusted: yes"
# A threshold looser than the trust distance: the pose is refit on the matches within it (JSON says so too).
check "loose threshold" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --threshold 0.3 \
  --output "$tmp/loose.json" --keypoints 5000
contains "loose threshold" "refit on the matches within the trust distance"
if grep -q '"polished": true' "$tmp/loose.json" && grep -q '"polished": false' "$tmp/r.json"; then
  pass=$((pass + 1))
else
  fail=$((fail + 1)); echo "FAIL: JSON polished flag"
fi
if [ -f "$fixtures/tiny_scnn.pt" ]; then
  check "scnn fixture" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --model "$fixtures/tiny_scnn.pt" --keypoints 200
  contains "scnn fixture" "descriptor: scnn"
fi

# Issue 9 regressions: flags that used to wrap, overflow or mean nothing are rejected (exit 2).
for bad in "--keypoints 4294967297" "--threshold inf" "--voxel nan" "--voxel inf" "--voxel 1e-30" \
           "--min-inlier-ratio nan" "--seed -1" "--threads -2" "--iterations 0"; do
  # shellcheck disable=SC2086
  check "flag $bad" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh $bad
done
contains "flag --iterations 0" "out of range"
# Outputs are checked before the work and every write is checked.
check "output /dev/full" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --output /dev/full
contains "output /dev/full" "disk full"
check "output in missing folder" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh \
  --output "$tmp/no/such/dir/r.json"
contains "output in missing folder" "cannot be created"
check "aligned in /proc" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --aligned /proc/x.ply
# A transposed ground truth is no transform.
awk '{for (i = 1; i <= NF; i++) m[NR, i] = $i} END {for (i = 1; i <= 4; i++) print m[1, i], m[2, i], m[3, i], m[4, i]}' \
  "$ex/T_5_6.txt" >"$tmp/T_transposed.txt"
check "transposed gt" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --gt "$tmp/T_transposed.txt"
contains "transposed gt" "not a rigid transform"
# A PCD that is no PCD (crashed inside PCL before).
printf 'hello\n' >"$tmp/hello.pcd"
check "non-PCD header" 2 "$reg" "$tmp/hello.pcd" "$ex/cloud_bin_5.ply" --descriptor fpfh
contains "non-PCD header" "malformed PCD"
# --model means nothing for FPFH: said, not silently ignored.
check "model with fpfh" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --model "$tmp/model.pt"
contains "model with fpfh" "ignored"

# spherenet_benchmark: flag ranges and the --out probe fail at once with exit 2 (nothing is run).
bench=$bin/spherenet_benchmark
mini=$shared/benchmarks/3dmatch-mini
check "benchmark no --out" 2 "$bench" --dataset "$mini"
contains "benchmark no --out" "--out is required"
check "benchmark keypoints overflow" 2 "$bench" --dataset "$mini" --out "$tmp/b" --keypoints 4294967297
contains "benchmark keypoints overflow" "out of range"
check "benchmark negative max-pairs" 2 "$bench" --dataset "$mini" --out "$tmp/b" --max-pairs -1
check "benchmark NaN tau1" 2 "$bench" --dataset "$mini" --out "$tmp/b" --tau1 nan
contains "benchmark NaN tau1" "spherenet_benchmark: error: --tau1"
check "benchmark inf threshold" 2 "$bench" --dataset "$mini" --out "$tmp/b" --threshold inf
check "benchmark tau2 1" 2 "$bench" --dataset "$mini" --out "$tmp/b" --tau2 1
check "benchmark negative seed" 2 "$bench" --dataset "$mini" --out "$tmp/b" --seed -1
check "benchmark noise 3 ratio" 2 "$bench" --dataset "$mini" --out "$tmp/b" --noise 3 --noise-levels 1.5
check "benchmark bad noise" 2 "$bench" --dataset "$mini" --out "$tmp/b" --noise 5
check "benchmark bad dataset type" 2 "$bench" --dataset "$mini" --out "$tmp/b" --dataset-type foo
check "benchmark unwritable out" 2 timeout 20 "$bench" --dataset "$mini" --out /proc/spherenet_x
contains "benchmark unwritable out" "--out: cannot create folder"
if [ ! -e "$tmp/b" ]; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: rejected flags created --out"; fi

# tools/candidate_ceiling.py reads the benchmark's descriptor cache: its mutual matches and their true ones
# (within 5 cm under the GT) are the benchmark's own (pairs.csv num_correspondences, and num_gt_inliers at --tau1
# 0.05; a near-tied row may move one mutual match), and its run column sums to the run's registered pairs.
check "benchmark for the ceiling" 0 "$bench" --dataset "$mini" --methods fpfh --benchmark 3DLoMatch --keypoints 1000 \
  --tau1 0.05 --cache "$tmp/cc_cache" --out "$tmp/cc_run" --no-progress
# The run's estimator is the default (MAC over the top-3 candidates) indoors, RANSAC at street scale unless given.
if grep -q "^\* estimator: mac (" "$tmp/cc_run/summary.md"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: benchmark default estimator"; fi
check "benchmark street scale" 0 "$bench" --dataset "$mini" --methods fpfh --benchmark 3DLoMatch --keypoints 250 \
  --max-pairs 1 --radius 2.0 --out "$tmp/street_run" --no-progress
if grep -q "^\* estimator: ransac$" "$tmp/street_run/summary.md"; then pass=$((pass + 1)); else
  fail=$((fail + 1)); echo "FAIL: benchmark street estimator"; grep estimator "$tmp/street_run/summary.md"; fi
# Flags given with --radius keep their values (estimator, threshold); the notes name what is not a column:
# the SCNN keypoint copy (R / 6), FPFH's surface rule when not the default, and the pose refit at the trust
# distance (R / 6 < the given 1.0 m threshold).
street_methods=fpfh
[ -f "$fixtures/tiny_scnn.pt" ] && street_methods="fpfh,scnn:$fixtures/tiny_scnn.pt"
check "benchmark street scale, given flags" 0 "$bench" --dataset "$mini" --methods "$street_methods" \
  --benchmark 3DLoMatch --keypoints 250 --max-pairs 1 --radius 2.0 --estimator mac --threshold 1.0 \
  --fpfh-voxel-min-points 0 --out "$tmp/street_given" --no-progress
for note in "^\* estimator: mac (" "^\* poses refit on the matches within the trust distance 0.333333 m" \
  "^\* FPFH surface: voxels of stray points left out"; do
  if grep -q "$note" "$tmp/street_given/summary.md"; then pass=$((pass + 1)); else
    fail=$((fail + 1)); echo "FAIL: benchmark note $note"; grep "^\*" "$tmp/street_given/summary.md"; fi
done
if [ -f "$fixtures/tiny_scnn.pt" ]; then
  if grep -q "^\* SCNN keypoints: from a 0.333333 m voxel copy" "$tmp/street_given/summary.md"; then
    pass=$((pass + 1))
  else
    fail=$((fail + 1)); echo "FAIL: benchmark SCNN keypoint note"
  fi
fi
if grep -q "poses refit" "$tmp/street_run/summary.md"; then fail=$((fail + 1)); echo "FAIL: refit note at R / 6"; else
  pass=$((pass + 1)); fi
# pairs.csv carries the kept pose's free-space share where the re-ranking ran (5000 keypoints: above its
# 2000-keypoint floor) and -1 where it did not (--free-space-top-k 0, or 1000 keypoints as in the run above).
for fs in 10 0; do
  check "benchmark free space $fs" 0 "$bench" --dataset "$mini" --methods fpfh --benchmark 3DLoMatch --max-pairs 1 \
    --free-space-top-k "$fs" --cache "$tmp/fs_cache" --out "$tmp/fs_run_$fs" --no-progress
done
share_of() { /usr/bin/python3 -c 'import csv,sys; print(next(csv.DictReader(open(sys.argv[1])))["free_space_share"])' "$1"; }
if /usr/bin/python3 -c 'import sys; sys.exit(not (0 <= float(sys.argv[1]) <= 1 and float(sys.argv[2]) == -1 and float(sys.argv[3]) == -1))' \
  "$(share_of "$tmp/fs_run_10/pairs.csv")" "$(share_of "$tmp/fs_run_0/pairs.csv")" "$(share_of "$tmp/cc_run/pairs.csv")" &&
  ! grep -q "free-space" "$tmp/fs_run_0/summary.md"; then pass=$((pass + 1)); else
  fail=$((fail + 1)); echo "FAIL: pairs.csv free_space_share / --free-space-top-k 0 in the benchmark"; fi
# The free-space re-ranking is named where it runs (indoors), not at street scale (the verification runs there).
if grep -q "^\* free-space re-ranking of the best 10" "$tmp/cc_run/summary.md" &&
  ! grep -q "free-space" "$tmp/street_run/summary.md"; then pass=$((pass + 1)); else
  fail=$((fail + 1)); echo "FAIL: benchmark free-space note"; fi
check "candidate_ceiling" 0 /usr/bin/python3 "$src/tools/candidate_ceiling.py" --dataset "$mini" --cache "$tmp/cc_cache" \
  --runs "$tmp/cc_run" --csv "$tmp/cc.csv"
cp "$tmp/out" "$tmp/cc.md"
check "candidate_ceiling without GT" 1 /usr/bin/python3 "$src/tools/candidate_ceiling.py" --dataset "$tmp/none" --cache "$tmp/cc_cache"
contains "candidate_ceiling without GT" "no 3DLoMatch ground truth"
check "candidate_ceiling run without pairs.csv" 1 /usr/bin/python3 "$src/tools/candidate_ceiling.py" --dataset "$mini" \
  --cache "$tmp/cc_cache" --runs "$tmp/cc_cache"
contains "candidate_ceiling run without pairs.csv" "has no pairs.csv"
check "candidate_ceiling agrees with the benchmark" 0 /usr/bin/python3 - "$tmp" <<'PY'
import csv, sys
tmp = sys.argv[1]
ours = {(r["scene"], r["i"], r["j"]): r for r in csv.DictReader(open(tmp + "/cc.csv"))}
bench = [p for p in csv.DictReader(open(tmp + "/cc_run/pairs.csv")) if p["evaluated"] == "1"]
assert len(bench) == 7 and len(ours) == 7, (len(bench), len(ours))
for p in bench:
    r = ours[(p["scene"], p["i"], p["j"])]
    assert abs(int(r["mutual"]) - int(p["num_correspondences"])) <= 2, (p["i"], p["j"], r["mutual"], p["num_correspondences"])
    assert abs(int(r["true_mutual"]) - int(p["num_gt_inliers"])) <= 1, (p["i"], p["j"], r["true_mutual"], p["num_gt_inliers"])
    assert int(r["true_candidates"]) >= int(r["true_mutual"])
# the table's bin rows: first cell "0-2", ..., ">= 25" (not the header or the separator)
cells = [l.split("|") for l in open(tmp + "/cc.md") if l.startswith("|")]
rows = [c for c in cells if c[1].strip()[:1].isdigit() or c[1].strip().startswith(">=")]
assert sum(int(c[2]) for c in rows) == 7, rows
registered = sum(p["registered"] == "1" for p in bench if p["consecutive"] == "0")
assert sum(int(c[4]) for c in rows) == registered, (rows, registered)
PY

# A georeferenced copy of the demo pair (+500 km, +4000 km, as UTM; text files in double) gives the RRE/RTE
# of the same pair near the origin (within 0.1 deg / 1 cm); float storage alone gave RRE 174 deg before.
/usr/bin/python3 - "$ex" "$tmp" <<'PY'
import sys
import numpy as np
ex, tmp = sys.argv[1:3]
def read_ply(path):
    data = open(path, "rb").read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    n = int([l for l in data[:end].decode().split("\n") if l.startswith("element vertex")][0].split()[2])
    return np.frombuffer(data[end:], dtype="<f4", count=3 * n).reshape(n, 3).astype(np.float64)
shift = np.array([500000.0, 4000000.0, 0.0])
for n in (5, 6):
    x = read_ply("%s/cloud_bin_%d.ply" % (ex, n))
    np.savetxt("%s/near_%d.xyz" % (tmp, n), x, fmt="%.6f")
    np.savetxt("%s/geo_%d.xyz" % (tmp, n), x + shift, fmt="%.6f")
T = np.loadtxt("%s/T_5_6.txt" % ex)
T[:3, 3] += shift - T[:3, :3] @ shift
np.savetxt("%s/T_geo.txt" % tmp, T, fmt="%.10f")
PY
check "near pair" 0 "$reg" "$tmp/near_6.xyz" "$tmp/near_5.xyz" --descriptor fpfh --gt "$ex/T_5_6.txt"
near=$(grep "^RRE:" "$tmp/out")
check "georeferenced pair" 0 "$reg" "$tmp/geo_6.xyz" "$tmp/geo_5.xyz" --descriptor fpfh --gt "$tmp/T_geo.txt"
far=$(grep "^RRE:" "$tmp/out")
if echo "$near $far" | awk '{ exit !($2 - $8 < 0.1 && $8 - $2 < 0.1 && $5 - $11 < 0.01 && $11 - $5 < 0.01) }'; then
  pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: georeferenced pair: '$far' vs near '$near'"; fi
# PCL's own console messages do not leak (a degenerate cloud: PCL's RANSAC complains about samples).
awk 'BEGIN { for (i = 0; i < 500; i++) printf "%f 0 0\n", i * 0.01 }' >"$tmp/line.xyz"
# Every FPFH of a line is the same: exact matching keeps only the lowest-index ties, too few for a model.
check "degenerate line" 4 "$reg" "$tmp/line.xyz" "$tmp/line.xyz" --descriptor fpfh
contains "degenerate line" "no transform found (mac and its RANSAC fallback found no consistent model)"
if grep -q "\[pcl::" "$tmp/out"; then fail=$((fail + 1)); echo "FAIL: PCL messages leaked:"; head -3 "$tmp/out"; else
  pass=$((pass + 1)); fi

# spherenet_microbench --compare fpfh: both pipelines as whole processes, medians and their ratio.
check "microbench compare" 0 "$bin/spherenet_microbench" --compare fpfh "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" \
  --runs 1 --keypoints 500
contains "microbench compare" "ratio scnn/fpfh"

# Scale: auto keeps the model's R for a room-sized pair; --preset / --radius set R and every distance; an
# explicit distance flag still wins; bad values fail before any work.
check "auto scale" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --keypoints 500 \
  --output "$tmp/scale.json"
contains "auto scale" "scale: R = 0.300 m (auto:"
contains "auto scale" "inlier threshold 0.050 m, FPFH voxel 0.050 m"
contains "auto scale" "estimator: mac$"  # the default (issue 11): MAC over the top-3 candidates, no fallback here
check "estimator ransac" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --keypoints 500 \
  --estimator ransac
contains "estimator ransac" "estimator: ransac$"
if grep -q '"radius_m": 0.3' "$tmp/scale.json"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: radius in JSON"; fi
check "preset outdoor" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --keypoints 500 \
  --preset outdoor
contains "preset outdoor" "scale: R = 2.000 m (--preset outdoor); inlier threshold 0.333 m, FPFH voxel 0.333 m; verification of the best 10 poses"
contains "preset outdoor" "estimator: ransac$"  # street scale: RANSAC with the verification
check "preset outdoor, estimator given" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh \
  --keypoints 500 --preset outdoor --estimator mac
contains "preset outdoor, estimator given" "estimator: .*mac"  # MAC, or its RANSAC fallback named as such
check "preset outdoor, verification off" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh \
  --keypoints 500 --preset outdoor --verify-top-k 0
if grep -q "verification of the best" "$tmp/out"; then fail=$((fail + 1)); echo "FAIL: --verify-top-k 0 kept verification"; else pass=$((pass + 1)); fi
check "radius with explicit threshold" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh \
  --keypoints 500 --radius 0.6 --threshold 0.07
contains "radius with explicit threshold" "scale: R = 0.600 m (--radius); inlier threshold 0.070 m, FPFH voxel 0.100 m"
# A value from --config is as explicit as one on the command line: the radius does not move it either.
printf '# settings\nthreshold = 0.07\n' >"$tmp/threshold.toml"
check "radius with threshold from --config" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh \
  --keypoints 500 --radius 0.6 --config "$tmp/threshold.toml"
contains "radius with threshold from --config" "inlier threshold 0.070 m, FPFH voxel 0.100 m"
# SCNN keypoints come from a voxel copy at R/6 that follows --radius; --voxel wins, 0 = the full cloud.
check "scnn keypoint voxel" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --keypoints 300 --radius 0.6
contains "scnn keypoint voxel" "keypoints from a 0.100 m voxel copy"
check "scnn full-cloud keypoints" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --keypoints 300 --voxel 0 \
  --voxel-min-points 1
contains "scnn full-cloud keypoints" "keypoints from the full cloud"
check "scnn bad voxel min points" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --voxel-min-points -2
# With no --model the bundled model trained nearest the run's scale is used: a model dir with an indoor
# (R 0.3) and an outdoor (R 2.0) fixture; the exit code of random weights does not matter here.
if [ -f "$fixtures/tiny_scnn_r2.pt" ]; then
  mkdir -p "$tmp/models"
  cp "$fixtures/tiny_scnn.pt" "$tmp/models/spherenet_default.pt"
  cp "$fixtures/tiny_scnn_r2.pt" "$tmp/models/spherenet_outdoor.pt"
  for want in "outdoor:spherenet_outdoor.pt:R = 2.000 m" "indoor:spherenet_default.pt:R = 0.300 m"; do
    IFS=: read -r preset file scale <<<"$want"
    SPHERENET_MODEL_DIR=$tmp/models "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --keypoints 100 \
      --preset "$preset" >"$tmp/out" 2>&1
    contains "bundled model for --preset $preset" "$tmp/models/$file"
    contains "bundled model for --preset $preset" "$scale"
  done
  SPHERENET_MODEL_DIR=$tmp/models "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --keypoints 100 >"$tmp/out" 2>&1
  contains "bundled model for auto (a room)" "$tmp/models/spherenet_default.pt"
  SPHERENET_MODEL_DIR=$tmp/models "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --keypoints 100 \
    --model "$fixtures/tiny_scnn.pt" --preset outdoor >"$tmp/out" 2>&1
  contains "--model wins over the bundled choice" "$fixtures/tiny_scnn.pt"
fi
check "bad radius" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --radius big
check "zero radius" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --radius 0
check "radius and preset" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --radius 0.1 --preset object
contains "radius and preset" "a radius and a preset exclude each other"
# --write-config writes the run's resolved settings (R as a number, not auto); --config of that file
# repeats the run: the same transform.
check "register write-config" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --descriptor fpfh --keypoints 500 \
  --write-config "$tmp/run.toml" --output "$tmp/run1.json"
check "register config read back" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --config "$tmp/run.toml" \
  --output "$tmp/run2.json"
if grep -q '^radius = "0.300000012"$' "$tmp/run.toml" && grep -q '^keypoints = 500$' "$tmp/run.toml" &&
  /usr/bin/python3 -c 'import json, sys; a, b = (json.load(open(f)) for f in sys.argv[1:])
assert a["T_target_source"] == b["T_target_source"] and b["scale_reason"] == "--radius"' "$tmp/run1.json" "$tmp/run2.json"
then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: register --write-config / --config round trip"; fi
check "bad preset" 2 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" --preset street
# Every kernel path gives the same result: SPHERENET_MAX_CPU_ISA caps the CPU's (on a CPU without AVX-512
# or AVX2 the wider runs fall back to what it has, and still agree).
for isa in portable avx512 avx2; do
  SPHERENET_MAX_CPU_ISA=$isa check "register on $isa kernels" 0 "$reg" "$ex/cloud_bin_6.ply" "$ex/cloud_bin_5.ply" \
    --keypoints 1000 --output "$tmp/isa_$isa.json"
done
contains "kernels capped at avx2" "native \(avx2-fma\|portable\)"
if /usr/bin/python3 -c 'import json, sys; a, b, c = (json.load(open(f)) for f in sys.argv[1:])
for r in (a, b, c): r.pop("times_s")
assert a == b == c' "$tmp/isa_portable.json" "$tmp/isa_avx2.json" "$tmp/isa_avx512.json"
then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: register differs between kernel paths"; fi

echo "cli: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
