"""``erik stream``: dry run, a real run against the fake device, USD input, bad input."""

import math
import re

import numpy as np
import pytest

from erik.cli.main import main
from erik.io.robot_csv import read_robot_csv, write_robot_csv
from erik.robot import load_calibration
from erik.robot.protocols import parse_ascii_line

CAL = "assets/robot/erik-c5.calibration.toml"
ANIM = "assets/robot/gaze_sweep.csv"


def test_dry_run_prints_every_frame(repo, capsys):
    code = main(["stream", str(repo / ANIM), "--calibration", str(repo / CAL), "--dry-run", "--rate", "25"])
    out = capsys.readouterr().out.splitlines()
    assert code == 0
    _, times, _ = read_robot_csv(repo / ANIM)
    frames = [ln for ln in out if ln.startswith("t=")]
    assert len(frames) == math.floor(times[-1] * 25 + 1e-9) + 1
    cal = load_calibration(repo / CAL)
    for i, ln in enumerate(frames):
        seq, values = parse_ascii_line(ln.split()[-1].encode())
        assert seq == i and len(values) == cal.n_joints
        assert all(j.device_min <= v <= j.device_max for j, v in zip(cal.joints, values, strict=False))
    assert out[-1].startswith(f"dry run: {len(frames)} frames at 25 Hz; no requested value needed clamping")


def test_dry_run_reports_clamped_requests(repo, tmp_path, capsys):
    cal = load_calibration(repo / CAL)
    times = np.arange(10) / 10.0
    angles = np.zeros((10, 5))
    angles[5:, 1] = math.radians(120.0)  # j1_X beyond its ±80° limit for 5 frames
    path = tmp_path / "over.csv"
    write_robot_csv(path, times, angles, cal.joint_names, degrees=True)
    code = main(["stream", str(path), "--calibration", str(repo / CAL), "--dry-run", "--protocol", "maestro", "-q"])
    out = capsys.readouterr().out
    assert code == 0
    assert "requested values outside the joint limits were clamped (j1_X:" in out


def test_stream_to_fake_device(repo, tmp_path, capsys):
    pytest.importorskip("serial")
    from erik.robot.fake import FakeDevice

    cal = load_calibration(repo / CAL)
    times = np.arange(12) / 24.0  # 0.5 s animation starting at the rest pose
    angles = np.tile(cal.rest_rad, (12, 1))
    angles[:, 0] = np.linspace(0.0, 0.2, 12)
    path = tmp_path / "short.csv"
    write_robot_csv(path, times, angles, cal.joint_names)
    with FakeDevice("dynamixel", channels=range(1, 6)) as dev:
        dxl = repo / "assets/robot/erik-c5-dynamixel.calibration.toml"
        code = main(
            [
                "stream",
                str(path),
                "--calibration",
                str(dxl),
                "--protocol",
                "dynamixel",
                "--port",
                dev.path,
                "--rate",
                "50",
            ]
        )
        dev.wait_for(10)
        frames = dev.snapshot()
    out = capsys.readouterr().out
    assert code == 0, out
    assert "frames sent; no requested value needed clamping" in out
    assert "rate:" in out and "Hz achieved (requested 50 Hz)" in out
    assert len(frames) >= 20 and dev.bad_frames == 0
    assert set(frames[0].values) == {1, 2, 3, 4, 5}


def test_stream_usd_animation(repo, tmp_path, capsys):
    usd = pytest.importorskip("erik.io.usd")
    import erik

    sk = erik.preset("C")
    angles = np.radians([[0, 20, -40, 0, 0], [10, 20, -40, 0, 0], [20, 25, -40, 0, 0]])
    path = tmp_path / "anim.usda"
    usd.write_joint_animation(path, sk, angles, time_codes_per_second=24.0)
    code = main(["stream", str(path), "--calibration", str(repo / CAL), "--dry-run", "-q"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert out.startswith("dry run: ")


def test_stream_needs_a_port_or_dry_run(repo, capsys):
    code = main(["stream", str(repo / ANIM), "--calibration", str(repo / CAL)])
    assert code == 2
    assert "--port is required" in capsys.readouterr().err


def test_unknown_animation_format_and_bad_rate(repo, tmp_path, capsys):
    bad = tmp_path / "anim.bvh"
    bad.write_text("HIERARCHY\n")
    code = main(["stream", str(bad), "--calibration", str(repo / CAL), "--dry-run"])
    err = capsys.readouterr().err
    assert code == 2 and "anim.bvh" in err and "unknown animation format" in err
    code = main(["stream", str(repo / ANIM), "--calibration", str(repo / CAL), "--dry-run", "--rate", "0"])
    assert code == 2
    code = main(["stream", str(repo / ANIM), "--calibration", str(repo / CAL), "--dry-run", "--filter", "wobbly"])
    err = capsys.readouterr().err
    assert code == 2 and "unknown motion-filter preset 'wobbly'" in err


def test_stream_to_loop_url_never_blocks(repo, capsys):
    pytest.importorskip("serial")
    # 200 Hz for ~1 s of ASCII frames is far more than loop://'s 4096-byte buffer:
    # the bridge must keep draining it, or writes would time out and count as port faults
    code = main(
        [
            "stream",
            str(repo / ANIM),
            "--calibration",
            str(repo / CAL),
            "--port",
            "loop://",
            "--rate",
            "200",
            "--speed",
            "4",
            "--no-rest",
        ]
    )
    out = capsys.readouterr().out
    assert code == 0, out
    assert "link:" not in out or "link: 0 write errors, 0 reconnects" in out
    sent = int(next(ln for ln in out.splitlines() if "frames sent;" in ln).split()[0])
    assert sent * 28 > 4096


@pytest.mark.parametrize("loops", ["1", "2", "3"])
def test_dry_run_of_a_single_frame_with_loops(repo, tmp_path, capsys, loops):
    # the live run submits the one frame once per loop (at the same instant); the dry run
    # used to refuse the repeated time with "animation times must strictly increase"
    cal = load_calibration(repo / CAL)
    path = tmp_path / "pose.csv"
    write_robot_csv(path, [0.0], cal.rest_rad[None, :], cal.joint_names)
    code = main(["stream", str(path), "--calibration", str(repo / CAL), "--dry-run", "--loops", loops])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    # issue 14 item 5: the line now ends with the filter's deviation (one frame, at its request)
    assert captured.out.splitlines()[-1] == (
        "dry run: 1 frames at 50 Hz; no requested value needed clamping; motion filter: deviation from the "
        "requested poses 0.00° mean / 0.00° max over 1 frames, 0 over the bound 5°"
    )


# ---------------------------------------------------------------- the filter's deviation (issue 14 item 5)

_DEVIATION = re.compile(
    r"motion filter: deviation from the requested poses ([\d.]+)° mean / ([\d.]+)° max "
    r"over (\d+) frames, (\d+) over the bound 5°"
)


def _half_unit_deg(cal):
    """Half a device unit [deg] (the largest on any joint): the wire's rounding of a pose."""
    return max(abs(math.degrees(j.to_angle(1.0) - j.to_angle(0.0))) for j in cal.joints) / 2.0


def _reported(text):
    m = _DEVIATION.search(text)
    assert m, text
    return float(m[1]), float(m[2]), int(m[3]), int(m[4])


def _check(reported, devs, rounding):
    """The reported (mean, max, frames, over) against the test's own per-frame deviations [deg]."""
    mean, worst, frames, over = reported
    tol = rounding + 0.005  # the wire's rounding, and the 2 decimals printed
    assert frames == len(devs)
    assert mean == pytest.approx(devs.mean(), abs=tol) and worst == pytest.approx(devs.max(), abs=tol)
    assert np.sum(devs > 5.0 + rounding) <= over <= np.sum(devs > 5.0 - rounding)


def test_dry_run_reports_the_deviation_of_a_take_the_filter_cannot_follow(repo, tmp_path, capsys):
    cal = load_calibration(repo / CAL)
    times = np.arange(36) / 24.0
    angles = np.tile(cal.rest_rad, (36, 1))
    angles[:, 0] = np.radians(70.0) * np.sin(2 * np.pi * 1.5 * times)  # 660°/s peak; the filter: 65°/s
    angles[12:, 1] = np.radians(-30.0)
    path = tmp_path / "fast.csv"
    write_robot_csv(path, times, angles, cal.joint_names, degrees=True)
    code = main(["stream", str(path), "--calibration", str(repo / CAL), "--dry-run"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    frames = [ln for ln in captured.out.splitlines() if ln.startswith("t=")]
    # the test's own recomputation: each printed frame decoded from device units, against the
    # CSV frame at or before its output time k / 50 Hz (what the player would be on)
    _, t_csv, a_csv = read_robot_csv(path)
    devs = []
    for k, ln in enumerate(frames):
        _, values = parse_ascii_line(ln.split()[-1].encode())
        by_channel = dict(zip(sorted(cal.channels), values, strict=True))
        x = np.array([j.to_angle(by_channel[j.channel]) for j in cal.joints])
        i = int(np.nonzero(t_csv <= k / 50.0 + 1e-9)[0][-1])
        devs.append(math.degrees(np.max(np.abs(x - np.clip(a_csv[i], cal.lower_rad, cal.upper_rad)))))
    devs = np.array(devs)
    reported = _reported(captured.out.splitlines()[-1])
    _check(reported, devs, _half_unit_deg(cal))
    assert devs.max() > 30.0 and reported[3] > 0
    warning = f"erik: warning: {reported[3]} of {len(devs)} frames sent deviate more than 5° from the requested poses"
    assert captured.err.startswith(warning), captured.err
    assert f"(worst {reported[1]:.2f}° on j0_Y at t=" in captured.err and "--speed" in captured.err


def test_a_live_stream_reports_the_deviation_of_the_frames_the_device_received(repo, tmp_path, capsys):
    pytest.importorskip("serial")
    from erik.robot.fake import FakeDevice
    from erik.robot.pipeline import FramePipeline

    dxl = repo / "assets/robot/erik-c5-dynamixel.calibration.toml"
    cal = load_calibration(dxl)
    ticks = {j.channel: int(round(j.to_device(r))) for j, r in zip(cal.joints, cal.rest_rad, strict=True)}
    a = np.array([j.to_angle(ticks[j.channel]) for j in cal.joints])  # the pose the device reports at start
    b = a + np.radians([60.0, -30.0, 0.0, 0.0, 0.0])
    times = np.arange(24) / 24.0
    angles = np.vstack([a, np.tile(b, (23, 1))])  # a step of 60°: the default filter needs > 1 s
    path = tmp_path / "step.csv"
    write_robot_csv(path, times, angles, cal.joint_names)
    # the step is visible on the wire: the first frame toward b is > 2 ticks from a
    step = FramePipeline(cal, "dynamixel", 50.0, initial_rad=a).step(b)[1]
    assert np.max(np.abs(step - np.array([ticks[c] for c in cal.channels]))) > 2
    with FakeDevice("dynamixel", channels=cal.channels, positions=ticks) as dev:
        args = ["stream", str(path), "--calibration", str(dxl), "--protocol", "dynamixel", "--port", dev.path]
        code = main([*args, "--no-rest"])
        out = capsys.readouterr()
        sent = int(next(ln for ln in out.out.splitlines() if "frames sent;" in ln).split()[0])
        dev.wait_for(sent)
        frames = dev.snapshot()
    assert code == 0, out.err
    assert "start: start pose read from the device" in out.out and dev.bad_frames == 0 and len(frames) == sent
    reported = _reported(out.out)
    # the test's own recomputation: the last `frames` frames the device received were sent
    # while the player was on the CSV (--no-rest: nothing after it); those still at a's ticks
    # were made toward a (the first CSV frame), the rest toward b
    rows = np.array([[j.to_angle(f.values[j.channel]) for j in cal.joints] for f in frames[-reported[2] :]])
    at_a = np.all(np.abs(rows - a) < 1e-9, axis=1)
    n_a = int(np.argmin(at_a)) if not at_a.all() else len(at_a)
    assert not at_a[n_a:].any()  # once the robot left a, it never came back to it
    devs = np.degrees(np.max(np.abs(rows - np.where(np.arange(len(rows))[:, None] < n_a, a, b)), axis=1))
    _check(reported, devs, _half_unit_deg(cal))
    assert reported[1] > 50.0 and "erik: warning: " in out.err and "cannot follow the animation" in out.err
