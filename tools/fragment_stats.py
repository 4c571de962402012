#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Fragment statistics of a dataset in the 3DMatch layout: points, extent (largest bounding-box side) and
mean nearest-neighbour spacing (over ~2000 strided points), the measures spherenet_synth writes into its
manifest, so real and synthetic sets can be compared side by side.

  /usr/bin/python3 tools/fragment_stats.py DATASET_ROOT [--max-fragments N]
Reads binary little-endian / ascii PLY with float x y z (the layout's fragments).
"""
import argparse
import glob
import os
import sys

import numpy as np


def read_ply_xyz(path):
    with open(path, "rb") as f:
        header = []
        while True:
            line = f.readline()
            if not line:
                raise ValueError(f"{path}: no end_header")
            header.append(line.decode("ascii", "replace").strip())
            if header[-1] == "end_header":
                break
        fmt = next(h.split()[1] for h in header if h.startswith("format"))
        count = 0
        props = []
        in_vertex = False
        for h in header:
            if h.startswith("element"):
                in_vertex = h.split()[1] == "vertex"
                if in_vertex:
                    count = int(h.split()[2])
            elif h.startswith("property") and in_vertex:
                props.append((h.split()[-1], h.split()[1]))
        sizes = {"float": "f4", "float32": "f4", "double": "f8", "uchar": "u1", "uint8": "u1", "int": "i4",
                 "uint": "u4", "short": "i2", "ushort": "u2"}
        if fmt == "ascii":
            data = np.loadtxt(f, max_rows=count)
            names = [p[0] for p in props]
            return data[:, [names.index("x"), names.index("y"), names.index("z")]].astype(np.float64)
        dtype = np.dtype([(n, "<" + sizes[t]) for n, t in props])
        arr = np.frombuffer(f.read(count * dtype.itemsize), dtype=dtype, count=count)
        return np.stack([arr["x"], arr["y"], arr["z"]], axis=1).astype(np.float64)


def mean_spacing(pts, samples=2000):
    step = max(1, len(pts) // samples)
    q = pts[::step]
    best = np.full(len(q), np.inf)
    for start in range(0, len(pts), 20000):
        chunk = pts[start:start + 20000]
        d2 = ((q[:, None, :] - chunk[None, :, :]) ** 2).sum(-1)
        d2[d2 == 0] = np.inf  # the query itself
        best = np.minimum(best, d2.min(1))
    return float(np.sqrt(best[np.isfinite(best)]).mean())


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("root")
    ap.add_argument("--max-fragments", type=int, default=10)
    a = ap.parse_args()
    files = sorted(glob.glob(os.path.join(a.root, "fragments", "*", "cloud_bin_*.ply")))
    if not files:
        sys.exit(f"no fragments under {a.root}/fragments")
    files = files[:: max(1, len(files) // a.max_fragments)][: a.max_fragments]
    rows = []
    for path in files:
        pts = read_ply_xyz(path)
        ext = float((pts.max(0) - pts.min(0)).max())
        rows.append((len(pts), ext, mean_spacing(pts)))
        print(f"{os.path.relpath(path, a.root)}: {len(pts)} points, extent {ext:.2f} m, spacing {rows[-1][2]*1000:.1f} mm")
    r = np.array(rows)
    print(f"| {a.root} | {len(rows)} | {int(r[:,0].min())} / {int(r[:,0].mean())} / {int(r[:,0].max())} | "
          f"{r[:,1].mean():.2f} | {r[:,2].mean()*1000:.1f} |")


if __name__ == "__main__":
    main()
