"""What a motion filter did to a solved sequence: deviation and the filtered poses' errors.

Issue 14 item 5, docs/motion.md ("The filter report"). The Nutty Motion Filter (paper
§3.7, Eq. 23; ``erik.motion_filter``) trades accuracy for smooth, bounded motion: the
filtered poses lag behind the solutions and may miss the targets. ``filter_report``
measures by how much, with the paper's error function (``erik.error_function.score``,
Eq. 19–22) on the *filtered* angles, and returns its warnings as data (a tuple of
one-line strings the caller prints), never printing itself.

Deviation of frame f: ``max_k |θ̃_{f,k} − θ_{f,k}|`` in degrees (θ̃ filtered, θ solved),
the largest joint difference of that frame; the report gives its mean and max over the
frames. Degrees because the report is for people (docs/conventions.md §1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._types import ArrayLike, BoolArray, FloatArray
from .error_function import score
from .errors import ErikError
from .hyperparameters import Hyperparameters
from .joint_model import joint_distance
from .skeleton import Skeleton


class SequenceError(ErikError, ValueError):
    """Invalid input of the sequence API (``erik.sequence``); the message names the input and frame."""


def _ro(a: ArrayLike, dtype: type = np.float64) -> Any:
    out: Any = np.array(a, dtype=dtype)
    out.flags.writeable = False
    return out


def frame_deviation_deg(solved_rad: ArrayLike, filtered_rad: ArrayLike, skeleton: Skeleton | None = None) -> float:
    """``max_k |filtered_k − solved_k|`` of one frame [deg] (shapes (n,)); with ``skeleton``
    a full turn's the short way round (``erik.joint_model.joint_distance``): how far the
    pose is, not the written angle."""
    if skeleton is None:
        d = np.abs(np.asarray(filtered_rad, dtype=np.float64) - np.asarray(solved_rad, dtype=np.float64))
    else:
        d = joint_distance(skeleton.lower, skeleton.upper, filtered_rad, solved_rad)
    return math.degrees(float(d.max())) if d.size else 0.0


def frame_scores(
    skeleton: Skeleton, angles_rad: ArrayLike, target_wxyz: ArrayLike, posture_rad: ArrayLike, hp: Hyperparameters
) -> tuple[float, float, float]:
    """(combined, orientation, posture) of Eq. 19–21 for one frame (``erik.error_function.score``)."""
    e = score(skeleton, angles_rad, target_wxyz, posture_rad, hyperparameters=hp)
    return float(e.combined), float(e.orientation), float(e.posture)


@dataclass(frozen=True, eq=False)
class FilterReport:
    """How far the filtered poses are from the solutions, and how well they meet the targets.

    Attributes:
        deviation_deg: Per frame, the largest joint difference filtered − solved [deg], shape (F,).
        deviation_mean_deg: Mean of ``deviation_deg`` [deg] (0 for F = 0).
        deviation_max_deg: Max of ``deviation_deg`` [deg] (0 for F = 0).
        error: Combined error (Eq. 19) of the filtered angles per frame, shape (F,).
        orientation_error: ε_orientation of the filtered angles, shape (F,), in [0, 1].
        posture_error: ε_posture of the filtered angles, shape (F,), in [0, 1].
        over_threshold: ``error > threshold``, shape (F,), bool.
        threshold: The acceptance threshold the errors were compared with (the solver's).
        warnings: One-line warnings for the caller to print (empty when every filtered
            frame meets the threshold).
    """

    deviation_deg: FloatArray
    deviation_mean_deg: float
    deviation_max_deg: float
    error: FloatArray
    orientation_error: FloatArray
    posture_error: FloatArray
    over_threshold: BoolArray
    threshold: float
    warnings: tuple[str, ...]

    @property
    def frames_over_threshold(self) -> int:
        """How many filtered frames miss the threshold."""
        return int(self.over_threshold.sum())

    def summary(self) -> str:
        """One line for people: the deviation and the frames over the threshold."""
        F = len(self.error)
        return (
            f"motion filter: filtered poses deviate from the solutions by {self.deviation_mean_deg:.2f}° mean, "
            f"{self.deviation_max_deg:.2f}° max; {self.frames_over_threshold} of {F} filtered frames "
            f"exceed the error threshold {self.threshold:g}"
        )


def make_report(
    deviation_deg: ArrayLike, errors: ArrayLike, threshold: float, *, what: str = "motion filter"
) -> FilterReport:
    """A ``FilterReport`` from per-frame deviations [deg] (F,) and filtered errors (F, 3)."""
    dev = _ro(np.asarray(deviation_deg, dtype=np.float64).reshape(-1))
    err = np.asarray(errors, dtype=np.float64).reshape(-1, 3)
    over = _ro(err[:, 0] > threshold, bool)
    warnings: list[str] = []
    k = int(over.sum())
    if k:
        worst = int(np.argmax(err[:, 0]))
        warnings.append(
            f"{what}: {k} of {len(err)} filtered frames exceed the error threshold {threshold:g} "
            f"(worst: frame {worst}, error {err[worst, 0]:.4g}); the filtered poses deviate from the "
            f"solutions by {float(dev.mean()):.2f}° mean, {float(dev.max()):.2f}° max — "
            "a slower target or a faster filter preset brings them closer"
        )
    return FilterReport(
        dev,
        float(dev.mean()) if dev.size else 0.0,
        float(dev.max()) if dev.size else 0.0,
        _ro(err[:, 0]),
        _ro(err[:, 1]),
        _ro(err[:, 2]),
        over,
        float(threshold),
        tuple(warnings),
    )


def filter_report(
    skeleton: Skeleton,
    targets_wxyz: ArrayLike,
    postures_rad: ArrayLike,
    solved_rad: ArrayLike,
    filtered_rad: ArrayLike,
    *,
    hyperparameters: Hyperparameters | None = None,
) -> FilterReport:
    """Measure a filtered sequence against its solutions and its targets (issue 14 item 5).

    For callers that filter on their own (the robot bridge's output filter, a Bake that
    filters the solutions afterwards); ``erik.sequence.solve_sequence`` with a filter
    returns the same report (``SequenceResult.report``), computed with the same functions.

    Args:
        skeleton: The chain.
        targets_wxyz: Target orientations (w, x, y, z), shape (F, 4).
        postures_rad: Target postures [rad], shape (F, n) or (n,) for every frame.
        solved_rad: The solver's (unfiltered) solutions [rad], shape (F, n).
        filtered_rad: The filter's output [rad], shape (F, n).
        hyperparameters: Weights, threshold, α and SymmetricEndpoint of the error
            function (the solver's; ``erik.Hyperparameters()`` when None).
    Returns:
        FilterReport; its ``warnings`` are for the caller to print.
    Raises:
        SequenceError: shapes that do not agree (the message names the input).
    """
    hp = Hyperparameters() if hyperparameters is None else hyperparameters
    n = skeleton.n_joints
    solved = np.asarray(solved_rad, dtype=np.float64)
    filtered = np.asarray(filtered_rad, dtype=np.float64)
    if solved.ndim != 2 or solved.shape[1] != n:
        raise SequenceError(f"solved angles: expected shape (F, {n}), got {solved.shape}")
    F = solved.shape[0]
    if filtered.shape != solved.shape:
        raise SequenceError(
            f"filtered angles: expected shape {solved.shape} like the solved ones, got {filtered.shape}"
        )
    targets = np.asarray(targets_wxyz, dtype=np.float64)
    if targets.shape != (F, 4):
        raise SequenceError(f"targets: expected shape ({F}, 4) of (w, x, y, z), got {targets.shape}")
    postures = broadcast_postures(postures_rad, F, n)
    dev = np.array([frame_deviation_deg(solved[f], filtered[f], skeleton) for f in range(F)])
    errs = np.array([frame_scores(skeleton, filtered[f], targets[f], postures[f], hp) for f in range(F)])
    return make_report(dev, errs.reshape(F, 3), hp.threshold)


def broadcast_postures(postures_rad: ArrayLike, F: int, n: int) -> FloatArray:
    """Postures [rad] as shape (F, n): one row per frame, or one (n,) posture repeated.

    Raises:
        SequenceError: another shape, or a non-finite angle (naming the frame).
    """
    try:
        p = np.asarray(postures_rad, dtype=np.float64)
    except (TypeError, ValueError):
        raise SequenceError(f"postures: expected numbers of shape ({F}, {n}) or ({n},)") from None
    if p.shape == (n,):
        p = np.broadcast_to(p, (F, n))
    if p.shape != (F, n):
        raise SequenceError(f"postures: expected shape ({F}, {n}) (one per frame) or ({n},), got {p.shape}")
    bad = ~np.isfinite(p).all(axis=1)
    if bad.any():
        raise SequenceError(f"postures: frame {int(np.argmax(bad))} has NaN or infinite angles")
    return p
