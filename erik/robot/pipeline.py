"""One output sample at a time: motion filter → servo clamp → encoder (paper §3.7).

Shared by ``Bridge`` (its output thread) and the offline dry runs of ``erik.robot.player``,
so a dry run sends exactly the frames a live run would. See docs/robot.md, "Safety,
precisely".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TypeAlias

import numpy as np

from .._types import ArrayLike, FloatArray, IntArray
from ..errors import ParameterError
from ..motion_filter import DEFAULT_PRESET, FilterParams, MotionFilter, per_joint_params
from .calibration import Calibration
from .protocols import Protocol, make_protocol

__all__ = ["FilterSpec", "FramePipeline", "ProtocolSpec", "check_bridge_args", "check_pose"]

#: Motion-filter parameters: FilterParams or a preset name (erik.motion_filter.PRESETS),
#: or one of those per joint, in calibration order.
FilterSpec: TypeAlias = FilterParams | str | Sequence[FilterParams | str]
#: A Protocol instance or a protocol name (erik.robot.protocols.PROTOCOL_NAMES).
ProtocolSpec: TypeAlias = Protocol | str


def check_pose(values: ArrayLike, n: int, what: str) -> FloatArray:
    """``values`` as a finite float vector of ``n`` joint angles [rad], shape (n,).

    Raises:
        ParameterError: another shape, or a non-finite value (``what`` names the input).
    """
    arr = np.array(values, dtype=np.float64).reshape(-1)
    if arr.shape != (n,):
        raise ParameterError(f"{what} must have {n} joint angles [rad], got shape {np.shape(values)}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{what} must be finite, got {arr.tolist()}")
    return arr


def check_bridge_args(
    rate_hz: float,
    hold_timeout_s: float,
    backoff_s: tuple[float, float],
    stall_timeout_s: float | None,
    ease_velocity_deg_s: float,
    ease_s: float,
) -> tuple[float, float, tuple[float, float], float]:
    """``Bridge``'s timing arguments, checked: (rate [Hz], hold [s], back-off (first, max) [s], stall timeout [s]).

    The stall timeout defaults (None) to 4 periods, at least 0.1 s.

    Raises:
        ParameterError: a value out of range (one line naming the argument and its range).
    """
    rate = float(rate_hz)
    if not (math.isfinite(rate) and 1.0 <= rate <= 1000.0):
        raise ParameterError(f"rate_hz must be between 1 and 1000 Hz, got {rate_hz!r}")
    hold = float(hold_timeout_s)
    if not (math.isfinite(hold) and hold > 0.0):
        raise ParameterError(f"hold_timeout_s must be > 0 s, got {hold_timeout_s!r}")
    b0, b1 = (float(b) for b in backoff_s)
    if not (0.0 < b0 <= b1):
        raise ParameterError(f"backoff_s must be (first, maximum) with 0 < first <= maximum, got {backoff_s!r}")
    stall = max(0.1, 4.0 / rate) if stall_timeout_s is None else float(stall_timeout_s)
    if not (math.isfinite(stall) and stall > 0.0):
        raise ParameterError(f"stall_timeout_s must be > 0 s, got {stall_timeout_s!r}")
    if not (ease_velocity_deg_s > 0 and ease_s >= 0 and math.isfinite(ease_s)):
        raise ParameterError(f"ease: velocity must be > 0 °/s, time >= 0 s, got {ease_velocity_deg_s!r}, {ease_s!r}")
    return rate, hold, (b0, b1), stall


class FramePipeline:
    """Filter → clamp → encode, one output sample at a time (shared by Bridge and dry runs).

    Args:
        calibration: The robot.
        protocol: A Protocol or a protocol name.
        rate_hz: Output rate [Hz].
        filter_params: FilterParams or a preset name (erik.motion_filter.PRESETS), or one per
            joint (a sequence in calibration order).
        initial_rad: Start pose [rad], shape (n,); default the rest pose.

    Attributes:
        params: The motion filter's FilterParams per joint, after the calibration's caps.
        filter: The MotionFilter (stepped once per sample).
        seq: Sequence number of the next frame (0…65535, wrapping).
        clamped_commands: Per joint, device commands clamped to the servo limits so far, shape (n,).
        last_setpoint: The set-point [rad] (n,) the last ``step`` was given — the object itself,
            not a copy, so ``erik.robot.stats.RequestFollower`` can tell a submitted request
            from a hold or the start set-point by identity (None before the first step).
    """

    def __init__(
        self,
        calibration: Calibration,
        protocol: ProtocolSpec,
        rate_hz: float,
        filter_params: FilterSpec = DEFAULT_PRESET,
        initial_rad: ArrayLike | None = None,
    ) -> None:
        if not isinstance(calibration, Calibration):
            raise TypeError(f"calibration must be an erik.robot.Calibration, got {type(calibration).__name__}")
        self.calibration = calibration
        self.protocol = protocol if isinstance(protocol, Protocol) else make_protocol(protocol, calibration)
        start = (
            calibration.rest_rad
            if initial_rad is None
            else calibration.clamp_angles(check_pose(initial_rad, calibration.n_joints, "initial pose"))[0]
        )
        per_joint = per_joint_params(filter_params, calibration.n_joints)  # validates, resolves preset names
        # the calibration's per-joint caps (docs/robot.md, max_velocity_deg_s …)
        self.params: tuple[FilterParams, ...] = tuple(
            j.filter_params(q) for j, q in zip(calibration.joints, per_joint, strict=False)
        )
        self.filter = MotionFilter(calibration.lower_rad, calibration.upper_rad, self.params, rate_hz, start)
        self.seq = 0
        n = calibration.n_joints
        self.clamped_commands: IntArray = np.zeros(n, dtype=np.int64)
        self.last_setpoint: FloatArray | None = None

    def step(self, setpoint_rad: ArrayLike) -> tuple[FloatArray, FloatArray, bytes]:
        """One output sample toward ``setpoint_rad`` [rad], shape (n,) (inside the limits).

        Returns:
            (filtered positions [rad] (n,), device commands [device units] (n,), encoded frame bytes).
        """
        self.last_setpoint = setpoint_rad if isinstance(setpoint_rad, np.ndarray) else None
        x = self.filter.step(setpoint_rad)
        device, mask = self.calibration.to_device(x)
        self.clamped_commands += mask
        frame = self.protocol.encode(device, self.seq)
        self.seq = (self.seq + 1) % 65536
        return x, device, frame
