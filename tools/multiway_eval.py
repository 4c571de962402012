#!/usr/bin/python3
# SPDX-License-Identifier: BSD-3-Clause
"""Scores a spherenet_multiway run against ground truth, from its global poses (poses.json); 3dmatch
also scores the pairwise edges' own T_i_j, the baseline without the pose graph.

  3dmatch  --poses P --gt-root ROOT --scene S: every gt pair (i, j) of ROOT/{3DMatch,3DLoMatch}/S/gt.log,
           T_i_j = T_map_i^-1 T_map_j, the official error (RMSE under gt.info, success <= 0.2 m); scans are
           matched by their cloud_bin_N number; a pair with an unregistered scan (or scans in different
           components) counts as a failure
  bunny    --poses P --conf bun.conf: each map scan's RRE (deg) and RTE (mm) against bun.conf (the map put in
           bun.conf's frame by its first scan), and every scan pair's
  log      --poses P --gt-log poses.log: synthetic trajectories (spherenet_synth's poses/<scene>.log): ATE
           (rms of the scan positions after mapping the gt into the map frame by scan 0 of the map), and the
           same after the best rigid fit of the positions
Prints one markdown block.
"""
from __future__ import annotations

import argparse
import json
import math
import re

import numpy as np


def read_log(path: str, rows: int) -> dict[tuple[int, int], np.ndarray]:
    lines = [line.split() for line in open(path) if line.strip()]
    out = {}
    k = 0
    while k < len(lines):
        i, j = int(lines[k][0]), int(lines[k][1])
        out[(i, j)] = np.array([[float(x) for x in lines[k + 1 + r]] for r in range(rows)])
        k += 1 + rows
    return out


def quat_matrix(q) -> np.ndarray:
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def rotation_quaternion(R: np.ndarray) -> np.ndarray:
    w = math.sqrt(max(0.0, 1 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + R[0, 0] - R[1, 1] - R[2, 2])) / 2, R[2, 1] - R[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] + R[1, 1] - R[2, 2])) / 2, R[0, 2] - R[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] - R[1, 1] + R[2, 2])) / 2, R[1, 0] - R[0, 1])
    return np.array([x, y, z, w])


def rre_deg(A: np.ndarray, B: np.ndarray) -> float:
    D = A[:3, :3].T @ B[:3, :3]
    return math.degrees(math.acos(min(1.0, max(-1.0, (np.trace(D) - 1) / 2))))


def load_poses(path: str):
    scans = json.load(open(path))["scans"]
    return scans, {s["file"]: (np.array(s["T_map_scan"]), s["component"]) for s in scans}


def relative(poses, a: str, b: str):
    (Ta, ca), (Tb, cb) = poses[a], poses[b]
    if ca < 0 or ca != cb:
        return None
    return np.linalg.inv(Ta) @ Tb


def official_error(T_gt: np.ndarray, T_est: np.ndarray, info: np.ndarray) -> float:
    E = np.linalg.inv(T_gt) @ T_est
    q = rotation_quaternion(E[:3, :3])
    if q[3] < 0:
        q = -q
    xi = np.concatenate([E[:3, 3], q[:3]])
    return float(xi @ info @ xi / info[0, 0])


def eval_3dmatch(args) -> None:
    scans, poses = load_poses(args.poses)
    by_number = {int(re.search(r"cloud_bin_(\d+)", s["file"]).group(1)): s["file"] for s in scans}
    index = {s["file"]: k for k, s in enumerate(scans)}
    # Each pair's own result (T_i_j of every edge that converged, i < j in scan order), as the pairwise baseline.
    edges = {}
    for e in json.load(open(args.poses))["edges"]:
        if e["converged"]:
            T = np.array(e["T_i_j"])
            edges[(e["i"], e["j"])], edges[(e["j"], e["i"])] = T, np.linalg.inv(T)
    print("| benchmark | pairs | registered (RMSE <= 0.2 m) | mean RRE (deg) | mean RTE (m) | mean RMSE (m) |\n"
          "|---|---|---|---|---|---|")
    for bench in ("3DMatch", "3DLoMatch"):
        root = f"{args.gt_root}/{bench}/{args.scene}"
        gt, info = read_log(f"{root}/gt.log", 4), read_log(f"{root}/gt.info", 6)
        for source in ("global poses", "pairwise edges"):
            ok, rre, rte, rmse, n = 0, [], [], [], 0
            for (i, j), T_gt in sorted(gt.items()):
                if i not in by_number or j not in by_number:
                    continue
                n += 1
                T = relative(poses, by_number[i], by_number[j]) if source == "global poses" else \
                    edges.get((index[by_number[i]], index[by_number[j]]))
                if T is None:
                    continue
                error = official_error(T_gt, T, info[(i, j)])
                ok += error <= 0.04
                rmse.append(math.sqrt(max(0.0, error)))
                rre.append(rre_deg(T_gt, T))
                rte.append(float(np.linalg.norm(T_gt[:3, 3] - T[:3, 3])))
            mean = lambda v: f"{sum(v) / len(v):.3f}" if v else "-"
            print(f"| {bench}, {source} | {n} | {ok} | {mean(rre)} | {mean(rte)} | {mean(rmse)} |")


def eval_bunny(args) -> None:
    _, poses = load_poses(args.poses)
    world = {}
    for line in open(args.conf):
        f = line.split()
        if len(f) == 9 and f[0] == "bmesh":
            T = np.eye(4)
            T[:3, :3] = quat_matrix([float(v) for v in f[5:9]]).T  # p_world = R(q)^T p_scan + t (README)
            T[:3, 3] = [float(v) for v in f[2:5]]
            world[f[1]] = T
    name_of = {k: next((w for w in world if k.endswith("/" + w)), None) for k in poses}
    # Per scan: the map put into bun.conf's frame by its anchor (the map's first scan).
    in_map = [k for k in poses if name_of[k] and poses[k][1] == 0]
    if in_map:
        anchor = in_map[0]
        world_map = world[name_of[anchor]] @ np.linalg.inv(poses[anchor][0])
        print("| scan | RRE (deg) | RTE (mm) |\n|---|---|---|")
        for k in sorted(k for k in poses if name_of[k]):
            if poses[k][1] != 0:
                print(f"| {name_of[k]} | not in the map | |")
                continue
            T, T_gt = world_map @ poses[k][0], world[name_of[k]]
            print(f"| {name_of[k]} | {rre_deg(T_gt, T):.2f} | {1000 * np.linalg.norm(T_gt[:3, 3] - T[:3, 3]):.2f} |")
        print()
    print("| pair | RRE (deg) | RTE (mm) |\n|---|---|---|")
    keys = sorted(k for k in poses if name_of[k])
    for a_index, a in enumerate(keys):
        for b in keys[a_index + 1:]:
            T = relative(poses, a, b)
            T_gt = np.linalg.inv(world[name_of[a]]) @ world[name_of[b]]
            if T is None:
                print(f"| {name_of[a]} - {name_of[b]} | not registered together | |")
                continue
            print(f"| {name_of[a]} - {name_of[b]} | {rre_deg(T_gt, T):.2f} | "
                  f"{1000 * np.linalg.norm(T_gt[:3, 3] - T[:3, 3]):.1f} |")


def eval_log(args) -> None:
    scans, poses = load_poses(args.poses)
    gt = {i: T for (i, _), T in read_log(args.gt_log, 4).items()}
    mapped = [k for k, s in enumerate(scans) if s["component"] == 0]
    anchor = mapped[0]
    errors = []
    for k in mapped:
        T_gt = np.linalg.inv(gt[anchor]) @ gt[k]
        errors.append(float(np.linalg.norm(np.array(scans[k]["T_map_scan"])[:3, 3] - T_gt[:3, 3])))
    ate = math.sqrt(sum(e * e for e in errors) / len(errors))
    # The same after the rigid motion that fits the map's positions to the gt's best (Horn / Umeyama, no
    # scale), as the TUM RGB-D benchmark's ATE: the map's shape, without the error of its first scan's edges.
    P = np.array([np.array(scans[k]["T_map_scan"])[:3, 3] for k in mapped])
    Q = np.array([(np.linalg.inv(gt[anchor]) @ gt[k])[:3, 3] for k in mapped])
    U, _, Vt = np.linalg.svd((Q - Q.mean(0)).T @ (P - P.mean(0)))
    R = U @ np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    fitted = (R @ (P - P.mean(0)).T).T + Q.mean(0)
    ate_fit = math.sqrt(float(np.mean(np.sum((fitted - Q) ** 2, axis=1))))
    print(f"| scans | in the map | ATE rms (m) | max position error (m) | ATE rms, best rigid fit (m) |\n"
          f"|---|---|---|---|---|\n"
          f"| {len(scans)} | {len(mapped)} | {ate:.4f} | {max(errors):.4f} | {ate_fit:.4f} |")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("mode", choices=["3dmatch", "bunny", "log"])
    p.add_argument("--poses", required=True)
    p.add_argument("--gt-root")
    p.add_argument("--scene", default="7-scenes-redkitchen")
    p.add_argument("--conf")
    p.add_argument("--gt-log")
    args = p.parse_args()
    {"3dmatch": eval_3dmatch, "bunny": eval_bunny, "log": eval_log}[args.mode](args)


if __name__ == "__main__":
    main()
