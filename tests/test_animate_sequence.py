"""``erik animate`` on the sequence API (issue 14 items 2 and 5): one loop, the filter's truth.

The frames equal ``erik.sequence.solve_sequence`` / ``Stepper`` bit for bit; the filter's
deviation and the filtered errors are judged with maths written here (the deviation from
the ``--filter none`` solutions; the orientation error Z of conventions §2 with a forward
kinematics of the lamp written in this file); the warning, the USD attributes and the
frames CSV agree; keyframes recorded against another zero are refused.
"""

from __future__ import annotations

import csv
import math
import pathlib

import numpy as np
import pytest
from independent_maths import end_orientation as _end_orientation
from independent_maths import qaa as _quat_axis_angle
from independent_maths import qmul as _qmul

pytest.importorskip("pxr")

import erik  # noqa: E402
from erik.cli.main import main  # noqa: E402
from erik.io import usd  # noqa: E402
from erik.io.robot_csv import write_robot_csv  # noqa: E402
from erik.io.targets import read_targets  # noqa: E402
from erik.jobs.animate import animate, frame_times, interpolate_postures  # noqa: E402
from erik.jobs.outputs import FRAMES_CSV_COLUMNS  # noqa: E402
from erik.motion_filter import get_preset  # noqa: E402
from erik.sequence import FilterSpec, Stepper, solve_sequence  # noqa: E402

ASSETS = pathlib.Path(__file__).resolve().parent.parent / "assets"
KEYS = ASSETS / "animations" / "lamp6_performance.usda"
TRACK = ASSETS / "targets" / "look_at.usda"
RATE = 20


def run(*args: object) -> int:
    return main([str(a) for a in args])


def _attr(path: pathlib.Path, name: str) -> np.ndarray | None:
    """A time-sampled ``erik:`` attribute of the Animation prim, one value per time code (None if absent)."""
    from pxr import Usd, UsdSkel

    stage = Usd.Stage.Open(str(path))
    anim = next(p for p in stage.Traverse() if p.IsA(UsdSkel.Animation))
    a = anim.GetAttribute(name)
    if not a or not a.HasAuthoredValue():
        return None
    vals = [a.Get(t) for t in a.GetTimeSamples()]
    if hasattr(vals[0], "GetImaginary"):  # a quaternion: (w, x, y, z)
        return np.array([[q.GetReal(), *q.GetImaginary()] for q in vals])
    return np.array(vals, dtype=float)


@pytest.fixture(scope="module")
def takes(tmp_path_factory):
    """The bundled animation at RATE Hz: filtered (USD, frames CSV, stderr, stdout) and raw (USD)."""
    d = tmp_path_factory.mktemp("seq")
    cap = {}
    for name, extra in (("filt", []), ("raw", ["--filter", "none"])):
        out, frames = d / f"{name}.usda", d / f"{name}.csv"
        code = run("animate", KEYS, "-t", TRACK, "-o", out, "--frames-csv", frames, "--rate", RATE, "-q", *extra)
        assert code == 0
        cap[name] = (out, frames)
    return cap


def test_frames_equal_the_sequence_api_and_the_stepper():
    """One loop in the project: animate's frames are solve_sequence's and the Stepper's, bit for bit."""
    keys = usd.read_joint_animation(KEYS)
    sk = usd.read_skeleton(KEYS)
    track = read_targets(TRACK)
    solver = erik.Solver(sk)
    params = get_preset("Fast Smooth")
    run_ = animate(solver, keys.times_s, keys.angles_rad, track, float(RATE), params)
    times = frame_times(0.0, 8.0, float(RATE))
    np.testing.assert_array_equal(run_.times_s, times)
    postures = interpolate_postures(keys.times_s, keys.angles_rad, times)
    targets = np.array([track.at(t) for t in times])
    seq = solve_sequence(solver, targets, postures, filter=FilterSpec(params, float(RATE)))
    np.testing.assert_array_equal(run_.solved_rad, seq.angles)
    np.testing.assert_array_equal(run_.filtered_rad, seq.filtered)
    np.testing.assert_array_equal(run_.filtered_error, seq.report.error)
    st = Stepper(solver, FilterSpec(params, float(RATE)))
    for i in range(0, len(times)):
        assert np.array_equal(st.step(targets[i], postures[i]).output, run_.filtered_rad[i])


def test_deviation_is_measured_against_the_unfiltered_solutions(takes, capsys):
    """The summary's deviation = max_k |filtered − raw| per frame, from the two USD outputs."""
    (fout, fcsv), (rout, _) = takes["filt"], takes["raw"]
    filt = usd.read_joint_animation(fout).angles_rad
    raw = usd.read_joint_animation(rout).angles_rad
    dev = np.degrees(np.abs(filt - raw).max(axis=1))
    np.testing.assert_allclose(_attr(fout, "erik:filterDeviationDeg"), dev, atol=1e-3)  # float32 USD angles
    rows = list(csv.DictReader(open(fcsv)))
    np.testing.assert_allclose([float(r["deviation_deg"]) for r in rows], dev, atol=1e-3)
    assert tuple(rows[0]) == FRAMES_CSV_COLUMNS
    from erik.jobs import run_animate

    s = run_animate(KEYS, TRACK, None, frames_csv=pathlib.Path(fcsv).with_name("again.csv"), rate_hz=float(RATE))
    assert s.deviation_mean_deg == pytest.approx(dev.mean(), abs=1e-3)
    assert s.deviation_max_deg == pytest.approx(dev.max(), abs=1e-3)
    print(f"bundled animation at {RATE} Hz: deviation {s.deviation_mean_deg:.2f} mean / {s.deviation_max_deg:.2f} max")


def test_filtered_orientation_error_judged_with_own_fk(takes):
    """erik:filteredOrientationError is Z(τ, Ω) of the filtered pose (conventions §2, the §3.9
    half-turn about the aim allowed: erik's own lamp declares it), FK written here."""
    fout, _ = takes["filt"]
    sk = usd.read_skeleton(KEYS)
    filt = usd.read_joint_animation(fout).angles_rad
    tau = _attr(fout, "erik:target")
    z_file = _attr(fout, "erik:filteredOrientationError")
    aim = erik.error_function.aim_axis(sk)
    half = np.concatenate([[0.0], aim / np.linalg.norm(aim)])  # rotation by π about the aim
    mine = []
    for t, a in zip(tau, filt, strict=True):
        q = _end_orientation(sk, a)
        zs = [math.sqrt(max(0.0, 1.0 - abs(float(np.dot(t, qq))))) for qq in (q, _qmul(q, half))]
        mine.append(min(zs))
    np.testing.assert_allclose(z_file, mine, atol=2e-3)
    assert max(mine) > 0.01  # the filter lags: the filtered poses miss the targets somewhere


def test_one_warning_line_when_filtered_frames_miss_the_threshold(tmp_path, capsys):
    out, frames = tmp_path / "a.usda", tmp_path / "a.csv"
    assert run("animate", KEYS, "-t", TRACK, "-o", out, "--frames-csv", frames, "--rate", RATE, "-q") == 0
    cap = capsys.readouterr()
    warn = [ln for ln in cap.err.splitlines() if ln.startswith("erik: warning:")]
    err = _attr(out, "erik:filteredError")
    over = int((err > erik.Hyperparameters().threshold).sum())
    assert over > 0 and len(warn) == 1
    assert warn[0].startswith(f"erik: warning: motion filter: {over} of {len(err)} filtered frames exceed the error")
    assert f"{over} filtered frames over the threshold" in cap.out and "deviation from the solutions" in cap.out
    rows = list(csv.DictReader(open(frames)))
    assert sum(int(r["filtered_over_threshold"]) for r in rows) == over
    np.testing.assert_allclose([float(r["filtered_error"]) for r in rows], err, rtol=1e-6)


def test_no_filter_no_report_no_warning(takes, capsys):
    rout, rcsv = takes["raw"]
    assert _attr(rout, "erik:filteredError") is None and _attr(rout, "erik:error") is not None
    rows = list(csv.DictReader(open(rcsv)))
    assert all(r["filtered_error"] == "" and r["deviation_deg"] == "" for r in rows)
    out = pathlib.Path(rout).with_name("raw2.usda")
    assert run("animate", KEYS, "-t", TRACK, "-o", out, "--rate", 5, "--filter", "none", "-q") == 0
    cap = capsys.readouterr()
    assert "erik: warning" not in cap.err and "deviation" not in cap.out and "no filter" in cap.out


ARM = """<robot name="arm">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="tool"/>
  <joint name="pan" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="lift" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.2" rpy="0 {pitch!r} 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="twist" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0 0 0.2"/><axis xyz="1 0 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="mount" type="fixed"><parent link="l3"/><child link="tool"/><origin xyz="0 0 0.15"/></joint>
</robot>
"""


def test_csv_keyframes_recorded_against_another_zero_are_refused(tmp_path, capsys):
    """rig_loader.load_library runs check_robot_csv_zero on timed CSV keyframes (issue 13 item 6)."""
    from erik.io.urdf import read_urdf

    (tmp_path / "arm.urdf").write_text(ARM.format(pitch=0.0))
    (tmp_path / "shifted.urdf").write_text(ARM.format(pitch=math.radians(12.5)))
    rig = read_urdf(tmp_path / "arm.urdf").draft.complete()
    shifted = read_urdf(tmp_path / "shifted.urdf").draft.complete()
    times = np.array([0.0, 0.5, 1.0])
    keys = np.radians([[0.0, 10.0, 0.0], [20.0, 30.0, 10.0], [-10.0, 20.0, -5.0]])
    write_robot_csv(tmp_path / "mine.csv", times, keys, rig.names, degrees=True, rig=rig)
    write_robot_csv(tmp_path / "theirs.csv", times, keys, rig.names, degrees=True, rig=shifted)
    write_robot_csv(tmp_path / "old.csv", times, keys, rig.names, degrees=True)  # records no zero
    track = tmp_path / "track.csv"
    track.write_text("time_s,w,x,y,z\n0,1,0,0,0\n1,0.9659258,0,0.2588190,0\n")
    args = ["--skeleton", tmp_path / "arm.urdf", "-t", track, "--rate", 10, "-q"]
    assert run("animate", tmp_path / "theirs.csv", *args, "--csv", tmp_path / "o.csv") == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert err[-1].startswith(f"erik: error: {tmp_path / 'theirs.csv'}: erik-zero: the recorded zero")
    assert "joint 'lift'" in err[-1] and "12.5" in err[-1] and not (tmp_path / "o.csv").exists()
    for ok in ("mine.csv", "old.csv"):
        assert run("animate", tmp_path / ok, *args, "--csv", tmp_path / f"out_{ok}") == 0
        assert (tmp_path / f"out_{ok}").exists()


def test_orientation_frames_unchanged_from_the_loop_animate_had(tmp_path):
    """The loop animate had before the sequence API (written out here): solve with the previous
    frame's solution, then MotionFilter from the first solution; the same numbers, bit for bit."""
    from erik.motion_filter import MotionFilter

    keys = usd.read_joint_animation(KEYS)
    sk = usd.read_skeleton(KEYS)
    track = read_targets(ASSETS / "targets" / "sphere.csv")
    timed = type(track)(track.names[:6], track.wxyz[:6], np.arange(6) * 1.5, "sphere")
    solver = erik.Solver(sk)
    params = get_preset("Fast Smooth")
    new = animate(solver, keys.times_s, keys.angles_rad, timed, float(RATE), params)
    times = frame_times(0.0, 8.0, float(RATE))
    postures = interpolate_postures(keys.times_s, keys.angles_rad, times)
    prev = None
    solved = []
    for t, p in zip(times, postures, strict=True):
        r = solver.solve(timed.at(t), p, previous=prev)
        prev = np.array(r.angles)
        solved.append(prev)
    filt = MotionFilter(sk.lower, sk.upper, params, float(RATE), solved[0])
    filtered = np.array([filt.step(s) for s in solved])
    np.testing.assert_array_equal(new.solved_rad, np.array(solved))
    np.testing.assert_array_equal(new.filtered_rad, filtered)


def test_bundled_look_at_track_is_aimed_from_the_lamps_head(tmp_path, capsys):
    """assets/targets/look_at.usda holds points: by default each frame aims through its point
    as seen from the head (issue 14 item 4), judged with this file's FK of the lamp."""
    sk = usd.read_skeleton(KEYS)
    robot = tmp_path / "r.csv"
    assert run("animate", KEYS, "-t", TRACK, "--csv", robot, "--rate", 10, "--filter", "none", "-q") == 0
    assert "look-at from-end: 0 of 81 stopped short" in capsys.readouterr().out
    from erik.io.robot_csv import read_robot_csv

    track = read_targets(TRACK)
    _, times, angles = read_robot_csv(robot)
    aim_local = erik.error_function.aim_axis(sk)
    worst = 0.0
    for t, a in zip(times, angles, strict=True):
        p = np.array([np.interp(t, track.times_s, track.points[:, k]) for k in range(3)])
        q = _end_orientation(sk, a)
        pos = np.zeros(3)
        qq = np.array([1.0, 0.0, 0.0, 0.0])
        for axis, seg, th in zip(np.asarray(sk.axes), np.asarray(sk.segments), a, strict=True):
            qq = _qmul(qq, _quat_axis_angle(axis, th))
            pos = pos + Rotation_apply(qq, seg)
        aim = Rotation_apply(q, aim_local)
        d = (p - pos) / np.linalg.norm(p - pos)
        worst = max(worst, math.degrees(math.acos(min(1.0, float(aim @ d) / np.linalg.norm(aim)))))
    print(f"bundled look_at.usda at 10 Hz, unfiltered: seen from the head max {worst:.4f}°")
    assert worst <= 0.1


def Rotation_apply(q: np.ndarray, v: np.ndarray) -> np.ndarray:  # noqa: N802 - reads as the rotation it is
    """v rotated by the unit quaternion q: q (0, v) q*."""
    w, x, y, z = q
    conj = np.array([w, -x, -y, -z])
    return _qmul(_qmul(q, np.concatenate([[0.0], v])), conj)[1:]
