"""Solver results, shared by ERIK and the classic solvers."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._types import AnyArray, BoolArray, FloatArray, IntArray

#: Why a solver stopped (``Result.status``).
STATUS_CONVERGED = "converged"  # error below the threshold / tolerance
STATUS_MAX_ITERATIONS = "max_iterations"  # iteration cap reached
STATUS_STUCK = "stuck"  # no improvement any more (local minimum)
STATUS_TIME_BUDGET = "time_budget"  # wall-clock budget exhausted
STATUSES = (STATUS_CONVERGED, STATUS_MAX_ITERATIONS, STATUS_STUCK, STATUS_TIME_BUDGET)

_new = object.__new__


@dataclass(frozen=True, eq=False)
class Result:
    """One solve.

    Attributes:
        angles: Solution joint angles [rad], shape (n_joints,), always inside the limits.
        error: Combined error of Eq. 19 (weights of the solver's hyperparameters).
        orientation_error: ε_orientation, unweighted, in [0, 1].
        posture_error: ε_posture, unweighted, in [0, 1].
        iterations: Main-loop iterations run.
        converged: ``error <= threshold``.
        status: Why the solver stopped: one of ``STATUSES``.
        literal_orientation_error: Z(τ, Ω_EE) against the literal target, without the
            §3.9 symmetric half-turn (equal to ``orientation_error`` when that was not
            used); NaN when the solver does not report it.
        half_turn_used: True when SymmetricEndpoint scored the end-point rolled by π
            about its aim (``orientation_error`` is then the half-turned one's).
    """

    angles: FloatArray
    error: float
    orientation_error: float
    posture_error: float
    iterations: int
    converged: bool
    status: str = STATUS_CONVERGED
    literal_orientation_error: float = math.nan
    half_turn_used: bool = False

    def __post_init__(self) -> None:
        a = np.array(self.angles, dtype=np.float64)
        a.flags.writeable = False
        object.__setattr__(self, "angles", a)

    @classmethod
    def _make(
        cls,
        angles: FloatArray,
        error: float,
        orientation: float,
        posture: float,
        iterations: int,
        converged: bool,
        status: str,
        literal: float = math.nan,
        half_turn: bool = False,
    ) -> Result:
        """A Result from a fresh, read-only float64 array (n,) that no one else writes
        (taken as it is, not copied) and Python numbers: the solver's fast path, with no
        ``__post_init__`` copy; the instance is as frozen as one built by the constructor.

        The fields are stored into the instance's own ``__dict__`` one by one (its
        key-sharing dict, as the constructor leaves it): ≈ 30 % cheaper than assigning a
        new ``__dict__`` (``benchmarks/call_entry.py``).
        """
        r = _new(cls)
        d = r.__dict__
        d["angles"] = angles
        d["error"] = error
        d["orientation_error"] = orientation
        d["posture_error"] = posture
        d["iterations"] = iterations
        d["converged"] = converged
        d["status"] = status
        d["literal_orientation_error"] = literal
        d["half_turn_used"] = half_turn
        return r


@dataclass(frozen=True, eq=False)
class BatchResult:
    """``solve_batch`` output for P postures × T targets.

    Attributes:
        angles: shape (P, T, n_joints) [rad].
        error, orientation_error, posture_error: shape (P, T).
        iterations: shape (P, T), int64.
        converged: shape (P, T), bool.
        status: shape (P, T), int8 index into ``erik.result.STATUSES``.
        seconds: shape (P, T), wall-clock seconds per solve (measured inside the batch).
        literal_orientation_error: shape (P, T), the orientation error without the §3.9
            half-turn (``Result.literal_orientation_error``); None when not reported.
        half_turn_used: shape (P, T), bool (``Result.half_turn_used``); None when not reported.
    """

    angles: FloatArray
    error: FloatArray
    orientation_error: FloatArray
    posture_error: FloatArray
    iterations: IntArray
    converged: BoolArray
    status: AnyArray
    seconds: FloatArray
    literal_orientation_error: FloatArray | None = None
    half_turn_used: BoolArray | None = None

    def __post_init__(self) -> None:
        for f in (
            "literal_orientation_error",
            "half_turn_used",
        ):
            v = getattr(self, f)
            if v is not None:
                v.flags.writeable = False
        for f in (
            "angles",
            "error",
            "orientation_error",
            "posture_error",
            "iterations",
            "converged",
            "status",
            "seconds",
        ):
            getattr(self, f).flags.writeable = False

    def __len__(self) -> int:
        return int(np.prod(self.error.shape))
