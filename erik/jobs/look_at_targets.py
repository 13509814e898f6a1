"""Points to look at in ``erik warp`` and ``erik animate`` (issue 14 item 4, docs/warp.md "Look-at targets").

A target file that gives points (a CSV with ``point_x,point_y,point_z``, optionally
``up_x,up_y,up_z``) keeps them as points (``TargetSet.points``); the jobs solve each one
with ``erik.look_at.solve_look_at``: the end-point's aim axis passes through the point as
seen from the end-point itself (``--look-at from-end``, the default), or is parallel to
the root → point line (``--look-at from-root``, the old reading, one solve). Points and up
directions are in the skeleton's space or, with ``--target-space world``, in the scene
(``RigFrame.point_to_skeleton``). Lengths in the skeleton's unit, angles [rad] inside,
aim errors reported in degrees.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._types import AnyArray, ArrayLike, FloatArray
from ..errors import ErikError
from ..interface import IKSolver
from ..io.rig_loader import TARGET_SPACES
from ..io.targets import TargetSet
from ..look_at import LOOK_AT_AIMED, LOOK_AT_INSIDE, LOOK_AT_STATUSES, LOOK_AT_UNREACHABLE, solve_look_at
from ..result import STATUSES, BatchResult
from ..rig_model import Rig
from ..rotations import quat_conjugate, quat_rotate
from ..sequence import LookAtSpec

#: ``--look-at`` choices: the aim through the point seen from the end-point (true look-at,
#: the default), or parallel to the root → point line (the reading before issue 14).
LOOK_AT_FROM_END = "from-end"
LOOK_AT_FROM_ROOT = "from-root"
LOOK_AT_MODES = (LOOK_AT_FROM_END, LOOK_AT_FROM_ROOT)


def look_at_spec(mode: str) -> Callable[[Rig], LookAtSpec]:
    """The ``LookAtSpec`` maker of a ``--look-at`` mode (checked now, before any file is read).

    Raises:
        ErikError: a mode not in ``LOOK_AT_MODES``.
    """
    if mode not in LOOK_AT_MODES:
        raise ErikError(f"--look-at must be {' or '.join(LOOK_AT_MODES)}, got {mode!r}")
    from_root = mode == LOOK_AT_FROM_ROOT
    return lambda rig: LookAtSpec(rig, from_root=from_root)


def look_at_mode(mode: str | None, targets: TargetSet) -> str | None:
    """The ``--look-at`` mode for ``targets``: None for orientations, ``mode`` (default from-end) for points.

    Raises:
        ErikError: ``--look-at`` given for a set of orientations (it would do nothing).
    """
    if targets.points is None:
        if mode is not None:
            raise ErikError(
                f"{targets.source or 'targets'}: --look-at is for targets given as points "
                "(point_x,point_y,point_z or a USD lookAt track); this file gives orientations"
            )
        return None
    return LOOK_AT_FROM_END if mode is None else mode


def points_in_skeleton(rig: Rig, targets: TargetSet, target_space: str) -> tuple[FloatArray, FloatArray | None]:
    """The set's points, shape (T, 3), and up directions, (T, 3) or None, in the skeleton's space.

    ``target_space="world"``: points through ``RigFrame.point_to_skeleton`` (``W⁻¹ (p − c) / s``),
    up directions turned by ``W⁻¹`` (directions: no shift, no scale).

    Raises:
        ErikError: a set without points, or an unknown ``target_space``.
    """
    if targets.points is None:
        raise ErikError(f"{targets.source or 'targets'}: holds orientations, not points to look at")
    if target_space not in TARGET_SPACES:
        raise ErikError(f"--target-space must be {' or '.join(TARGET_SPACES)}, got {target_space!r}")
    pts = np.array(targets.points, dtype=np.float64)
    up = None if targets.up is None else np.array(targets.up, dtype=np.float64)
    if target_space == "world":
        pts = rig.frame.point_to_skeleton(pts)
        if up is not None:
            up = quat_rotate(quat_conjugate(rig.frame.rotation), up)
    return pts, up


@dataclass(frozen=True, eq=False)
class LookAtBatch:
    """Every posture × every point, looked at (``look_at_batch``).

    Attributes:
        result: BatchResult of the solves, arrays shape (P, T, …) (the errors against the
            orientation each look-at aimed with).
        targets_wxyz: The solver target each solve aimed with, shape (P, T, 4).
        status: ``erik.look_at`` status per solve, shape (P, T), str (``LOOK_AT_STATUSES``).
        aim_error_rad: Angle between the aim axis and the tip → point direction (the root
            → point direction with ``from-root``) [rad], shape (P, T).
        seconds: Wall-clock time of the look-ats [s].
    """

    result: BatchResult
    targets_wxyz: FloatArray
    status: AnyArray
    aim_error_rad: FloatArray
    seconds: float

    def count(self, status: str) -> int:
        """Solves that ended with ``status`` (one of ``LOOK_AT_STATUSES``)."""
        return int((self.status == status).sum())

    @property
    def stopped_short(self) -> int:
        """Solves that do not aim through their point (inside the end segment, or unreachable)."""
        return self.count(LOOK_AT_INSIDE) + self.count(LOOK_AT_UNREACHABLE)


def look_at_batch(
    solver: IKSolver,
    spec: LookAtSpec,
    postures_rad: ArrayLike,
    points: ArrayLike,
    up: ArrayLike | None = None,
    progress: Callable[[int], None] | None = None,
) -> LookAtBatch:
    """``erik.look_at.solve_look_at`` for every posture × every point (each solved cold).

    Args:
        solver: The chain's solver.
        spec: The chain (``spec.chain``: the rig, points in its skeleton's space), axes, ``from_root``.
        postures_rad: shape (P, n) [rad].
        points: shape (T, 3), in the spec's chain space.
        up: Up directions, shape (T, 3), or None (roll free).
        progress: Optional ``progress(n_done_since_last_call)``, once per posture.
    Returns:
        LookAtBatch, arrays shape (P, T, …).
    """
    P = np.asarray(postures_rad, dtype=np.float64)
    pts = np.asarray(points, dtype=np.float64)
    ups = None if up is None else np.asarray(up, dtype=np.float64)
    if P.ndim != 2 or len(P) == 0:
        raise ErikError(f"warp needs at least one posture, shape (P, n); got {P.shape}")
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
        raise ErikError(f"warp needs at least one point to look at, shape (T, 3); got {pts.shape}")
    nP, nT, n = len(P), len(pts), solver.skeleton.n_joints
    angles = np.empty((nP, nT, n))
    errs = np.empty((nP, nT, 4))
    its = np.empty((nP, nT), dtype=np.int64)
    conv = np.empty((nP, nT), dtype=bool)
    code = np.empty((nP, nT), dtype=np.int8)
    secs = np.empty((nP, nT))
    half = np.zeros((nP, nT), dtype=bool)
    tau = np.empty((nP, nT, 4))
    status = np.empty((nP, nT), dtype=object)
    aim = np.empty((nP, nT))
    t0 = time.perf_counter()
    for i in range(nP):
        post = np.ascontiguousarray(P[i])
        for j in range(nT):
            s0 = time.perf_counter()
            la = solve_look_at(
                solver,
                spec.chain,
                pts[j],
                post,
                aim_axis=spec.aim_axis,
                up=None if ups is None else ups[j],
                up_axis=spec.up_axis,
                from_root=spec.from_root,
            )
            secs[i, j] = time.perf_counter() - s0
            r = la.result
            angles[i, j] = la.angles
            errs[i, j] = (r.error, r.orientation_error, r.posture_error, r.literal_orientation_error)
            its[i, j], conv[i, j], code[i, j] = r.iterations, r.converged, STATUSES.index(r.status)
            half[i, j] = bool(r.half_turn_used)
            tau[i, j], status[i, j], aim[i, j] = la.target_wxyz, la.status, la.aim_error_rad
        if progress is not None:
            progress(nT)
    wall = time.perf_counter() - t0
    literal = errs[..., 3]
    reported = not np.isnan(literal).all()
    b = BatchResult(
        angles,
        errs[..., 0].copy(),
        errs[..., 1].copy(),
        errs[..., 2].copy(),
        its,
        conv,
        code,
        secs,
        literal.copy() if reported else None,
        half if reported else None,
    )
    return LookAtBatch(b, tau, status.astype(str), aim, wall)


__all__ = [
    "LOOK_AT_AIMED",
    "LOOK_AT_FROM_END",
    "LOOK_AT_FROM_ROOT",
    "LOOK_AT_MODES",
    "LOOK_AT_STATUSES",
    "LookAtBatch",
    "look_at_batch",
    "look_at_mode",
    "look_at_spec",
    "points_in_skeleton",
]
