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

Points to look at (issue 14 item 4) go through the same loop: ``Stepper.step_point``
turns each frame's point into a solve with ``erik.look_at.solve_look_at`` (warm-started
and roll-referenced from the previous frame's solution), then the same jump, filter and
report as an orientation frame.

Shapes: F frames, n joints. Angles [rad]; deviations in degrees (a report for people).
"""

from __future__ import annotations

import copy

import numpy as np

from ._types import ArrayLike, FloatArray
from .errors import ErikError
from .interface import IKSolver
from .joint_model import joint_distance
from .look_at import solve_look_at
from .motion_filter import FilterParams, MotionFilter, per_joint_params
from .result import Result
from .sequence_report import (
    FilterReport,
    SequenceError,
    broadcast_postures,
    filter_report,
    frame_deviation_deg,
    frame_scores,
)
from .sequence_types import FilterSpec, FrameResult, LookAtSpec, SequenceResult, collect

__all__ = [
    "FilterReport",
    "FilterSpec",
    "FrameResult",
    "LookAtSpec",
    "SequenceError",
    "SequenceResult",
    "Stepper",
    "filter_report",
    "solve_sequence",
]


class Stepper:
    """Solve a track one frame at a time (Live in Blender, a live target for the bridge).

    State: the previous frame's solution (the next solve's ``previous``), the frame
    count, the state before the last step (``rewind``), and the motion filter's state
    (position, velocity, acceleration) when a filter is given. The filter starts at rest
    at the first frame's solution, like ``erik.motion_filter.filter_trajectory`` with its
    default ``initial_rad``; a joint with equal limits (fixed) is passed through unfiltered.

    Args:
        solver: Any ``erik.interface.IKSolver`` (``erik.Solver``, a classic solver).
        filter: A ``FilterSpec`` to filter the solutions, or None.
        previous: The solution [rad], shape (n,), of the frame before the first one (a
            warm start for frame 0), or None.
        look_at: A ``LookAtSpec`` for ``step_point`` (points to look at), or None.
    Raises:
        SequenceError: a solver without ``solve``/``skeleton``, a filter that is not a
            ``FilterSpec``, bad filter parameters, or a ``previous`` of the wrong shape.
    """

    def __init__(
        self,
        solver: IKSolver,
        filter: FilterSpec | None = None,
        previous: ArrayLike | None = None,
        look_at: LookAtSpec | None = None,
    ) -> None:
        if not (hasattr(solver, "solve") and hasattr(solver, "skeleton")):
            raise SequenceError(
                f"Stepper needs a solver (erik.Solver or a registered one), not {type(solver).__name__}"
            )
        if filter is not None and not isinstance(filter, FilterSpec):
            raise SequenceError(
                f"filter must be erik.sequence.FilterSpec(params, rate_hz) or None, got {type(filter).__name__}"
            )
        if look_at is not None and not isinstance(look_at, LookAtSpec):
            raise SequenceError(
                f"look_at must be erik.sequence.LookAtSpec(chain, …) or None, got {type(look_at).__name__}"
            )
        self._solver = solver
        self._skeleton = solver.skeleton
        self._hp = solver.hyperparameters
        self._n = solver.skeleton.n_joints
        self._spec = filter
        self._look = look_at
        if filter is not None:
            try:
                per_joint_params(filter.params, self._n)
            except ErikError as exc:
                raise SequenceError(f"filter: {exc}") from None
        self._filter: MotionFilter | None = None
        self._movable = np.asarray(self._skeleton.upper > self._skeleton.lower)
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
        self._undo: tuple[FloatArray | None, MotionFilter | None, int] | None = None

    def rewind(self) -> None:
        """Undo the last step (one level): Live re-solving the frame it shows after the user
        moved the target replaces that frame instead of adding one (``rewind()`` then ``step``).

        Raises:
            SequenceError: nothing to rewind (no step since the stepper was made, reset or rewound).
        """
        if self._undo is None:
            raise SequenceError("rewind: no step to undo (one level only, none since reset)")
        self._prev, self._filter, self._index = self._undo
        self._undo = None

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
        t = np.asarray(target_wxyz, dtype=np.float64)
        p = np.asarray(posture_rad, dtype=np.float64)
        try:
            r = self._solver.solve(t, p, previous=self._prev)
        except ErikError as exc:
            raise SequenceError(f"frame {self._index}: {exc}") from None
        return self._advance(r, t, p, None)

    def step_point(self, point: ArrayLike, posture_rad: ArrayLike, up: ArrayLike | None = None) -> FrameResult:
        """Look at ``point`` in the next frame (``erik.look_at.solve_look_at``), then as ``step``.

        Needs the stepper's ``look_at`` spec (the chain and its axes). The previous
        frame's solution is the look-at's warm start and roll reference.

        Args:
            point: The point, shape (3,), in the spec's chain space [length unit].
            posture_rad: The frame's target posture [rad], shape (n,).
            up: An up direction, shape (3,), or None (roll free).
        Returns:
            FrameResult with ``look_at`` set; its errors are against the aimed orientation.
        Raises:
            SequenceError: no ``look_at`` spec, a bad point or posture (naming the frame).
        """
        if self._look is None:
            raise SequenceError("step_point needs Stepper(..., look_at=erik.sequence.LookAtSpec(chain))")
        lk = self._look
        p = np.asarray(posture_rad, dtype=np.float64)
        try:
            la = solve_look_at(
                self._solver,
                lk.chain,
                point,
                p,
                aim_axis=lk.aim_axis,
                up=up,
                up_axis=lk.up_axis,
                from_root=lk.from_root,
                previous=self._prev,
            )
        except ErikError as exc:
            raise SequenceError(f"frame {self._index}: {exc}") from None
        return self._advance(la.result, np.array(la.target_wxyz), p, la)

    def _advance(self, r: Result, t: FloatArray, p: FloatArray, la: object) -> FrameResult:
        """The one frame step after the solve: jump, warm start, filter, filtered errors."""
        i = self._index
        # the state before this frame, for ``rewind`` (MotionFilter.step replaces its arrays,
        # it never writes into them, so a shallow copy is a snapshot)
        self._undo = (self._prev, None if self._filter is None else copy.copy(self._filter), i)
        # a writable float64 copy: the next frame's warm start (a read-only array would make
        # numba compile a second variant of the solver's entry point)
        sol = np.array(r.angles, dtype=np.float64)
        sk = self._skeleton
        jump = 0.0 if self._prev is None else float(joint_distance(sk.lower, sk.upper, sol, self._prev).max())
        self._prev = sol
        self._index = i + 1
        angles = np.array(sol)
        angles.flags.writeable = False
        base = (i, angles, r.error, r.orientation_error, r.posture_error, r.iterations, r.converged, r.status, jump, r)
        if self._spec is None:
            return FrameResult(*base, look_at=la)  # type: ignore[arg-type]
        filt = self._filtered(sol)
        e, o, q = frame_scores(self._skeleton, filt, t, p, self._hp)
        return FrameResult(
            *base,
            filtered=filt,
            filtered_error=e,
            filtered_orientation_error=o,
            filtered_posture_error=q,
            deviation_deg=frame_deviation_deg(sol, filt, self._skeleton),
            over_threshold=e > self._hp.threshold,
            look_at=la,  # type: ignore[arg-type]
        )

    def _filtered(self, sol: FloatArray) -> FloatArray:
        """One filter step on the solution (read-only (n,) [rad]). A joint whose limits are
        equal (a fixed joint, which ``MotionFilter`` refuses) is not filtered: it holds its one value."""
        spec = self._spec
        assert spec is not None
        sk = self._skeleton
        m = self._movable
        if self._filter is None and m.any():
            params = spec.params
            if not isinstance(params, (str, FilterParams)):
                params = [q for q, keep in zip(per_joint_params(params, self._n), m, strict=True) if keep]
            self._filter = MotionFilter(sk.lower[m], sk.upper[m], params, float(spec.rate_hz), sol[m])
        out = sol.copy()
        if self._filter is not None:
            out[m] = self._filter.step(sol[m])
        out.flags.writeable = False
        return out


def solve_sequence(
    solver: IKSolver,
    targets: ArrayLike,
    postures: ArrayLike,
    previous: ArrayLike | None = None,
    filter: FilterSpec | None = None,
    *,
    look_at: LookAtSpec | None = None,
    up: ArrayLike | None = None,
) -> SequenceResult:
    """Solve F frames in order, each warm-started from the previous frame's solution.

    The same code as ``Stepper(solver, filter, previous, look_at)`` stepped F times
    (``step``, or ``step_point`` with ``look_at``).

    Args:
        solver: Any ``erik.interface.IKSolver``.
        targets: Target orientations (w, x, y, z), shape (F, 4), one per frame; with
            ``look_at``: points to look at, shape (F, 3).
        postures: Target postures [rad], shape (F, n), or (n,) for every frame.
        previous: The solution [rad], shape (n,), before frame 0 (a warm start), or None.
        filter: A ``FilterSpec`` to run the motion filter on the solutions, or None.
        look_at: A ``LookAtSpec``: the targets are points (``erik.look_at``).
        up: With ``look_at``: up directions, shape (F, 3) or (3,), or None (roll free).
    Returns:
        SequenceResult (with ``filtered`` and ``report`` when filtered, ``look_at`` for points).
    Raises:
        SequenceError: shapes, non-finite values or a bad target (naming the frame).
    """
    n = solver.skeleton.n_joints
    width, what = (4, "(w, x, y, z)") if look_at is None else (3, "points (x, y, z)")
    try:
        tq = np.asarray(targets, dtype=np.float64)
    except (TypeError, ValueError):
        raise SequenceError(f"targets: expected numbers of shape (F, {width}) of {what}") from None
    if tq.ndim != 2 or tq.shape[1] != width:
        raise SequenceError(f"targets: expected shape (F, {width}) of {what}, got {tq.shape}")
    F = tq.shape[0]
    ps = broadcast_postures(postures, F, n)
    stepper = Stepper(solver, filter, previous, look_at)
    if look_at is None:
        if up is not None:
            raise SequenceError("up directions are for points to look at (give look_at=LookAtSpec(chain))")
        frames = [stepper.step(tq[i], np.ascontiguousarray(ps[i])) for i in range(F)]
    else:
        ups = None if up is None else np.broadcast_to(np.asarray(up, dtype=np.float64), (F, 3))
        frames = [
            stepper.step_point(tq[i], np.ascontiguousarray(ps[i]), None if ups is None else ups[i]) for i in range(F)
        ]
    return collect(frames, n, solver.hyperparameters.threshold)
