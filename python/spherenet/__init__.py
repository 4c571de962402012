# SPDX-License-Identifier: BSD-3-Clause
"""spherenet: rigid registration of two overlapping point clouds (SphereNet or FPFH descriptors).

    import spherenet
    source = spherenet.read_cloud("source.ply")            # (N, 3) float64
    target = spherenet.read_cloud("target.ply")
    result = spherenet.Registrar(preset="indoor").register(source, target)
    print(result.T_target_source, result.trusted)          # maps source points into the target frame

The C++ library does the work (the compiled module spherenet._core); docs/python.md has the API.
"""

from __future__ import annotations

from ._core import InputError, MissingFileError, Registrar, read_cloud
from ._result import Result

__all__ = ["InputError", "MissingFileError", "Registrar", "Result", "read_cloud"]
