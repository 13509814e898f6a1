"""The bridge's counters, as a frozen snapshot (``Bridge.stats``, ``Bridge.stop``), and its filter deviation.

**The filter's deviation** (issue 14 item 5): the bridge keeps its own output filter
(paper §3.7; docs/motion.md, "The filter report"), so the frames it sends lag behind the
requests and may never reach them when the animation is faster than the filter allows.
``DeviationMeter`` measures by how much, per output sample::

    deviation = max_k |x_k − r_k|      [deg]

``x`` is the motion filter's output in the frame sent (before the device's rounding), ``r``
the request the filter was stepping toward at that tick: the pose last submitted, clamped
to the joint limits (for ``erik stream``: the animation frame the player is on). Only
samples that follow a submitted request are compared — not the move to the first pose
before ``submit`` (the start set-point), not a hold (no request for ``hold_timeout_s``),
not the move to rest in ``stop``. During an eased start the eased set-point lags the
request; the request is compared (the ease is one more reason the robot is not there).
The dry run (``dry_run_deviation``) compares every tick with the schedule's frame, as the
live run does. Wording: docs/robot.md, "What the filter did".
"""

from __future__ import annotations

import dataclasses
import math
import threading
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from .._types import ArrayLike, FloatArray
from ..errors import ParameterError
from ..joint_model import joint_distance
from .calibration import Calibration
from .output import Ease, FrameCallback, OutputLoop, Shared

__all__ = [
    "COUNTERS",
    "DEFAULT_DEVIATION_BOUND_DEG",
    "BridgeStats",
    "DeviationMeter",
    "FilterDeviation",
    "RecordingEase",
    "RequestFollower",
    "dry_run_deviation",
]

#: The default bound [deg] of ``FilterDeviation``: a frame whose filtered pose is farther than
#: this from its request is counted (``over_bound``), and ``erik stream`` warns.
DEFAULT_DEVIATION_BOUND_DEG = 5.0

#: The event counters a Bridge keeps (each one a field of BridgeStats).
COUNTERS: tuple[str, ...] = (
    "frames_sent",
    "frames_acked",
    "frames_dropped_stale",
    "ticks_skipped",
    "submitted",
    "holds",
    "stalls_detected",
    "write_timeouts",
    "write_errors",
    "reconnects",
)


@dataclasses.dataclass(frozen=True)
class FilterDeviation:
    """How far the frames sent were from the poses requested (``DeviationMeter``, docs/robot.md).

    Per compared frame, the deviation is ``max_k |filtered_k − requested_k|`` [deg]: the
    motion filter's output in the frame sent against the submitted request it was stepping
    toward (clamped to the joint limits). The start move, holds and the move to rest are
    not compared.

    Attributes:
        frames: Frames compared.
        mean_deg: Mean deviation [deg] (0 with no frame).
        max_deg: Largest deviation [deg].
        max_t_s: When the largest one was sent [s since ``start``; dry run: output time].
        max_joint: The joint it was on ("" with no frame).
        bound_deg: The bound [deg] frames were compared with.
        over_bound: Frames deviating more than ``bound_deg``.
    """

    frames: int = 0
    mean_deg: float = 0.0
    max_deg: float = 0.0
    max_t_s: float = 0.0
    max_joint: str = ""
    bound_deg: float = DEFAULT_DEVIATION_BOUND_DEG
    over_bound: int = 0


@dataclasses.dataclass(frozen=True)
class BridgeStats:
    """A snapshot of the bridge's counters (since the last ``start``).

    Attributes:
        frames_sent: Frames written completely to the port (or given to ``on_frame``
            without a port). A write that failed or timed out is not counted.
        frames_acked: Frames the device acknowledged having applied (``flow_mode`` "ack")
            or that left the port's output queue ("queue"); 0 in "none" mode.
        frames_dropped_stale: Output ticks whose frame was not sent because the device had
            not taken the previous one (or was stalled), plus frames flushed unsent from the
            port's output queue: frames that would have arrived late.
        ticks_skipped: Output ticks skipped because the loop itself was late (a busy machine).
        submitted: Requests received by ``submit``.
        clamped_requests: Requested joint values outside the joint limits (clamped).
        clamped_requests_per_joint: Same, per joint (calibration order).
        clamped_commands: Device commands clamped to the servo limits.
        clamped_commands_per_joint: Same, per joint.
        holds: Times the hold timeout fired (robot held its pose).
        stalls_detected: Times the device stopped taking frames while the port stayed open
            (an answer overdue by ``stall_timeout_s``, or a write timeout). Never a reconnect.
        write_timeouts: Writes that timed out with the port open (counted in a stall, not as lost).
        write_errors: Writes that failed because the port faulted (it is closed and reopened).
        reconnects: Successful re-openings of the port after it really closed or failed.
        connected: Whether the port is open now.
        achieved_rate_hz: Frames sent per second since ``start`` [Hz] (0 before).
        latency_mean_s: Mean time from writing a frame to the device taking it [s]
            (acknowledged, or out of the port's queue; 0 when nothing tells).
        latency_max_s: Largest such time [s].
        flow_mode: How the bridge knows what the device has taken: "ack" (the device's
            answers), "queue" (the port's ``out_waiting``) or "none" (nothing: frames count
            as taken when written).
        start_pose: Where the first frame started from: "read" (the device's present
            position), "continued" (the last pose this process commanded on this port),
            "assumed rest" (nothing known: eased from rest at a slow velocity cap) or
            "none" (no port).
        start_note: One readable line saying the same, for a CLI to print.
        stop_timed_out: ``stop(rest=True)`` gave up before the rest pose was reached.
        filter_deviation: How far the frames sent were from the requests (``FilterDeviation``;
            ``filter_deviation_mean_deg``, ``filter_deviation_max_deg`` and
            ``filter_deviation_frames`` read it).
    """

    frames_sent: int = 0
    frames_acked: int = 0
    frames_dropped_stale: int = 0
    ticks_skipped: int = 0
    submitted: int = 0
    clamped_requests: int = 0
    clamped_requests_per_joint: tuple[int, ...] = ()
    clamped_commands: int = 0
    clamped_commands_per_joint: tuple[int, ...] = ()
    holds: int = 0
    stalls_detected: int = 0
    write_timeouts: int = 0
    write_errors: int = 0
    reconnects: int = 0
    connected: bool = False
    achieved_rate_hz: float = 0.0
    latency_mean_s: float = 0.0
    latency_max_s: float = 0.0
    flow_mode: str = "none"
    start_pose: str = "none"
    start_note: str = ""
    stop_timed_out: bool = False
    filter_deviation: FilterDeviation = FilterDeviation()

    @property
    def filter_deviation_mean_deg(self) -> float:
        """Mean deviation of the compared frames from their requests [deg]."""
        return self.filter_deviation.mean_deg

    @property
    def filter_deviation_max_deg(self) -> float:
        """Largest deviation of a compared frame from its request [deg]."""
        return self.filter_deviation.max_deg

    @property
    def filter_deviation_frames(self) -> int:
        """Frames compared with their requests."""
        return self.filter_deviation.frames

    @classmethod
    def from_counters(
        cls,
        counts: Mapping[str, int],
        clamped_requests: Iterable[int],
        clamped_commands: Iterable[int],
        connected: bool,
        elapsed_s: float,
        **extra: object,
    ) -> BridgeStats:
        """The snapshot of raw counters.

        Args:
            counts: One count per name of ``COUNTERS``.
            clamped_requests, clamped_commands: Per-joint counts, shape (n,).
            connected: Whether the port is open.
            elapsed_s: Time since ``start`` [s] (0 before it).
            extra: The other fields by name (latency, flow mode, start pose, …).
        """
        req = tuple(int(x) for x in clamped_requests)
        cmd = tuple(int(x) for x in clamped_commands)
        rate = counts["frames_sent"] / elapsed_s if elapsed_s > 0 else 0.0
        fields: dict[str, Any] = {name: int(counts[name]) for name in COUNTERS}
        fields.update(extra)
        return cls(
            clamped_requests=sum(req),
            clamped_requests_per_joint=req,
            clamped_commands=sum(cmd),
            clamped_commands_per_joint=cmd,
            connected=connected,
            achieved_rate_hz=rate,
            **fields,
        )


class DeviationMeter:
    """Running mean and max of the per-sample deviation [deg]; thread-safe (one lock).

    Args:
        joint_names: The calibration's joint names (the worst joint is named by them).
        bound_deg: Frames deviating more than this [deg] are counted (> 0, finite).
    Raises:
        ParameterError: a bound that is not a finite number > 0.
    """

    def __init__(
        self,
        joint_names: Sequence[str],
        bound_deg: float = DEFAULT_DEVIATION_BOUND_DEG,
        lower_rad: ArrayLike | None = None,
        upper_rad: ArrayLike | None = None,
    ) -> None:
        bound = float(bound_deg)
        #: The joints' limits [rad], to measure a full turn the short way round (None: as written).
        self._limits = None
        if lower_rad is not None and upper_rad is not None:
            self._limits = (np.asarray(lower_rad, dtype=np.float64), np.asarray(upper_rad, dtype=np.float64))
        if not (math.isfinite(bound) and bound > 0.0):
            raise ParameterError(f"deviation_bound_deg must be a finite number of degrees > 0, got {bound_deg!r}")
        self.joint_names = tuple(joint_names)
        self.bound_deg = bound
        self._lock = threading.Lock()
        self.reset()

    def reset(self) -> None:
        """Forget every sample (a new ``Bridge.start``)."""
        with self._lock:
            self._n = 0
            self._sum = 0.0
            self._max = 0.0
            self._max_t = 0.0
            self._max_joint = -1
            self._over = 0

    def add(self, t_s: float, filtered_rad: ArrayLike, requested_rad: ArrayLike) -> float:
        """Count one sample at ``t_s`` [s]: filtered and requested poses [rad] (n,); returns its deviation [deg]."""
        if self._limits is not None:  # a full turn waiting at its limit for a pose just across the seam
            d = joint_distance(self._limits[0], self._limits[1], filtered_rad, requested_rad)
        else:
            d = np.abs(np.asarray(filtered_rad, dtype=np.float64) - np.asarray(requested_rad, dtype=np.float64))
        k = int(np.argmax(d)) if d.size else -1
        dev = math.degrees(float(d[k])) if d.size else 0.0
        with self._lock:
            self._n += 1
            self._sum += dev
            if dev > self._max or self._n == 1:
                self._max, self._max_t, self._max_joint = dev, float(t_s), k
            self._over += dev > self.bound_deg
        return dev

    def snapshot(self) -> FilterDeviation:
        """The figures so far (a frozen value)."""
        with self._lock:
            n = self._n
            joint = self.joint_names[self._max_joint] if 0 <= self._max_joint < len(self.joint_names) else ""
            return FilterDeviation(
                frames=n,
                mean_deg=self._sum / n if n else 0.0,
                max_deg=self._max,
                max_t_s=self._max_t,
                max_joint=joint,
                bound_deg=self.bound_deg,
                over_bound=self._over,
            )


@dataclasses.dataclass
class RecordingEase(Ease):
    """An ``Ease`` that remembers the set-point it was given (the request) on each tick it eases.

    ``request``: the set-point [rad] (n,) the last ``apply`` was given (None before).
    """

    request: FloatArray | None = None

    def apply(self, setpoint: FloatArray, now_s: float, dt_s: float) -> FloatArray:
        """As ``Ease.apply``; keeps ``setpoint`` as ``request``."""
        self.request = setpoint
        return super().apply(setpoint, now_s, dt_s)


class RequestFollower:
    """The bridge's ``on_frame``: measures each frame sent against its request, then calls the user's callback.

    Runs on the output thread right after a frame was written (``OutputLoop._send``), so
    the loop's state is that of the tick the frame was made in: the set-point the filter
    stepped toward is ``FramePipeline.last_setpoint`` (the request itself, the same
    object, when the loop follows it; the eased point during an eased start, whose
    request ``RecordingEase`` kept).

    Args:
        meter: Where the samples go.
        shared: The bridge's shared state (``stopping``: the move to rest).
        start_request: The start set-point object (``Bridge.start``'s ``initial_rad`` or
            start pose): not a submitted request, never compared.
        on_frame: The user's callback, or None.
    Attributes:
        loop: The OutputLoop (set once it is built).
    """

    def __init__(
        self, meter: DeviationMeter, shared: Shared, start_request: object, on_frame: FrameCallback | None
    ) -> None:
        self.meter = meter
        self.shared = shared
        self.start_request = start_request
        self.on_frame = on_frame
        self.loop: OutputLoop | None = None

    def requested(self) -> FloatArray | None:
        """The submitted request the last frame was made toward [rad] (n,), or None (start, hold, rest)."""
        loop = self.loop
        if loop is None or loop.holding:
            return None
        with self.shared.lock:
            if self.shared.stopping:
                return None
        setpoint = loop.pipe.last_setpoint
        ease = loop.ease
        if isinstance(ease, RecordingEase) and setpoint is ease.point and ease.request is not None:
            setpoint = ease.request  # eased this tick: compare with what was asked for
        if setpoint is None or setpoint is self.start_request:
            return None
        return setpoint

    def __call__(self, t_s: float, positions_rad: FloatArray, device: FloatArray, frame: bytes) -> None:
        request = self.requested()
        if request is not None:
            self.meter.add(t_s, positions_rad, request)
        if self.on_frame is not None:
            self.on_frame(t_s, positions_rad, device, frame)


def dry_run_deviation(
    calibration: Calibration,
    times_s: ArrayLike,
    positions_rad: ArrayLike,
    schedule_times_s: ArrayLike,
    schedule_angles_rad: ArrayLike,
    bound_deg: float = DEFAULT_DEVIATION_BOUND_DEG,
) -> FilterDeviation:
    """The deviation of a dry run (``erik.robot.player.dry_run``) from its schedule, as a live run measures it.

    Tick k's request is the schedule's latest frame at or before ``times_s[k]`` (what
    ``simulate`` steps toward), clamped to the joint limits.

    Args:
        calibration: The robot (joint names and limits).
        times_s: Output times [s], shape (K,) (``DryRun.times_s``).
        positions_rad: Filtered positions [rad], shape (K, n) (``DryRun.positions_rad``).
        schedule_times_s, schedule_angles_rad: The schedule played (``dry_run_schedule``),
            shapes (F,) [s] and (F, n) [rad].
        bound_deg: As for ``DeviationMeter``.
    """
    meter = DeviationMeter(calibration.joint_names, bound_deg, calibration.lower_rad, calibration.upper_rad)
    t = np.asarray(times_s, dtype=np.float64).reshape(-1)
    x = np.asarray(positions_rad, dtype=np.float64)
    st = np.asarray(schedule_times_s, dtype=np.float64).reshape(-1)
    sa = np.asarray(schedule_angles_rad, dtype=np.float64)
    if st.size == 0:
        return meter.snapshot()
    st = st - st[0]  # simulate times the schedule from its first frame
    lo, hi = calibration.lower_rad, calibration.upper_rad
    idx = np.clip(np.searchsorted(st, t + 1e-12, side="right") - 1, 0, st.size - 1)
    for k in range(t.size):
        meter.add(float(t[k]), x[k], np.clip(sa[idx[k]], lo, hi))
    return meter.snapshot()
