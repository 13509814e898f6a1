"""The frames of ``erik animate``: output times, interpolated keyframe postures, the filter's parameters, timed solves.

Split from ``erik.jobs.animate`` (which re-exports every name here) for the module size;
docs/warp.md describes the command. Times [s], rates [Hz], angles [rad] (the filter's
overrides in degrees: they come from the command line).
"""

from __future__ import annotations

import math
import time

import numpy as np

from .._types import ArrayLike, FloatArray
from ..errors import ErikError
from ..motion_filter import FilterParams, get_preset
from ..result import BatchResult, Result
from ..solver import Solver


def filter_params(
    name: str, max_velocity_deg: float | None = None, max_acceleration_deg: float | None = None
) -> FilterParams | None:
    """The motion-filter parameters of preset ``name`` (``"none"``: no filter, None).

    Args:
        max_velocity_deg: Override the preset's velocity limit [deg/s].
        max_acceleration_deg: Override the preset's acceleration limit [deg/s²].
    Raises:
        ErikError: an unknown preset, or an override without a filter.
    """
    if name.strip().lower() == "none":
        if max_velocity_deg is not None or max_acceleration_deg is not None:
            raise ErikError("--max-velocity / --max-acceleration need a filter (not --filter none)")
        return None
    params = get_preset(name)
    if max_velocity_deg is not None:
        params = params.replace(max_velocity=math.radians(max_velocity_deg))
    if max_acceleration_deg is not None:
        params = params.replace(max_acceleration=math.radians(max_acceleration_deg))
    return params


def animation_span(key_times_s: FloatArray, track_times_s: FloatArray | None) -> tuple[float, float]:
    """First and last output time [s]: the span of the keyframes and the target track together.

    Args:
        key_times_s: Keyframe times [s], shape (K,), increasing.
        track_times_s: Target track times [s], shape (T,), increasing; None (a set
            without times, which ``animate`` refuses) counts as one sample at 0 s.
    """
    tt = np.zeros(1) if track_times_s is None else track_times_s
    return float(min(key_times_s[0], tt[0])), float(max(key_times_s[-1], tt[-1]))


def frame_times(start_s: float, end_s: float, rate_hz: float) -> FloatArray:
    """Output frame times ``start + i / rate`` up to ``end`` (inclusive), shape (F,)."""
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ErikError(f"output rate must be > 0 Hz, got {rate_hz!r}")
    n = int(math.floor((end_s - start_s) * rate_hz + 1e-9)) + 1
    return start_s + np.arange(n) / rate_hz


def interpolate_postures(key_times_s: ArrayLike, key_angles_rad: ArrayLike, times_s: ArrayLike) -> FloatArray:
    """Joint angles linearly interpolated between keyframes (held before / after), (F, n)."""
    kt = np.asarray(key_times_s, dtype=np.float64)
    ka = np.asarray(key_angles_rad, dtype=np.float64)
    t = np.asarray(times_s, dtype=np.float64)
    return np.stack([np.interp(t, kt, ka[:, k]) for k in range(ka.shape[1])], axis=1)


class TimedSolver:
    """``solver`` with its ``solve`` calls timed (``seconds``): the frame loop's solves alone,
    apart from the filter steps and the filtered poses' errors (``erik.interface.IKSolver``)."""

    def __init__(self, solver: Solver) -> None:
        self._solver = solver
        self.name = solver.name
        self.skeleton = solver.skeleton
        self.hyperparameters = solver.hyperparameters
        self.seconds = 0.0

    def solve(self, target_wxyz: ArrayLike, posture_angles: ArrayLike, previous: ArrayLike | None = None) -> Result:
        t0 = time.perf_counter()
        try:
            return self._solver.solve(target_wxyz, posture_angles, previous=previous)
        finally:
            self.seconds += time.perf_counter() - t0

    def solve_batch(self, postures: ArrayLike, targets: ArrayLike) -> BatchResult:
        return self._solver.solve_batch(postures, targets)
