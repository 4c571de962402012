#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Builds a 3DMatch-layout dataset of NEGATIVE pairs: each pair is two fragments of different scenes of a
source dataset (no overlap at all), linked, not copied. Registering them must never give a trusted
result; spherenet_benchmark's pairs.csv on this dataset counts the `trusted` ones (false positives).
The gt.log holds identity matrices (there is no true transform) and there is no gt.info.

With FRAGMENTS > 0 the pairs are drawn among the first FRAGMENTS fragments of each scene, each linked once,
so a benchmark describes only those (more pairs for fewer descriptors).

usage: make_negative_pairs.py SOURCE_DATASET OUT_DIR [PAIRS=40] [FRAGMENTS=0]"""
import os
import sys


def fragments(root, scene):
    folder = os.path.join(root, "fragments", scene)
    names = [n for n in os.listdir(folder) if n.startswith("cloud_bin_") and n.endswith(".ply")]
    return sorted(os.path.join(folder, n) for n in names)


def shared_fragment_pairs(source, out, pairs, per_scene):
    scenes = sorted(os.listdir(os.path.join(source, "fragments")))
    frag_dir = os.path.join(out, "fragments", "negatives")
    gt_dir = os.path.join(out, "gt_result", "3DMatch", "negatives")
    os.makedirs(frag_dir, exist_ok=True)
    os.makedirs(gt_dir, exist_ok=True)
    # Fragment f of scene s gets index 3 * (s * per_scene + f): any two differ by 3 or more, never "consecutive".
    index = {}
    for s, scene in enumerate(scenes):
        for f, path in enumerate(fragments(source, scene)[:per_scene]):
            index[(s, f)] = 3 * (s * per_scene + f)
            link = os.path.join(frag_dir, "cloud_bin_%d.ply" % index[(s, f)])
            if os.path.lexists(link):
                os.remove(link)
            os.symlink(path, link)
    identity = "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"
    total = 3 * len(index)
    combos = [(index[(a, fa)], index[(b, fb)]) for (a, fa) in index for (b, fb) in index if a < b]
    step = max(1.0, len(combos) / pairs)
    chosen = [combos[int(k * step)] for k in range(min(pairs, len(combos)))]
    with open(os.path.join(gt_dir, "gt.log"), "w") as log:
        for i, j in chosen:
            log.write("%d %d %d\n%s" % (i, j, total, identity))
    pairs = len(chosen)
    print("%d negative pairs among %d fragments of %d scenes in %s" % (pairs, len(index), len(scenes), out))
    return 0


def main(argv):
    if len(argv) < 3:
        print(__doc__, file=sys.stderr)
        return 2
    source, out = os.path.abspath(argv[1]), argv[2]
    pairs = int(argv[3]) if len(argv) > 3 else 40
    if len(argv) > 4 and int(argv[4]) > 0:
        return shared_fragment_pairs(source, out, pairs, int(argv[4]))
    scenes = sorted(os.listdir(os.path.join(source, "fragments")))
    if len(scenes) < 2:
        print("error: need at least two scenes in %s/fragments" % source, file=sys.stderr)
        return 2
    frag_dir = os.path.join(out, "fragments", "negatives")
    gt_dir = os.path.join(out, "gt_result", "3DMatch", "negatives")
    os.makedirs(frag_dir, exist_ok=True)
    os.makedirs(gt_dir, exist_ok=True)
    identity = "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"
    with open(os.path.join(gt_dir, "gt.log"), "w") as log:
        for k in range(pairs):
            a_scene, b_scene = scenes[k % len(scenes)], scenes[(k + 1) % len(scenes)]
            a_list, b_list = fragments(source, a_scene), fragments(source, b_scene)
            # Deterministic spread over the fragments; i < j - 1 so that the pair is not "consecutive".
            picks = [(a_list[(7 * k) % len(a_list)], 3 * k), (b_list[(13 * k + 3) % len(b_list)], 3 * k + 2)]
            for path, index in picks:
                link = os.path.join(frag_dir, "cloud_bin_%d.ply" % index)
                if os.path.lexists(link):
                    os.remove(link)
                os.symlink(path, link)
            log.write("%d %d %d\n%s" % (3 * k, 3 * k + 2, 3 * pairs, identity))
    print("%d negative pairs from %d scenes in %s" % (pairs, len(scenes), out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
