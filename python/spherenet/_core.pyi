# SPDX-License-Identifier: BSD-3-Clause
# Type stub of the compiled module spherenet._core (python/src/*.cpp); docstrings as the module has them.
from typing import Literal, Optional, Union

import numpy as np
import numpy.typing as npt

from ._result import Result as Result

class InputError(ValueError):
    """Bad input the caller can fix (the library's InputError): a ValueError."""

class MissingFileError(InputError, FileNotFoundError):
    """A cloud file that does not exist: an InputError and a FileNotFoundError."""

def read_cloud(path: str, min_points: int = 1) -> npt.NDArray[np.float64]:
    """The points of a cloud file as an (N, 3) float64 array, with spherenet_register's readers: .pcd, .ply,
    .las, .xyz / .txt / .csv, KITTI .bin. Non-finite points are dropped. Raises MissingFileError (a
    FileNotFoundError) for a missing file and InputError (a ValueError) for any other bad file, or for fewer
    than min_points points."""

class Registrar:
    """Registers pairs of clouds with one set of options.

    Keywords are spherenet_register's flags (docs/cli.md): preset ('object', 'indoor', 'outdoor'),
    radius (metres or 'auto'), descriptor ('scnn' or 'fpfh'), model (an SCNN model file; default: the
    bundled model nearest the scale), keypoints (default: 1000, then 2500, then 5000 while the result is not
    trusted; a number: exactly that many for every pair), estimator ('mac' or 'ransac'; default: the scale's),
    threshold (inlier threshold in metres; default R / 6), icp, seed, threads (0: all cores).
    SCNN models are loaded once and kept. One Registrar may be used from several threads at once.
    """

    def __init__(
        self,
        preset: Optional[Literal["object", "indoor", "outdoor"]] = None,
        radius: Union[float, Literal["auto"], None] = "auto",
        descriptor: Literal["scnn", "fpfh"] = "scnn",
        model: Optional[str] = None,
        keypoints: Optional[int] = None,
        estimator: Optional[Literal["mac", "ransac"]] = None,
        threshold: Optional[float] = None,
        icp: bool = False,
        seed: int = 42,
        threads: int = 0,
    ) -> None: ...
    def register(self, source: npt.ArrayLike, target: npt.ArrayLike) -> Result:
        """T_target_source and its evidence (a Result) for two (N, 3) arrays of points in metres."""
    def describe(self, points: npt.ArrayLike) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float32]]:
        """(keypoints (K, 3) float64, descriptors (K, D) float32) of one (N, 3) cloud."""
    @property
    def descriptor(self) -> str: ...
    @property
    def keypoints(self) -> int: ...
    @property
    def seed(self) -> int: ...
