"""What a user is told: the start line, the flow counters, stalls told from lost ports; the pty device's answers.

The bridge facts come from runs against devices that behave as the fault says (a stalled
simulated device on a fake clock, a pty device that answers or stays silent); the tests
assert on what was printed or returned, never on how long anything took.
"""

import math
import os

import numpy as np
import pytest

from erik.cli.main import main
from erik.io.robot_csv import write_robot_csv
from erik.robot import Bridge, FakeClock, SimulatedPort, load_calibration, make_device_model
from erik.robot.acks import ascii_ping, dynamixel_read, maestro_get_position, parse_ascii_reply
from erik.robot.protocols import parse_ascii_line
from erik.robot.session import stream_animation

CAL = "assets/robot/erik-c5.calibration.toml"
DXL = "assets/robot/erik-c5-dynamixel.calibration.toml"
posix_only = pytest.mark.skipif(os.name != "posix", reason="pseudo-terminals")


def _cli():
    import importlib

    return importlib.import_module("erik.cli.stream")


class _Port:
    """A serial-like object that keeps every frame written (answers nothing)."""

    def __init__(self):
        self.frames = []

    def write(self, data):
        self.frames.append(bytes(data))
        return len(data)

    def close(self):
        pass


def _j0_deg(cal, frame):
    _, values = parse_ascii_line(frame)
    by_channel = dict(zip(sorted(cal.channels), values, strict=True))
    return math.degrees(cal.joints[0].to_angle(by_channel[cal.joints[0].channel]))


# ---------------------------------------------------------------- stall ≠ lost port


def test_a_stall_is_reported_as_a_stall_not_as_a_lost_port(repo):
    clock = FakeClock(100.0)
    cal = load_calibration(repo / CAL)
    model = make_device_model("ascii", cal.channels)
    port = SimulatedPort(model, clock, 115200, report_queue=False)
    bridge = Bridge(cal, "ascii", lambda: port, clock=clock, sleep=clock.sleep, ease_s=0.0)
    bridge.start(thread=False)
    port.stall(101.0, 3.0)
    bridge.run_for(2.0)  # one second into the stall
    stats = bridge.stats
    assert bridge.stalled and stats.connected and stats.stalls_detected == 1 and stats.reconnects == 0
    link = _cli()._link(stats, bridge.stalled)
    assert link.startswith("device stalled (port open, 1 stalls so far)") and "port lost" not in link
    bridge.run_for(3.0)  # the stall is over
    assert not bridge.stalled
    assert _cli()._link(bridge.stats, bridge.stalled) == "connected"
    port.unplug()
    bridge.run_for(0.1)
    stats = bridge.stats
    assert not stats.connected and not bridge.stalled
    assert (
        _cli()._link(stats, bridge.stalled).startswith(f"port lost, reconnecting ({stats.write_errors} write errors)")
    )
    bridge.stop(rest=False)


def test_the_flow_line_names_every_counter_and_the_mode(repo):
    clock = FakeClock(100.0)
    cal = load_calibration(repo / CAL)
    model = make_device_model("ascii", cal.channels)
    port = SimulatedPort(model, clock, 115200, report_queue=False)
    bridge = Bridge(cal, "ascii", lambda: port, clock=clock, sleep=clock.sleep, ease_s=0.0)
    bridge.start(thread=False)
    port.stall(101.0, 1.0)
    bridge.run_for(3.0)
    stats = bridge.stop(rest=False)
    line = _cli()._flow_line(stats)
    assert line.startswith("flow control: ack (the device's answers tell what it applied); ")
    assert f"{stats.frames_acked} frames acked, {stats.frames_dropped_stale} ticks dropped as stale" in line
    assert "1 stalls detected, 0 write timeouts; latency written → taken mean " in line
    assert stats.frames_acked > 0 and stats.frames_dropped_stale > 0
    silent = _cli()._flow_line(type(stats)(flow_mode="none"))
    assert "a frame counts as taken when written" in silent and "latency not measured (nothing acked)" in silent


# ---------------------------------------------------------------- the start


def test_the_session_plays_the_animation_only_once_the_first_pose_is_reached(repo):
    cal = load_calibration(repo / CAL)
    times = np.arange(12) / 24.0
    angles = np.tile(cal.rest_rad, (12, 1))
    angles[:, 0] = math.radians(30.0)  # 30° from rest: the eased start (≤ 20°/s) needs > 1.5 s
    for wait in (True, False):
        port = _Port()
        at_first_frame = []

        def progress(p, port=port, seen=at_first_frame):
            if not seen:
                seen.append(_j0_deg(cal, port.frames[-1]) if port.frames else 0.0)  # 0°: at rest, nothing sent

        started = []
        summary = stream_animation(
            cal,
            "ascii",
            lambda port=port: port,
            times,
            angles,
            rest=False,
            on_progress=progress,
            progress_interval_s=0,
            on_start=started.append,
            wait_start=wait,
        )
        assert summary.error is None and len(started) == 1
        assert started[0].start_pose == "assumed rest" and "eased at ≤ 20°/s" in started[0].start_note
        if wait:
            assert summary.start_reached and summary.start_wait_s > 0
            assert at_first_frame[0] == pytest.approx(30.0, abs=1.0)  # at the first pose when it played
        else:
            assert summary.start_wait_s == 0 and at_first_frame[0] < 10.0  # played while still near rest


def test_a_new_port_object_never_continues_from_a_dead_one_s_pose(repo):
    # Python reuses the id of a dead object: a new opener lambda used to "continue" from the
    # pose another device was left at (no eased start) — seen as test-order dependent starts
    from erik.robot.startup import remember_pose, remembered_pose

    cal = load_calibration(repo / CAL)
    old = lambda: None  # noqa: E731
    remember_pose(old, "ascii", cal, cal.rest_rad + 0.1)
    assert remembered_pose(old, "ascii", cal) is not None  # the same object: a restart continues
    ident = id(old)
    del old
    new = None
    for _ in range(1000):
        new = lambda: None  # noqa: E731
        if id(new) == ident:
            break
    assert remembered_pose(new, "ascii", cal) is None  # reused id or not: nothing is known about it
    remember_pose("/dev/ttyACM9", "ascii", cal, cal.rest_rad)
    assert remembered_pose("/dev/ttyACM9", "ascii", cal) is not None  # a path is the same port


@posix_only
@pytest.mark.parametrize(
    ("answers", "mode", "start"),
    [(True, "flow control: ack", "start: start pose read from the device"), (False, "flow control: none", None)],
)
def test_erik_stream_on_a_pty_prints_the_start_and_the_flow_counters(repo, tmp_path, capsys, answers, mode, start):
    pytest.importorskip("serial")
    from erik.robot.fake import FakeDevice

    cal = load_calibration(repo / DXL)
    times = np.arange(12) / 24.0
    angles = np.tile(cal.rest_rad, (12, 1))
    path = tmp_path / "short.csv"
    write_robot_csv(path, times, angles, cal.joint_names)
    with FakeDevice("dynamixel", channels=cal.channels, answers=answers) as dev:
        args = ["stream", str(path), "--calibration", str(repo / DXL), "--protocol", "dynamixel"]
        code = main([*args, "--port", dev.path, "--no-rest"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "frames sent; no requested value needed clamping" in out  # the existing lines stay
    assert "Hz achieved (requested 50 Hz)" in out
    flow = next(ln for ln in out.splitlines() if ln.startswith("flow control:"))
    assert flow.startswith(mode), flow
    start_line = next(ln for ln in out.splitlines() if ln.startswith("start:"))
    if start is not None:
        assert start_line.startswith(start) and " 0 frames acked" not in flow
    else:  # a silent bus: the pose cannot be read, the start is eased from rest
        assert "start pose unknown: assumed at rest" in start_line and " 0 frames acked" in flow


# ---------------------------------------------------------------- the pty device answers


def _ask(dev, query, n_bytes):
    """Write ``query`` to the device's port and read ``n_bytes`` of answer (pyserial, 2 s guard)."""
    import serial

    with serial.Serial(dev.path, 115200, timeout=2.0) as port:
        port.write(query)
        return port.read(n_bytes)


@posix_only
def test_the_pty_device_answers_like_the_device(repo):
    pytest.importorskip("serial")
    from erik.robot.fake import FakeDevice

    cal = load_calibration(repo / CAL)
    with FakeDevice("ascii", channels=cal.channels) as dev:
        frame = b"$7," + b",".join(b"1500" for _ in cal.channels)
        payload = frame[1:]
        cc = 0
        for b in payload:
            cc ^= b
        line = frame + b"*" + f"{cc:02X}".encode() + b"\n"
        reply = _ask(dev, line + ascii_ping(42), 16)
        answers = [parse_ascii_reply(x + b"\n") for x in reply.split(b"\n") if x]
        assert [(a.seq, a.ping_id) for a in answers] == [(7, None), (7, 42)]
        assert dev.bad_frames == 0 and len(dev.snapshot()) == 1 and dev.queries == 1
    with FakeDevice("maestro", channels=cal.channels, positions={0: 6000}) as dev:
        assert _ask(dev, maestro_get_position(0) + maestro_get_position(1), 4) == bytes([0x70, 0x17, 0, 0])
    dxl = load_calibration(repo / DXL)
    with FakeDevice("dynamixel", channels=dxl.channels) as dev:
        reply = _ask(dev, dynamixel_read(dxl.channels[0], 132, 4), 15)
        assert len(reply) == 15 and reply[7] == 0x55 and reply[8] == 0  # a status packet, no error
        assert int.from_bytes(reply[9:13], "little") == 2048  # Present Position: the centre by default


# ---------------------------------------------------------------- the filter's deviation (issue 14 item 5)


def _decode(cal, values):
    """Joint angles [rad] (n,) of one frame as the device got it: {channel: device units}."""
    return np.array([j.to_angle(values[j.channel]) for j in cal.joints])


def _half_unit_deg(cal):
    """Half a device unit [deg] (the largest on any joint): how far the wire's rounding moves a pose."""
    return max(abs(math.degrees(j.to_angle(1.0) - j.to_angle(0.0))) for j in cal.joints) / 2.0


def _fast_take(cal, n_frames=48, fps=24.0):
    """A take faster than the default filter: j0 swings ±60° at 2 Hz (754°/s peak), j1 jumps 40° halfway."""
    t = np.arange(n_frames) / fps
    a = np.tile(cal.rest_rad, (n_frames, 1))
    a[:, 0] = np.radians(60.0) * np.sin(2 * np.pi * 2.0 * t)
    a[n_frames // 2 :, 1] += np.radians(40.0)
    return t, a


def _sim_bridge(repo, **kw):
    clock = FakeClock(100.0)
    cal = load_calibration(repo / CAL)
    model = make_device_model("ascii", cal.channels)
    port = SimulatedPort(model, clock, 115200, report_queue=False)
    bridge = Bridge(cal, "ascii", lambda: port, clock=clock, sleep=clock.sleep, **kw)
    return clock, cal, model, bridge


def test_the_bridge_reports_the_deviation_of_the_frames_sent_from_the_requests(repo):
    clock, cal, model, bridge = _sim_bridge(repo, ease_s=0.0)
    times, take = _fast_take(cal)
    bridge.start(initial_rad=take[0], thread=False)
    bridge.run_for(0.3)  # the move to the start set-point: not a submitted request, not compared
    assert bridge.stats.filter_deviation.frames == 0 and bridge.stats.frames_sent > 0
    first = []  # frames_sent when frame i was submitted: frames from there on were made toward frame i
    t0 = clock()
    for i, pose in enumerate(take):
        bridge.run_for(t0 + times[i] - clock())
        first.append(bridge.stats.frames_sent)
        bridge.submit(pose)
    bridge.run_for(1.0 / 24.0)
    live = bridge.stats
    first.append(live.frames_sent)
    bridge.run_for(0.1)  # let the last frames reach the device
    # the test's own recomputation: each frame the device applied (its sequence number = the
    # order sent), decoded from device units, against the CSV frame it was sent toward
    by_seq = {a.seq: _decode(cal, a.values) for a in model.applied}
    devs = []
    for i in range(len(take)):
        request = np.clip(take[i], cal.lower_rad, cal.upper_rad)
        for seq in range(first[i], first[i + 1]):
            devs.append(math.degrees(np.max(np.abs(by_seq[seq] - request))))
    devs = np.array(devs)
    rounding = _half_unit_deg(cal)
    dev = live.filter_deviation
    assert dev.frames == len(devs) == first[-1] - first[0] > 40
    assert dev.mean_deg == pytest.approx(devs.mean(), abs=rounding)
    assert dev.max_deg == pytest.approx(devs.max(), abs=rounding)
    assert live.filter_deviation_mean_deg == dev.mean_deg and live.filter_deviation_max_deg == dev.max_deg
    assert live.filter_deviation_frames == dev.frames
    assert devs.max() > 30.0  # the default filter cannot follow this take
    assert np.sum(devs > 5.0 + rounding) <= dev.over_bound <= np.sum(devs > 5.0 - rounding)
    assert dev.bound_deg == 5.0 and dev.max_joint in cal.joint_names
    # a hold (no request for hold_timeout_s) and the move to rest are not compared
    bridge.run_for(1.5)
    held = bridge.stats
    assert held.holds == 1 and held.frames_sent - live.frames_sent >= 70
    assert held.filter_deviation.frames - dev.frames <= int(0.5 * 50) + 2  # only until the hold
    assert bridge.stop(rest=True).filter_deviation == held.filter_deviation


def test_an_eased_start_is_compared_with_the_request_not_the_eased_set_point(repo):
    clock, cal, model, bridge = _sim_bridge(repo)  # ASCII: start pose unknown, eased at <= 20°/s
    bridge.start(thread=False)
    assert bridge.stats.start_pose == "assumed rest"
    request = cal.rest_rad + np.radians([60.0, 0.0, 0.0, 0.0, 0.0])
    bridge.submit(request)
    first = bridge.stats.frames_sent
    bridge.submit(request)  # keeps the request fresh (no hold)
    for _ in range(10):
        bridge.run_for(0.1)
        bridge.submit(request)
    stats = bridge.stats
    bridge.run_for(0.1)
    devs = np.array(
        [
            math.degrees(np.max(np.abs(_decode(cal, a.values) - request)))
            for a in model.applied
            if first <= a.seq < stats.frames_sent
        ]
    )
    dev = stats.filter_deviation
    assert dev.frames == len(devs) > 40
    assert dev.mean_deg == pytest.approx(devs.mean(), abs=_half_unit_deg(cal))
    assert dev.mean_deg > 40.0  # 1 s at 20°/s: 40° to go at least; the eased point itself is ~0° away
    bridge.stop(rest=False)


def test_a_bridge_refuses_a_deviation_bound_that_is_not_positive(repo):
    from erik.errors import ParameterError

    cal = load_calibration(repo / CAL)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ParameterError) as info:
            Bridge(cal, deviation_bound_deg=bad)
        assert str(info.value).startswith("deviation_bound_deg must be a finite number of degrees > 0, got ")


def test_the_summary_says_when_nothing_was_compared_and_warns_over_the_bound(repo):
    from erik.robot.stats import FilterDeviation

    cli = _cli()
    assert cli._deviation_part(FilterDeviation()) == (
        "motion filter: no frame was sent toward a requested pose (no deviation to measure)"
    )
    assert cli._deviation_warnings(FilterDeviation(frames=10, mean_deg=1.0, max_deg=4.0), "Heavy") == ()
    dev = FilterDeviation(frames=10, mean_deg=6.0, max_deg=12.345, max_t_s=1.5, max_joint="j0_Y", over_bound=3)
    assert cli._deviation_part(dev) == (
        "motion filter: deviation from the requested poses 6.00° mean / 12.35° max over 10 frames, 3 over the bound 5°"
    )
    (warning,) = cli._deviation_warnings(dev, "Heavy")
    assert warning.startswith(
        "3 of 10 frames sent deviate more than 5° from the requested poses (worst 12.35° on j0_Y at t=1.50 s): "
        "the motion filter 'Heavy' cannot follow the animation there"
    )


def test_the_deviation_of_a_full_turn_is_measured_the_short_way():
    """A full turn ([−180°, 180°]) waiting at its limit for a pose just across the seam is
    0.57° from it, not 359.43°; a joint short of a turn is measured as written."""
    from erik.robot.stats import DeviationMeter

    lower, upper = np.array([-math.pi, -1.0]), np.array([math.pi, 1.0])
    meter = DeviationMeter(("pan", "tilt"), 5.0, lower, upper)
    dev = meter.add(0.0, [math.pi, 0.5], [-math.pi + math.radians(0.57), 0.5])
    assert dev == pytest.approx(0.57)
    assert meter.add(0.02, [math.pi, 0.9], [math.pi, -0.9]) == pytest.approx(math.degrees(1.8))
    written = DeviationMeter(("pan", "tilt"), 5.0)
    assert written.add(0.0, [math.pi, 0.5], [-math.pi + math.radians(0.57), 0.5]) == pytest.approx(359.43)
