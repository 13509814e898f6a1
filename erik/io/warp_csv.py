"""The CSV output of ``erik warp``: one row per (posture, target) pair (docs/warp.md).

Units of the columns (issue 13 item 8): joint angles in radians (``<joint>_rad``) or
degrees (``<joint>_deg``); ``error``, ``orientation_error`` and ``posture_error`` are the
paper's dimensionless measures in [0, 1] (Eq. 19, 20, 21: the combined error, Z(τ, Ω)
of docs/conventions.md §2 and the raw ε_posture); ``converged`` 1 or 0. With
``extra_columns`` four more columns follow, for people and for the end-point's roll
(issue 14 item 3):

- ``orientation_error_deg`` — the rotation angle [deg] between the end-point and the
  target as scored (the §3.9 half-turn allowed when the solver used it):
  ``φ = 2 acos(1 − Z²)``, exact for unit quaternions, since ``Z² = 1 − |τ·ω|`` and
  ``|τ·ω| = cos(φ/2)``;
- ``literal_orientation_error`` — Z against the literal target (no half-turn), in [0, 1],
  and ``literal_orientation_error_deg`` the same as an angle [deg] (empty when the
  solver does not report it);
- ``half_turn_used`` — 1 when the symmetric end-point scored the end-point rolled by π
  about its aim (empty when not reported).
"""

from __future__ import annotations

import csv
import math
import pathlib
from collections.abc import Sequence
from typing import Protocol

import numpy as np

from .._atomic import atomic_path
from ..result import BatchResult
from ..skeleton import Skeleton


class HasBatchResult(Protocol):
    """What the writer reads of a warp run (``erik.jobs.warp.WarpRun``): its ``result``."""

    @property
    def result(self) -> BatchResult: ...


#: The columns ``extra_columns`` appends (module docstring).
EXTRA_COLUMNS = (
    "orientation_error_deg",
    "literal_orientation_error",
    "literal_orientation_error_deg",
    "half_turn_used",
)


def z_to_degrees(z: float) -> float:
    """The rotation angle [deg] of a quaternion distance Z in [0, 1] (``φ = 2 acos(1 − Z²)``); NaN stays NaN."""
    if math.isnan(z):
        return math.nan
    return math.degrees(2.0 * math.acos(max(-1.0, min(1.0, 1.0 - z * z))))


def _extra(b: BatchResult, i: int, j: int) -> list[str]:
    lit = getattr(b, "literal_orientation_error", None)
    half = getattr(b, "half_turn_used", None)
    lv = math.nan if lit is None else float(lit[i, j])
    return [
        f"{z_to_degrees(float(b.orientation_error[i, j])):.9g}",
        "" if math.isnan(lv) else f"{lv:.9g}",
        "" if math.isnan(lv) else f"{z_to_degrees(lv):.9g}",
        "" if half is None else str(int(half[i, j])),
    ]


def write_warp_csv(
    path: str | pathlib.Path,
    skeleton: Skeleton,
    posture_names: Sequence[str],
    target_names: Sequence[str],
    run: HasBatchResult,
    degrees: bool = False,
    *,
    extra_columns: bool = False,
) -> pathlib.Path:
    """CSV output of ``erik warp``: one row per (posture, target), posture-major (docs/warp.md).

    ``run.result`` holds the solves, arrays shape (P, T, …); ``degrees`` writes the
    angle columns in degrees (else radians); ``extra_columns`` appends
    ``EXTRA_COLUMNS`` (the orientation error in degrees, the literal orientation error
    and the half-turn flag; module docstring) after the old columns, which keep their
    names, order and meaning. Written atomically; returns ``path``.
    """
    b = run.result
    nP, nT = b.error.shape
    unit = "deg" if degrees else "rad"
    ang = np.degrees(b.angles) if degrees else b.angles
    p = pathlib.Path(path)
    with atomic_path(p) as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(
                ["posture", "target"]
                + [f"{j}_{unit}" for j in skeleton.names]
                + ["error", "orientation_error", "posture_error", "converged"]
                + (list(EXTRA_COLUMNS) if extra_columns else [])
            )
            for i in range(nP):
                for j in range(nT):
                    w.writerow(
                        [posture_names[i], target_names[j]]
                        + [repr(float(v)) for v in ang[i, j]]
                        + [
                            f"{b.error[i, j]:.9g}",
                            f"{b.orientation_error[i, j]:.9g}",
                            f"{b.posture_error[i, j]:.9g}",
                            int(b.converged[i, j]),
                        ]
                        + (_extra(b, i, j) if extra_columns else [])
                    )
    return p
