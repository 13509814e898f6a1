"""Validation of the solvers' inputs: targets (unit quaternions) and batches of postures.

One place for the checks every solver (ERIK and the classic ones) applies before its
kernel runs, so that they refuse bad input with the same messages, and one
normalisation (``unit_rows``) so that a batch and a loop of single solves see the very
same target bits.
"""

from __future__ import annotations

import numpy as np

from ._types import ArrayLike, FloatArray
from .errors import SolverError, TargetError
from .skeleton import Skeleton, refuse_non_real


def unit_rows(q: FloatArray) -> FloatArray:
    """Rows of ``q`` (T, 4) divided by their norms, each norm summed w, x, y, z in order.

    The one normalisation of targets (``check_target``, ``check_targets`` and the fast
    path of ``erik.Solver.solve``): ``sqrt(((w² + x²) + y²) + z²)``.
    """
    n = np.sqrt(((q[:, 0] * q[:, 0] + q[:, 1] * q[:, 1]) + q[:, 2] * q[:, 2]) + q[:, 3] * q[:, 3])
    return np.ascontiguousarray(q / n[:, None])


def check_target(target_wxyz: ArrayLike, what: str = "target") -> FloatArray:
    """Validate a unit quaternion (w, x, y, z); returns a normalised float64 copy (4,), sign kept."""
    refuse_non_real(target_wxyz, what, TargetError)
    try:
        q = np.asarray(target_wxyz, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TargetError(f"{what}: not a quaternion (w, x, y, z): {target_wxyz!r}") from exc
    if q.shape in ((1, 4), (4, 1)):  # one row of a (T, 4) array, or a column vector
        q = q.reshape(4)
    if q.ndim != 1:
        raise TargetError(f"{what}: one quaternion (w, x, y, z) of shape (4,), got shape {q.shape}")
    if q.shape != (4,):
        raise TargetError(f"{what}: a quaternion has 4 components (w, x, y, z), got {q.size}")
    if not np.all(np.isfinite(q)):
        raise TargetError(f"{what}: quaternion contains NaN or infinity: {q.tolist()}")
    n = float(np.linalg.norm(q))
    if abs(n - 1.0) > 1e-3:
        raise TargetError(f"{what}: quaternion must be unit length (|q| = {n:.6g}): {q.tolist()}")
    out: FloatArray = unit_rows(q[None, :])[0]
    return out


def check_targets(targets_wxyz: ArrayLike, what: str = "targets") -> FloatArray:
    """Validate an array of unit quaternions, shape (T, 4); returns normalised float64."""
    refuse_non_real(targets_wxyz, what, TargetError)
    try:
        q = np.asarray(targets_wxyz, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TargetError(f"{what}: not an array of quaternions") from exc
    if q.ndim == 1:
        q = q[None, :]
    if q.ndim != 2 or q.shape[1] != 4:
        raise TargetError(f"{what}: expected shape (T, 4) of (w, x, y, z), got {q.shape}")
    bad = ~np.all(np.isfinite(q), axis=1)
    if bad.any():
        raise TargetError(f"{what}: row {int(np.argmax(bad))} contains NaN or infinity")
    n = np.linalg.norm(q, axis=1)
    off = np.abs(n - 1.0) > 1e-3
    if off.any():
        i = int(np.argmax(off))
        raise TargetError(f"{what}: row {i} is not a unit quaternion (|q| = {n[i]:.6g})")
    return unit_rows(q)


def batch_inputs(skeleton: Skeleton, postures: ArrayLike, targets: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Validated, writable float64 copies for a batch: postures (P, n) [rad] and targets (T, 4)."""
    P = np.array(skeleton.check_angles(postures, "postures"), dtype=np.float64)
    if P.ndim == 1:
        P = P[None, :]
    if P.ndim != 2:
        raise SolverError(f"postures must have shape (P, {skeleton.n_joints}), got {P.shape}")
    return P, check_targets(targets)
