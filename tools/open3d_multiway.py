#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""The baseline users run today: Open3D's multiway registration (FPFH + RANSAC per pair, point-to-plane
ICP, a pose graph optimised with Levenberg-Marquardt and line-process edge pruning), on the same scans
as spherenet_multiway, writing a poses.json that tools/multiway_eval.py scores the same way.

Needs open3d (PyPI) in a virtual environment; it is a benchmark baseline only, never a spherenet dependency:
  python3 -m venv /tmp/o3d && /tmp/o3d/bin/pip install open3d
  /tmp/o3d/bin/python tools/open3d_multiway.py SCAN... --out DIR [--voxel 0.05]

Settings follow Open3D's own multiway example: voxel v (default 5 cm, the 3DMatch scale), normals within
2v, FPFH within 5v, mutual-filtered feature RANSAC (100000 iterations, confidence 0.999, edge-length 0.9
and distance 1.5v checkers), ICP within 1.5v, every pair an edge (consecutive scans odometry, others
uncertain), edge prune threshold 0.25. Open3D keeps every scan in the map: it has no verdict.
"""
import argparse
import json
import os
import sys
import time

import numpy as np


def describe(o3d, path, voxel):
    cloud = o3d.io.read_point_cloud(path)
    if not cloud.has_points():
        raise SystemExit(f"open3d_multiway: cannot read {path}")
    down = cloud.voxel_down_sample(voxel)
    down.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2 * voxel, max_nn=30))
    fpfh = o3d.pipelines.registration.compute_fpfh_feature(
        down, o3d.geometry.KDTreeSearchParamHybrid(radius=5 * voxel, max_nn=100))
    return down, fpfh


def align(o3d, source, target, voxel):
    """(T mapping source into target, information, RANSAC fitness) for one pair."""
    reg = o3d.pipelines.registration
    d = 1.5 * voxel
    coarse = reg.registration_ransac_based_on_feature_matching(
        source[0], target[0], source[1], target[1], True, d, reg.TransformationEstimationPointToPoint(False), 3,
        [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(d)],
        reg.RANSACConvergenceCriteria(100000, 0.999))
    fine = reg.registration_icp(source[0], target[0], d, coarse.transformation,
                                reg.TransformationEstimationPointToPlane())
    info = reg.get_information_matrix_from_point_clouds(source[0], target[0], d, fine.transformation)
    return fine.transformation, info, coarse.fitness


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scans", nargs="+")
    ap.add_argument("--out", required=True)
    ap.add_argument("--voxel", type=float, default=0.05)
    args = ap.parse_args(argv)
    import open3d as o3d  # noqa: PLC0415 - the venv's, only when run

    reg = o3d.pipelines.registration
    start = time.time()
    feats = []
    for k, path in enumerate(args.scans):
        print(f"[{k + 1}/{len(args.scans)}] describe {path}", file=sys.stderr)
        feats.append(describe(o3d, path, args.voxel))
    graph = reg.PoseGraph()
    odometry = np.identity(4)
    graph.nodes.append(reg.PoseGraphNode(odometry))
    n = len(feats)
    for j in range(1, n):  # Open3D's layout: node pose = T_world_node; edge (source j, target i)
        for i in range(j):
            T, info, _ = align(o3d, feats[j], feats[i], args.voxel)
            if i == j - 1:
                odometry = odometry @ T  # T maps scan j into scan j-1
                graph.nodes.append(reg.PoseGraphNode(odometry.copy()))
            graph.edges.append(reg.PoseGraphEdge(j, i, T, info, uncertain=i != j - 1))
    option = reg.GlobalOptimizationOption(max_correspondence_distance=1.5 * args.voxel, edge_prune_threshold=0.25,
                                          reference_node=0)
    reg.global_optimization(graph, reg.GlobalOptimizationLevenbergMarquardt(),
                            reg.GlobalOptimizationConvergenceCriteria(), option)
    seconds = time.time() - start
    os.makedirs(args.out, exist_ok=True)
    scans = [{"file": p, "registered": True, "component": 0, "T_map_scan": graph.nodes[k].pose.tolist()}
             for k, p in enumerate(args.scans)]
    with open(os.path.join(args.out, "poses.json"), "w") as f:
        json.dump({"scans": scans, "edges": [], "open3d_version": o3d.__version__, "seconds": seconds,
                   "pairs_tried": n * (n - 1) // 2, "edges_kept": len(graph.edges)}, f, indent=1)
    print(f"open3d multiway: {n} scans, {n * (n - 1) // 2} pairs, {len(graph.edges)} edges kept after pruning, "
          f"{seconds:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
