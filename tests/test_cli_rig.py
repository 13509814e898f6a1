"""``erik rig init`` and the rig flags of ``erik warp`` / ``animate`` / ``evaluate``, end to end.

Inputs no erik code wrote: the hand-written URDF of tests/data/urdf and the arm Blender
built and exported with its own USD exporter (tests/data/usd_foreign). Judged with maths
written here (a URDF forward kinematics by 4×4 matrices; Blender's own world matrices;
Blender's own importer on the output) and every refusal with its one-line message.
"""

from __future__ import annotations

import csv
import json
import math
import os
import pathlib
import subprocess
import sys
import tomllib
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from erik.cli import _options
from erik.cli.main import main

DATA = pathlib.Path(__file__).resolve().parent / "data"
URDF = DATA / "urdf" / "tilted_arm.urdf"
BLENDER_USD = DATA / "usd_foreign" / "blender_arm.usda"
BLENDER_INFO = DATA / "usd_foreign" / "blender_arm.json"
ASSETS = pathlib.Path(__file__).resolve().parent.parent / "assets"
LIB = ASSETS / "libraries" / "lamp6_expressive.usda"
YAW = ASSETS / "targets" / "yaw_sweep.csv"
URDF_JOINTS = ("pan", "lift", "elbow", "roll", "flex")


def run(*args: object) -> int:
    return main([str(a) for a in args])


def _err_line(capsys: pytest.CaptureFixture[str]) -> str:
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip() and not ln.startswith("erik: warning")]
    assert lines and lines[-1].startswith("erik: error: "), lines
    assert not any("Traceback" in ln for ln in lines)
    return lines[-1]


def _rot_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Angle of the rotation between two rotation matrices [deg]."""
    c = (np.trace(a.T @ b) - 1.0) / 2.0
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def _mat(q_wxyz: np.ndarray) -> np.ndarray:
    return Rotation.from_quat(np.roll(np.asarray(q_wxyz, dtype=float), -1)).as_matrix()


def _wxyz(m: np.ndarray) -> np.ndarray:
    return np.roll(Rotation.from_matrix(m).as_quat(), 1)


# -- an independent URDF forward kinematics (xml.etree + 4×4 matrices) ---------------------


def _urdf_fk(path: pathlib.Path, tip: str, angles: dict[str, float]) -> np.ndarray:
    """The tip link's 4×4 pose in the tree root's frame, URDF's own rules (rpy = Rz·Ry·Rx)."""
    by_child = {j.find("child").get("link"): j for j in ET.parse(path).getroot().iter("joint")}
    chain = []
    link = tip
    while link in by_child:
        chain.append(by_child[link])
        link = by_child[link].find("parent").get("link")
    m = np.eye(4)
    for j in reversed(chain):
        o = j.find("origin")
        xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
        rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
        t = np.eye(4)
        t[:3, :3] = Rotation.from_euler("ZYX", rpy[::-1]).as_matrix()
        t[:3, 3] = xyz
        m = m @ t
        if j.get("type") in ("revolute", "continuous"):
            ax = j.find("axis")
            a = np.array([float(v) for v in (ax.get("xyz") if ax is not None else "1 0 0").split()])
            r = np.eye(4)
            r[:3, :3] = Rotation.from_rotvec(a / np.linalg.norm(a) * angles[j.get("name")]).as_matrix()
            m = m @ r
    return m


def _write_targets(path: pathlib.Path, quats: list[np.ndarray]) -> pathlib.Path:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["name", "w", "x", "y", "z"])
        for i, q in enumerate(quats):
            w.writerow([f"t{i}", *(repr(float(v)) for v in q)])
    return path


# -- erik rig init ------------------------------------------------------------------------


def test_rig_init_urdf_writes_the_axes_and_limits_of_the_file(tmp_path, capsys):
    out = tmp_path / "arm.rig.toml"
    assert run("rig", "init", URDF, "-o", out) == 0
    printed = capsys.readouterr().out
    assert printed.splitlines()[0].startswith(f"wrote {out}: 5 joints, pan → flex")
    assert "axes from the URDF joint's <axis>: pan, lift, elbow, roll, flex" in printed and "BLANK" not in printed
    data = tomllib.loads(out.read_text())
    assert data["zero_rule"] == "urdf" and data["root"] == "world" and data["tip"] == "tool"
    assert data["skeleton"] == pathlib.Path(os.path.relpath(URDF, tmp_path)).as_posix()
    assert data["joints"]["roll"]["min_deg"] == -180.0  # a continuous joint: the full turn
    # an existing rig file is kept, unless --force
    assert run("rig", "init", URDF, "-o", out) == 2
    assert "arm.rig.toml: exists (it may hold limits set by hand); pass --force to overwrite it" in _err_line(capsys)
    assert run("rig", "init", URDF, "-o", out, "--force") == 0
    assert run("rig", "init", URDF, "-o", tmp_path / "arm.txt") == 2
    assert "arm.txt: a rig file must end in .toml" in _err_line(capsys)
    assert run("rig", "init", "C", "--root", "j0", "-o", tmp_path / "c.toml") == 2
    assert "C: --root / --tip choose a chain in a USD or URDF skeleton; C is one chain already" in _err_line(capsys)


def test_rig_init_default_path_next_to_the_skeleton(tmp_path, capsys):
    urdf = tmp_path / "robot.urdf"
    urdf.write_bytes(URDF.read_bytes())
    assert run("rig", "init", urdf) == 0
    assert (tmp_path / "robot.rig.toml").exists()
    assert tomllib.loads((tmp_path / "robot.rig.toml").read_text())["skeleton"] == "robot.urdf"


def test_rig_init_notes_a_zero_end_segment(tmp_path, capsys):
    """The tip link on the last joint's origin (ABB's tool0): the template's end segment is
    zero, and rig init says how to give the tool's length; the tilted arm's tool is not."""
    urdf = tmp_path / "flat.urdf"
    urdf.write_text(
        '<robot name="f"><link name="a"/><link name="b"/><link name="c"/>'
        '<joint name="j1" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 0.3"/>'
        '<axis xyz="0 1 0"/><limit lower="-1" upper="1"/></joint>'
        '<joint name="j2" type="revolute"><parent link="b"/><child link="c"/><origin xyz="0 0 0.3"/>'
        '<axis xyz="1 0 0"/><limit lower="-1" upper="1"/></joint></robot>'
    )
    assert run("rig", "init", urdf, "-o", tmp_path / "f.rig.toml") == 0
    out = capsys.readouterr().out
    assert "the tip sits on the origin of joint 'j2', so the end segment is zero" in out
    assert tomllib.loads((tmp_path / "f.rig.toml").read_text())["end_segment"] == [0.0, 0.0, 0.0]
    assert run("rig", "init", URDF, "-o", tmp_path / "arm.rig.toml") == 0
    assert "end segment is zero" not in capsys.readouterr().out


def test_a_missing_skeleton_is_one_line_naming_it(tmp_path, capsys):
    missing = tmp_path / "missing.urdf"
    assert run("rig", "init", missing) == 2
    assert _err_line(capsys) == f"erik: error: {missing}: no such file"
    lib = tmp_path / "p.csv"
    lib.write_text("name,j0_deg\nrest,0\n")
    assert run("warp", lib, "--skeleton", missing, "-t", YAW, "--csv", tmp_path / "o.csv") == 2
    assert _err_line(capsys) == f"erik: error: {missing}: no such file"


def test_a_rig_file_widening_the_urdfs_limits_is_warned_about(tmp_path, capsys):
    """The rig file is what erik solves, writes and streams within: a limit there past the
    URDF's own (a typo, a copied file) is said on every load; one inside it is not."""
    rig = tmp_path / "arm.rig.toml"
    assert run("rig", "init", URDF, "-o", rig) == 0
    text = rig.read_text()
    wide = tmp_path / "wide.rig.toml"
    wide.write_text(text.replace("max_deg = 120.32113697747289", "max_deg = 150.0", 1))
    narrow = tmp_path / "narrow.rig.toml"
    narrow.write_text(text.replace("max_deg = 120.32113697747289", "max_deg = 90.0", 1))
    assert "max_deg = 150.0" in wide.read_text() and "max_deg = 90.0" in narrow.read_text()
    capsys.readouterr()
    lib = tmp_path / "p.csv"
    lib.write_text("name," + ",".join(f"{j}_deg" for j in URDF_JOINTS) + "\nrest,10,20,30,40,50\n")
    targets = ASSETS / "targets" / "sphere.csv"
    assert run("warp", lib, "--skeleton", URDF, "--rig", wide, "-t", targets, "--csv", tmp_path / "o.csv", "-q") == 0
    err = capsys.readouterr().err
    assert "wide.rig.toml: joint 'lift': limits [-22.9°, 150.0°] go past " in err, err
    assert "tilted_arm.urdf's [-22.9°, 120.3°]; erik solves, writes and streams within the rig file's" in err
    lift = [math.degrees(float(r["lift_rad"])) for r in csv.DictReader(open(tmp_path / "o.csv"))]
    assert max(lift) <= 150.0  # within the rig file's limits, which the warning is about
    assert run("warp", lib, "--skeleton", URDF, "--rig", narrow, "-t", targets, "--csv", tmp_path / "n.csv", "-q") == 0
    assert "go past" not in capsys.readouterr().err


# -- the Blender arm: rig init → warp → Blender's importer -------------------------------


@pytest.fixture(scope="module")
def blender_rig(tmp_path_factory):
    d = tmp_path_factory.mktemp("blender")
    rig = d / "arm.rig.toml"
    assert run("rig", "init", BLENDER_USD, "--root", "upper", "--tip", "claw", "-o", rig) == 0
    return rig


def test_rig_init_blender_export_guesses_axes_and_sets_no_limits(blender_rig, capsys):
    info = json.loads(BLENDER_INFO.read_text())
    data = tomllib.loads(blender_rig.read_text())
    assert [data["joints"][nm]["axis"] for nm in info["arm"]] == info["axes"]
    assert data["zero_rule"] == "bind" and data["symmetric_endpoint"] is False
    assert all(data["joints"][nm]["min_deg"] == -180.0 for nm in info["arm"])
    assert "set your limits" in blender_rig.read_text()


_TWISTERS_ONLY = """<robot name="tw">
  <link name="a"/><link name="b"/><link name="c"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1"/></joint>
  <joint name="j2" type="revolute"><parent link="b"/><child link="c"/><origin xyz="0 0 0.5"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1"/></joint>
</robot>
"""


def test_a_chain_whose_posture_term_counts_nothing_is_reported(tmp_path, capsys):
    """Two twisters on one axis: no bend to keep. rig init notes it, warp warns (stderr)
    and still writes its output; a chain with a bend gets no such line."""
    urdf = tmp_path / "tw.urdf"
    urdf.write_text(_TWISTERS_ONLY)
    assert run("rig", "init", urdf, "-o", tmp_path / "tw.rig.toml") == 0
    printed = capsys.readouterr()
    assert "note: " in printed.out and "the posture term counts no joint of this chain" in printed.out
    lib = tmp_path / "p.csv"
    lib.write_text("name,j1_deg,j2_deg\nrest,10,20\n")
    assert (
        run("warp", lib, "--skeleton", urdf, "-t", ASSETS / "targets" / "sphere.csv", "--csv", tmp_path / "o.csv", "-q")
        == 0
    )
    err = capsys.readouterr().err
    assert "erik: warning:" in err and "the posture term counts no joint of this chain" in err
    assert (tmp_path / "o.csv").exists()
    bent = tmp_path / "bent.urdf"  # j1 about Y: a bend to keep, no line
    bent.write_text(
        _TWISTERS_ONLY.replace('<child link="b"/><axis xyz="0 0 1"/>', '<child link="b"/><axis xyz="0 1 0"/>')
    )
    assert run("rig", "init", bent, "-o", tmp_path / "bent.rig.toml") == 0
    assert "counts no joint" not in capsys.readouterr().out


def test_an_unknown_skeleton_type_is_refused_with_every_kind_accepted(tmp_path, capsys):
    bad = tmp_path / "arm.xml"
    bad.write_text("<robot/>")
    assert run("rig", "init", bad) == 2
    line = _err_line(capsys)
    assert "arm.xml: unknown skeleton file type '.xml'" in line and ".urdf" in line and ".usda" in line
    assert list(tmp_path.iterdir()) == [bad]


def test_foreign_usd_without_rig_file_is_refused_with_the_fix(tmp_path, capsys):
    assert run("warp", BLENDER_USD, "-t", YAW, "-o", tmp_path / "o.usda") == 2
    line = _err_line(capsys)
    assert "blender_arm.usda: the skeleton does not say everything erik needs (joint 'upper': no" in line
    assert line.endswith(f"run `erik rig init {BLENDER_USD}` and pass --rig RIG.toml")
    assert not (tmp_path / "o.usda").exists()


def test_blank_axis_and_changed_zero_rule_are_refused_by_name(blender_rig, tmp_path, capsys):
    text = blender_rig.read_text()
    blank = tmp_path / "blank.toml"
    blank.write_text(text.replace('axis = "Z"', 'axis = ""', 1))
    assert run("warp", BLENDER_USD, "--rig", blank, "-t", YAW, "-o", tmp_path / "o.usda") == 2
    assert "blank.toml: joints.fore.axis: blank: joint 'fore' has no rotation axis" in _err_line(capsys)
    moved = tmp_path / "moved.toml"
    moved.write_text(text.replace('zero_rule = "bind"', 'zero_rule = "rest"'))
    assert run("warp", BLENDER_USD, "--rig", moved, "-t", YAW, "-o", tmp_path / "o.usda") == 2
    line = _err_line(capsys)
    assert "moved.toml: zero_rule: made with rest rule 'rest', the skeleton now reads as 'bind': " in line
    assert "the zero of every joint would shift" in line
    unknown = tmp_path / "unknown.toml"
    unknown.write_text(text.replace("[joints.claw]", "[joints.claws]"))
    assert run("warp", BLENDER_USD, "--rig", unknown, "-t", YAW, "-o", tmp_path / "o.usda") == 2
    assert "unknown.toml: joints.claws: the chain has no joint 'claws'" in _err_line(capsys)
    assert not (tmp_path / "o.usda").exists()


def _blender_import(path: pathlib.Path) -> dict:
    proc = subprocess.run(
        [sys.executable, str(DATA / "usd_foreign" / "blender_import.py"), str(path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("JSON"))
    return json.loads(line[4:])


def test_blender_arm_warped_in_world_space_and_imported_by_blender(blender_rig, tmp_path, capsys):
    """Issue 13's 'done when': targets from Blender's own world matrices of the keyed poses
    (inside the rig's limits), solved literally (symmetric end-point off, the rig's default),
    written onto the user's rig and imported by Blender: the claw's world orientation."""
    pytest.importorskip("pxr")
    if subprocess.run([sys.executable, "-c", "import bpy"], capture_output=True).returncode != 0:
        pytest.skip("bpy (Blender as a Python module) is not installed")
    from erik.io.rig_loader import load_rig, read_draft

    info = json.loads(BLENDER_INFO.read_text())
    claw = [np.array(f[-1])[:3, :3] for f in info["world"]]
    claw = [m / np.linalg.norm(m, axis=0) for m in claw]  # the object's scale 1.5
    targets = _write_targets(tmp_path / "world.csv", [_wxyz(m) for m in claw])
    out, out_csv = tmp_path / "warped.usda", tmp_path / "warped.csv"
    args = ["warp", BLENDER_USD, "--rig", blender_rig, "-t", targets, "--target-space", "world"]
    assert run(*args, "-o", out, "--csv", out_csv, "-q") == 0
    captured = capsys.readouterr()
    assert "symmetric end-point off; targets in world space" in captured.err
    assert "3 postures × 3 targets = 9 solves: 9 converged" in captured.out
    data = _blender_import(out)
    assert data["range"] == [1, 9]
    with pytest.warns(UserWarning, match="restTransforms and bindTransforms disagree"):
        read_draft(BLENDER_USD, root="upper", tip="claw")  # no rig file: the reader says it
    with warnings.catch_warnings():  # the rig file was made with the bind pose as zero: no repeat
        warnings.simplefilter("error")
        rig = load_rig(BLENDER_USD, rig_file=blender_rig).rig
    rows = list(csv.DictReader(open(out_csv)))
    worst_target = worst_fk = 0.0
    for f, frame in enumerate(data["frames"]):
        got = np.array(frame["claw"]["world"])[:3, :3]
        got = got / np.linalg.norm(got, axis=0)
        worst_target = max(worst_target, _rot_deg(got, claw[f % 3]))
        angles = [float(rows[f][f"{nm}_rad"]) for nm in info["arm"]]
        ours = _mat(rig.frame.skeleton_to_world(rig.forward(angles)[0]))
        worst_fk = max(worst_fk, _rot_deg(got, ours))
    print(f"claw vs erik's FK {worst_fk:.2e}°, vs targets {worst_target:.2e}° (max over 9 frames)")
    assert worst_fk < 0.05, worst_fk
    assert worst_target < 0.5, worst_target
    # the same targets in the skeleton's space (converted here: W⁻¹ q) give the same solves
    w_inv = _mat(rig.frame.rotation).T
    skel = _write_targets(tmp_path / "skel.csv", [_wxyz(w_inv @ m) for m in claw])
    out2 = tmp_path / "skel.csv.out.csv"
    assert run("warp", BLENDER_USD, "--rig", blender_rig, "-t", skel, "--csv", out2, "-q") == 0
    rows2 = list(csv.DictReader(open(out2)))
    for a, b in zip(rows, rows2, strict=True):
        for nm in info["arm"]:
            assert abs(float(a[f"{nm}_rad"]) - float(b[f"{nm}_rad"])) < 1e-6


# -- the URDF robot: posture CSV → warp → robot CSV → erik stream --dry-run ---------------


def _calibration(path: pathlib.Path) -> pathlib.Path:
    limits = {"pan": (-140, 65), "lift": (-20, 120), "elbow": (-105, 15), "roll": (-180, 180), "flex": (-40, 90)}
    lines = ['[robot]\nname = "tilted-arm"\nbaudrate = 115200\n']
    for ch, (nm, (lo, hi)) in enumerate(limits.items()):
        lines.append(
            f'[[joint]]\nname = "{nm}"\nchannel = {ch}\nmin_deg = {lo}.0\nmax_deg = {hi}.0\n'
            "pulse_min = 500.0\npulse_max = 2500.0\nrange_deg = 360.0\n"
        )
    path.write_text("\n".join(lines))
    return path


def test_urdf_warp_robot_csv_plays_in_stream_dry_run(tmp_path, capsys):
    postures = tmp_path / "postures.csv"
    postures.write_text(
        "name,pan_deg,lift_deg,elbow_deg,roll_deg,flex_deg\nrest,0,10,-10,0,0\nreach,-30,60,-50,45,20\n"
    )
    rng = np.random.default_rng(7)
    lo = np.radians([-140, -20, -105, -180, -40])
    hi = np.radians([65, 120, 15, 180, 90])
    goals = [rng.uniform(lo * 0.8, hi * 0.8) for _ in range(3)]
    tips = [_urdf_fk(URDF, "tool", dict(zip(URDF_JOINTS, g, strict=True)))[:3, :3] for g in goals]
    targets = _write_targets(tmp_path / "targets.csv", [_wxyz(m) for m in tips])
    robot = tmp_path / "robot.csv"
    table = tmp_path / "table.csv"
    assert run("warp", postures, "--skeleton", URDF, "-t", targets, "--robot-csv", robot, "--csv", table, "-q") == 0
    captured = capsys.readouterr()
    assert (
        "postures.csv (tilted_arm, 5 joints): 2 postures × 3 targets = 6 solves; symmetric end-point off"
        in captured.err
    )
    lines = robot.read_text().splitlines()
    assert lines[0].startswith("# erik-zero: rule=urdf joints=5 ")  # the zero the angles refer to (item 6)
    assert next(ln for ln in lines if not ln.startswith("#")) == ",".join(["time_s", *URDF_JOINTS])
    from erik.io.rig_loader import load_rig
    from erik.io.robot_csv import check_robot_csv_zero, read_robot_csv

    check_robot_csv_zero(robot, load_rig(URDF).rig)
    names, times, angles = read_robot_csv(robot)
    assert names == URDF_JOINTS and angles.shape == (6, 5)
    np.testing.assert_allclose(times, np.arange(6) / 24.0, atol=1e-6)
    for k, row in enumerate(angles):
        got = _urdf_fk(URDF, "tool", dict(zip(URDF_JOINTS, row, strict=True)))[:3, :3]
        assert _rot_deg(got, tips[k % 3]) < 0.5, k
    assert run("stream", robot, "--calibration", _calibration(tmp_path / "cal.toml"), "--dry-run", "--rate", "10") == 0
    assert "robot 'tilted-arm' (5 joints)" in capsys.readouterr().out


def test_animate_robot_csv_keyframes_with_a_urdf(tmp_path, capsys):
    keys = tmp_path / "keys.csv"
    keys.write_text("time_s,pan,lift,elbow,roll,flex\n0.0,0,0.2,-0.2,0,0\n0.5,0.3,0.6,-0.5,0.4,0.2\n")
    q = _wxyz(_urdf_fk(URDF, "tool", dict(zip(URDF_JOINTS, [0.1, 0.4, -0.3, 0.2, 0.1], strict=True)))[:3, :3])
    track = tmp_path / "track.csv"
    track.write_text(f"time_s,w,x,y,z\n0.0,{q[0]},{q[1]},{q[2]},{q[3]}\n0.5,{q[0]},{q[1]},{q[2]},{q[3]}\n")
    out = tmp_path / "take.csv"
    assert run("animate", keys, "--skeleton", URDF, "-t", track, "--csv", out, "--filter", "none", "-q") == 0
    from erik.io.robot_csv import read_robot_csv

    _, _, angles = read_robot_csv(out)
    got = _urdf_fk(URDF, "tool", dict(zip(URDF_JOINTS, angles[-1], strict=True)))[:3, :3]
    assert _rot_deg(got, _mat(q)) < 0.5
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,pan,lift,elbow,roll\n0.0,0,0,0,0\n")
    assert run("animate", bad, "--skeleton", URDF, "-t", track, "--csv", out) == 2
    assert "bad.csv: header: joint columns must be the chain's joints pan, lift, elbow, roll, flex; missing flex" in (
        _err_line(capsys)
    )


# -- refusals of the library / skeleton / output combination -------------------------------


@pytest.mark.parametrize(
    "args, message",
    [
        (["warp", "{tmp}/p.csv", "-t", YAW, "-o", "{tmp}/o.usda"], "p.csv: a posture CSV names joints but holds no"),
        (["warp", URDF, "-t", YAW, "-o", "{tmp}/o.usda"], "a URDF holds no postures; give a posture CSV as the"),
        (["warp", LIB, "--skeleton", URDF, "-t", YAW, "-o", "{tmp}/o.usda"], "is for a CSV library; "),
        (["warp", LIB, "-t", YAW], "nothing to write: give --out (a USD file) or a CSV output (--csv)"),
        (["warp", LIB, "-t", YAW, "--csv", "{tmp}/a.csv", "--robot-csv", "{tmp}/a.csv"], "--robot-csv and --csv name"),
        (["animate", LIB, "-t", YAW], "nothing to write: give --out (a USD file) or a CSV output (--csv)"),
        (
            ["warp", LIB, "-t", YAW, "-o", "{tmp}/o.usda", "--target-space", "scene"],
            "Invalid value for '--target-space'",
        ),
        (["warp", LIB, "-t", YAW, "-o", "{tmp}/o.usda", "--rig", "{tmp}/none.toml"], "none.toml: rig file not found"),
        (
            ["evaluate", "-s", "C", "--symmetric-endpoint", "-H", "symmetric_endpoint=false", "-o", "{tmp}/ev"],
            "--symmetric-endpoint/--no-symmetric-endpoint and -H symmetric_endpoint=… both given; keep one",
        ),
    ],
)
def test_refusals_are_one_line(args, message, tmp_path, capsys):
    (tmp_path / "p.csv").write_text("name,a_deg\nx,1\n")
    argv = [str(a).replace("{tmp}", str(tmp_path)) for a in args]
    assert run(*argv) == 2
    assert message in _err_line(capsys)
    assert {p.name for p in tmp_path.iterdir()} == {"p.csv"}


# -- the symmetric end-point's precedence and the first-run notice --------------------------


def test_symmetric_endpoint_flag_over_the_rig_declaration(tmp_path, capsys):
    out = tmp_path / "o.csv"
    # erik's own asset: declared on (as before); the flag turns it off
    assert run("warp", LIB, "-t", YAW, "--csv", out, "--posture", "curious", "-q") == 0
    assert "symmetric end-point off" not in capsys.readouterr().err
    assert run("warp", LIB, "-t", YAW, "--csv", out, "--posture", "curious", "-q", "--no-symmetric-endpoint") == 0
    assert "symmetric end-point off" in capsys.readouterr().err
    # a URDF: off unless declared; the flag or the rig file's declaration turn it on
    postures = tmp_path / "p.csv"
    postures.write_text("pan_deg,lift_deg,elbow_deg,roll_deg,flex_deg\n0,10,-10,0,0\n")
    base = ["warp", postures, "--skeleton", URDF, "-t", YAW, "--csv", out, "-q"]
    assert run(*base) == 0
    assert "symmetric end-point off" in capsys.readouterr().err
    assert run(*base, "--symmetric-endpoint") == 0
    assert "symmetric end-point off" not in capsys.readouterr().err
    rig = tmp_path / "arm.rig.toml"
    assert run("rig", "init", URDF, "-o", rig) == 0
    rig.write_text(rig.read_text().replace("symmetric_endpoint = false", "symmetric_endpoint = true"))
    assert run(*base, "--rig", rig) == 0
    assert "symmetric end-point off" not in capsys.readouterr().err
    assert run(*base, "--rig", rig, "--no-symmetric-endpoint") == 0
    assert "symmetric end-point off" in capsys.readouterr().err


def test_kernels_cached_reads_the_index_files(tmp_path, monkeypatch):
    if not _options.JIT_ENABLED:
        assert _options.kernels_cached(str(tmp_path))
        return
    assert not _options.kernels_cached(str(tmp_path))
    sub = tmp_path / "erik_0123"
    sub.mkdir()
    (sub / "_erik_batch.erik_solve_many-71.py311.nbi").write_bytes(b"")
    assert not _options.kernels_cached(str(tmp_path))
    (sub / "solver_call.solve_call-59.py311.nbi").write_bytes(b"")
    assert _options.kernels_cached(str(tmp_path))


def test_first_run_notice_before_the_solves(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(_options, "kernels_cached", lambda cache_dir=None: False)
    assert run("warp", LIB, "-t", YAW, "--csv", tmp_path / "o.csv", "--posture", "curious", "-q") == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("warp: lamp6_expressive.usda") and err[1] == "compiling solver kernels (first run only) …"
    monkeypatch.setattr(_options, "kernels_cached", lambda cache_dir=None: True)
    assert run("warp", LIB, "-t", YAW, "--csv", tmp_path / "o.csv", "--posture", "curious", "-q") == 0
    assert "compiling" not in capsys.readouterr().err


def test_write_rig_file_of_a_urdf_rig_reads_back(tmp_path):
    import numpy as np

    from erik.io.rig_file import write_rig_file
    from erik.io.rig_loader import load_rig

    rig = load_rig(URDF).rig
    limited = rig.with_limits(rig.lower * 0.5, rig.upper * 0.5)
    path = write_rig_file(tmp_path / "arm.rig.toml", limited, skeleton_path=URDF, comment="half the range")
    data = tomllib.loads(path.read_text())
    assert "root" not in data and "tip" not in data  # URDF flags take link names, the rig holds joint names
    back = load_rig(URDF, rig_file=path).rig
    np.testing.assert_allclose(back.upper, limited.upper, atol=1e-15)
    np.testing.assert_allclose(back.local_axes, rig.local_axes, atol=1e-15)
    assert back.zero_rule == "urdf" and back.symmetric_endpoint is None  # not declared: off (docs/own-rig.md)


def test_evaluate_symmetric_flag_reaches_the_hyperparameters(tmp_path, capsys):
    out = tmp_path / "ev"
    args = ["evaluate", "-s", "C", "--posture-steps", "2", "--target-steps", "2", "--no-figures", "-j", "1"]
    assert run(*args, "--no-symmetric-endpoint", "-o", out) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["hyperparameters"]["symmetric_endpoint"] is False
    assert run(*args, "-o", tmp_path / "ev2") == 0  # no flag: the presets' declaration, on
    assert json.loads((tmp_path / "ev2" / "manifest.json").read_text())["hyperparameters"]["symmetric_endpoint"] is True


def test_demo_prints_the_first_run_notice_when_the_cache_is_cold(capsys, monkeypatch):
    monkeypatch.setattr(_options, "kernels_cached", lambda cache_dir=None: False)
    assert run("demo", "--posture-steps", "2", "--target-steps", "2", "--mode", "refined") == 0
    assert capsys.readouterr().err.splitlines()[0] == "compiling solver kernels (first run only) …"


def test_animate_a_blender_export_with_its_rig_file(blender_rig, tmp_path, capsys):
    pytest.importorskip("pxr")
    info = json.loads(BLENDER_INFO.read_text())
    claw = [np.array(f[-1])[:3, :3] for f in info["world"]]
    q = [_wxyz(m / np.linalg.norm(m, axis=0)) for m in claw]
    track = tmp_path / "track.csv"
    track.write_text(
        "time_s,w,x,y,z\n" + "".join(f"{0.1 * i},{','.join(map(repr, map(float, v)))}\n" for i, v in enumerate(q))
    )
    out, out_csv = tmp_path / "take.usda", tmp_path / "take.csv"
    args = ["animate", BLENDER_USD, "--rig", blender_rig, "-t", track, "--target-space", "world", "--rate", "10"]
    assert run(*args, "-o", out, "--csv", out_csv, "-q") == 0
    assert "symmetric end-point off; targets in world space" in capsys.readouterr().err
    from erik.io.robot_csv import read_robot_csv

    names, times, _ = read_robot_csv(out_csv)
    assert names == tuple(info["arm"]) and len(times) >= 2
    from pxr import Usd, UsdGeom

    assert UsdGeom.GetStageUpAxis(Usd.Stage.Open(str(out))) == UsdGeom.Tokens.z  # written onto the user's rig


def test_posture_csv_for_a_usd_skeleton_is_written_onto_that_rig(blender_rig, tmp_path, capsys):
    pytest.importorskip("pxr")
    from pxr import Usd, UsdGeom

    info = json.loads(BLENDER_INFO.read_text())
    lib = tmp_path / "poses.csv"
    lib.write_text(
        "name," + ",".join(f"{nm}_deg" for nm in info["arm"]) + "\n"
        "a," + ",".join(str(v) for v in info["angles_deg"][0]) + "\n"
    )
    out = tmp_path / "o.usda"
    assert run("warp", lib, "--skeleton", BLENDER_USD, "--rig", blender_rig, "-t", YAW, "-o", out, "-q") == 0
    stage = Usd.Stage.Open(str(out))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert stage.GetPrimAtPath("/root/Carrier/Arm/ArmData")  # the user's prim paths


def test_a_rig_file_on_erik_own_file_overrides_its_limits(tmp_path, capsys):
    rig = tmp_path / "lamp.rig.toml"
    assert run("rig", "init", LIB, "-o", rig) == 0
    assert "axes from the file's erik:axes" in capsys.readouterr().out
    text = rig.read_text()
    data = tomllib.loads(text)
    assert data["zero_rule"] == "rest" and data["symmetric_endpoint"] is True
    first = next(iter(data["joints"]))
    lo = data["joints"][first]["min_deg"]
    rig.write_text(text.replace(f"min_deg = {lo!r}", "min_deg = -5.0", 1).replace("max_deg = ", "max_deg = 5.0 #", 1))
    out = tmp_path / "o.csv"
    assert run("warp", LIB, "--rig", rig, "-t", YAW, "--csv", out, "--posture", "curious", "-q") == 0
    rows = list(csv.DictReader(open(out)))
    assert all(abs(float(r[f"{first}_rad"])) <= math.radians(5.0) + 1e-9 for r in rows)


def test_usd_outputs_carry_the_literal_error_and_the_half_turn(tmp_path, capsys):
    """Issue 14 item 3: with the symmetric end-point on (the lamp's declaration) the literal
    error and whether the half-turn was used are written per frame, next to the scored error."""
    pytest.importorskip("pxr")
    from pxr import Usd

    out = tmp_path / "w.usda"
    assert run("warp", LIB, "-t", YAW, "-o", out, "--posture", "curious", "-q") == 0
    stage = Usd.Stage.Open(str(out))
    anim = next(p for p in stage.Traverse() if p.HasAttribute("erik:halfTurnUsed"))
    for tc in range(1, 14):
        lit = anim.GetAttribute("erik:literalOrientationError").Get(tc)
        used = anim.GetAttribute("erik:halfTurnUsed").Get(tc)
        scored = anim.GetAttribute("erik:orientationError").Get(tc)
        assert lit >= scored - 1e-12 and (used or abs(lit - scored) < 1e-9)
