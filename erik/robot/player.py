"""Play a recorded joint animation through a Bridge, or simulate the frames offline.

The player stands in for the solver of paper §3.7: it submits the animation's frames at
their own times (24 fps, 30 fps, whatever the file has), while the bridge's output
thread filters and sends at its own fixed rate.

- ``load_animation``: a robot CSV or USD joint animation; ``load_stream`` also loads the
  calibration, puts the joints in its order and refuses angles measured from another
  zero than the servos' (erik.robot.calibration_zero), all before a port is opened.
- ``play``: submit the frames to a started Bridge (erik.robot.session runs a whole live
  run around it).
- ``simulate``: the frames a Bridge would send, offline; ``dry_run``: the same for the
  schedule ``play`` follows with loops and speed, returned as a ``DryRun``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable, Generator
from typing import NamedTuple

import numpy as np

from .._types import ArrayLike, BoolArray, FloatArray, IntArray
from ..errors import FileFormatError, ParameterError
from ..io.formats import CSV_SUFFIXES, USD_READ_SUFFIXES, describe, is_csv, is_usd, suffix_of
from ..motion_filter import DEFAULT_PRESET, DEFAULT_RATE_HZ, get_preset
from ..rig_model import Rig
from .bridge import Bridge
from .calibration import Calibration
from .calibration_file import load_calibration
from .calibration_zero import StreamZero, check_stream_zero
from .pipeline import FilterSpec, FramePipeline, ProtocolSpec
from .protocols import Protocol, make_protocol

__all__ = [
    "DryRun",
    "Schedule",
    "StreamInput",
    "dry_run",
    "dry_run_schedule",
    "load_animation",
    "load_stream",
    "play",
    "simulate",
]


def load_animation(path: str | os.PathLike[str]) -> tuple[tuple[str, ...], FloatArray, FloatArray]:
    """Read an animation file: robot CSV (erik.io.robot_csv) or USD (erik.io.usd).

    Returns:
        (joint_names, times_s shape (F,) [s], angles_rad shape (F, n) [rad]).
    Raises:
        FileFormatError: unknown suffix or malformed file; ErikError from the USD reader.
    """
    p = os.fspath(path)
    if is_csv(p):
        from ..io.robot_csv import read_robot_csv

        return read_robot_csv(p)
    if is_usd(p):
        try:
            from ..io.usd import read_joint_animation
        except ImportError as exc:
            raise FileFormatError(p, "", f"reading USD needs OpenUSD (pip install 'erik[usd]'): {exc}") from None
        anim = read_joint_animation(p)
        return (
            tuple(anim.joint_names),
            np.asarray(anim.times_s, dtype=np.float64),
            np.asarray(anim.angles_rad, dtype=np.float64),
        )
    suffix = suffix_of(p)
    raise FileFormatError(
        p,
        "",
        f"unknown animation format {suffix or '(no suffix)'!r}; "
        f"use {describe(CSV_SUFFIXES)} or {describe(USD_READ_SUFFIXES)}",
    )


@dataclasses.dataclass(frozen=True)
class StreamInput:
    """An animation ready for a robot: its joints in calibration order.

    Attributes:
        calibration: The robot.
        protocol: The wire protocol's encoder.
        times_s: Frame times [s], shape (F,), strictly increasing.
        angles_rad: Joint angles [rad], shape (F, n), calibration order.
        unused_joints: Animation joints without calibration (not sent).
        zero: The angle zero played against (``digest`` None: not recorded).
    """

    calibration: Calibration
    protocol: Protocol
    times_s: FloatArray
    angles_rad: FloatArray
    unused_joints: tuple[str, ...]
    zero: StreamZero = StreamZero(None)

    @property
    def n_frames(self) -> int:
        """Number of animation frames F."""
        return len(self.times_s)

    @property
    def duration_s(self) -> float:
        """Time from the first to the last frame [s]."""
        return float(self.times_s[-1] - self.times_s[0])


def load_stream(
    animation: str | os.PathLike[str],
    calibration: Calibration | str | os.PathLike[str],
    protocol: str = "ascii",
    filter_params: FilterSpec = DEFAULT_PRESET,
    *,
    rig: Rig | None = None,
    rig_source: str = "",
) -> StreamInput:
    """Load a calibration (unless given one) and an animation, and pick the robot's joints.

    Args:
        animation: A robot CSV or USD joint animation (``load_animation``).
        calibration: A Calibration or the path of its TOML file.
        protocol: The wire protocol's name (checked against the calibration).
        filter_params: Checked now when it is a preset name (an unknown name lists the presets).
        rig: A rig to check the animation's recorded zero and the calibration's ``rig_zero``
            against (``check_stream_zero``), or None; ``rig_source`` names it in messages.
    Raises:
        CalibrationError, ProtocolError, FilterError, FileFormatError: in that order of
        checking; then a zero that differs (``check_stream_zero``: CalibrationError or
        FileFormatError, one line naming the joint and the shift where known).
    """
    cal = calibration if isinstance(calibration, Calibration) else load_calibration(calibration)
    cal.check_protocol(protocol)  # e.g. no Maestro pulse below 64 µs (a target of 0 = no pulses)
    proto = make_protocol(protocol, cal)
    if isinstance(filter_params, str):
        get_preset(filter_params)  # an unknown name: one-line error listing the presets
    names, times, angles = load_animation(animation)
    angles = cal.reorder(names, angles)
    unused = tuple(n for n in names if n not in cal.joint_names)
    zero = check_stream_zero(animation, cal, rig, rig_source=rig_source)  # never a shifted zero to a servo
    return StreamInput(cal, proto, times, angles, unused, zero)


def _check(times_s: ArrayLike, angles_rad: ArrayLike, n: int) -> tuple[FloatArray, FloatArray]:
    t = np.asarray(times_s, dtype=np.float64).reshape(-1)
    a = np.asarray(angles_rad, dtype=np.float64)
    if a.ndim != 2 or a.shape != (t.size, n):
        raise ParameterError(f"animation must have shape (F, {n}) matching {t.size} times, got {a.shape}")
    if t.size == 0:
        raise ParameterError("animation has no frames")
    if t.size > 1 and not np.all(np.diff(t) > 0):
        raise ParameterError("animation times must strictly increase")
    return t - t[0], a


#: Longest sleep [s] between two checks of ``should_stop`` (a signal is acted on within it).
_POLL_S = 0.02


def _sleep_until(deadline: float, should_stop: Callable[[], bool] | None) -> bool:
    """Sleep until ``time.monotonic()`` reaches ``deadline`` [s]; False if ``should_stop`` said stop first."""
    while True:
        remaining = deadline - time.monotonic()
        if should_stop is not None and should_stop():
            return False
        if remaining <= 0:
            return True
        time.sleep(remaining if should_stop is None else min(remaining, _POLL_S))


def protocol_name(protocol: ProtocolSpec) -> str:
    """The wire protocol's name, for a name or a Protocol instance."""
    return protocol if isinstance(protocol, str) else protocol.name


def _check_playback(speed: float, loops: int) -> None:
    if not (math.isfinite(speed) and speed > 0):
        raise ParameterError(f"speed must be > 0, got {speed!r}")
    if loops < 1:
        raise ParameterError(f"loops must be >= 1, got {loops!r}")


def play(
    bridge: Bridge,
    times_s: ArrayLike,
    angles_rad: ArrayLike,
    *,
    speed: float = 1.0,
    loops: int = 1,
    on_progress: Callable[[int, int, int], object] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> int:
    """Submit each frame to ``bridge`` at its own time (blocking; call after ``start``).

    Args:
        bridge: A started Bridge.
        times_s: Frame times [s], shape (F,), strictly increasing.
        angles_rad: Joint angles [rad], shape (F, n), calibration order.
        speed: Playback speed factor (> 0).
        loops: Times to play the animation (≥ 1).
        on_progress: Optional ``callback(frame_index, n_frames, loop_index)``.
        should_stop: Optional ``callable() -> bool``, checked before each frame and at
            least every 20 ms while waiting (a signal handler's flag is acted on at once).
    Returns:
        Number of frames submitted (fewer when ``should_stop`` stopped it).
    """
    _check_playback(speed, loops)
    t, a = _check(times_s, angles_rad, bridge.calibration.n_joints)
    sent = 0
    for loop in range(loops):
        t0 = time.monotonic()
        for i in range(t.size):
            if not _sleep_until(t0 + t[i] / speed, should_stop):
                return sent
            bridge.submit(a[i])
            sent += 1
            if bridge.error is not None:
                raise bridge.error
            if on_progress is not None:
                on_progress(i, t.size, loop)
        # hold the last frame for one frame interval so it is reached, not cut short
        if t.size > 1 and not _sleep_until(time.monotonic() + float(t[-1] - t[-2]) / speed, should_stop):
            return sent
    return sent


def simulate(
    calibration: Calibration,
    protocol: ProtocolSpec,
    times_s: ArrayLike,
    angles_rad: ArrayLike,
    rate_hz: float = DEFAULT_RATE_HZ,
    filter_params: FilterSpec = DEFAULT_PRESET,
    *,
    settle_s: float = 0.0,
) -> Generator[tuple[float, FloatArray, FloatArray, bytes, BoolArray], None, IntArray]:
    """The frames a Bridge would send for this animation, computed offline (no clock, no port).

    The set-point at output time ``k/rate_hz`` is the latest animation frame at or before
    it (what ``play`` submits); the first output is the first frame's pose. ``dry_run``
    collects these frames into one value.

    Args:
        calibration, protocol: As for Bridge.
        times_s, angles_rad: The animation, shapes (F,) [s] and (F, n) [rad], calibration order.
        rate_hz: Output rate [Hz].
        filter_params: FilterParams or preset name.
        settle_s: Extra time [s] after the last frame (holding it).
    Yields:
        (t_s, positions_rad (n,), device (n,), frame bytes, clamped_request_mask (n,)).
    Returns (via ``StopIteration.value``): per-joint counts of clamped device commands.
    """
    n = calibration.n_joints
    calibration.check_protocol(protocol_name(protocol))
    t, a = _check(times_s, angles_rad, n)
    first, _ = calibration.clamp_angles(a[0])
    pipe = FramePipeline(calibration, protocol, rate_hz, filter_params, initial_rad=first)
    n_out = int(math.floor((t[-1] + max(0.0, settle_s)) * rate_hz + 1e-9)) + 1
    idx = 0
    for k in range(n_out):
        tk = k / rate_hz
        while idx + 1 < t.size and t[idx + 1] <= tk + 1e-12:
            idx += 1
        setpoint, mask = calibration.clamp_angles(a[idx])
        x, device, frame = pipe.step(setpoint)
        yield tk, x, device, frame, mask
    return pipe.clamped_commands.copy()


class Schedule(NamedTuple):
    """Set-points at their submission times: times_s [s] shape (F·loops,), angles_rad [rad] shape (F·loops, n)."""

    times_s: FloatArray
    angles_rad: FloatArray


def dry_run_schedule(times_s: ArrayLike, angles_rad: ArrayLike, speed: float = 1.0, loops: int = 1) -> Schedule:
    """The schedule ``play`` follows: each loop holds its last frame one frame interval, ``speed`` scales time.

    Times start at 0 (the first frame), as in ``play``. A single-frame animation is one
    set-point however many loops: ``play`` submits it again at the same instant, which
    changes nothing (and a schedule with equal times would be refused).

    Args:
        times_s: Frame times [s], shape (F,).
        angles_rad: Joint angles [rad], shape (F, n).
        speed: Playback speed factor (> 0).
        loops: Times the animation is played (≥ 1).
    """
    _check_playback(speed, loops)
    times = np.asarray(times_s, dtype=np.float64).reshape(-1)
    angles = np.asarray(angles_rad, dtype=np.float64)
    if times.size == 0:
        return Schedule(times, angles)  # simulate refuses it with its own message
    times = times - times[0]  # play times each loop from its first frame
    if times.size == 1:
        return Schedule(times / speed, angles)
    hold = float(times[-1] - times[-2])
    period = float(times[-1]) + hold
    sched_t = np.concatenate([(loop * period + times) / speed for loop in range(loops)])
    sched_a = np.concatenate([angles] * loops)
    return Schedule(sched_t, sched_a)


@dataclasses.dataclass(frozen=True)
class DryRun:
    """The frames a live run would send, computed offline (``dry_run``).

    Attributes:
        times_s: Output time of each frame [s], length K (``k / rate_hz``).
        frames: The encoded frames, length K.
        positions_rad: Filtered joint positions [rad], shape (K, n).
        device: Device commands [device units], shape (K, n).
        clamped_requests_per_joint: Set-points outside the joint limits (clamped), per joint.
        clamped_commands_per_joint: Device commands clamped to the servo limits, per joint.
    """

    times_s: tuple[float, ...]
    frames: tuple[bytes, ...]
    positions_rad: FloatArray
    device: FloatArray
    clamped_requests_per_joint: tuple[int, ...]
    clamped_commands_per_joint: tuple[int, ...]


def dry_run(
    calibration: Calibration,
    protocol: ProtocolSpec,
    times_s: ArrayLike,
    angles_rad: ArrayLike,
    rate_hz: float = DEFAULT_RATE_HZ,
    filter_params: FilterSpec = DEFAULT_PRESET,
    *,
    speed: float = 1.0,
    loops: int = 1,
) -> DryRun:
    """``simulate`` over the schedule ``play`` would follow (``dry_run_schedule``): every frame, as a value.

    Args:
        calibration, protocol: As for Bridge.
        times_s, angles_rad: The animation, shapes (F,) [s] and (F, n) [rad], calibration order.
        rate_hz: Output rate [Hz].
        filter_params: FilterParams or preset name, or one per joint.
        speed: Playback speed factor (> 0).
        loops: Times the animation is played (≥ 1).
    """
    sched = dry_run_schedule(times_s, angles_rad, speed, loops)
    gen = simulate(calibration, protocol, sched.times_s, sched.angles_rad, rate_hz, filter_params)
    times: list[float] = []
    frames: list[bytes] = []
    positions: list[FloatArray] = []
    devices: list[FloatArray] = []
    clamped = np.zeros(calibration.n_joints, dtype=np.int64)
    while True:
        try:
            t, x, dev, frame, mask = next(gen)
        except StopIteration as stop:
            commands = stop.value
            break
        times.append(t)
        frames.append(frame)
        positions.append(x)
        devices.append(dev)
        clamped += mask
    n = calibration.n_joints
    return DryRun(
        times_s=tuple(times),
        frames=tuple(frames),
        positions_rad=np.array(positions, dtype=np.float64).reshape(-1, n),
        device=np.array(devices, dtype=np.float64).reshape(-1, n),
        clamped_requests_per_joint=tuple(int(c) for c in clamped),
        clamped_commands_per_joint=tuple(int(c) for c in commands),
    )
