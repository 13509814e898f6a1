"""Angle zero on the robot side (issue 13 item 6): a calibration's ``rig_zero``, ``erik stream``'s checks.

A servo calibrated against one zero and sent angles measured from another moves by the
difference; every refusal here happens before a port is opened. The arm is hand-written
in the test (two joints, identity rest rotations), so the expected digest is computed
here from its definition (docs/urdf.md, "Robot CSV: the zero it was written against"):
12 hex digits of SHA-256 over ``name:w,x,y,z,ax,ay,az`` lines rounded to 1e-6; the
shifted arm turns the ``lift`` joint's origin by 12.5° about its own axis (+Y).
"""

from __future__ import annotations

import hashlib
import math
import pathlib

import numpy as np
import pytest

from erik.cli.main import main
from erik.errors import CalibrationError, FileFormatError
from erik.io.robot_csv import read_robot_csv, read_robot_csv_zero, write_robot_csv
from erik.io.urdf import read_urdf
from erik.robot import Bridge, FakeClock, SimulatedPort, load_calibration, load_stream, make_device_model
from erik.robot.calibration import Calibration
from erik.robot.calibration_file import parse_calibration
from erik.robot.calibration_zero import check_stream_zero, rig_zero_of, set_rig_zero

SHIFT_DEG = 12.5

URDF = """<robot name="arm">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="tool"/>
  <joint name="pan" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="lift" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.2" rpy="0 {pitch!r} 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="mount" type="fixed"><parent link="l2"/><child link="tool"/><origin xyz="0 0 0.15"/></joint>
</robot>
"""

CAL = """# my arm's servos
[robot]
name = "arm"   # hobby servos
{extra}
[[joint]]
name = "pan"
channel = 0
min_deg = -90.0
max_deg = 90.0
pulse_min = 500.0
pulse_max = 2500.0
range_deg = 180.0
{lift}"""

LIFT = """
[[joint]]
name = "lift"
channel = 1
min_deg = -90.0
max_deg = 90.0
pulse_min = 500.0
pulse_max = 2500.0
range_deg = 180.0
"""


def _digest(lines: list[tuple[str, tuple[float, ...]]]) -> str:
    """The digest by its definition, written apart from erik.io.robot_csv."""
    h = hashlib.sha256()
    for name, vals in lines:
        h.update((name + ":" + ",".join(f"{v:.6f}" for v in vals) + "\n").encode())
    return h.hexdigest()[:12]


#: The arm's zero: identity rest rotations, axes +Z (pan) and +Y (lift).
PAN = ("pan", (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0))
LIFT_ZERO = ("lift", (1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0))
ZERO = _digest([PAN, LIFT_ZERO])
ZERO_PAN = _digest([PAN])
half = math.radians(SHIFT_DEG) / 2
SHIFTED = _digest([PAN, ("lift", (math.cos(half), 0.0, math.sin(half), 0.0, 0.0, 1.0, 0.0))])


@pytest.fixture
def arm(tmp_path):
    """(folder, rig, shifted rig): the URDFs, a robot CSV with its zero, one without, the shifted arm's CSV."""
    (tmp_path / "arm.urdf").write_text(URDF.format(pitch=0.0))
    (tmp_path / "shifted.urdf").write_text(URDF.format(pitch=math.radians(SHIFT_DEG)))
    rig = read_urdf(tmp_path / "arm.urdf").draft.complete()
    shifted = read_urdf(tmp_path / "shifted.urdf").draft.complete()
    times = np.arange(6) / 10.0
    angles = np.outer(np.sin(times), [0.3, 0.4])
    write_robot_csv(tmp_path / "run.csv", times, angles, rig.names, degrees=True, rig=rig)
    write_robot_csv(tmp_path / "old.csv", times, angles, rig.names, degrees=True)
    write_robot_csv(tmp_path / "shifted_run.csv", times, angles, rig.names, degrees=True, rig=shifted)
    return tmp_path, rig, shifted


def _cal(path: pathlib.Path, rig_zero: str | None = None, lift: bool = True) -> pathlib.Path:
    extra = f'rig_zero = "{rig_zero}"\n' if rig_zero is not None else ""
    path.write_text(CAL.format(extra=extra, lift=LIFT if lift else ""))
    return path


def _stream(capsys, *args: object) -> tuple[int, str, str]:
    code = main(["stream", *map(str, args), "--dry-run", "--rate", "5"])
    out, err = capsys.readouterr()
    return code, out, err


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


# -- the digest and the calibration's key --------------------------------------------------


def test_digest_by_its_definition(arm):
    folder, rig, shifted = arm
    assert read_robot_csv_zero(folder / "run.csv").digest == ZERO
    assert read_robot_csv_zero(folder / "shifted_run.csv").digest == SHIFTED
    assert rig_zero_of(rig, ["pan", "lift"]) == ZERO and rig_zero_of(shifted, ["lift", "pan"]) == SHIFTED
    assert rig_zero_of(rig, ["pan"]) == ZERO_PAN
    cal = load_calibration(_cal(folder / "cal.toml"))
    assert rig_zero_of(rig, cal) == ZERO


def test_calibration_records_rig_zero(arm, repo):
    folder, _, _ = arm
    assert load_calibration(_cal(folder / "cal.toml", ZERO)).rig_zero == ZERO
    assert load_calibration(_cal(folder / "none.toml")).rig_zero is None
    for bundled in ("erik-c5.calibration.toml", "erik-c5-dynamixel.calibration.toml"):
        assert load_calibration(repo / "assets/robot" / bundled).rig_zero is None  # unchanged, still valid


@pytest.mark.parametrize("bad", ["xyz", "3F1C0A9B27DE", "3f1c0a9b27", 12])
def test_bad_rig_zero_is_refused(arm, bad):
    folder, _, _ = arm
    text = CAL.format(extra=f"rig_zero = {bad!r}\n".replace("'", '"'), lift=LIFT)
    with pytest.raises(CalibrationError) as exc:
        parse_calibration(text, source="cal.toml")
    assert str(exc.value) == (
        "cal.toml: [robot] rig_zero must be the 12 lower-case hex digits of a rig zero (`erik stream --dry-run` "
        f"prints the line to paste), got {bad!r}"
    )
    cal = load_calibration(_cal(folder / "cal.toml"))
    with pytest.raises(CalibrationError, match=r"^calibration: \[robot\] rig_zero must be the 12"):
        Calibration(cal.joints, rig_zero=bad)  # the constructor, by the same rule


def test_bad_rig_zero_in_stream_is_one_line(arm, capsys):
    folder, _, _ = arm
    (folder / "bad.toml").write_text(CAL.format(extra='rig_zero = "zero"\n', lift=LIFT))
    code, _, err = _stream(capsys, folder / "run.csv", "--calibration", folder / "bad.toml")
    assert code == 2
    assert _one_line(err).startswith(f"erik: error: {folder / 'bad.toml'}: [robot] rig_zero must be the 12 ")


def test_calibrated_joint_not_in_the_rig(arm):
    _, rig, _ = arm
    with pytest.raises(CalibrationError) as exc:
        rig_zero_of(rig, ["pan", "wrist"])
    assert str(exc.value) == (
        "calibrated joint(s) 'wrist' are not joints of rig 'arm' (pan, lift): its zero cannot be recorded for them"
    )


# -- refusals, each one line, exit status 2 ------------------------------------------------


def test_csv_zero_differs_from_calibration(arm, capsys):
    folder, _, _ = arm
    cal = _cal(folder / "cal.toml", ZERO)
    code, out, err = _stream(capsys, folder / "shifted_run.csv", "--calibration", cal)
    assert code == 2 and "t=" not in out
    assert _one_line(err) == (
        f"erik: error: {folder / 'shifted_run.csv'}: erik-zero: written against zero {SHIFTED} (rig 'arm', rule "
        f"'urdf'), but {cal} was calibrated against zero {ZERO} ([robot] rig_zero): a servo would move by the "
        "difference (check against the calibrated rig, `erik stream --skeleton`, to see which joint by how much); "
        f'write the file again with the calibrated rig, or recalibrate and set rig_zero = "{SHIFTED}"'
    )


def test_csv_zero_differs_from_skeleton_names_the_joint(arm, capsys):
    folder, _, _ = arm
    code, _, err = _stream(
        capsys, folder / "run.csv", "--calibration", _cal(folder / "cal.toml"), "--skeleton", folder / "shifted.urdf"
    )
    assert code == 2
    line = _one_line(err)
    assert line.startswith(f"erik: error: {folder / 'run.csv'}: erik-zero: the recorded zero (rig 'arm', rule 'urdf')")
    assert f"joint 'lift': zero shifted by {SHIFT_DEG:.3f}° about its axis" in line
    assert "'pan'" not in line  # only the joint that moved
    assert "write the file again with this rig" in line


def test_skeleton_zero_differs_from_calibration(arm, capsys):
    folder, _, _ = arm
    cal = _cal(folder / "cal.toml", ZERO)
    skeleton = folder / "shifted.urdf"
    code, _, err = _stream(capsys, folder / "shifted_run.csv", "--calibration", cal, "--skeleton", skeleton)
    assert code == 2
    assert _one_line(err) == (
        f"erik: error: {cal}: [robot] rig_zero: the servos were calibrated against zero {ZERO}, but rig 'arm' "
        f"({skeleton}) (rule 'urdf') has zero {SHIFTED}: a servo would move by the difference; check against the rig "
        f'the calibration was made with, or recalibrate and set rig_zero = "{SHIFTED}"'
    )


def test_rig_file_with_a_turned_axis_is_refused(arm, capsys):
    folder, _, _ = arm
    assert main(["rig", "init", str(folder / "arm.urdf"), "-o", str(folder / "arm.rig.toml")]) == 0
    text = (folder / "arm.rig.toml").read_text()
    (folder / "flipped.rig.toml").write_text(text.replace('axis = "Y"', 'axis = "-Y"'))
    capsys.readouterr()
    code, _, err = _stream(
        capsys, folder / "run.csv", "--calibration", _cal(folder / "cal.toml"), "--rig", folder / "flipped.rig.toml"
    )
    assert code == 2
    assert "joint 'lift': axis differs by 180.000°" in _one_line(err)


def test_rig_file_without_skeleton_and_chain_flags_alone(arm, capsys):
    folder, _, _ = arm
    assert main(["rig", "init", str(folder / "arm.urdf"), "-o", str(folder / "arm.rig.toml")]) == 0
    lines = (folder / "arm.rig.toml").read_text().splitlines()
    (folder / "bare.rig.toml").write_text("\n".join(ln for ln in lines if not ln.startswith("skeleton =")))
    capsys.readouterr()
    cal = _cal(folder / "cal.toml")
    code, _, err = _stream(capsys, folder / "run.csv", "--calibration", cal, "--rig", folder / "bare.rig.toml")
    assert code == 2
    assert _one_line(err) == (
        f"erik: error: {folder / 'bare.rig.toml'}: skeleton: the rig file names no skeleton: give it with "
        "--skeleton FILE"
    )
    code, _, err = _stream(capsys, folder / "run.csv", "--calibration", cal, "--root", "base")
    assert code == 2
    assert _one_line(err) == (
        "erik: error: --root / --tip choose the chain of --skeleton (or of --rig's skeleton); give one "
        "(see 'erik stream --help')"
    )


# -- accepted: the same zero, and files without the records as before ---------------------


def test_same_zero_plays_and_says_so(arm, capsys):
    folder, _, _ = arm
    cal = _cal(folder / "cal.toml", ZERO)
    code, out, _ = _stream(capsys, folder / "run.csv", "--calibration", cal)
    assert code == 0
    assert out.splitlines()[1] == f"zero {ZERO} (rig 'arm', rule 'urdf'), recorded in the CSV; matches {cal}'s rig_zero"
    code, out, _ = _stream(capsys, folder / "run.csv", "--calibration", cal, "--skeleton", folder / "arm.urdf")
    assert code == 0
    assert out.splitlines()[1] == (
        f"zero {ZERO} (rig 'arm', rule 'urdf'), recorded in the CSV, checked against rig 'arm' "
        f"({folder / 'arm.urdf'}); matches {cal}'s rig_zero"
    )
    # the rig file's own skeleton (relative to its folder) when --skeleton is not given
    assert main(["rig", "init", str(folder / "arm.urdf"), "-o", str(folder / "arm.rig.toml")]) == 0
    capsys.readouterr()
    code, out, _ = _stream(capsys, folder / "run.csv", "--calibration", cal, "--rig", folder / "arm.rig.toml")
    assert code == 0 and f"; matches {cal}'s rig_zero" in out.splitlines()[1]


def test_a_partial_calibration_records_its_joints_zero(arm, capsys):
    folder, _, _ = arm
    for digest in (ZERO_PAN, ZERO):  # the calibrated joints' zero, or the CSV's own digest
        cal = _cal(folder / "pan.toml", digest, lift=False)
        code, out, _ = _stream(capsys, folder / "run.csv", "--calibration", cal)
        assert code == 0, digest
        assert "note: animation joint(s) without calibration, not sent: lift" in out
    cal = _cal(folder / "pan.toml", None, lift=False)
    code, out, _ = _stream(capsys, folder / "run.csv", "--calibration", cal)
    assert f'add `rig_zero = "{ZERO_PAN}"` under [robot]' in out


def test_files_without_the_records_play_as_before(arm, capsys, repo):
    folder, _, _ = arm
    code, out, _ = _stream(capsys, folder / "old.csv", "--calibration", _cal(folder / "none.toml"))
    assert code == 0
    assert out.splitlines()[1] == (
        "zero not recorded (neither the animation nor the calibration records one): played as it is"
    )
    cal = _cal(folder / "cal.toml", ZERO)
    code, out, _ = _stream(capsys, folder / "old.csv", "--calibration", cal)
    assert code == 0
    assert out.splitlines()[1] == (
        f"zero not recorded in the animation: it cannot be checked against {cal}'s rig_zero {ZERO}; played as it is"
    )
    code, out, _ = _stream(capsys, folder / "old.csv", "--calibration", cal, "--skeleton", folder / "arm.urdf")
    assert code == 0
    assert out.splitlines()[1] == (
        f"zero not recorded in the animation: its angles are taken as measured from zero {ZERO} of rig 'arm' "
        f"({folder / 'arm.urdf'}) (rule 'urdf'); matches {cal}'s rig_zero"
    )
    # a calibration without the key plays a CSV that records one, and prints the line to paste
    code, out, _ = _stream(capsys, folder / "run.csv", "--calibration", _cal(folder / "none.toml"))
    assert code == 0
    assert f'records no zero: add `rig_zero = "{ZERO}"` under [robot]' in out.splitlines()[1]
    # the bundled animation and calibration: the frames of before, and the note
    anim, bundled = repo / "assets/robot/gaze_sweep.csv", repo / "assets/robot/erik-c5.calibration.toml"
    code, out, _ = _stream(capsys, anim, "--calibration", bundled)
    assert code == 0 and out.splitlines()[1].startswith("zero not recorded (neither")
    src = load_stream(anim, bundled)
    names, times, angles = read_robot_csv(anim)
    np.testing.assert_array_equal(src.angles_rad, angles)
    assert src.zero.digest is None


def test_usd_animation_records_no_zero(arm, capsys):
    usd = pytest.importorskip("erik.io.usd")
    import erik

    folder, _, _ = arm
    path = folder / "anim.usda"
    usd.write_joint_animation(path, erik.preset("C"), np.radians([[0, 20, -40, 0, 0], [10, 20, -40, 0, 0]]))
    cal = folder / "c5.toml"
    text = (pathlib.Path(__file__).parents[1] / "assets/robot/erik-c5.calibration.toml").read_text()
    cal.write_text(text)
    set_rig_zero(cal, ZERO)
    code, out, _ = _stream(capsys, path, "--calibration", cal)
    assert code == 0
    assert out.splitlines()[1].startswith(f"zero not recorded in the animation: it cannot be checked against {cal}")


# -- the helper that writes the key -------------------------------------------------------


def test_paste_the_printed_line_then_the_zero_is_checked(arm, capsys):
    folder, _, _ = arm
    cal = _cal(folder / "cal.toml")
    _, out, _ = _stream(capsys, folder / "run.csv", "--calibration", cal)
    line = out.splitlines()[1]
    paste = line.split("add `", 1)[1].split("`", 1)[0]
    assert paste == f'rig_zero = "{ZERO}"'
    cal.write_text(cal.read_text().replace("[robot]\n", f"[robot]\n{paste}\n"))  # what a builder does by hand
    assert _stream(capsys, folder / "run.csv", "--calibration", cal)[0] == 0
    assert _stream(capsys, folder / "shifted_run.csv", "--calibration", cal)[0] == 2


def test_set_rig_zero_keeps_the_file(arm):
    folder, _, _ = arm
    cal = _cal(folder / "cal.toml")
    before = cal.read_text().splitlines()
    set_rig_zero(cal, ZERO)
    after = cal.read_text().splitlines()
    assert after == before[:2] + [f'rig_zero = "{ZERO}"'] + before[2:]  # comments and order kept
    set_rig_zero(cal, SHIFTED)  # replaced, not added twice
    assert cal.read_text().splitlines() == before[:2] + [f'rig_zero = "{SHIFTED}"'] + before[2:]
    assert load_calibration(cal).rig_zero == SHIFTED
    bare = folder / "bare.toml"
    bare.write_text(LIFT)
    set_rig_zero(bare, ZERO)
    assert load_calibration(bare).rig_zero == ZERO and bare.read_text().startswith("[robot]\n")
    text = cal.read_text()
    with pytest.raises(CalibrationError, match=r"\[robot\] rig_zero must be the 12 lower-case hex digits"):
        set_rig_zero(cal, "nonsense")
    assert cal.read_text() == text  # refused: the file is unchanged


# -- never a shifted zero to the hardware: refused before a port is opened -----------------


class _PortOpened(RuntimeError):
    pass


def test_refusal_comes_before_the_port_opens(arm, capsys, monkeypatch):
    import erik.cli.stream as cli_stream

    folder, _, _ = arm
    calls = []

    def spy(*args, **kwargs):
        calls.append(args)
        raise _PortOpened

    monkeypatch.setattr(cli_stream, "stream_animation", spy)
    cal = _cal(folder / "cal.toml", ZERO)
    code = main(["stream", str(folder / "shifted_run.csv"), "--calibration", str(cal), "--port", "loop://"])
    assert code == 2 and calls == []
    assert "calibrated against zero" in _one_line(capsys.readouterr().err)
    with pytest.raises(_PortOpened):  # the same command with the calibrated zero goes on to open the port
        main(["stream", str(folder / "run.csv"), "--calibration", str(cal), "--port", "loop://"])
    assert len(calls) == 1


def test_accepted_stream_reaches_the_simulated_device(arm):
    """load_stream's checks, then a Bridge on a fake clock: the device gets the calibration's map of the CSV."""
    folder, rig, shifted = arm
    cal = load_calibration(_cal(folder / "cal.toml", ZERO))
    opened = []
    clock = FakeClock(100.0)
    model = make_device_model("ascii", cal.channels)

    def opener():
        opened.append(1)
        return SimulatedPort(model, clock, 115200, report_queue=False)

    with pytest.raises(FileFormatError):
        load_stream(folder / "shifted_run.csv", cal, "ascii")
    with pytest.raises(CalibrationError, match="calibrated against zero"):
        load_stream(folder / "run.csv", cal, "ascii", rig=shifted)
    with pytest.raises(FileFormatError, match="zero shifted by"):
        load_stream(folder / "run.csv", load_calibration(_cal(folder / "none.toml")), "ascii", rig=shifted)
    assert opened == []  # nothing to hand to a Bridge: no port was opened
    src = load_stream(folder / "run.csv", cal, "ascii", rig=rig, rig_source="arm.urdf")
    assert src.zero.digest == ZERO and src.zero.where == "the CSV"
    bridge = Bridge(cal, "ascii", opener, clock=clock, sleep=clock.sleep, ease_s=0.0)
    bridge.start(thread=False)
    last = src.angles_rad[-1]
    while clock() < 104.0:  # a solver submitting the last frame (the bridge holds after 0.5 s without one)
        bridge.submit(last)
        bridge.run_for(0.1)
    bridge.stop(rest=False)
    assert opened == [1]
    final = model.applied[-1].values
    expected = [1500.0 + 2000.0 / math.pi * a for a in last]  # pulse_min/max 500/2500 over 180°: the map by hand
    assert np.abs(np.array([final[0], final[1]]) - expected).max() <= 1.0  # one wire unit (integers, filter)


def test_check_stream_zero_as_a_value(arm):
    folder, rig, _ = arm
    cal = load_calibration(_cal(folder / "cal.toml"))
    zero = check_stream_zero(folder / "run.csv", cal)
    assert (zero.digest, zero.rig_name, zero.rule, zero.paste_line) == (ZERO, "arm", "urdf", f'rig_zero = "{ZERO}"')
    assert check_stream_zero(folder / "old.csv", cal).digest is None
    assert check_stream_zero(folder / "old.csv", cal, rig).where == "the rig"


# -- the round trip: erik warp → robot CSV with its zero → erik stream --dry-run ----------


def test_warp_robot_csv_zero_stream_round_trip(arm, capsys):
    folder, rig, _ = arm
    (folder / "postures.csv").write_text("name,pan_deg,lift_deg\nrest,0,10\nreach,30,-40\n")
    (folder / "targets.csv").write_text("name,yaw_deg,pitch_deg,roll_deg\nleft,30,0,0\nup,0,-30,0\n")
    robot = folder / "robot.csv"
    args = ["warp", folder / "postures.csv", "--skeleton", folder / "arm.urdf", "-t", folder / "targets.csv"]
    assert main([*map(str, args), "--robot-csv", str(robot), "-q"]) == 0, capsys.readouterr()
    zero = read_robot_csv_zero(robot)
    assert zero is not None and zero.digest == ZERO, "erik warp --robot-csv records the rig's zero"
    cal = _cal(folder / "cal.toml")
    capsys.readouterr()
    code, out, _ = _stream(capsys, robot, "--calibration", cal)
    assert code == 0
    paste = out.splitlines()[1].split("add `", 1)[1].split("`", 1)[0]
    set_rig_zero(cal, paste.split('"')[1])
    code, out, _ = _stream(capsys, robot, "--calibration", cal, "--skeleton", folder / "arm.urdf")
    assert code == 0
    assert out.splitlines()[1].endswith(f"matches {cal}'s rig_zero")
    assert out.splitlines()[-1].startswith("dry run: ")
    # the rig's zero changes (another rest pose of 'lift'): the same calibration refuses the new CSV
    assert main([*map(str, args[:3]), str(folder / "shifted.urdf"), *map(str, args[4:]), "--robot-csv",
                 str(folder / "robot2.csv"), "-q"]) == 0  # fmt: skip
    capsys.readouterr()
    code, _, err = _stream(capsys, folder / "robot2.csv", "--calibration", cal)
    assert code == 2 and f"calibrated against zero {ZERO}" in _one_line(err)


def test_calibration_for_another_robot_checked_against_a_rig(arm, capsys, repo):
    folder, _, _ = arm
    bundled = repo / "assets/robot/erik-c5.calibration.toml"
    code, _, err = _stream(capsys, repo / "assets/robot/gaze_sweep.csv", "--calibration", bundled, "--skeleton",
                           folder / "arm.urdf")  # fmt: skip
    assert code == 2
    assert _one_line(err) == (
        f"erik: error: {bundled}: calibrated joint(s) 'j0_Y', 'j1_X', 'j2_X', 'j3_Z', 'j4_Y' are not joints of rig "
        "'arm' (pan, lift): its zero cannot be recorded for them; check against the rig the calibration is for"
    )
    code, out, _ = _stream(capsys, repo / "assets/robot/gaze_sweep.csv", "--calibration", bundled, "--skeleton", "C")
    assert code == 0 and "of rig 'C' (rule 'canonical')" in out.splitlines()[1]  # erik's own preset: its zero


def test_animate_take_records_the_zero_stream_checks(arm, capsys):
    folder, rig, _ = arm
    keys = folder / "keys.csv"
    write_robot_csv(keys, [0.0, 0.5], np.radians([[0.0, 10.0], [20.0, -30.0]]), rig.names, degrees=True, rig=rig)
    (folder / "track.csv").write_text("time_s,yaw_deg,pitch_deg,roll_deg\n0.0,10,0,0\n0.5,20,-10,0\n")
    take = folder / "take.csv"
    args = ["animate", keys, "--skeleton", folder / "arm.urdf", "-t", folder / "track.csv", "--csv", take, "-q"]
    assert main(list(map(str, args))) == 0, capsys.readouterr()
    assert read_robot_csv_zero(take).digest == ZERO
    capsys.readouterr()
    code, out, _ = _stream(capsys, take, "--calibration", _cal(folder / "cal.toml", ZERO))
    assert code == 0 and out.splitlines()[1].endswith("'s rig_zero") and "matches" in out.splitlines()[1]
    code, _, err = _stream(capsys, take, "--calibration", _cal(folder / "v2.toml", SHIFTED))
    assert code == 2 and f"calibrated against zero {SHIFTED}" in _one_line(err)
