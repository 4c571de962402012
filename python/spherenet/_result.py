# SPDX-License-Identifier: BSD-3-Clause
"""The result of Registrar.register: plain read-only attributes."""

from __future__ import annotations

from typing import Any, Optional

import numpy as np
import numpy.typing as npt


class Result:
    """T_target_source and the evidence to judge it by.

    The compiled module sets every field in one place (python/src/result.cpp, make_result); this class
    only holds them, so a field added to the library needs no change here.
    """

    # The fields, for IDEs and type checkers (annotations only: the values live in _fields).
    T_target_source: npt.NDArray[np.float64]
    """4 x 4: maps source points into the target frame, in the arrays' own coordinates."""
    converged: bool
    """A transform was found; if False, T_target_source is no result."""
    trusted: bool
    """confidence >= the model's threshold, chosen for >= 99.5% precision (docs/results/confidence.md)."""
    confidence: float
    """Estimated probability that the alignment is right (RRE < 15 deg, RTE < R); 0 unless converged."""
    inliers: int
    """Matches within the inlier threshold of the transform."""
    correspondences: int
    """Mutual nearest-neighbour matches of the descriptors."""
    inlier_ratio: float
    overlap: Optional[float]
    """The kept pose's surface overlap, where the overlap verification ran (street scale); else None."""
    icp_refined: bool
    source_offset: npt.NDArray[np.float64]
    target_offset: npt.NDArray[np.float64]
    radius: float
    """The support radius R of the run (m)."""
    scale_reason: str
    inlier_threshold: float
    timings: dict[str, float]
    """Seconds per stage that ran (spherenet_register's times_s names) and 'total'."""
    diagnostics: dict[str, Any]
    """What the stages found: the 'diagnostics' object of spherenet_register --output (docs/cli.md)."""
    json: str
    """The result as the library's JSON (spherenet_register --output without the run's scale fields)."""
    # (confidence: added here and in make_result when RegistrationResult has it)

    __slots__ = ("_fields",)

    def __init__(self, fields: dict[str, Any]) -> None:
        object.__setattr__(self, "_fields", dict(fields))

    def __getattr__(self, name: str) -> Any:
        try:
            return self._fields[name]
        except KeyError:
            raise AttributeError(f"Result has no field {name!r}") from None

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("Result is read-only")

    def __dir__(self) -> list[str]:
        return sorted(self._fields) + ["as_dict"]

    def as_dict(self) -> dict[str, Any]:
        """Every field, by name (the arrays are the result's own)."""
        return dict(self._fields)

    def __repr__(self) -> str:
        f = self._fields
        return (
            f"Result(converged={f['converged']}, trusted={f['trusted']}, confidence={f['confidence']:.3f}, "
            f"inliers={f['inliers']}, "
            f"correspondences={f['correspondences']})"
        )
