#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# spherenet_multiway end to end on a synthetic scene (4 fragments) plus an intruder scan from another scene:
# the outputs and their layouts, the intruder left unregistered, the cache (a re-run computes nothing, a
# damaged cache file is made again, an added scan costs only its own work), mpirun -np 2 and --shard parts + --merge giving byte for byte the
# files of one process, and bad input as exit-2 errors.
# usage: multiway_tests.sh BIN_DIR
set -u
bin=$1
syn=$bin/spherenet_synth mw=$bin/spherenet_multiway
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# shellcheck source=tests/shell_helpers.sh
source "$(dirname "$0")/shell_helpers.sh"
same_outputs() {  # same_outputs NAME A B: every output file identical
  local f
  for f in poses.json trajectory.log poses_kitti.txt pose_graph.g2o pose_graph.json map.ply map.png; do
    if cmp -s "$2/$f" "$3/$f"; then ok; else bad "$1: $f differs"; fi
  done
}

synth=(--scenes 1 --width 160 --height 120 --fx 120 --fy 120 --cx 80 --cy 60 --frames 20 --no-meshes --quiet --threads 2)
run "synth scene" "$syn" --out "$tmp/a" "${synth[@]}" --fragments 4 --seed 7101 --prefix mwa
run "synth intruder" "$syn" --out "$tmp/b" "${synth[@]}" --fragments 2 --seed 7102 --prefix mwb
scene=$tmp/a/fragments/mwa-000 intruder=$tmp/b/fragments/mwb-000/cloud_bin_1.ply
printf '%s\n' "$scene" "$intruder" >"$tmp/list.txt"
flags=(--keypoints 1000 --threads 2)

# --- one process: outputs, layouts, the intruder unregistered; the scene alone first, so that the run with
# the intruder added costs only the new scan's describe and its 4 pairs (the pose-graph flags do not count)
cached() { grep -c '(cached)' "$tmp/log"; }
run "scene alone" "$mw" "$scene" --out "$tmp/alone" "${flags[@]}" --cache "$tmp/cache" --max-rotation 5
run "one process" "$mw" --list "$tmp/list.txt" --out "$tmp/one" "${flags[@]}" --cache "$tmp/cache"
cp "$tmp/log" "$tmp/one.log"
check "only the new scan and its pairs computed" [ "$(cached)" -eq 10 ]
check "progress lines" grep -q '^\[5/5\] describe scan' "$tmp/one.log"
check "pair lines" grep -q '^\[10/10\] pair 3-4' "$tmp/one.log"
check "summary" grep -q 'registered 4 of 5 scans in 1 component' "$tmp/one.log"
check "intruder named" grep -q "not registered: $intruder" "$tmp/one.log"
check "intruder unregistered in poses.json" /usr/bin/python3 -c '
import json, sys
p = json.load(open(sys.argv[1]))
s = p["scans"]
assert [x["registered"] for x in s] == [True] * 4 + [False], s
assert s[4]["component"] == -1 and s[0]["component"] == 0
assert s[0]["T_map_scan"] == [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
assert len(p["edges"]) == 10 and all(e["status"] != "kept" for e in p["edges"] if 4 in (e["i"], e["j"]))
' "$tmp/one/poses.json"
check "trajectory.log: 4 scans" [ "$(grep -c ' 5$' "$tmp/one/trajectory.log")" -eq 4 ]
check "trajectory.log: 20 lines" [ "$(wc -l <"$tmp/one/trajectory.log")" -eq 20 ]
check "kitti: 4 lines of 12" [ "$(awk 'NF == 12' "$tmp/one/poses_kitti.txt" | wc -l)" -eq 4 ]
check "g2o vertices" [ "$(grep -c '^VERTEX_SE3:QUAT' "$tmp/one/pose_graph.g2o")" -eq 4 ]
check "g2o edges: 30 numbers" [ "$(awk '/^EDGE_SE3:QUAT/ && NF == 31' "$tmp/one/pose_graph.g2o" | wc -l)" -ge 3 ]
check "open3d pose graph" /usr/bin/python3 -c '
import json, sys
g = json.load(open(sys.argv[1]))
assert g["class_name"] == "PoseGraph" and g["version_major"] == 1 and len(g["nodes"]) == 5
assert all(len(n["pose"]) == 16 and n["class_name"] == "PoseGraphNode" for n in g["nodes"])
e = g["edges"][0]
assert e["class_name"] == "PoseGraphEdge" and len(e["transformation"]) == 16 and len(e["information"]) == 36
assert e["transformation"][3] == 0 and e["transformation"][15] == 1  # column-major: last row 0 0 0 1
' "$tmp/one/pose_graph.json"
check "map.ply header" grep -qa 'property uchar red' "$tmp/one/map.ply"
check "map.png" [ "$(head -c 4 "$tmp/one/map.png" | tail -c 3)" = "PNG" ]

# --- the cache: a re-run describes and registers nothing (5 scans, 10 pairs); a damaged file is made again;
# the outputs stay the same
run "cached re-run" "$mw" --list "$tmp/list.txt" --out "$tmp/again" "${flags[@]}" --cache "$tmp/cache"
check "all cached" [ "$(cached)" -eq 15 ]
same_outputs "cached re-run" "$tmp/one" "$tmp/again"
run "--icp" "$mw" --list "$tmp/list.txt" --out "$tmp/refined" "${flags[@]}" --cache "$tmp/cache" --icp
check "--icp: every scan and pair from the cache (the refinement comes after the pairs)" [ "$(cached)" -eq 15 ]
check "--icp: kept edges refined by ICP, the graph optimised again, the intruder still out" /usr/bin/python3 -c '
import json, sys
d, plain = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
refined = [e for e in d["edges"] if e["refined"]]
assert refined and all(e["status"] == "kept" and e["refined_points"] > 0 for e in refined), d["edges"]
assert d["optimisations"] >= 2 and not d["scans"][4]["registered"]
assert not any(e["refined"] for e in plain["edges"]) and all("corroborated" in e for e in plain["edges"])
' "$tmp/refined/poses.json" "$tmp/one/poses.json"
run "--corroboration 2" "$mw" --list "$tmp/list.txt" --out "$tmp/strict" "${flags[@]}" --cache "$tmp/cache" --corroboration 2
check "--corroboration 2: only trusted edges kept" /usr/bin/python3 -c '
import json, sys
d = json.load(open(sys.argv[1]))
assert all(not e["corroborated"] and (e["status"] != "kept" or e["trusted"]) for e in d["edges"]), d["edges"]
' "$tmp/strict/poses.json"
check "--corroboration 2: the summary says so" grep -q 'corroborated by cycles 0,' "$tmp/log"
first=$(ls "$tmp/cache"/*.features | head -1)
head -c 1000 "$first" >"$tmp/cut" && mv "$tmp/cut" "$first"
run "damaged features" "$mw" --list "$tmp/list.txt" --out "$tmp/damaged" "${flags[@]}" --cache "$tmp/cache"
check "one scan described again, its pairs still cached" [ "$(cached)" -eq 14 ]
same_outputs "damaged features" "$tmp/one" "$tmp/damaged"
pair=$(ls "$tmp/cache/pairs"/*.json | head -1)
echo '{"scans": [' >"$pair"
run "damaged pair" "$mw" --list "$tmp/list.txt" --out "$tmp/damaged2" "${flags[@]}" --cache "$tmp/cache"
check "one pair registered again" [ "$(cached)" -eq 14 ]
same_outputs "damaged pair" "$tmp/one" "$tmp/damaged2"

# --- mpirun -np 2 (other thread count) equals one process
if command -v mpirun >/dev/null && ldd "$mw" | grep -q libmpi; then
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
  # Sanitizer builds: Open MPI keeps allocations past MPI_Finalize in components it has unloaded, which
  # LeakSanitizer reports without a usable stack (no suppression can name them); this run alone goes without
  # leak checking; the runs above, the same code without MPI, keep it.
  mpi_env=()
  if ldd "$mw" | grep -q libasan; then mpi_env=(env "ASAN_OPTIONS=${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0"); fi
  run "mpirun -np 2" "${mpi_env[@]}" mpirun -np 2 "$mw" --list "$tmp/list.txt" --out "$tmp/mpi" --keypoints 1000 --threads 1
  check "both ranks worked" grep -q '^rank 1: ' "$tmp/log"
  same_outputs "mpirun -np 2" "$tmp/one" "$tmp/mpi"
elif [ "${SPHERENET_REQUIRE_DATA:-0}" = 1 ]; then
  check "MPI in this build and mpirun installed (SPHERENET_REQUIRE_DATA=1)" false
else
  echo "note: no MPI in this build or no mpirun: the MPI check is skipped"
fi

# --- job array: describe parts into a shared cache, pair parts (reverse order), merge
for k in 0 1; do
  run "describe part $k" "$mw" --list "$tmp/list.txt" --out "$tmp/job" "${flags[@]}" --cache "$tmp/jobcache" --shard $k/2 --describe-only
done
check "describe parts make no part folders" [ ! -e "$tmp/job/part-0-of-2" ]
for k in 1 0; do
  run "pair part $k" "$mw" --list "$tmp/list.txt" --out "$tmp/job" "${flags[@]}" --cache "$tmp/jobcache" --shard $k/2
  check "part $k used the cache" [ "$(grep -c '(cached)' "$tmp/log")" -eq 5 ]
done
check "part files" [ -f "$tmp/job/part-0-of-2/edges.json" ] && [ -f "$tmp/job/part-1-of-2/edges.json" ]
run "merge" "$mw" --list "$tmp/list.txt" --out "$tmp/job" "${flags[@]}" --merge
same_outputs "shard + merge" "$tmp/one" "$tmp/job"
expect_error "merge with other settings" "other settings" "$mw" --list "$tmp/list.txt" --out "$tmp/job" --keypoints 900 --merge
rm -r "$tmp/job/part-1-of-2"
expect_error "merge with a part missing" "1 of 2 parts" "$mw" --list "$tmp/list.txt" --out "$tmp/job" "${flags[@]}" --merge

# --- bad input
expect_error "one scan" "at least 2 scans" "$mw" "$intruder" --out "$tmp/x"
expect_error "missing scan" "nothere.ply" "$mw" "$intruder" "$tmp/nothere.ply" --out "$tmp/x"
expect_error "duplicate scan" "given twice" "$mw" "$intruder" "$tmp/b/fragments/mwb-000/../mwb-000/cloud_bin_1.ply" --out "$tmp/x"
printf 'ply\nformat ascii 1.0\nelement vertex 5\n' >"$tmp/broken.ply"
expect_error "unreadable scan" "broken.ply" "$mw" "$intruder" "$tmp/broken.ply" --out "$tmp/x"
expect_error "no --out" "--out" "$mw" "$intruder" "$scene/cloud_bin_0.ply"
expect_error "merge without parts" "no part" "$mw" "$intruder" "$scene/cloud_bin_0.ply" --out "$tmp/x" --merge
expect_error "describe-only without cache" "--cache" "$mw" "$intruder" "$scene/cloud_bin_0.ply" --out "$tmp/x" --shard 0/2 --describe-only
expect_error "bad shard" "shard" "$mw" "$intruder" "$scene/cloud_bin_0.ply" --out "$tmp/x" --shard 2/2
expect_error "bad --sequential" "sequential" "$mw" "$intruder" "$scene/cloud_bin_0.ply" --out "$tmp/x" --sequential 0
expect_error "bad --corroboration" "out of range" "$mw" "$intruder" "$scene/cloud_bin_0.ply" --out "$tmp/x" --corroboration 3
run "--write-config" "$mw" "$scene" --out "$tmp/wc" "${flags[@]}" --cache "$tmp/cache" --write-config "$tmp/run.toml" --quiet
check "--write-config: R as a number" grep -q '^radius = "0.3' "$tmp/run.toml"
run "--config of it" "$mw" "$scene" --out "$tmp/wc2" --config "$tmp/run.toml" --cache "$tmp/cache" --quiet
check "--config repeats the run" cmp -s "$tmp/wc/poses.json" "$tmp/wc2/poses.json"
run "--help" "$mw" --help
check "--help names the outputs" grep -q 'poses.json' "$tmp/log"

echo "multiway_tests: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
