"""Points to look at in ``erik warp`` / ``erik animate`` (issue 14 item 4), judged from the end-point.

Reachable points are made here: a random pose inside the limits, a forward kinematics
written in this file (the rig's rest transforms, docs/conventions.md §7, with scipy's
rotations), a point on that pose's aim ray at 0.3–5 × the chain's length. The solved
angles (the CSV outputs, radians) go through the same FK: the angle between the aim axis
and the tip → point direction must be ≤ 0.1°. On erik's lamp and on the arm Blender built
and exported with its own USD exporter (tests/data/usd_foreign; points in the scene's
space through Blender's own object matrix). Every refusal with its one-line message.
"""

from __future__ import annotations

import csv
import json
import math
import pathlib
import re
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

pytest.importorskip("pxr")

import erik  # noqa: E402
from erik.cli.main import main  # noqa: E402
from erik.io.rig_loader import load_rig  # noqa: E402
from erik.io.targets import TargetSet  # noqa: E402
from erik.jobs.animate import animate  # noqa: E402
from erik.jobs.look_at_targets import look_at_spec, points_in_skeleton  # noqa: E402

ASSETS = pathlib.Path(__file__).resolve().parent.parent / "assets"
LAMP = ASSETS / "skeletons" / "lamp6.usda"
LIB = ASSETS / "libraries" / "lamp6_expressive.usda"
KEYS = ASSETS / "animations" / "lamp6_performance.usda"
DATA = pathlib.Path(__file__).resolve().parent / "data" / "usd_foreign"
BLENDER_USD = DATA / "blender_arm.usda"
BLENDER_INFO = DATA / "blender_arm.json"


def run(*args: object) -> int:
    return main([str(a) for a in args])


def _mat(q_wxyz: np.ndarray) -> np.ndarray:
    return Rotation.from_quat(np.roll(np.asarray(q_wxyz, dtype=float), -1)).as_matrix()


def fk(rig: erik.rig_model.Rig, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(end joint, tip, aim) in the skeleton's space: p += R t_k; R = R R_k Rot(a_k, θ_k); tip = p + R e."""
    R = np.eye(3)
    p = np.zeros(3)
    for k in range(rig.n_joints):
        p = p + R @ np.asarray(rig.rest_translations[k])
        a = np.asarray(rig.local_axes[k]) / np.linalg.norm(rig.local_axes[k])
        R = R @ _mat(rig.rest_rotations[k]) @ Rotation.from_rotvec(a * float(angles[k])).as_matrix()
    aim = R @ np.asarray(rig.aim_axis, dtype=float)
    return p, p + R @ np.asarray(rig.end_segment), aim / np.linalg.norm(aim)


def seen_from_tip_deg(rig: erik.rig_model.Rig, angles: np.ndarray, point: np.ndarray) -> float:
    _, tip, aim = fk(rig, angles)
    d = (point - tip) / np.linalg.norm(point - tip)
    return math.degrees(math.acos(max(-1.0, min(1.0, float(aim @ d)))))


def chain_length(rig: erik.rig_model.Rig) -> float:
    return float(np.linalg.norm(rig.rest_translations[1:], axis=1).sum() + np.linalg.norm(rig.end_segment))


def reachable_points(rig: erik.rig_model.Rig, seed: int, count: int) -> np.ndarray:
    """Points on the aim rays of random poses inside the limits, 0.3–5 × the chain's length from the tip."""
    rng = np.random.default_rng(seed)
    lo, hi = np.maximum(rig.lower, -math.pi), np.minimum(rig.upper, math.pi)
    out = []
    for _ in range(count):
        _, tip, aim = fk(rig, rng.uniform(lo, hi))
        out.append(tip + aim * rng.uniform(0.3, 5.0) * chain_length(rig))
    return np.array(out)


def write_points(path: pathlib.Path, pts: np.ndarray, times: np.ndarray | None = None) -> pathlib.Path:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["name"] + ([] if times is None else ["time_s"]) + ["point_x", "point_y", "point_z"])
        for i, p in enumerate(pts):
            w.writerow([f"p{i}"] + ([] if times is None else [repr(float(times[i]))]) + [repr(float(v)) for v in p])
    return path


def rows_angles(path: pathlib.Path, names: tuple[str, ...]) -> list[tuple[str, np.ndarray]]:
    return [
        (r["target"], np.array([float(r[f"{n}_rad"]) for n in names])) for r in csv.DictReader(open(path, newline=""))
    ]


@pytest.fixture(scope="module")
def lamp() -> erik.rig_model.Rig:
    return load_rig(LAMP).rig


def test_warp_true_look_at_on_the_lamp_aims_through_reachable_points(lamp, tmp_path, capsys):
    pts = reachable_points(lamp, 1, 8)
    targets = write_points(tmp_path / "pts.csv", pts)
    out = tmp_path / "o.csv"
    assert run("warp", LIB, "-t", targets, "--csv", out, "--posture", "curious", "--posture", "shy", "-q") == 0
    cap = capsys.readouterr()
    assert "points looked at from-end" in cap.err
    assert "2 postures × 8 targets = 16 solves" in cap.out and "look-at from-end: 0 of 16 stopped short" in cap.out
    seen = [seen_from_tip_deg(lamp, a, pts[int(t[1:])]) for t, a in rows_angles(out, lamp.names)]
    assert len(seen) == 16 and max(seen) <= 0.1, seen
    # --look-at from-root: the aim parallel to the root → point line (no parallax correction)
    out2 = tmp_path / "r.csv"
    assert run("warp", LIB, "-t", targets, "--csv", out2, "--posture", "curious", "--look-at", "from-root", "-q") == 0
    assert "look-at from-root" in capsys.readouterr().out
    root = np.asarray(lamp.rest_translations[0])
    for t, a in rows_angles(out2, lamp.names):
        p = pts[int(t[1:])]
        _, _, aim = fk(lamp, a)
        d = (p - root) / np.linalg.norm(p - root)
        assert math.degrees(math.acos(min(1.0, float(aim @ d)))) <= 0.1
    near = [seen_from_tip_deg(lamp, a, pts[int(t[1:])]) for t, a in rows_angles(out2, lamp.names)]
    assert max(near) > 1.0  # seen from the tip, the root's direction misses a near point


def test_warp_of_the_bundled_usd_look_at_track(lamp, tmp_path, capsys):
    """assets/targets/look_at.usda is a track of points (erik:targetMode = "lookAt")."""
    from erik.io.targets import read_targets

    track = read_targets(ASSETS / "targets" / "look_at.usda")
    assert track.points is not None
    out = tmp_path / "o.usda"
    csv_out = tmp_path / "o.csv"
    assert (
        run(
            "warp",
            LIB,
            "-t",
            ASSETS / "targets" / "look_at.usda",
            "-o",
            out,
            "--csv",
            csv_out,
            "--posture",
            "shy",
            "-q",
        )
        == 0
    )
    assert "points looked at from-end" in capsys.readouterr().err
    rows = rows_angles(csv_out, lamp.names)
    seen = [seen_from_tip_deg(lamp, a, track.points[j]) for j, (_, a) in enumerate(rows)]
    assert max(seen) <= 0.1
    from pxr import Usd, UsdSkel

    stage = Usd.Stage.Open(str(out))
    anim = next(p for p in stage.Traverse() if p.IsA(UsdSkel.Animation))
    aim = anim.GetAttribute("erik:aimErrorDeg")
    st = anim.GetAttribute("erik:lookAtStatus")
    assert len(aim.GetTimeSamples()) == len(rows) and max(aim.Get(t) for t in aim.GetTimeSamples()) <= 0.1
    assert {st.Get(t) for t in st.GetTimeSamples()} == {"aimed"}


def test_points_that_cannot_be_aimed_at_are_counted_and_named(lamp, tmp_path, capsys):
    pts = np.vstack([reachable_points(lamp, 2, 2), [[0.0, 0.3, 0.0]]])  # the last: on the lamp's own upper arm
    targets = write_points(tmp_path / "pts.csv", pts)
    out = tmp_path / "o.usda"
    assert run("warp", LIB, "-t", targets, "-o", out, "--posture", "curious", "-q") == 0
    line = capsys.readouterr().out
    m = re.search(
        r"look-at from-end: (\d+) of 3 stopped short \((\d+) inside the end segment, (\d+) not reachable", line
    )
    assert m is not None, line
    assert int(m[1]) >= 1 and int(m[1]) == int(m[2]) + int(m[3])
    from pxr import Usd, UsdSkel

    stage = Usd.Stage.Open(str(out))  # held: the prims expire with their stage
    anim = next(p for p in stage.Traverse() if p.IsA(UsdSkel.Animation))
    st = anim.GetAttribute("erik:lookAtStatus")
    ae = anim.GetAttribute("erik:aimErrorDeg")
    status = [st.Get(t) for t in st.GetTimeSamples()]
    assert sum(s != "aimed" for s in status) == int(m[1]) and status[2] != "aimed"
    assert ae.Get(st.GetTimeSamples()[2]) > 0.1


@pytest.fixture(scope="module")
def blender_rig(tmp_path_factory) -> pathlib.Path:
    d = tmp_path_factory.mktemp("blender")
    rig = d / "arm.rig.toml"
    assert run("rig", "init", BLENDER_USD, "--root", "upper", "--tip", "claw", "-o", rig) == 0
    return rig


def test_user_rig_from_blender_looks_at_world_points(blender_rig, tmp_path, capsys):
    """The Blender arm (rest rotations, Z up, scale 1.5): points in the scene through Blender's
    own object matrix, the true look-at judged in the skeleton's space with this file's FK."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rig = load_rig(BLENDER_USD, rig_file=blender_rig).rig
    obj = np.array(json.loads(BLENDER_INFO.read_text())["object_world"])  # Blender's matrix_world
    skel_pts = reachable_points(rig, 3, 5)
    world = (obj @ np.c_[skel_pts, np.ones(len(skel_pts))].T).T[:, :3]
    targets = write_points(tmp_path / "world.csv", world)
    out = tmp_path / "o.csv"
    args = ["warp", BLENDER_USD, "--rig", blender_rig, "-t", targets, "--target-space", "world", "--csv", out, "-q"]
    assert run(*args) == 0
    cap = capsys.readouterr()
    assert "targets in world space; points looked at from-end" in cap.err
    assert "stopped short" in cap.out
    back = (np.linalg.inv(obj) @ np.c_[world, np.ones(len(world))].T).T[:, :3]
    seen = [seen_from_tip_deg(rig, a, back[int(t[1:])]) for t, a in rows_angles(out, rig.names)]
    print(f"Blender arm, world points: seen from the tip max {max(seen):.4f}° over {len(seen)} solves")
    assert max(seen) <= 0.1, seen


def test_animate_looks_at_a_track_of_points_from_the_end_point(lamp, tmp_path, capsys):
    pts = reachable_points(lamp, 4, 5)
    targets = write_points(tmp_path / "track.csv", pts, np.arange(5) * 2.0)
    robot, frames = tmp_path / "r.csv", tmp_path / "f.csv"
    args = ["animate", KEYS, "-t", targets, "--csv", robot, "--frames-csv", frames, "--rate", 5, "--filter", "none"]
    assert run(*args, "-q") == 0
    cap = capsys.readouterr()
    assert "look-at from-end: " in cap.out
    from erik.io.robot_csv import read_robot_csv

    _, times, angles = read_robot_csv(robot)
    rows = list(csv.DictReader(open(frames)))
    assert [r["look_at_status"] for r in rows].count("aimed") == len(rows) - int(
        re.search(r"look-at from-end: (\d+) of", cap.out)[1]
    )
    t_key = np.arange(5) * 2.0
    for f, (t, a) in enumerate(zip(times, angles, strict=True)):
        p = np.array([np.interp(t, t_key, pts[:, k]) for k in range(3)])  # the track, linear between samples
        if rows[f]["look_at_status"] == "aimed":
            assert seen_from_tip_deg(lamp, a, p) <= 0.1 + 1e-6
            assert float(rows[f]["aim_error_deg"]) <= 0.1


def test_refusals_one_line(lamp, tmp_path, capsys):
    pts = write_points(tmp_path / "pts.csv", reachable_points(lamp, 5, 2))  # no time_s: a set, not a track
    assert run("warp", LIB, "-t", pts, "-o", tmp_path / "o.usda", "--look-at", "sideways") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "Invalid value for '--look-at'" in err[-1] and "'from-end', 'from-root'" in err[-1]
    assert run("animate", KEYS, "-t", pts, "-o", tmp_path / "o.usda") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("erik: error: ") and "animate needs a target track with times" in err[-1]
    assert not (tmp_path / "o.usda").exists()
    yaw = ASSETS / "targets" / "yaw_sweep.csv"  # orientations: --look-at would do nothing
    assert run("warp", LIB, "-t", yaw, "-o", tmp_path / "o.usda", "--look-at", "from-root") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == (
        f"erik: error: {yaw}: --look-at is for targets given as points (point_x,point_y,point_z or a USD "
        "lookAt track); this file gives orientations"
    )
    assert not (tmp_path / "o.usda").exists()
    with pytest.raises(erik.ErikError, match=r"^--look-at must be from-end or from-root, got 'sideways'$"):
        look_at_spec("sideways")
    q = TargetSet(("a", "b"), np.array([[1.0, 0, 0, 0]] * 2), np.array([0.0, 1.0]), "q.csv")
    with pytest.raises(erik.ErikError, match=r"^q.csv: holds orientations, not points to look at$"):
        points_in_skeleton(lamp, q, "skeleton")
    p = TargetSet.from_points(("a",), [[0.3, 0.5, 0.2]], None, "p.csv")
    with pytest.raises(erik.ErikError, match=r"^--target-space must be skeleton or world, got 'scene'$"):
        points_in_skeleton(lamp, p, "scene")
    solver = erik.Solver(lamp.skeleton)
    with pytest.raises(erik.ErikError, match=r"^q.csv: look-at needs points to look at \(columns point_x"):
        animate(solver, [0.0], np.zeros((1, 6)), q, 10.0, None, look_at=look_at_spec("from-end")(lamp))


def test_world_points_and_up_directions_come_into_the_skeletons_space(lamp):
    """--target-space world: p_skel = W⁻¹ (p − c) / s, an up direction by W⁻¹ alone (maths here: scipy)."""
    import dataclasses

    from erik.rig_model import RigFrame

    w = Rotation.from_rotvec([0.3, -0.8, 0.5])
    c, s = np.array([1.0, -2.0, 0.5]), 1.5
    rig = dataclasses.replace(lamp, frame=RigFrame(np.roll(w.as_quat(), 1), c, s))
    world = np.array([[0.3, 1.2, -0.4], [2.0, 0.1, 0.7]])
    up = np.array([[0.0, 0.0, 1.0], [1.0, 1.0, 0.0]])
    ts = TargetSet.from_points(("a", "b"), world, [0.0, 1.0], "w.csv", up=up)
    pts, ups = points_in_skeleton(rig, ts, "world")
    np.testing.assert_allclose(pts, w.inv().apply(world - c) / s, atol=1e-12)
    np.testing.assert_allclose(ups, w.inv().apply(up / np.linalg.norm(up, axis=1)[:, None]), atol=1e-12)
    same, none = points_in_skeleton(rig, TargetSet.from_points(("a", "b"), world, [0.0, 1.0]), "skeleton")
    np.testing.assert_array_equal(same, world)
    assert none is None


def test_up_directions_turn_the_roll(lamp, tmp_path, capsys):
    """With up_x,up_y,up_z (and the symmetric end-point off, so the roll counts) the lamp's +Z
    (its up axis, tip-local) turns toward the up direction about the aim (FK here)."""
    p = np.array([0.6, 1.0, 0.8])
    targets = tmp_path / "up.csv"
    targets.write_text(
        "name,point_x,point_y,point_z,up_x,up_y,up_z\n"
        + "".join(f"{n},0.6,1.0,0.8,{u}\n" for n, u in (("a", "0,1,0"), ("b", "1,0,0")))
    )
    out = tmp_path / "o.csv"
    assert run("warp", LIB, "-t", targets, "--csv", out, "--posture", "curious", "--no-symmetric-endpoint", "-q") == 0
    capsys.readouterr()
    ups = []
    for (_, a), want in zip(rows_angles(out, lamp.names), ([0.0, 1.0, 0.0], [1.0, 0.0, 0.0]), strict=True):
        R = np.eye(3)
        tip = np.zeros(3)
        for k in range(lamp.n_joints):
            tip = tip + R @ np.asarray(lamp.rest_translations[k])
            spin = Rotation.from_rotvec(np.asarray(lamp.local_axes[k]) * a[k]).as_matrix()
            R = R @ _mat(lamp.rest_rotations[k]) @ spin
        tip = tip + R @ np.asarray(lamp.end_segment)
        d = (p - tip) / np.linalg.norm(p - tip)
        assert seen_from_tip_deg(lamp, a, p) <= 0.1
        have = R @ np.array([0.0, 0.0, 1.0])
        have, w = have - (have @ d) * d, np.array(want) - (np.array(want) @ d) * d
        ups.append(have / np.linalg.norm(have))
        off = math.degrees(math.acos(np.clip(ups[-1] @ (w / np.linalg.norm(w)), -1.0, 1.0)))
        assert off <= 3.0, off
    assert abs(float(ups[0] @ ups[1])) < 0.5  # two up directions, two rolls
