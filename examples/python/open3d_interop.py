#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Open3D point clouds in, the registered source cloud out: registers the bundled pair with spherenet and
draws both clouds, aligned, into a PNG (offscreen).

    python examples/python/open3d_interop.py [--out aligned.png] [--ply aligned.ply]

Open3D is optional (pip install open3d); without it the script says so and exits 0.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import spherenet

PAIR = Path(__file__).resolve().parents[1] / "redkitchen"
COLORS = {"source": (0.95, 0.55, 0.1), "target": (0.1, 0.45, 0.85)}


def load(o3d, path: Path, color):
    cloud = o3d.io.read_point_cloud(str(path))
    cloud.paint_uniform_color(color)
    return cloud


def render_offscreen(o3d, clouds, out: Path, size=(960, 720)) -> bool:
    """Open3D's offscreen renderer (needs EGL or OSMesa); False where this machine has neither."""
    try:
        renderer = o3d.visualization.rendering.OffscreenRenderer(*size)
    except Exception:  # no headless rendering back end
        return False
    material = o3d.visualization.rendering.MaterialRecord()
    material.shader, material.point_size = "defaultUnlit", 2.0
    for i, cloud in enumerate(clouds):
        renderer.scene.add_geometry(f"cloud{i}", cloud, material)
    box = renderer.scene.bounding_box
    # 3DMatch fragments are in their camera's frame (z forward, y down): look from behind the camera.
    eye = box.get_center() + np.array([0.0, -0.4, -1.0]) * box.get_max_extent()
    renderer.setup_camera(60.0, box.get_center(), eye, [0.0, -1.0, 0.0])
    return o3d.io.write_image(str(out), renderer.render_to_image())


def render_projection(o3d, clouds, out: Path, size=(960, 720)) -> bool:
    """The coloured points seen along z (x right, y down), rasterised with numpy, written by Open3D."""
    points = np.vstack([np.asarray(c.points) for c in clouds])
    colors = np.vstack([np.asarray(c.colors) for c in clouds])
    lo, hi = points[:, :2].min(axis=0), points[:, :2].max(axis=0)
    scale = 0.95 * min((size[0] - 1) / (hi[0] - lo[0]), (size[1] - 1) / (hi[1] - lo[1]))
    pixels = ((points[:, :2] - lo) * scale).astype(int) + 10
    image = np.full((size[1] + 20, size[0] + 20, 3), 255, dtype=np.uint8)
    image[pixels[:, 1], pixels[:, 0]] = (colors * 255).astype(np.uint8)
    return o3d.io.write_image(str(out), o3d.geometry.Image(image))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("aligned.png"), help="the PNG to draw")
    parser.add_argument("--ply", type=Path, help="also write the aligned source cloud here")
    parser.add_argument("--descriptor", default="scnn", choices=["scnn", "fpfh"])
    args = parser.parse_args()
    try:
        import open3d as o3d
    except ImportError:
        print("open3d is not installed (pip install open3d): nothing to do")
        return 0

    source = load(o3d, PAIR / "cloud_bin_6.ply", COLORS["source"])
    target = load(o3d, PAIR / "cloud_bin_5.ply", COLORS["target"])
    # Open3D hands its points over as an (N, 3) float64 view: spherenet reads it through its strides.
    registrar = spherenet.Registrar(descriptor=args.descriptor)
    result = registrar.register(np.asarray(source.points), np.asarray(target.points))
    if not result.converged:
        print("no transform found")
        return 4
    aligned = o3d.geometry.PointCloud(source).transform(result.T_target_source)
    print(f"trusted: {result.trusted}, {result.inliers} inliers")
    print(result.T_target_source)
    if args.ply:
        o3d.io.write_point_cloud(str(args.ply), aligned)
        print(f"wrote {args.ply}")
    drawn = render_offscreen(o3d, [aligned, target], args.out) or render_projection(o3d, [aligned, target], args.out)
    print(f"drew {args.out}" if drawn else f"could not write {args.out}")
    return 0 if drawn else 1


if __name__ == "__main__":
    sys.exit(main())
