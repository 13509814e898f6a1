"""The serial robot bridge: filtered, clamped servo frames at a fixed rate, on its own thread.

Paper §3.7: the motion filter runs at the animation output rate, decoupled from the
solver, which may be slower or irregular. The bridge does exactly that::

    bridge = Bridge(calibration, "maestro", "/dev/ttyACM0", rate_hz=50)
    bridge.start()                  # opens the port, starts the output thread
    bridge.submit(angles_rad)       # from any thread, any rate; never blocks
    bridge.stop()                   # moves smoothly to the rest pose, closes the port

Thread safety: ``submit``, ``stats``, ``position`` and ``stop`` may be called from any
thread (a Blender timer, a solver thread, a GUI). ``submit`` only stores the newest
request under a lock and returns; the output thread picks up the newest one each tick
(older ones that were never picked up are simply superseded).

Safety, per frame: the requested angles are clamped to the joint limits (each clamped
value is counted, ``stats.clamped_requests``); the motion filter (erik.motion_filter) limits
velocity, acceleration and jerk and never leaves the joint limits; the device command is
clamped again to the servo's own limits (counted in ``stats.clamped_commands``); the
encoder refuses anything that does not fit the wire format. If no request arrives for
``hold_timeout_s`` the set-point becomes the current pose, so the robot eases to a stop
and holds it. If the port fails, the bridge stops sending, retries opening it with
exponential back-off and, on reconnect, continues from the last pose it actually sent
(filter reset to rest there) with one frame per tick — frames that could not be sent
are dropped, never sent late in a burst. When the output loop falls behind (a busy
machine), missed ticks are skipped and counted (``stats.ticks_skipped``), not caught up.

Flow control (erik.robot.flow): at most ``max_in_flight`` frames the device has not
taken (its answers, or the port's queue, tell); a stalled device is told apart from a
lost port (no reconnect while the port is open), probed, and resumed with the newest
frame from the last pose it took. Start (erik.robot.startup): the device's pose is read
where the protocol can, else this process's last pose on the port is continued, else
the start is eased from rest (``stats.start_pose``, ``stats.start_note``).

Parts: erik.robot.pipeline, .output (the loop, ``poll``), .flow, .feedback, .startup, .timing, .port, .stats.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from types import TracebackType

import numpy as np

from .._types import ArrayLike, FloatArray
from ..errors import ParameterError
from ..motion_filter import DEFAULT_PRESET, DEFAULT_RATE_HZ, FilterParams
from .calibration import Calibration
from .feedback import make_feedback
from .flow import FlowControl
from .output import FrameCallback, OutputLoop, Shared
from .pipeline import FilterSpec, FramePipeline, ProtocolSpec, check_bridge_args, check_pose
from .port import PortSpec, SerialLike, check_link_capacity, close_quietly, open_port
from .startup import StartPlan, plan_start, read_pose, remember_pose, remembered_pose
from .stats import COUNTERS, DEFAULT_DEVIATION_BOUND_DEG, BridgeStats, DeviationMeter, RecordingEase, RequestFollower
from .timing import Backoff

__all__ = ["STOP_TIMEOUT_MAX_S", "Bridge", "BridgeStats", "FrameCallback", "FramePipeline"]

log = logging.getLogger("erik.robot")

#: The longest ``stop(rest=True)`` waits for the rest pose by default [s] (``stats.stop_timed_out`` says it gave up).
STOP_TIMEOUT_MAX_S = 30.0
#: Bytes of acknowledgement the bridge may add per frame, for the bandwidth check: Maestro
#: Get Position (2); Dynamixel Ping (10) plus its status packet (14) on the half-duplex bus.
_ACK_BYTES = {"maestro": 2, "dynamixel": 24}


class Bridge:
    """Streams joint angles to a servo controller at a fixed rate (see the module doc).

    Args:
        calibration: The robot (erik.robot.load_calibration).
        protocol: "ascii", "maestro", "dynamixel" or a Protocol instance.
        port: A device path or pyserial URL ("/dev/ttyUSB0", "COM3", "loop://",
            "spy://..."), a callable returning an open serial-like object (``write``,
            ``close``), or None to send frames only to ``on_frame`` (dry runs).
        rate_hz: Output rate [Hz] (1…1000).
        filter_params: FilterParams or preset name for the motion filter, or one per joint.
        hold_timeout_s: Hold the pose if no request arrives for this long [s] (> 0).
        baudrate: Serial baud rate [bit/s] (default: the calibration's).
        write_timeout_s: A write blocking longer than this [s] is a stall (the port stays open).
        backoff_s: (first, maximum) delay [s] between reconnection attempts.
        on_frame: Optional ``callback(t_s, positions_rad, device, frame_bytes)``, called
            on the output thread after each frame is sent; keep it quick.
        clock: Monotonic clock [s] (tests inject a fake one).
        sleep: ``sleep(seconds)`` used by ``start`` (pose read) and ``stop`` (tests inject
            the fake clock's).
        stall_timeout_s: An answer overdue this long [s] is a stall (default: 4 periods,
            at least 0.1 s).
        max_in_flight: Frames the device may not have taken before the bridge holds (≥ 1).
        ease_velocity_deg_s, ease_s: Without a known start pose, the set-point moves at most
            this fast [°/s] for this long [s] after ``start`` (ease_s = 0: no easing).
        read_timeout_s: How long ``start`` waits for the device's pose [s].
        deviation_bound_deg: Frames farther than this [deg] from their request are counted
            (``stats.filter_deviation``, erik.robot.stats).
    """

    def __init__(
        self,
        calibration: Calibration,
        protocol: ProtocolSpec = "ascii",
        port: PortSpec = None,
        *,
        rate_hz: float = DEFAULT_RATE_HZ,
        filter_params: FilterSpec = DEFAULT_PRESET,
        hold_timeout_s: float = 0.5,
        baudrate: int | None = None,
        write_timeout_s: float = 0.25,
        backoff_s: tuple[float, float] = (0.05, 2.0),
        on_frame: FrameCallback | None = None,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], object] = time.sleep,
        stall_timeout_s: float | None = None,
        max_in_flight: int = 1,
        ease_velocity_deg_s: float = 20.0,
        ease_s: float = 5.0,
        read_timeout_s: float = 0.25,
        deviation_bound_deg: float = DEFAULT_DEVIATION_BOUND_DEG,
    ) -> None:
        rate, hold, (b0, b1), stall = check_bridge_args(
            rate_hz, hold_timeout_s, backoff_s, stall_timeout_s, ease_velocity_deg_s, ease_s
        )
        self._pipeline_args = (calibration, protocol, rate, filter_params)
        # build once now so that a bad protocol / calibration fails at construction
        self._pipeline = FramePipeline(calibration, protocol, rate, filter_params)
        self.calibration = calibration
        self.protocol = self._pipeline.protocol
        self.rate_hz = rate
        self.period_s = 1.0 / rate
        self.hold_timeout_s = hold
        self.stall_timeout_s = stall
        self._port_spec = port
        self._baudrate = int(baudrate or calibration.baudrate)
        self._write_timeout_s = float(write_timeout_s)
        self._backoff = (b0, b1)
        self._on_frame = on_frame
        self._clock = clock
        self._sleep = sleep
        self._max_in_flight = int(max_in_flight)
        self._ease = (math.radians(float(ease_velocity_deg_s)), float(ease_s))
        self._read_timeout_s = float(read_timeout_s)
        self._meter = DeviationMeter(
            calibration.joint_names, deviation_bound_deg, calibration.lower_rad, calibration.upper_rad
        )
        if port is not None:
            extra = _ACK_BYTES.get(self.protocol.name, 0)
            check_link_capacity(self.protocol, calibration, rate, self._baudrate, extra)

        n = calibration.n_joints
        self._sh = Shared(threading.Lock(), dict.fromkeys(COUNTERS, 0), calibration.rest_rad.copy(), np.zeros(n))
        self._wake = threading.Event()
        self._thread: threading.Thread | None = None
        self._loop: OutputLoop | None = None
        self._clamped_req = np.zeros(n, dtype=np.int64)
        self._t_start: float | None = None
        self._error: BaseException | None = None
        self._plan = StartPlan(calibration.rest_rad.copy(), "none", "")
        self._stop_timed_out = False
        self._last_commanded: FloatArray | None = None
        self._flow_final: FlowControl | None = None

    # ------------------------------------------------------------------ start

    def start(self, initial_rad: ArrayLike | None = None, *, thread: bool = True) -> Bridge:
        """Open the port, find the start pose, and start the output loop.

        The filter starts where the robot is known to be (``stats.start_pose``): the pose
        read from the device, else the last pose this process commanded on this port,
        else the rest pose with an eased start (``ease_s``, ``ease_velocity_deg_s``; the
        reason is logged and in ``stats.start_note``). ``initial_rad`` is then the first
        set-point, reached through the filter — never a direct jump.

        Args:
            initial_rad: First set-point [rad], shape (n,), calibration order (held until
                the first ``submit``, never timing out into a hold); default: stay at the
                start pose. Without a port, the filter starts there directly.
            thread: Run the loop on its own thread (False: the caller steps it with
                ``poll`` / ``run_for``, e.g. on a fake clock).
        Raises:
            HardwareError: the port cannot be opened.
            RuntimeError: already running (a stopped bridge may be started again).
        """
        if self.running or self._loop is not None:
            raise RuntimeError("bridge already started")
        cal = self.calibration
        target = (
            None if initial_rad is None else cal.clamp_angles(check_pose(initial_rad, cal.n_joints, "initial pose"))[0]
        )
        self._clamped_req[:] = 0
        self._stop_timed_out = False
        self._error = None
        self._wake.clear()
        port: SerialLike | None = None
        if self._port_spec is not None:
            port = self._open()
        feedback = make_feedback(self.protocol)
        flow = FlowControl(self.stall_timeout_s, self._max_in_flight)
        last = self._last_commanded
        if last is None:
            last = remembered_pose(self._port_spec, self.protocol.name, cal)
        plan, ease, limits_after = plan_start(
            cal,
            self._pipeline.params,
            port,
            feedback,
            target,
            last,
            self._ease,
            lambda: read_pose(port, feedback, self._clock, self._sleep, self._read_timeout_s) if port else None,
        )
        if feedback.enabled or not feedback.ordinal:  # answers found at start / may come (ASCII)
            flow.mode = "ack" if feedback.enabled else "detect"
        self._plan = plan
        if plan.note:
            log.info("erik.robot: %s", plan.note)
        pipe = FramePipeline(*self._pipeline_args, initial_rad=plan.pose)
        self._pipeline = pipe
        sh = self._sh
        with sh.lock:
            sh.counts = dict.fromkeys(COUNTERS, 0)  # statistics count from this start
            sh.quit = sh.stopping = False
            sh.request = target if target is not None else plan.pose.copy()
            sh.request_t = math.inf  # the start set-point never times out into a hold
            sh.position = plan.pose.copy()
            sh.velocity = np.zeros(cal.n_joints)
            sh.port = port
        t_start = self._clock()
        self._t_start = t_start
        spec = self._port_spec
        self._meter.reset()
        follower = RequestFollower(self._meter, sh, sh.request, self._on_frame)  # the filter's deviation
        self._loop = OutputLoop(
            sh,
            pipe,
            period_s=self.period_s,
            hold_timeout_s=self.hold_timeout_s,
            rest_rad=cal.rest_rad,
            port_spec=spec,
            opener=self._open,
            backoff=Backoff(*self._backoff),
            flow=flow,
            feedback=feedback,
            t_start=t_start,
            on_frame=follower,
            ease=None if ease is None else RecordingEase(plan.pose.copy(), ease, t_start + self._ease[1]),
            after_ease=limits_after,
        )
        follower.loop = self._loop
        if thread:
            self._thread = threading.Thread(target=self._run, name="erik-robot-bridge", daemon=True)
            self._thread.start()
        return self

    # ------------------------------------------------------------------ requests

    def submit(self, angles_rad: ArrayLike | dict[str, float]) -> None:
        """Request a pose; returns at once. Thread-safe.

        Args:
            angles_rad: Joint angles [rad], shape (n,) in calibration order, or a
                mapping ``{joint name: angle_rad}`` covering every calibrated joint.
                Values outside the joint limits are clamped and counted.
        Raises:
            ValueError: wrong shape, missing joint, or a non-finite value.
        """
        cal = self.calibration
        if isinstance(angles_rad, dict):
            missing = [n for n in cal.joint_names if n not in angles_rad]
            if missing:
                raise ParameterError(f"submit: missing joint(s) {', '.join(missing)}")
            angles_rad = [angles_rad[n] for n in cal.joint_names]
        a = check_pose(angles_rad, cal.n_joints, "submit: angles")
        clamped, mask = cal.clamp_angles(a)
        sh = self._sh
        with sh.lock:
            sh.request = clamped
            sh.request_t = self._clock()
            self._clamped_req += mask
            sh.counts["submitted"] += 1

    # ------------------------------------------------------------------ stepping (no thread)

    def poll(self) -> float:
        """Run the output loop once at ``clock()`` (``start(thread=False)``); returns when it is next due [s]."""
        loop = self._loop
        if loop is None:
            return math.inf
        return loop.poll(self._clock())

    def run_for(self, seconds: float) -> None:
        """Step the loop (``start(thread=False)``) for ``seconds`` [s] of the injected clock, sleeping between steps."""
        end = self._clock() + float(seconds)
        while self._clock() < end:
            due = self.poll()
            self._sleep(max(1e-4, min(due, end) - self._clock()))

    # ------------------------------------------------------------------ stop

    def stop(self, rest: bool = True, timeout_s: float | None = None) -> BridgeStats:
        """Move smoothly to the rest pose (unless ``rest=False``), stop the loop, close the port.

        Blocks until the rest pose is reached (within 0.5°) or ``timeout_s`` [s] passes
        (default: the widest joint range at the slowest velocity limit, plus 2 s, at most
        ``STOP_TIMEOUT_MAX_S``); ``stats.stop_timed_out`` says whether it gave up. Idempotent.

        Returns:
            The final statistics.
        """
        loop = self._loop
        if loop is not None and (self.running or self._thread is None) and self._error is None:
            if rest:
                self._ease_to_rest(timeout_s)
        sh = self._sh
        with sh.lock:
            sh.quit = True
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        if loop is not None:
            self._last_commanded = loop.last_sent.copy()
            remember_pose(self._port_spec, self.protocol.name, self.calibration, loop.last_sent)
            self._flow_final = loop.flow
        self._close_port()
        stats = self.stats
        self._loop, self._thread = None, None
        return stats

    def _ease_to_rest(self, timeout_s: float | None) -> None:
        cal = self.calibration
        with self._sh.lock:
            self._sh.stopping = True
        if timeout_s is None:
            span = float(np.max(cal.upper_rad - cal.lower_rad))
            timeout_s = min(span / float(np.min(self._pipeline.filter.max_velocity)) + 2.0, STOP_TIMEOUT_MAX_S)
        if not (math.isfinite(timeout_s) and timeout_s >= 0):
            raise ParameterError(f"stop: timeout_s must be a finite number >= 0, got {timeout_s!r}")
        deadline = self._clock() + float(timeout_s)
        tol = math.radians(0.5)
        while True:
            with self._sh.lock:
                pos, vel = self._sh.position.copy(), self._sh.velocity.copy()
            if np.max(np.abs(pos - cal.rest_rad)) < tol and np.max(np.abs(vel)) < tol:
                return
            if self._clock() >= deadline or (self._thread is not None and not self._thread.is_alive()):
                self._stop_timed_out = self._clock() >= deadline
                return
            if self._thread is None:
                due = self.poll()
                self._sleep(max(1e-4, min(due, deadline) - self._clock()))
            else:
                self._sleep(self.period_s)

    # ------------------------------------------------------------------ state

    @property
    def stats(self) -> BridgeStats:
        """Counters so far (a frozen snapshot). Thread-safe."""
        sh = self._sh
        loop = self._loop
        flow = loop.flow if loop is not None else self._flow_final
        with sh.lock:
            counts = dict(sh.counts)
            req = self._clamped_req.copy()
            cmd = self._pipeline.clamped_commands.copy()
            connected = sh.port is not None
            t0 = self._t_start
        extra: dict[str, object] = {
            "start_pose": self._plan.source,
            "start_note": self._plan.note,
            "stop_timed_out": self._stop_timed_out,
            "filter_deviation": self._meter.snapshot(),
        }
        if flow is not None:
            counts["frames_acked"] = flow.acked
            counts["frames_dropped_stale"] = flow.dropped_stale
            counts["stalls_detected"] = flow.stalls
            extra.update(latency_mean_s=flow.mean_latency_s, latency_max_s=flow.latency_max_s, flow_mode=flow.mode)
        elapsed = (self._clock() - t0) if t0 is not None else 0.0
        return BridgeStats.from_counters(counts, req, cmd, connected, elapsed, **extra)

    @property
    def position(self) -> FloatArray:
        """The pose of the last frame sent [rad], shape (n,). Thread-safe."""
        with self._sh.lock:
            return self._sh.position.copy()

    @property
    def stalled(self) -> bool:
        """Whether the device is stalled now (the port open, nothing taken for ``stall_timeout_s``)."""
        loop = self._loop
        return loop is not None and loop.flow.stalled

    @property
    def filter_params(self) -> tuple[FilterParams, ...]:
        """The motion filter's FilterParams per joint (after the calibration's caps)."""
        return tuple(self._pipeline.params)

    @property
    def running(self) -> bool:
        """Whether the output thread is running."""
        return self._thread is not None and self._thread.is_alive()

    @property
    def error(self) -> BaseException | None:
        """An unexpected exception that ended the output thread (None normally)."""
        return self._error

    def __enter__(self) -> Bridge:
        return self.start() if self._loop is None else self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.stop(rest=exc_type is None or exc_type is KeyboardInterrupt)

    # ------------------------------------------------------------------ internals

    def _open(self) -> SerialLike:
        spec = self._port_spec
        assert spec is not None
        return open_port(spec, self._baudrate, self._write_timeout_s)

    def _close_port(self) -> None:
        with self._sh.lock:
            port, self._sh.port = self._sh.port, None
        close_quietly(port)

    def _run(self) -> None:
        loop = self._loop
        assert loop is not None
        try:
            while True:
                due = loop.poll(self._clock())
                if due == math.inf:
                    return
                wait = due - self._clock()
                if wait > 0:
                    self._wake.wait(wait)
                    self._wake.clear()
        except BaseException as exc:  # noqa: BLE001 - keep it for the caller; never crash silently
            self._error = exc
            self._close_port()
