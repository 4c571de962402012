#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Job arrays: spherenet_synth (indoor and outdoor) and spherenet_patches made in parts with --shard K/N and
# joined with --merge give byte for byte the files of one run without --shard (file lists and contents
# compared with diff -r), whatever the order and thread count of the parts; bad --shard values and broken
# merges are exit-2 errors that change nothing.
# usage: shard_tests.sh BIN_DIR
set -u
bin=$1
syn=$bin/spherenet_synth pat=$bin/spherenet_patches
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# shellcheck source=tests/shell_helpers.sh
source "$(dirname "$0")/shell_helpers.sh"
same_tree() {  # same_tree NAME A B
  if diff -r "$2" "$3" >"$tmp/diff" 2>&1; then ok; else bad "$1: trees differ"; head -20 "$tmp/diff"; fi
}

# --- indoor: 3 scenes, whole vs 2 parts (run in reverse order, other thread counts) vs 4 parts (one empty)
in_flags=(--scenes 3 --fragments 3 --width 80 --height 60 --fx 60 --fy 60 --cx 40 --cy 30 --frames 4
  --no-meshes --prefix sh --quiet)
run "indoor whole" "$syn" --out "$tmp/in" "${in_flags[@]}" --seed 9 --threads 2
run "indoor part 1/2" "$syn" --out "$tmp/in2" "${in_flags[@]}" --seed 9 --shard 1/2 --threads 1
run "indoor part 0/2" "$syn" --out "$tmp/in2" "${in_flags[@]}" --seed 9 --shard 0/2 --threads 2
if [ -d "$tmp/in2/part-0-of-2/fragments/sh-000" ] && [ -d "$tmp/in2/part-1-of-2/fragments/sh-001" ] &&
  [ -d "$tmp/in2/part-0-of-2/fragments/sh-002" ] && [ ! -e "$tmp/in2/manifest.json" ]; then ok; else
  bad "indoor parts: scenes not in part-K-of-N (k, k+N, ...)"
fi
run "indoor merge 2" "$syn" --merge --out "$tmp/in2"
same_tree "indoor 2 parts + merge == whole" "$tmp/in" "$tmp/in2"
for k in 3 0 2 1; do run "indoor part $k/4" "$syn" --out "$tmp/in4" "${in_flags[@]}" --seed 9 --shard $k/4; done
run "indoor merge 4" "$syn" --merge --out "$tmp/in4"
same_tree "indoor 4 parts (one empty) + merge == whole" "$tmp/in" "$tmp/in4"
expect_error "merge twice" "no part-K-of-N" "$syn" --merge --out "$tmp/in4"

# --- outdoor: 3 sequences, whole vs 2 parts
out_flags=(--mode outdoor --sequences 3 --first-sequence 4 --scans 3 --azimuth-steps 100 --seed 4 --quiet)
run "outdoor whole" "$syn" --out "$tmp/outdoor" "${out_flags[@]}"
run "outdoor part 1/2" "$syn" --out "$tmp/outdoor2" "${out_flags[@]}" --shard 1/2
run "outdoor part 0/2" "$syn" --out "$tmp/outdoor2" "${out_flags[@]}" --shard 0/2
run "outdoor merge" "$syn" --mode outdoor --merge --out "$tmp/outdoor2"
same_tree "outdoor 2 parts + merge == whole" "$tmp/outdoor" "$tmp/outdoor2"

# --- patches from the indoor dataset: whole vs 3 parts; shards of 7 samples, so shards span pairs and parts
pat_flags=(--dataset "$tmp/in" --patches-per-pair 5 --points 64 --shard-size 7 --augment 0.5 --seed 3)
run "patches whole" "$pat" --out "$tmp/pat" "${pat_flags[@]}" --threads 2
for k in 2 0 1; do run "patches part $k/3" "$pat" --out "$tmp/pat3" "${pat_flags[@]}" --shard $k/3 --threads 1; done
if grep -q '"part": {"index": 2, "count": 3, "shard_size": 7}' "$tmp/pat3/part-2-of-3/index.json"; then ok; else
  bad "patches part index.json lacks its part line"
fi
run "patches merge" "$pat" --merge --out "$tmp/pat3"
same_tree "patches 3 parts + merge == whole" "$tmp/pat" "$tmp/pat3"
if [ "$(ls "$tmp/pat" | grep -c '_anchor.npy')" -ge 3 ]; then ok; else bad "patches: expected several shards"; fi

# --- patches from the outdoor sequences (KITTI layout, found by --layout auto): whole vs 2 parts
kpat_flags=(--dataset "$tmp/outdoor" --radius 2.0 --pair-distance 0,5 --patches-per-pair 3 --points 64 --shard-size 5
            --augment 0.5 --seed 5)
run "kitti patches whole" "$pat" --out "$tmp/kpat" "${kpat_flags[@]}" --threads 1
for k in 1 0; do run "kitti patches part $k/2" "$pat" --out "$tmp/kpat2" "${kpat_flags[@]}" --shard $k/2 --threads 2; done
run "kitti patches merge" "$pat" --merge --out "$tmp/kpat2"
same_tree "kitti patches 2 parts + merge == whole" "$tmp/kpat" "$tmp/kpat2"
if grep -q '"layout": "kitti", "sequences": \[4, 5, 6\]' "$tmp/kpat/index.json"; then ok; else
  bad "kitti patches: index.json lacks the layout and sequences"
fi
expect_error "kitti patches: no pair in range" "no scan pairs" "$pat" --out "$tmp/none" --dataset "$tmp/outdoor" \
  --pair-distance 500,600

# --- bad --shard values: exit 2 naming the flag, nothing written
for v in 3/3 1/0 a/2 1 -1/2 1/2/3 " 1/2" 2/ /2 x; do
  expect_error "synth --shard '$v'" "--shard" "$syn" --out "$tmp/none" "${in_flags[@]}" --seed 9 --shard "$v"
  expect_error "patches --shard '$v'" "--shard" "$pat" --out "$tmp/none" "${pat_flags[@]}" --shard "$v"
done
expect_error "K >= N message" "K must be below N" "$syn" --out "$tmp/none" --shard 4/4
expect_error "N = 0 message" "N must be" "$pat" --out "$tmp/none" --dataset "$tmp/in" --shard 0/0
if [ ! -e "$tmp/none" ]; then ok; else bad "bad --shard wrote output"; fi

# --- broken merges: exit 2, and the parts stay as they were
run "indoor part 0/2 only" "$syn" --out "$tmp/half" "${in_flags[@]}" --seed 9 --shard 0/2
expect_error "merge with a missing part" "parts 1 of 2 are missing" "$syn" --merge --out "$tmp/half"
mkdir -p "$tmp/half/part-1-of-2/fragments"
expect_error "merge with an unfinished part" "has not finished" "$syn" --merge --out "$tmp/half"
rm -rf "$tmp/half/part-1-of-2"
run "part 1/2 with another seed" "$syn" --out "$tmp/half" "${in_flags[@]}" --seed 10 --shard 1/2
expect_error "merge of parts with other flags" "other parameters" "$syn" --merge --out "$tmp/half"
if [ -f "$tmp/half/part-0-of-2/manifest.json" ] && [ ! -e "$tmp/half/manifest.json" ]; then ok; else
  bad "a refused merge moved files"
fi
run "patches part 0/2 only" "$pat" --out "$tmp/phalf" "${pat_flags[@]}" --shard 0/2
expect_error "patches merge with a missing part" "missing" "$pat" --merge --out "$tmp/phalf"
expect_error "merge and shard together" "exclude each other" "$pat" --merge --out "$tmp/phalf" --shard 0/2

echo "shard tests: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
