"""``erik animate``: velocity bound between frames, CSV rate and columns, warm start, bad input."""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest

pytest.importorskip("pxr")

import erik  # noqa: E402
from erik.cli.main import main  # noqa: E402
from erik.io import usd  # noqa: E402
from erik.io.robot_csv import read_robot_csv  # noqa: E402
from erik.io.targets import TargetSet, read_targets  # noqa: E402
from erik.jobs.animate import animate, frame_times, interpolate_postures  # noqa: E402
from erik.motion_filter import get_preset  # noqa: E402

ASSETS = pathlib.Path(__file__).resolve().parent.parent / "assets"
KEYS = ASSETS / "animations" / "lamp6_performance.usda"
TRACK = ASSETS / "targets" / "look_at.usda"


def run(*args):
    return main([str(a) for a in args])


@pytest.fixture(scope="module")
def take(tmp_path_factory):
    d = tmp_path_factory.mktemp("anim")
    out, out_csv = d / "take.usda", d / "take.csv"
    assert run("animate", KEYS, "-t", TRACK, "-o", out, "--csv", out_csv, "--rate", 40, "-q") == 0
    return out, out_csv


def test_csv_rate_and_columns(take):
    _, out_csv = take
    sk = usd.read_skeleton(KEYS)
    lines = out_csv.read_text().splitlines()
    # issue 13 item 6: the zero the angles are measured from comes first, as comment lines
    assert lines[0].startswith("# erik-zero: rule=rest joints=6 ") and lines[0].endswith(" rig=lamp6")
    header = next(ln for ln in lines if not ln.startswith("#"))
    assert header == ",".join(["time_s"] + sk.names)
    names, times, angles = read_robot_csv(out_csv)
    assert names == tuple(sk.names)
    np.testing.assert_allclose(np.diff(times), 1 / 40, atol=1e-6)  # the output rate
    assert times[0] == 0.0 and times[-1] == pytest.approx(8.0)  # the span of keys and track
    assert np.all(angles >= sk.lower) and np.all(angles <= sk.upper)


def test_consecutive_frames_never_jump_more_than_velocity_limit(take):
    out, out_csv = take
    vmax = get_preset("Fast Smooth").max_velocity
    _, times, angles = read_robot_csv(out_csv)
    assert np.abs(np.diff(angles, axis=0)).max() <= vmax * (1 / 40) * (1 + 1e-9)
    # the USD animation holds the same filtered frames at time code = t · rate
    anim = usd.read_joint_animation(out)
    np.testing.assert_allclose(anim.times_s, times, atol=1e-9)
    np.testing.assert_allclose(anim.angles_rad, angles, atol=2e-6)
    assert usd.check_compliance(out) == []


def test_filter_limits_a_fast_track_and_none_does_not(tmp_path):
    """A target jumping back and forth: raw solutions jump, filtered ones respect the bound."""
    sk = usd.read_skeleton(KEYS)
    keys = usd.read_joint_animation(KEYS)
    yaw = np.array([0.0, 1.2, -1.2, 1.2])
    q = np.stack([np.cos(yaw / 2), 0 * yaw, np.sin(yaw / 2), 0 * yaw], axis=1)  # yaw about +Y
    pitch = np.array([math.cos(math.pi / 4), math.sin(math.pi / 4), 0, 0])  # look ahead
    q = np.array([erik.rotations.qmul(tuple(a), tuple(pitch)) for a in q])
    track = TargetSet(("a", "b", "c", "d"), q, np.array([0.0, 0.1, 0.2, 0.3]))
    solver = erik.Solver(sk)
    params = get_preset("Servo Gentle")
    filt = animate(solver, keys.times_s[:2], keys.angles_rad[:2], track, 50.0, params)
    raw = animate(solver, keys.times_s[:2], keys.angles_rad[:2], track, 50.0, None)
    dt = 1 / 50
    assert np.abs(np.diff(raw.filtered_rad, axis=0)).max() > 3 * params.max_velocity * dt
    assert np.abs(np.diff(filt.filtered_rad, axis=0)).max() <= params.max_velocity * dt * (1 + 1e-9)
    np.testing.assert_allclose(filt.solved_rad, raw.solved_rad)  # the filter comes after the solves


def test_frames_interpolate_keys_and_warm_start(tmp_path):
    times = frame_times(0.0, 1.0, 4.0)
    np.testing.assert_allclose(times, [0, 0.25, 0.5, 0.75, 1.0])
    post = interpolate_postures([0.0, 1.0], [[0.0, 1.0], [1.0, -1.0]], [-1.0, 0.25, 2.0])
    np.testing.assert_allclose(post, [[0, 1], [0.25, 0.5], [1, -1]])
    # a still track and a still posture: every warm-started frame keeps the first solution
    sk = erik.preset("C")
    track = TargetSet(("a", "b"), np.array([[0.9238795, 0.3826834, 0, 0]] * 2), np.array([0.0, 1.0]))
    r = animate(erik.Solver(sk), [0.0], np.radians([[0, 20, 30, -10, 0]]), track, 20.0, None)
    assert len(r) == 21 and np.all(r.converged)
    np.testing.assert_allclose(r.solved_rad, np.repeat(r.solved_rad[:1], 21, axis=0), atol=1e-12)


def test_summary_line_reports_frames_per_second(tmp_path, capsys):
    assert run("animate", KEYS, "-t", TRACK, "-o", tmp_path / "a.usda", "--rate", 10, "-q") == 0
    line = capsys.readouterr().out.strip()
    assert "81 frames at 10 Hz" in line and "frames/s" in line and "converged" in line and "mean error" in line


def test_bad_input_exit_2_one_line_no_output(tmp_path, capsys):
    out, out_csv = tmp_path / "o.usda", tmp_path / "o.csv"
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,w,x,y,z\n0,1,0,0,0\n0.5,nan,0,0,0\n")
    nat = tmp_path / "notrack.csv"
    nat.write_text("w,x,y,z\n1,0,0,0\n")
    cases = [
        (["-t", bad], "line 3, column w: not a finite number"),
        (["-t", nat], "needs a target track with times"),
        (["-t", TRACK, "--filter", "wobbly"], "unknown motion-filter preset 'wobbly'"),
        (["-t", TRACK, "--filter", "none", "--max-velocity", "10"], "need a filter"),
    ]
    for extra, match in cases:
        assert run("animate", KEYS, *extra, "-o", out, "--csv", out_csv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert err[-1].startswith("erik: error: ") and match in err[-1]
        assert not out.exists() and not out_csv.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv", "notrack.csv"]
    assert run("animate", tmp_path / "none.usda", "-t", TRACK, "-o", out) == 2
    assert "no such file" in capsys.readouterr().err


def test_csv_targets_with_times_work(tmp_path):
    t = tmp_path / "track.csv"
    t.write_text("time_s,yaw_deg,pitch_deg,roll_deg\n0,0,80,0\n1,30,80,0\n2,-30,90,0\n")
    assert run("animate", KEYS, "-t", t, "-o", tmp_path / "a.usda", "--csv", tmp_path / "a.csv", "--degrees", "-q") == 0
    names, times, _ = read_robot_csv(tmp_path / "a.csv")
    header = next(ln for ln in (tmp_path / "a.csv").read_text().splitlines() if not ln.startswith("#"))
    assert header.split(",")[1].endswith("_deg")  # (after the '# erik-zero' lines, issue 13 item 6)
    assert times[-1] == pytest.approx(8.0)  # keyframes span 8 s, the track is held after 2 s
    assert len(read_targets(t)) == 3


def test_help_has_examples(capsys):
    assert run("animate", "--help") == 0
    assert "Examples:" in capsys.readouterr().out


def test_filter_params_from_a_preset_name_and_overrides():
    from erik.jobs.animate import filter_params

    assert filter_params("none") is None and filter_params(" None ") is None
    assert filter_params("fast_smooth") == get_preset("Fast Smooth")
    p = filter_params("Heavy", max_velocity_deg=40.0, max_acceleration_deg=100.0)
    assert p == get_preset("Heavy").replace(max_velocity=math.radians(40.0), max_acceleration=math.radians(100.0))
    with pytest.raises(erik.ErikError, match="need a filter"):
        filter_params("none", max_acceleration_deg=10.0)


def test_run_animate_plan_and_summary(tmp_path):
    from contextlib import nullcontext

    from erik.jobs import run_animate

    plans = []
    s = run_animate(KEYS, TRACK, tmp_path / "a.usda", rate_hz=10.0, solving=lambda p: plans.append(p) or nullcontext())
    assert len(plans) == 1 and plans[0] == s.plan
    assert s.plan.frames == s.frames == 81 and s.plan.filter_name == "Fast Smooth" and s.plan.rate_hz == 10.0
    assert s.duration_s == pytest.approx(8.0) and 0 <= s.converged <= 81
    assert s.velocity_limit == get_preset("Fast Smooth").max_velocity
    assert s.max_speed is not None and s.max_speed <= s.velocity_limit * (1 + 1e-9)
    assert s.outputs == (tmp_path / "a.usda",) and (tmp_path / "a.usda").exists()
    raw = run_animate(KEYS, TRACK, tmp_path / "b.usda", rate_hz=10.0, filter_name="none")
    assert raw.plan.filter_name is None and raw.max_speed is None and raw.velocity_limit is None
    assert raw.mean_error == pytest.approx(s.mean_error)  # the filter comes after the solves
