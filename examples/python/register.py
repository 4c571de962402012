#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Registers the bundled real 3DMatch pair (as scripts/demo.sh does) with the spherenet module and numpy.

    python examples/python/register.py [--descriptor fpfh]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import spherenet

PAIR = Path(__file__).resolve().parents[1] / "redkitchen"


def rotation_error_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    cos = (np.trace(R_a.T @ R_b) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--descriptor", default="scnn", choices=["scnn", "fpfh"])
    args = parser.parse_args()

    source = spherenet.read_cloud(str(PAIR / "cloud_bin_6.ply"))  # (N, 3) float64
    target = spherenet.read_cloud(str(PAIR / "cloud_bin_5.ply"))
    result = spherenet.Registrar(descriptor=args.descriptor).register(source, target)
    if not result.converged:
        print("no transform found")
        return 4

    np.set_printoptions(precision=6, suppress=True)
    print(f"source {len(source)} points, target {len(target)} points, descriptor {args.descriptor}")
    print("T_target_source:")
    print(result.T_target_source)
    print(f"trusted: {result.trusted} ({result.inliers} of {result.correspondences} matches are inliers)")
    T_gt = np.loadtxt(PAIR / "T_5_6.txt")
    rre = rotation_error_deg(T_gt[:3, :3], result.T_target_source[:3, :3])
    rte = float(np.linalg.norm(T_gt[:3, 3] - result.T_target_source[:3, 3]))
    print(f"against the ground truth: RRE {rre:.3f} deg, RTE {rte:.3f} m")
    print(f"time: {result.timings['total']:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
