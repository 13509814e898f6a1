"""Robot joint-angle CSV: round trips, degree header, validation naming line and column, the recorded zero."""

import dataclasses
import math
import pathlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from erik.errors import FileFormatError
from erik.io.robot_csv import (
    RigZero,
    check_robot_csv_digest,
    check_robot_csv_zero,
    read_robot_csv,
    read_robot_csv_zero,
    write_robot_csv,
)
from erik.io.urdf import read_urdf
from erik.rig_model import Rig
from erik.rotations import quat_from_axis_angle, quat_multiply

NAMES = ["base", "shoulder", "elbow"]


def _sample(rng, frames=7):
    times = np.arange(frames) / 30.0
    angles = rng.uniform(-3.0, 3.0, size=(frames, len(NAMES)))
    return times, angles


@pytest.mark.parametrize("degrees", [False, True])
def test_round_trip(tmp_path, rng, degrees):
    times, angles = _sample(rng)
    path = tmp_path / "anim.csv"
    write_robot_csv(path, times, angles, NAMES, degrees=degrees)
    header = path.read_text().splitlines()[0]
    expected = "time_s," + ",".join(n + "_deg" if degrees else n for n in NAMES)
    assert header == expected
    names, t, a = read_robot_csv(path)
    assert names == tuple(NAMES)
    np.testing.assert_allclose(t, times, atol=1e-6)
    np.testing.assert_allclose(a, angles, rtol=1e-12, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-10, 10, allow_nan=False), min_size=2, max_size=12))
def test_round_trip_property(tmp_path_factory, values):
    path = tmp_path_factory.mktemp("csv") / "a.csv"
    angles = np.array(values).reshape(-1, 1)
    times = np.arange(len(values)) * 0.01
    write_robot_csv(path, times, angles, ["j"])
    _, t, a = read_robot_csv(path)
    np.testing.assert_array_equal(a, angles)


def test_degree_file_written_by_hand(tmp_path):
    path = tmp_path / "hand.csv"
    path.write_text("# a comment\ntime_s,a_deg,b_deg\n\n0.0,90,-45\n0.5, 180 ,0\n")
    names, t, a = read_robot_csv(path)
    assert names == ("a", "b")
    np.testing.assert_allclose(a, [[np.pi / 2, -np.pi / 4], [np.pi, 0.0]])
    np.testing.assert_allclose(t, [0.0, 0.5])


@pytest.mark.parametrize(
    "text, where, problem",
    [
        ("", "line 1", "empty file"),
        ("t,a\n0,1\n", "line 1, column 1", "time_s"),
        ("time_s\n0\n", "line 1, column 2", "no joint"),
        ("time_s,a,a\n0,1,2\n", "line 1, column 3", "duplicate"),
        ("time_s,a_deg,b\n0,1,2\n", "line 1, column 3", "mix"),
        ("time_s,a,b\n", "line 2", "no data rows"),
        ("time_s,a,b\n0,1,2\n0.1,1\n", "line 3, column 3", "expected 3 values"),
        ("time_s,a,b\n0,1,2\n0.1,1,2,3\n", "line 3, column 4", "expected 3 values"),
        ("time_s,a,b\n0,1,x\n", "line 2, column 3", "joint 'b': not a number"),
        ("time_s,a,b\n0,nan,1\n", "line 2, column 2", "not a finite"),
        ("time_s,a,b\n0,1,2\n0,1,2\n", "line 3, column 1", "does not increase"),
    ],
)
def test_bad_files_name_the_place(tmp_path, text, where, problem):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(FileFormatError) as info:
        read_robot_csv(path)
    err = info.value
    assert err.path == str(path)
    assert err.where == where
    assert problem in err.problem
    assert str(path) in str(err)


def test_failed_write_leaves_existing_file_untouched(tmp_path, rng):
    path = tmp_path / "keep.csv"
    path.write_text("precious\n")
    times, angles = _sample(rng)
    with pytest.raises(ValueError):
        write_robot_csv(path, times, angles[:, :2], NAMES)
    angles[3, 1] = np.nan
    with pytest.raises(ValueError):
        write_robot_csv(path, times, angles, NAMES)
    with pytest.raises(ValueError, match="duplicate"):
        write_robot_csv(path, times, angles, ["a", "a", "b"])
    assert path.read_text() == "precious\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.csv"]


# --- the zero a file was written against (docs/urdf.md, "Robot CSV") ------------------------

URDF = pathlib.Path(__file__).parent / "data" / "urdf" / "tilted_arm.urdf"


def _urdf_rig() -> Rig:
    return read_urdf(URDF).draft.complete()


def _shifted(rig: Rig, k: int, angle: float) -> Rig:
    """The same rig with joint k's zero moved by ``angle`` about its axis: R_k ← R_k · QAA(a_k, angle)."""
    rot = np.array(rig.rest_rotations)
    rot[k] = quat_multiply(rot[k], quat_from_axis_angle(rig.local_axes[k], angle))
    return dataclasses.replace(rig, rest_rotations=rot, zero_rule="bind")


def _write_with_rig(path, rig, rng, degrees=False):
    times = np.arange(5) / 10.0
    angles = rng.uniform(-0.5, 0.5, (5, rig.n_joints))
    write_robot_csv(path, times, angles, rig.names, degrees=degrees, rig=rig)
    return times, angles


def test_zero_recorded_before_the_header_and_read_back(tmp_path, rng):
    rig = _urdf_rig()
    path = tmp_path / "urdf.csv"
    times, angles = _write_with_rig(path, rig, rng, degrees=True)
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# erik-zero: rule=urdf joints=5 digest=") and lines[0].endswith(" rig=tilted_arm")
    assert lines[1].startswith("# erik-zero-joint: rest_wxyz=") and lines[1].endswith(" joint=pan")
    assert lines[6] == "time_s,pan_deg,lift_deg,elbow_deg,roll_deg,flex_deg"  # URDF joint names
    names, t, a = read_robot_csv(path)  # the data part reads as before
    assert names == rig.names
    np.testing.assert_allclose(a, angles, atol=1e-12)
    zero = read_robot_csv_zero(path)
    assert zero is not None and (zero.rule, zero.rig_name, zero.joints) == ("urdf", "tilted_arm", rig.names)
    np.testing.assert_array_equal(zero.rest_rotations, rig.rest_rotations)  # repr() keeps every bit
    np.testing.assert_array_equal(zero.axes, rig.local_axes)
    assert zero.digest == RigZero.of_rig(rig).digest
    assert check_robot_csv_zero(path, rig) is not None
    assert check_robot_csv_digest(path, zero.digest) is not None


def test_files_without_zero_still_read_and_mean_unchecked(repo, tmp_path, rng):
    """Files written before the zero lines (and without rig=) record none: nothing to check."""
    for path in (repo / "assets/robot/gaze_sweep.csv", tmp_path / "plain.csv"):
        if not path.exists():
            write_robot_csv(path, np.arange(3) * 0.1, rng.uniform(-1, 1, (3, 5)), _urdf_rig().names)
        assert read_robot_csv_zero(path) is None
        assert check_robot_csv_zero(path, _urdf_rig()) is None
        assert check_robot_csv_digest(path, "000000000000") is None
        read_robot_csv(path)


def test_shifted_zero_refused_naming_joint_and_degrees(tmp_path, rng):
    rig = _urdf_rig()
    path = tmp_path / "old.csv"
    _write_with_rig(path, rig, rng)
    other = _shifted(rig, 1, math.radians(12.5))
    with pytest.raises(FileFormatError) as info:
        check_robot_csv_zero(path, other)
    msg = str(info.value)
    assert msg == (
        f"{path}: erik-zero: the recorded zero (rig 'tilted_arm', rule 'urdf') differs from rig 'tilted_arm' "
        "(rule 'bind'): joint 'lift': zero shifted by 12.500° about its axis; a servo calibrated against one zero "
        "would move by the difference: write the file again with this rig, or play it against the rig that wrote it"
    )
    with pytest.raises(FileFormatError, match=r"written against zero [0-9a-f]{12} \(rig 'tilted_arm', rule 'urdf'\)"):
        check_robot_csv_digest(path, RigZero.of_rig(other).digest)


def test_other_differences_named(tmp_path, rng):
    rig = _urdf_rig()
    path = tmp_path / "a.csv"
    _write_with_rig(path, rig, rng)
    axes = np.array(rig.local_axes)
    axes[0] = -axes[0]
    rot = np.array(rig.rest_rotations)
    rot[4] = quat_multiply(rot[4], quat_from_axis_angle(np.cross(rig.local_axes[4], [0.6, 0.0, 0.8]), 0.3))
    other = dataclasses.replace(rig, local_axes=axes, rest_rotations=rot)
    with pytest.raises(FileFormatError) as info:
        check_robot_csv_zero(path, other)
    msg = str(info.value)
    assert "joint 'pan': axis differs by 180.000°" in msg
    assert "joint 'flex': rest frame turned by 17.189°" in msg
    missing = dataclasses.replace(rig, names=("pan", "lift", "elbow", "roll", "wrist"))
    with pytest.raises(FileFormatError, match="joint 'flex' is not in the rig"):
        check_robot_csv_zero(path, missing)


def test_same_zero_under_another_rule_name_is_accepted(tmp_path, rng):
    """Only the numbers decide: the same rest rotations under another rule shift nothing."""
    rig = _urdf_rig()
    path = tmp_path / "a.csv"
    _write_with_rig(path, rig, rng)
    assert check_robot_csv_zero(path, dataclasses.replace(rig, zero_rule="rest")) is not None
    assert check_robot_csv_zero(path, _shifted(rig, 2, 1e-8)) is not None  # below ZERO_TOL_RAD


def test_names_ending_in_deg_need_a_degree_file(tmp_path):
    """A URDF joint named 'wrist_deg' would read back as degrees from a radian header: refused; degrees work."""
    path = tmp_path / "d.csv"
    with pytest.raises(ValueError, match=r"\['wrist_deg'\] end in '_deg': a radian header would read as degrees"):
        write_robot_csv(path, [0.0], [[0.1, 0.2]], ["elbow", "wrist_deg"])
    assert not path.exists()
    write_robot_csv(path, [0.0], [[0.1, 0.2]], ["elbow", "wrist_deg"], degrees=True)
    names, _, a = read_robot_csv(path)
    assert names == ("elbow", "wrist_deg")
    np.testing.assert_allclose(a, [[0.1, 0.2]])


def test_write_refuses_names_outside_the_rig(tmp_path):
    path = tmp_path / "x.csv"
    with pytest.raises(ValueError, match=r"\['hand'\] are not joints of rig 'tilted_arm'"):
        write_robot_csv(path, [0.0], [[0.0]], ["hand"], rig=_urdf_rig())
    assert not path.exists()


@pytest.mark.parametrize(
    "edit, where, problem",
    [
        (lambda ls: [ls[0].replace(" digest=", " digest=f")] + ls[1:], "line 1", "does not match its erik-zero-joint"),
        (lambda ls: [ls[0].replace("joints=5", "joints=4")] + ls[1:], "line 1", "joints=4 but 5 erik-zero-joint"),
        (lambda ls: ["# erik-zero: rule=urdf"] + ls[1:], "line 1", "expected 'rule=R joints=N digest=D rig=NAME'"),
        (lambda ls: ls[:1] + ["# erik-zero-joint: axis=1,0,0 joint=pan"] + ls[2:], "line 2", "expected 'rest_wxyz"),
        (lambda ls: ls[:1] + [ls[1].replace("rest_wxyz=", "rest_wxyz=x")] + ls[2:], "line 2", "rest_wxyz must be 4"),
        (lambda ls: ls[1:], "", "erik-zero-joint lines without their '# erik-zero:' line"),
    ],
)
def test_malformed_zero_lines(tmp_path, rng, edit, where, problem):
    path = tmp_path / "m.csv"
    _write_with_rig(path, _urdf_rig(), rng)
    path.write_text("\n".join(edit(path.read_text().splitlines())) + "\n")
    with pytest.raises(FileFormatError) as info:
        read_robot_csv_zero(path)
    assert (info.value.where, str(info.value.path)) == (where, str(path))
    assert problem in info.value.problem


CALIBRATION = """[robot]
name = "tilted-arm"
baudrate = 115200
"""


def test_urdf_robot_csv_streams_dry_run(tmp_path, rng, capsys):
    """A robot CSV in URDF joint names, with its zero recorded, plays in `erik stream --dry-run`."""
    from erik.cli.main import main

    rig = _urdf_rig()
    joints = "".join(
        f'\n[[joint]]\nname = "{n}"\nchannel = {k}\nmin_deg = -90.0\nmax_deg = 90.0\n'
        "pulse_min = 500.0\npulse_max = 2500.0\nrange_deg = 180.0\n"
        for k, n in enumerate(rig.names)
    )
    cal = tmp_path / "arm.calibration.toml"
    cal.write_text(CALIBRATION + joints)
    path = tmp_path / "urdf.csv"
    _write_with_rig(path, rig, rng, degrees=True)
    code = main(["stream", str(path), "--calibration", str(cal), "--dry-run", "--rate", "20", "-q"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "dry run: 9 frames at 20 Hz; no requested value needed clamping" in out
