"""Solving a sequence of frames: one warm-started loop, a stepper for one frame at a time.

Issue 14 items 2 and 5, docs/motion.md. A target track (an animation, a live target in
Blender, a stream to the robot bridge) is solved frame by frame, each solve given the
previous frame's *solution* (not the filtered pose) as ``previous`` — the warm start of
Algorithm 2 (*InitializeSolution*) — and, optionally, the Nutty Motion Filter (paper
§3.7, Eq. 23; ``erik.motion_filter``) run on the solutions at the output rate.

There is one implementation: ``Stepper.step`` advances one frame (solve, jump, filter,
filter report), and ``solve_sequence`` is F calls of it, so scrubbing forward with a
``Stepper`` gives the very same numbers as ``solve_sequence`` (bit for bit;
tests/test_sequence.py). ``erik.motion_filter.filter_trajectory`` of the solutions equals
the filtered angles here: both step the same ``MotionFilter`` from the first solution.

Shapes: F frames, n joints. Angles [rad]; deviations in degrees (a report for people).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._types import ArrayLike, BoolArray, FloatArray, IntArray
from .errors import ErikError
from .interface import IKSolver
from .motion_filter import DEFAULT_PRESET, DEFAULT_RATE_HZ, MotionFilter, ParamsLike, per_joint_params
from .result import Result
from .sequence_report import (
    FilterReport,
    SequenceError,
    broadcast_postures,
    filter_report,
    frame_deviation_deg,
    frame_scores,
    make_report,
)

__all__ = [
    "FilterReport",
    "FilterSpec",
    "FrameResult",
    "SequenceError",
    "SequenceResult",
    "Stepper",
    "filter_report",
    "solve_sequence",
]


@dataclass(frozen=True)
class FilterSpec:
    """Which motion filter runs on the solutions, and at what rate.

    Attributes:
        params: ``FilterParams``, a preset name (``erik.motion_filter.PRESETS``), or a
            sequence of n of those (per joint); default the filter's default preset.
        rate_hz: The frames' rate R [Hz] (Δt = 1/R between frames), > 0.
    """

    params: ParamsLike = DEFAULT_PRESET
    rate_hz: float = DEFAULT_RATE_HZ

    def __post_init__(self) -> None:
        r = self.rate_hz
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not math.isfinite(r) or r <= 0:
            raise SequenceError(f"FilterSpec.rate_hz must be a finite number of frames per second > 0, got {r!r}")


@dataclass(frozen=True, eq=False)
class FrameResult:
    """One frame of ``Stepper.step``.

    Attributes:
        index: The frame's number since the stepper was made or reset (0 first).
        angles: The solver's solution [rad], shape (n,), inside the limits (read-only).
        error, orientation_error, posture_error: Its errors (Eq. 19–21), as ``Result``.
        iterations, converged, status: As ``Result``.
        jump_rad: ``max_k |θ_k − θ_prev,k|`` [rad] against the previous frame's solution
            (or the ``previous`` the stepper was reset with; 0 for a first frame without).
        result: The solver's ``Result`` itself (every field the solver reports).
        filtered: The filter's output [rad], shape (n,), or None without a filter.
        filtered_error, filtered_orientation_error, filtered_posture_error: The errors of
            ``filtered`` (``erik.error_function.score``), or None without a filter.
        deviation_deg: ``max_k |filtered_k − angles_k|`` [deg], or None without a filter.
        over_threshold: The filtered error exceeds the threshold (False without a filter).
    """

    index: int
    angles: FloatArray
    error: float
    orientation_error: float
    posture_error: float
    iterations: int
    converged: bool
    status: str
    jump_rad: float
    result: Result
    filtered: FloatArray | None = None
    filtered_error: float | None = None
    filtered_orientation_error: float | None = None
    filtered_posture_error: float | None = None
    deviation_deg: float | None = None
    over_threshold: bool = False

    @property
    def output(self) -> FloatArray:
        """The pose to show or send [rad], shape (n,): ``filtered`` if filtered, else ``angles``."""
        return self.angles if self.filtered is None else self.filtered


class Stepper:
    """Solve a track one frame at a time (Live in Blender, a live target for the bridge).

    State: the previous frame's solution (the next solve's ``previous``), the frame
    count, and the motion filter's state (position, velocity, acceleration) when a
    filter is given. The filter starts at rest at the first frame's solution, like
    ``erik.motion_filter.filter_trajectory`` with its default ``initial_rad``.

    Args:
        solver: Any ``erik.interface.IKSolver`` (``erik.Solver``, a classic solver).
        filter: A ``FilterSpec`` to filter the solutions, or None.
        previous: The solution [rad], shape (n,), of the frame before the first one (a
            warm start for frame 0), or None.
    Raises:
        SequenceError: a solver without ``solve``/``skeleton``, a filter that is not a
            ``FilterSpec``, bad filter parameters, or a ``previous`` of the wrong shape.
    """

    def __init__(self, solver: IKSolver, filter: FilterSpec | None = None, previous: ArrayLike | None = None) -> None:
        if not (hasattr(solver, "solve") and hasattr(solver, "skeleton")):
            raise SequenceError(
                f"Stepper needs a solver (erik.Solver or a registered one), got {type(solver).__name__}"
            )
        if filter is not None and not isinstance(filter, FilterSpec):
            raise SequenceError(
                f"filter must be erik.sequence.FilterSpec(params, rate_hz) or None, got {type(filter).__name__}"
            )
        self._solver = solver
        self._skeleton = solver.skeleton
        self._hp = solver.hyperparameters
        self._n = solver.skeleton.n_joints
        self._spec = filter
        if filter is not None:
            try:
                per_joint_params(filter.params, self._n)
            except ErikError as exc:
                raise SequenceError(f"filter: {exc}") from None
        self._filter: MotionFilter | None = None
        self._prev: FloatArray | None = None
        self._index = 0
        self.reset(previous)

    @property
    def solver(self) -> IKSolver:
        """The solver."""
        return self._solver

    @property
    def filter(self) -> FilterSpec | None:
        """The filter spec, or None."""
        return self._spec

    @property
    def previous(self) -> FloatArray | None:
        """The last frame's solution [rad], shape (n,) (a copy), or None before the first frame."""
        return None if self._prev is None else self._prev.copy()

    @property
    def frames(self) -> int:
        """Frames stepped since the stepper was made or reset."""
        return self._index

    def reset(self, previous: ArrayLike | None = None) -> None:
        """Forget the past: frame count 0, the filter restarts at the next solution.

        Args:
            previous: The solution [rad], shape (n,), to warm-start the next frame from, or None.
        """
        self._prev = None if previous is None else self._angles(previous, "previous")
        self._filter = None
        self._index = 0

    def _angles(self, a: ArrayLike, what: str) -> FloatArray:
        try:
            v = np.array(a, dtype=np.float64)
        except (TypeError, ValueError):
            raise SequenceError(f"{what}: expected {self._n} joint angles [rad]") from None
        if v.shape != (self._n,):
            raise SequenceError(f"{what}: expected shape ({self._n},), got {v.shape}")
        if not np.isfinite(v).all():
            raise SequenceError(f"{what}: contains NaN or infinite angles")
        return v

    def step(self, target_wxyz: ArrayLike, posture_rad: ArrayLike) -> FrameResult:
        """Solve the next frame (warm-started from the last solution) and filter it.

        Args:
            target_wxyz: The frame's target orientation (w, x, y, z), shape (4,).
            posture_rad: The frame's target posture [rad], shape (n,).
        Returns:
            FrameResult of this frame.
        Raises:
            SequenceError: a bad target or posture (the message names the frame).
        """
        i = self._index
        t = np.asarray(target_wxyz, dtype=np.float64)
        p = np.asarray(posture_rad, dtype=np.float64)
        try:
            r = self._solver.solve(t, p, previous=self._prev)
        except ErikError as exc:
            raise SequenceError(f"frame {i}: {exc}") from None
        # a writable float64 copy: the next frame's warm start (a read-only array would make
        # numba compile a second variant of the solver's entry point)
        sol = np.array(r.angles, dtype=np.float64)
        jump = 0.0 if self._prev is None else float(np.abs(sol - self._prev).max())
        self._prev = sol
        self._index = i + 1
        angles = np.array(sol)
        angles.flags.writeable = False
        if self._spec is None:
            return FrameResult(
                i, angles, r.error, r.orientation_error, r.posture_error, r.iterations, r.converged, r.status, jump, r
            )
        if self._filter is None:
            sk = self._skeleton
            self._filter = MotionFilter(sk.lower, sk.upper, self._spec.params, float(self._spec.rate_hz), sol)
        filt = self._filter.step(sol)
        filt.flags.writeable = False
        e, o, q = frame_scores(self._skeleton, filt, t, p, self._hp)
        return FrameResult(
            i,
            angles,
            r.error,
            r.orientation_error,
            r.posture_error,
            r.iterations,
            r.converged,
            r.status,
            jump,
            r,
            filt,
            e,
            o,
            q,
            frame_deviation_deg(sol, filt),
            e > self._hp.threshold,
        )


@dataclass(frozen=True, eq=False)
class SequenceResult:
    """``solve_sequence`` output for F frames (every array read-only).

    Attributes:
        angles: The solver's solutions [rad], shape (F, n), inside the limits.
        error, orientation_error, posture_error: Their errors (Eq. 19–21), shape (F,).
        iterations: shape (F,), int64.
        converged: shape (F,), bool (of the solutions, before any filter).
        status: Why each solve stopped, length F (``erik.result.STATUSES``).
        jump_rad: Per frame ``max_k |θ_f,k − θ_f−1,k|`` [rad], shape (F,) (frame 0: against
            ``previous``, 0 without).
        results: The solver's ``Result`` per frame (every field the solver reports).
        filtered: The filter's output [rad], shape (F, n), or None without a filter.
        report: The filter report (deviation, filtered errors, warnings), or None.
    """

    angles: FloatArray
    error: FloatArray
    orientation_error: FloatArray
    posture_error: FloatArray
    iterations: IntArray
    converged: BoolArray
    status: tuple[str, ...]
    jump_rad: FloatArray
    results: tuple[Result, ...]
    filtered: FloatArray | None = None
    report: FilterReport | None = None

    def __len__(self) -> int:
        return len(self.status)

    @property
    def output(self) -> FloatArray:
        """The poses to write or send [rad], shape (F, n): ``filtered`` if filtered, else ``angles``."""
        return self.angles if self.filtered is None else self.filtered

    @property
    def warnings(self) -> tuple[str, ...]:
        """One-line warnings for the caller to print (the filter report's)."""
        return () if self.report is None else self.report.warnings

    def jumps_over(self, degrees: float) -> int:
        """Frames whose jump exceeds ``degrees`` [deg]."""
        return int((self.jump_rad > math.radians(degrees)).sum())


def _ro(a: ArrayLike, dtype: type = np.float64) -> Any:
    out: Any = np.array(a, dtype=dtype)
    out.flags.writeable = False
    return out


def collect(frames: list[FrameResult], n: int, threshold: float) -> SequenceResult:
    """A ``SequenceResult`` from the stepper's frames (in order)."""
    F = len(frames)
    filtered = frames[0].filtered is not None if F else False
    report = None
    filt = None
    if filtered:
        filt = _ro(np.stack([f.output for f in frames]))
        report = make_report(
            np.array([f.deviation_deg for f in frames], dtype=np.float64),
            np.array(
                [[f.filtered_error, f.filtered_orientation_error, f.filtered_posture_error] for f in frames],
                dtype=np.float64,
            ),
            threshold,
        )
    return SequenceResult(
        _ro(np.stack([f.angles for f in frames]) if F else np.zeros((0, n))),
        _ro([f.error for f in frames]),
        _ro([f.orientation_error for f in frames]),
        _ro([f.posture_error for f in frames]),
        _ro([f.iterations for f in frames], np.int64),
        _ro([f.converged for f in frames], bool),
        tuple(f.status for f in frames),
        _ro([f.jump_rad for f in frames]),
        tuple(f.result for f in frames),
        filt,
        report,
    )


def solve_sequence(
    solver: IKSolver,
    targets: ArrayLike,
    postures: ArrayLike,
    previous: ArrayLike | None = None,
    filter: FilterSpec | None = None,
) -> SequenceResult:
    """Solve F frames in order, each warm-started from the previous frame's solution.

    The same code as ``Stepper(solver, filter, previous)`` stepped F times.

    Args:
        solver: Any ``erik.interface.IKSolver``.
        targets: Target orientations (w, x, y, z), shape (F, 4), one per frame.
        postures: Target postures [rad], shape (F, n), or (n,) for every frame.
        previous: The solution [rad], shape (n,), before frame 0 (a warm start), or None.
        filter: A ``FilterSpec`` to run the motion filter on the solutions, or None.
    Returns:
        SequenceResult (with ``filtered`` and ``report`` when filtered).
    Raises:
        SequenceError: shapes, non-finite values or a bad target (naming the frame).
    """
    n = solver.skeleton.n_joints
    try:
        tq = np.asarray(targets, dtype=np.float64)
    except (TypeError, ValueError):
        raise SequenceError("targets: expected numbers of shape (F, 4) of (w, x, y, z)") from None
    if tq.ndim != 2 or tq.shape[1] != 4:
        raise SequenceError(f"targets: expected shape (F, 4) of (w, x, y, z), got {tq.shape}")
    F = tq.shape[0]
    ps = broadcast_postures(postures, F, n)
    stepper = Stepper(solver, filter, previous)
    frames = [stepper.step(tq[i], np.ascontiguousarray(ps[i])) for i in range(F)]
    return collect(frames, n, solver.hyperparameters.threshold)
