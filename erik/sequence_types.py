"""The result types of the sequence API (``erik.sequence``): filter spec, one frame, F frames.

docs/motion.md. Shapes: F frames, n joints; angles [rad], deviations [deg].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._types import ArrayLike, BoolArray, FloatArray, IntArray
from .look_at import LookAtResult
from .motion_filter import DEFAULT_PRESET, DEFAULT_RATE_HZ, ParamsLike
from .result import Result
from .sequence_report import FilterReport, SequenceError, make_report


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
class LookAtSpec:
    """How the frames' points are looked at (``erik.look_at.solve_look_at``'s options).

    Attributes:
        chain: The ``erik.Rig`` (points in the skeleton's space) or the solver's
            ``erik.Skeleton`` (points in the chain's space, the root at the origin).
        aim_axis: The end-point's aim in its own frame (the tip's rest frame for a rig),
            shape (3,), or None (the rig's declared aim / the end segment's direction).
        up_axis: The end-point's "up" axis in its own frame, shape (3,), or None (+Z
            made perpendicular to the aim); used only for frames given an up direction.
        from_root: Aim parallel to the root → point line (the old meaning), no iteration.
    """

    chain: Any
    aim_axis: Any = None
    up_axis: Any = None
    from_root: bool = False


@dataclass(frozen=True, eq=False)
class FrameResult:
    """One frame of ``Stepper.step``.

    Attributes:
        index: The frame's number since the stepper was made or reset (0 first).
        angles: The solver's solution [rad], shape (n,), inside the limits (read-only).
        error, orientation_error, posture_error: Its errors (Eq. 19–21), as ``Result``.
        iterations, converged, status: As ``Result``.
        jump_rad: ``max_k |θ_k − θ_prev,k|`` [rad] against the previous frame's solution
            (or the ``previous`` the stepper was reset with; 0 for a first frame without);
            a full turn's the short way round across its seam, as the continuity rule
            measures it (``erik.joint_model.joint_distance``).
        result: The solver's ``Result`` itself (every field the solver reports).
        filtered: The filter's output [rad], shape (n,), or None without a filter.
        filtered_error, filtered_orientation_error, filtered_posture_error: The errors of
            ``filtered`` (``erik.error_function.score``), or None without a filter.
        deviation_deg: ``max_k |filtered_k − angles_k|`` [deg] (a full turn's the short way), or None without a filter.
        over_threshold: The filtered error exceeds the threshold (False without a filter).
        look_at: For a point (``Stepper.step_point``): the look-at's result (status, aim
            error); the errors above are then against the orientation it aimed with
            (``look_at.target_wxyz``). None for an orientation target.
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
    look_at: LookAtResult | None = None

    @property
    def output(self) -> FloatArray:
        """The pose to show or send [rad], shape (n,): ``filtered`` if filtered, else ``angles``."""
        return self.angles if self.filtered is None else self.filtered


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
            ``previous``, 0 without); a full turn's the short way round (``FrameResult``).
        results: The solver's ``Result`` per frame (every field the solver reports).
        filtered: The filter's output [rad], shape (F, n), or None without a filter.
        report: The filter report (deviation, filtered errors, warnings), or None.
        look_at: Per frame the look-at's result, for points (``solve_sequence(look_at=…)``), else None.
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
    look_at: tuple[LookAtResult, ...] | None = None

    def __len__(self) -> int:
        return len(self.status)

    @property
    def output(self) -> FloatArray:
        """The poses to write or send [rad], shape (F, n): ``filtered`` if filtered, else ``angles``."""
        return self.angles if self.filtered is None else self.filtered

    @property
    def warnings(self) -> tuple[str, ...]:
        """One-line warnings for the caller to print: frames whose point was not aimed at
        (look-at), then the filter report's."""
        out: list[str] = []
        if self.look_at is not None:
            missed = [i for i, r in enumerate(self.look_at) if not r.aimed]
            if missed:
                looks = self.look_at
                worst = max(missed, key=lambda i: looks[i].aim_error_rad)
                why = looks[worst].message.removeprefix("look-at: ")
                out.append(
                    f"look-at: {len(missed)} of {len(self)} frames do not aim through their point "
                    f"(first: frame {missed[0]}; worst: frame {worst}, {why})"
                )
        return tuple(out) + (() if self.report is None else self.report.warnings)

    @property
    def literal_orientation_error(self) -> FloatArray:
        """Per frame Z against the literal target, without the §3.9 half-turn, shape (F,)
        (``Result.literal_orientation_error``; NaN where the solver does not report it)."""
        return _ro([getattr(r, "literal_orientation_error", math.nan) for r in self.results])

    @property
    def half_turn_used(self) -> BoolArray:
        """Per frame: the symmetric end-point scored the end-point rolled by π, shape (F,), bool."""
        out: BoolArray = _ro([bool(getattr(r, "half_turn_used", False)) for r in self.results], bool)
        return out

    @property
    def aim_error_deg(self) -> FloatArray | None:
        """Per frame the look-at's aim error [deg], shape (F,), or None for orientation targets."""
        if self.look_at is None:
            return None
        return _ro([math.degrees(r.aim_error_rad) for r in self.look_at])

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
        None if not F or frames[0].look_at is None else tuple(f.look_at for f in frames if f.look_at is not None),
    )
