"""The Nutty Motion Filter (NMF): smooth, limit-respecting joint motion at a fixed rate.

Paper §3.7 and Eq. 23 (Ribeiro & Paiva 2019), read as docs/conventions.md §5 records it (the
extracted Eq. 23 prints λ and Ω with the same body; that section names where the
structure below comes from, and docs/motion-filter.md describes it). Per joint, a
third-order chain runs once per output sample, at a fixed time-step ``Δt = 1/R`` (R the
output rate):

1. the *induced velocity* of the set-point, ``v_s = (s − x₋₁) / Δt`` (Eq. 23, ẋ(t_i));
2. the position limiter ``Ω`` scales velocity that points toward the nearer joint limit
   by ``1 − u^(2β)``, ``u = (x₋₁ − P_min − α)/α``, ``α = (P_max − P_min)/2`` (Eq. 23, Ω);
3. the stabilizer ``H(v) = v · (tanh((|v|/(1−ρ))^(1−σ) − π) + 1) / 2`` (Eq. 23, H) with
   the *character parameters* smoothness σ and responsiveness ρ;
4. the desired velocity, acceleration and jerk are each passed through the soft limiter
   ``λ(x, k) = (k/2) · tanh(x / (k/2))`` (or a hard clamp), and integrated:
   ``a = a₋₁ + j Δt``, ``v = v₋₁ + a Δt``, ``x = x₋₁ + v Δt`` (Eq. 23, ξ, ψ, χ).

Choices (the paper is silent or garbled here; each is tested in tests/test_motion_filter.py):

- **What "the limit" means.** ``FilterParams.max_velocity`` etc. are *true bounds*: the
  output never exceeds them. The soft limiter is called with ``k = 2 · limit`` so that
  it saturates at the stated limit (the author's reference filter, docs/conventions.md §5,
  passes the preset value as ``k`` and so saturates at half of it; our "Fast Smooth"
  65 °/s therefore moves twice as fast as that filter at the same numbers). The bounds are measured on the
  output itself: ``|x_i − x_{i−1}| / Δt ≤ max_velocity`` and the backward difference of
  that velocity ``≤ max_acceleration``, on every sample.
- **Limiting the desired values, not the integrated state.** Eq. 23 applies λ to the
  integrated velocity each step, which shrinks even a constant velocity every sample and
  makes the top speed depend on the rate. Here λ shapes the *desired* velocity,
  acceleration and jerk; the integrated acceleration then lies between the previous one
  and the (bounded) desired one, so it stays inside its bound, and the integrated
  velocity is clamped to its bound (a clamp toward a bound never needs more than the
  acceleration already allowed).
- **Braking before the position limits.** Ω alone slows the set-point velocity near a
  limit, but momentum can still carry a discrete chain past it. Velocity toward a limit
  is therefore also capped so that the joint can always stop before the limit while
  decelerating at ``braking_fraction · max_acceleration`` (an exact discrete stopping
  distance, see ``_brake_cap``). Set-points outside the limits are clamped into them.
  A final hard clamp of the position is the last line of defence; it is never reached
  in normal operation and, if it were, the output would still be inside the limits.
- **Jerk** is limited like the others except on samples where the velocity bound or the
  braking cap overrides the chain (there the jerk may be larger; velocity and
  acceleration bounds still hold).
- **Units of H.** H is not scale invariant (the power ``1 − σ``); the author tuned his
  presets with angles in degrees, so H is evaluated on ``|v|`` in °/s. Everything else
  is radians.
- **Rate.** The character (how much of the gap H closes per sample) depends on the
  output rate; presets were chosen by looking at responses at 50–100 Hz.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._types import ArrayLike, BoolArray, FloatArray
from .motion_filter_params import DEFAULT_PRESET as DEFAULT_PRESET
from .motion_filter_params import DEFAULT_RATE_HZ as DEFAULT_RATE_HZ
from .motion_filter_params import PRESETS as PRESETS
from .motion_filter_params import FilterError as FilterError
from .motion_filter_params import FilterParams as FilterParams
from .motion_filter_params import ParamsLike as ParamsLike
from .motion_filter_params import get_preset as get_preset
from .motion_filter_params import per_joint_params as per_joint_params
from .motion_filter_params import preset_names as preset_names

__all__ = [
    "DEFAULT_PRESET",
    "DEFAULT_RATE_HZ",
    "FilterError",
    "FilterParams",
    "MotionFilter",
    "PRESETS",
    "filter_trajectory",
    "get_preset",
    "per_joint_params",
    "preset_names",
]

#: H(v) is evaluated on |v| in degrees per second (see the module docstring).
_H_UNIT = 180.0 / math.pi


def _limit(x: FloatArray, bound: FloatArray | float, soft: BoolArray | bool) -> FloatArray:
    """λ(x, k) with k = 2·bound: (k/2)·tanh(x/(k/2)) (soft) or a clamp to ±bound (hard).

    ``bound`` and ``soft`` are scalars or per-joint arrays of x's shape.
    """
    return np.where(soft, bound * np.tanh(x / bound), np.clip(x, -bound, bound))


def stabilizer(v: ArrayLike, smoothness: FloatArray | float, responsiveness: FloatArray | float) -> FloatArray:
    """H(v) of Eq. 23: ``v · (tanh((|v|/(1−ρ))^(1−σ) − π) + 1) / 2``.

    Args:
        v: Velocities [rad/s], any shape (evaluated internally in °/s, see module doc).
        smoothness, responsiveness: σ in [0, 1] and ρ in [0, 1), scalars or per-joint
            arrays broadcasting with ``v``.
    Returns:
        Stabilized velocities [rad/s], same shape; 0 where v is 0.
    """
    v = np.asarray(v, dtype=np.float64)
    mag = np.abs(v) * _H_UNIT / (1.0 - responsiveness)
    with np.errstate(divide="ignore", invalid="ignore"):
        gain = (np.tanh(np.power(mag, 1.0 - smoothness) - math.pi) + 1.0) * 0.5
    return np.where(mag > 0.0, v * gain, 0.0)


def _brake_cap(distance: FloatArray, decel: FloatArray | float, dt: float) -> FloatArray:
    """Largest speed [rad/s] from which the joint can still stop within ``distance`` [rad].

    Discrete model: this sample moves ``v Δt``, every later sample is ``b = decel·Δt``
    slower, until stopped, so the distance covered is ``Δt · Σ_{m≥0} max(v − m b, 0)``.
    For ``v ∈ ((n−1) b, n b]`` that is ``Δt · (n v − b n(n−1)/2)``; invert it exactly.
    Because the tail of that sum is the same sum one sample later, a joint that respects
    the cap now can respect it next sample by slowing by at most ``b``.
    """
    b = decel * dt
    d = np.maximum(distance, 0.0) / dt
    n = np.ceil((np.sqrt(1.0 + 8.0 * d / b) - 1.0) * 0.5)
    n = np.maximum(n, 1.0)
    out: FloatArray = (d + b * n * (n - 1.0) * 0.5) / n
    return out


class _ParamArrays(NamedTuple):
    """The FilterParams fields as per-joint arrays, shape (n,) each."""

    max_velocity: FloatArray
    max_acceleration: FloatArray
    max_jerk: FloatArray
    smoothness: FloatArray
    responsiveness: FloatArray
    beta: FloatArray
    soft_limits: BoolArray
    braking_fraction: FloatArray


class MotionFilter:
    """Stateful Nutty Motion Filter for n joints, stepped once per output sample.

    Not thread-safe by itself: one thread steps it (the robot bridge's output thread).

    Args:
        lower_rad: Lower position limits P_min [rad], shape (n,).
        upper_rad: Upper position limits P_max [rad], shape (n,), each > lower.
        params: FilterParams or a preset name (one set for all joints), or a sequence
            of n of those (per-joint limits and character, as §3.7 allows).
        rate_hz: Output rate R [Hz]; Δt = 1/R.
        initial_rad: Initial positions x(0) [rad], shape (n,); clamped into the limits
            (default: the middle of each joint's range).
    """

    def __init__(
        self,
        lower_rad: ArrayLike,
        upper_rad: ArrayLike,
        params: ParamsLike = DEFAULT_PRESET,
        rate_hz: float = DEFAULT_RATE_HZ,
        initial_rad: ArrayLike | None = None,
    ) -> None:
        lower = np.array(lower_rad, dtype=np.float64).reshape(-1)
        upper = np.array(upper_rad, dtype=np.float64).reshape(-1)
        if lower.shape != upper.shape or lower.size == 0:
            raise FilterError(
                f"lower and upper limits must have the same shape (n,), got {lower.shape} and {upper.shape}"
            )
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
            raise FilterError("position limits must be finite")
        bad = np.flatnonzero(~(upper > lower))
        if bad.size:
            j = int(bad[0])
            raise FilterError(
                f"joint {j}: upper limit {upper[j]!r} rad must be greater than lower limit {lower[j]!r} rad"
            )
        per_joint = per_joint_params(params, lower.size)
        rate = float(rate_hz)
        if not math.isfinite(rate) or rate <= 0.0:
            raise FilterError(f"rate_hz must be a finite number > 0, got {rate_hz!r}")
        lower.flags.writeable = False
        upper.flags.writeable = False
        self._lower, self._upper = lower, upper
        self._half = (upper - lower) * 0.5
        self._params: FilterParams | tuple[FilterParams, ...] = (
            per_joint[0] if isinstance(params, (str, FilterParams)) else tuple(per_joint)
        )
        self._p = _ParamArrays(*(np.array([getattr(q, f) for q in per_joint]) for f in _ParamArrays._fields))
        self._rate = rate
        self._dt = 1.0 / rate
        self.reset(lower + self._half if initial_rad is None else initial_rad)

    @property
    def params(self) -> FilterParams | tuple[FilterParams, ...]:
        """The FilterParams given (a tuple of n if they were given per joint)."""
        return self._params

    @property
    def max_velocity(self) -> FloatArray:
        """Per-joint velocity bounds [rad/s], shape (n,)."""
        return self._p.max_velocity.copy()

    @property
    def rate_hz(self) -> float:
        """Output rate R [Hz]."""
        return self._rate

    @property
    def dt(self) -> float:
        """Time-step Δt = 1/R [s]."""
        return self._dt

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return int(self._lower.size)

    @property
    def lower(self) -> FloatArray:
        """Lower position limits P_min [rad], shape (n,), read-only."""
        return self._lower

    @property
    def upper(self) -> FloatArray:
        """Upper position limits P_max [rad], shape (n,), read-only."""
        return self._upper

    @property
    def position(self) -> FloatArray:
        """Current output positions [rad], shape (n,) (a copy)."""
        return self._x.copy()

    @property
    def velocity(self) -> FloatArray:
        """Current output velocities [rad/s], shape (n,) (a copy)."""
        return self._v.copy()

    @property
    def acceleration(self) -> FloatArray:
        """Current output accelerations [rad/s²], shape (n,) (a copy)."""
        return self._a.copy()

    def stopping_point(self) -> FloatArray:
        """Where each joint stops if it brakes now at ``braking_fraction · max_acceleration``.

        Returns:
            Positions [rad], shape (n,), clamped into the limits: ``x + v|v| / (2 a_brake)``.
        """
        decel = self._p.braking_fraction * self._p.max_acceleration
        out: FloatArray = np.clip(self._x + self._v * np.abs(self._v) / (2.0 * decel), self._lower, self._upper)
        return out

    def reset(self, position_rad: ArrayLike) -> None:
        """Jump to ``position_rad`` [rad], shape (n,), at rest (velocity, acceleration 0)."""
        x = self._vector(position_rad, "position")
        self._x = np.clip(x, self._lower, self._upper)
        self._v = np.zeros_like(self._x)
        self._a = np.zeros_like(self._x)

    def _vector(self, values: ArrayLike, what: str) -> FloatArray:
        """``values`` as a finite float64 copy of shape (n,) (FilterError naming ``what``)."""
        arr = np.array(values, dtype=np.float64).reshape(-1)
        if arr.shape != self._lower.shape:
            raise FilterError(f"{what} must have shape ({self._lower.size},), got {np.shape(values)}")
        if not np.all(np.isfinite(arr)):
            raise FilterError(f"{what} must be finite, got {arr.tolist()}")
        return arr

    def step(self, setpoint_rad: ArrayLike) -> FloatArray:
        """Advance one sample toward ``setpoint_rad`` [rad], shape (n,).

        Returns:
            The new output positions [rad], shape (n,), always inside [lower, upper].
        """
        p = self._p
        dt = self._dt
        soft = p.soft_limits
        s = np.clip(self._vector(setpoint_rad, "setpoint"), self._lower, self._upper)
        x, v0, a0 = self._x, self._v, self._a

        v_s = (s - x) / dt  # Eq. 23: induced velocity ẋ(t_i) from the set-point
        # Eq. 23, Ω: slow velocity that heads toward the nearer limit by 1 − u^(2β)
        u = (x - self._lower - self._half) / self._half
        toward = ((u > 0.0) & (v_s > 0.0)) | ((u < 0.0) & (v_s < 0.0))
        omega = 1.0 - np.power(np.minimum(np.abs(u), 1.0), 2.0 * p.beta)
        v_s = np.where(toward, v_s * omega, v_s)

        v_des = _limit(stabilizer(v_s, p.smoothness, p.responsiveness), p.max_velocity, soft)  # Eq. 23, H
        a_des = _limit((v_des - v0) / dt, p.max_acceleration, soft)
        jerk = _limit((a_des - a0) / dt, p.max_jerk, soft)  # Eq. 23, ξ
        a1 = a0 + jerk * dt  # between a0 and a_des: inside the acceleration bound (ψ)
        v1 = np.clip(v0 + a1 * dt, -p.max_velocity, p.max_velocity)

        # braking cap: always able to stop before a limit (see _brake_cap)
        decel = p.braking_fraction * p.max_acceleration
        v1 = np.minimum(v1, _brake_cap(self._upper - x, decel, dt))
        v1 = np.maximum(v1, -_brake_cap(x - self._lower, decel, dt))

        x1 = np.clip(x + v1 * dt, self._lower, self._upper)  # Eq. 23, χ (+ last-resort clamp)
        v1 = (x1 - x) / dt
        self._a = (v1 - v0) / dt
        self._v = v1
        self._x = x1
        out: FloatArray = x1.copy()
        return out


def filter_trajectory(
    setpoints_rad: ArrayLike,
    lower_rad: ArrayLike,
    upper_rad: ArrayLike,
    params: ParamsLike = DEFAULT_PRESET,
    rate_hz: float = DEFAULT_RATE_HZ,
    initial_rad: ArrayLike | None = None,
) -> FloatArray:
    """Filter a whole set-point sequence sampled at ``rate_hz``.

    The filter alone. Solving a track *and* filtering it is ``erik.sequence.solve_sequence``
    (or its ``Stepper``), the one warm-start + filter loop, whose filtered angles equal this
    function of its solutions bit for bit and which also reports the filter's deviation
    and the filtered errors (docs/motion.md).

    Args:
        setpoints_rad: Set-points [rad], shape (F, n), one row per output sample.
        lower_rad, upper_rad: Position limits [rad], shape (n,).
        params: FilterParams, a preset name, or a sequence of n of those.
        rate_hz: Sample rate of both input and output [Hz].
        initial_rad: Start positions [rad], shape (n,); default: the first set-point.
    Returns:
        Filtered positions [rad], shape (F, n), every value inside the limits.
    """
    sp = np.asarray(setpoints_rad, dtype=np.float64)
    if sp.ndim != 2:
        raise FilterError(f"setpoints must have shape (F, n), got {sp.shape}")
    if sp.shape[0] == 0:
        return np.zeros_like(sp)
    filt = MotionFilter(lower_rad, upper_rad, params, rate_hz, sp[0] if initial_rad is None else initial_rad)
    out = np.empty_like(sp)
    for i in range(sp.shape[0]):
        out[i] = filt.step(sp[i])
    return out
