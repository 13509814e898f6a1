"""Rig files (erik.io.rig_file) and the rig loader (erik.io.rig_loader), on drafts built by hand.

The drafts here are written out in the test (rest rotations no erik code made); the
expected rigs are checked with a forward kinematics written here, apart from erik's.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import tomllib

import numpy as np
import pytest

from erik.errors import ErikError, FileFormatError
from erik.io.rig_file import read_rig_file, write_rig_file, write_rig_template
from erik.io.rig_loader import load_rig, resolve_symmetric_endpoint, solver_targets
from erik.rig_draft import RigDraft
from erik.rig_model import RigFrame

NAN = float("nan")


def _q(axis: tuple[float, float, float], deg: float) -> list[float]:
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    h = math.radians(deg) / 2
    return [math.cos(h), *(math.sin(h) * a)]


def _draft(axes: list[list[float]] | None = None, zero_rule: str = "rest", end: list[float] | None = None) -> RigDraft:
    names = ("Bone", "Bone.001", "Bone 002")
    rot = np.array([_q((1, 0, 0), -90), _q((0.3, 0.2, 1), 25), _q((1, 1, 0), -40)])
    trans = np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.8, 0.0]])
    if axes is None:
        axes = [[1.0, 0.0, 0.0], [NAN, NAN, NAN], [0.0, 0.0, -1.0]]
    src = tuple("" if np.isnan(a).any() else "animation" for a in np.asarray(axes))
    return RigDraft(
        names,
        rot,
        trans,
        np.asarray(axes, dtype=float),
        np.full(3, NAN),
        np.full(3, NAN),
        None if end is None else np.asarray(end, dtype=float),
        zero_rule=zero_rule,
        name="arm",
        source="arm.usda, prim /Arm/Skel",
        axis_sources=src,
    )


def _one_line(exc: pytest.ExceptionInfo[BaseException]) -> str:
    msg = str(exc.value)
    assert "\n" not in msg
    return msg


def test_template_fills_known_axes_leaves_blanks_and_apply_refuses_the_blank(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "rig.toml"
    write_rig_template(path, _draft(), skeleton_path="arm.usda")
    text = path.read_text()
    data = tomllib.loads(text)
    assert data["joints"]["Bone"]["axis"] == "X"
    assert data["joints"]["Bone.001"]["axis"] == ""
    assert data["joints"]["Bone 002"]["axis"] == "-Z"
    assert data["joints"]["Bone"]["min_deg"] == -180.0 and "set your limits" in text
    assert "guessed: the animation turns this joint about this axis only" in text
    assert data["zero_rule"] == "rest" and data["skeleton"] == "arm.usda"
    assert data["symmetric_endpoint"] is False
    # the guessed end segment: along the tip's +Y, as long as the bone before it
    assert data["end_segment"] == [0.0, 0.8, 0.0]
    rf = read_rig_file(path)
    with pytest.raises(FileFormatError) as exc:
        rf.apply(_draft())
    assert 'joints."Bone.001".axis: blank' in _one_line(exc) and "'Bone.001'" in str(exc.value)
    # filled in by hand: accepted
    path.write_text(text.replace('axis = ""', "axis = [0.0, 0.0, 2.0]"))
    rig = read_rig_file(path).apply(_draft())
    assert np.allclose(rig.local_axes[1], [0, 0, 1])
    assert np.allclose(rig.lower, -math.pi) and np.allclose(rig.upper, math.pi)
    assert rig.symmetric_endpoint is False and rig.zero_rule == "rest"


def _fk(rot: np.ndarray, trans: np.ndarray, axes: np.ndarray, end: np.ndarray, th: np.ndarray) -> np.ndarray:
    """Tip end point by 4×4 matrices (written apart from erik.rig_model)."""

    def mat(q: np.ndarray) -> np.ndarray:
        w, x, y, z = q / np.linalg.norm(q)
        return np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
        )

    def rod(a: np.ndarray, t: float) -> np.ndarray:
        a = a / np.linalg.norm(a)
        k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
        return np.eye(3) + math.sin(t) * k + (1 - math.cos(t)) * k @ k

    m = np.eye(4)
    for k in range(len(th)):
        loc = np.eye(4)
        loc[:3, :3] = mat(rot[k]) @ rod(axes[k], th[k])
        loc[:3, 3] = trans[k]
        m = m @ loc
    return (m @ np.append(end, 1.0))[:3]


def test_write_rig_file_round_trip_and_fk(tmp_path: pathlib.Path) -> None:
    axes = [[1.0, 0.0, 0.0], [0.2, 0.3, 0.9], [0.0, 0.0, -1.0]]
    draft = _draft(axes, end=[0.0, 0.25, 0.05])
    rig = draft.complete() if not draft.missing() else None
    assert rig is None  # limits are blank in the draft
    path = tmp_path / "rig.toml"
    write_rig_template(path, draft, skeleton_path="arm.usda")
    rig = read_rig_file(path).apply(draft)
    rig = rig.with_limits(np.radians([-30.0, -45.5, 0.0]), np.radians([60.0, 45.5, 120.25]))
    out = tmp_path / "full.toml"
    write_rig_file(out, rig, skeleton_path="arm.usda", comment="exported by a test\nsecond line")
    assert out.read_text().startswith("# erik rig file (docs/own-rig.md)\n# exported by a test\n# second line\n")
    back = read_rig_file(out).apply(draft)
    assert back.names == rig.names
    assert np.allclose(back.local_axes, rig.local_axes, atol=1e-15)
    assert np.allclose(back.lower, rig.lower, atol=1e-15) and np.allclose(back.upper, rig.upper, atol=1e-15)
    assert np.array_equal(back.end_segment, rig.end_segment)
    rng = np.random.default_rng(3)
    for _ in range(5):
        th = rng.uniform(rig.lower, rig.upper)
        want = _fk(
            np.asarray(draft.rest_rotations),
            np.asarray(draft.rest_translations),
            np.asarray(axes),
            back.end_segment,
            th,
        )
        assert np.allclose(back.forward(th)[1], want, atol=1e-12)


def _complete_file(tmp_path: pathlib.Path, **edit: str) -> pathlib.Path:
    path = tmp_path / "rig.toml"
    write_rig_template(path, _draft([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]), skeleton_path="arm.usda")
    text = path.read_text()
    for old, new in edit.items():
        assert old.replace("_", " ") in text or old in text
        text = text.replace(old, new)
    path.write_text(text)
    return path


def test_refusals_name_the_joint_and_the_fix(tmp_path: pathlib.Path) -> None:
    full = [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]
    path = _complete_file(tmp_path)
    text = path.read_text()
    # a zero rule other than the draft's (issue 13 item 6)
    with pytest.raises(FileFormatError) as exc:
        read_rig_file(path).apply(_draft(full, zero_rule="bind"))
    msg = _one_line(exc)
    assert "zero_rule: made with rest rule 'rest', the skeleton now reads as 'bind'" in msg
    assert "the zero of every joint would shift" in msg and "erik rig init" in msg
    # a joint of the chain missing
    path.write_text(text.replace('[joints."Bone 002"]', '[joints."Bone 003"]'))
    with pytest.raises(FileFormatError) as exc:
        read_rig_file(path).apply(_draft(full))
    assert "the chain has no joint 'Bone 003'" in _one_line(exc)
    path.write_text(text[: text.index('[joints."Bone 002"]')])
    with pytest.raises(FileFormatError) as exc:
        read_rig_file(path).apply(_draft(full))
    assert "joints.\"Bone 002\": missing: joint 'Bone 002' of the chain has no table" in _one_line(exc)
    # bad values: each names the key
    for old, new, want in [
        ('axis = "X"', 'axis = "W"', "joints.Bone.axis: unknown axis 'W'"),
        ('axis = "X"', "axis = [0, 0]", "joints.Bone.axis: must be a string or a list of 3 numbers"),
        ('axis = "X"', "axis = [0, 0, 0]", "joints.Bone.axis: must be a finite, non-zero vector"),
        ("min_deg = -180.0", 'min_deg = "low"', "joints.Bone.min_deg: must be a finite number"),
        ("max_deg = 180.0", "max_deg = -190.0", "joints.Bone: min_deg -180.0 > max_deg -190.0; swap them"),
        ("max_deg = 180.0", "max_deg = 400.0", "joints.Bone: min_deg -180.0 .. max_deg 400.0 spans 580°, more than"),
        ('zero_rule = "rest"', 'zero_rule = "tpose"', "zero_rule: is 'tpose'; one of rest, bind, urdf, canonical"),
        ('zero_rule = "rest"', "", "zero_rule: missing: say which rest rule angle zero refers to"),
        ("symmetric_endpoint = false", "symmetric_endpoint = 1", "symmetric_endpoint: must be true or false"),
        ("end_segment = [0.0, 0.8, 0.0]", "end_segment = [0.0, 0.8]", "end_segment: must be 3 finite numbers"),
        ("format = 1", "format = 2", "format: is 2; this erik reads rig files of format 1"),
        ("format = 1", "format = 1\nbones = 3", "top level: unknown key(s) ['bones']"),
        ("min_deg = -180.0", "min_deg = -180.0\nlock = true", "joints.Bone: unknown key(s) ['lock']"),
        ("min_deg = -180.0", "min_deg = = -180.0", "invalid TOML: Invalid value (at line"),
    ]:
        path.write_text(text.replace(old, new, 1))
        with pytest.raises(FileFormatError) as exc:
            read_rig_file(path).apply(_draft(full))
        assert want in _one_line(exc), (want, str(exc.value))
        assert str(path) in str(exc.value)
    with pytest.raises(FileFormatError) as exc:
        read_rig_file(tmp_path / "none.toml")
    assert "rig file not found (make one with `erik rig init" in _one_line(exc)


def test_end_segment_missing_is_refused_when_neither_gives_it(tmp_path: pathlib.Path) -> None:
    path = _complete_file(tmp_path)
    path.write_text(path.read_text().replace("end_segment = [0.0, 0.8, 0.0]", ""))
    with pytest.raises(FileFormatError) as exc:
        read_rig_file(path).apply(_draft([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]))
    assert "end_segment: missing" in _one_line(exc)


def test_odd_joint_names_survive_the_round_trip(tmp_path: pathlib.Path) -> None:
    names = ('a"b', "c\\d", "é tab\t", "plain_name-1")
    d = RigDraft(
        names,
        np.tile([1.0, 0, 0, 0], (4, 1)),
        np.array([[0, 0, 0], [0, 1, 0], [0, 1, 0], [0, 1, 0]], dtype=float),
        np.tile([0.0, 0, 1], (4, 1)),
        np.full(4, -1.0),
        np.full(4, 1.0),
        np.array([0, 1.0, 0]),
        zero_rule="canonical",
    )
    path = tmp_path / "odd.toml"
    write_rig_file(path, d.complete(), skeleton_path="odd.usda")
    assert read_rig_file(path).apply(d).names == names
    assert "[joints.plain_name-1]" in path.read_text()


def test_loader_presets_and_tables_need_no_rig_file(tmp_path: pathlib.Path) -> None:
    loaded = load_rig("C")
    assert loaded.source is None and loaded.kind == "preset"
    assert loaded.rig.symmetric_endpoint is True and loaded.rig.zero_rule == "canonical"
    with pytest.raises(ErikError) as exc:
        load_rig("C", root="j0")
    assert "--root / --tip choose a chain in a USD or URDF skeleton" in _one_line(exc)
    # a rig file on a preset: its limits win
    path = tmp_path / "c.toml"
    n = loaded.rig.n_joints
    write_rig_file(path, loaded.rig.with_limits(np.full(n, -0.5), np.full(n, 0.5)), skeleton_path="C")
    assert np.allclose(load_rig("C", rig_file=path).rig.upper, 0.5)


def test_symmetric_endpoint_precedence() -> None:
    full = [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]
    d = _draft(full, end=[0, 1.0, 0])
    foreign = RigDraft(
        d.names, d.rest_rotations, d.rest_translations, d.local_axes, np.zeros(3) - 1, np.ones(3), d.end_segment
    ).complete()
    assert resolve_symmetric_endpoint(foreign) is False  # not declared: off
    assert resolve_symmetric_endpoint(foreign, True) is True  # the flag wins
    assert resolve_symmetric_endpoint(load_rig("C").rig) is True  # presets declare it on
    assert resolve_symmetric_endpoint(load_rig("C").rig, False) is False


def test_solver_targets_skeleton_and_world_space() -> None:
    full = [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]
    d = _draft(full, end=[0, 1.0, 0])
    frame = RigFrame(rotation=_q((1, 0, 0), 90), up_axis="Z")
    rig = RigDraft(
        d.names,
        d.rest_rotations,
        d.rest_translations,
        d.local_axes,
        np.zeros(3) - 1,
        np.ones(3),
        d.end_segment,
        frame=frame,
    ).complete()
    th = np.array([0.3, -0.2, 0.5])
    tip_q, _ = rig.forward(th)
    # the solver reaching its target puts the tip at the requested orientation
    tau = solver_targets(rig, tip_q[None])[0]
    assert np.allclose(rig.tip_orientation(tau), tip_q) or np.allclose(rig.tip_orientation(tau), -tip_q)
    world = rig.frame.skeleton_to_world(tip_q)
    tau_w = solver_targets(rig, world[None], "world")[0]
    assert min(np.abs(tau_w - tau).max(), np.abs(tau_w + tau).max()) < 1e-12
    with pytest.raises(ErikError) as exc:
        solver_targets(rig, world[None], "scene")
    assert "--target-space must be skeleton or world" in _one_line(exc)


def test_a_template_shows_no_rounding_noise_and_keeps_limits_exact(tmp_path: pathlib.Path) -> None:
    """A URDF's composed transforms leave ~1e-12 where the file wrote 0 (a KUKA KR16's tool:
    end_segment [7.7e-13, 0, 0.158]); the template writes 0 there and a coordinate axis by
    its letter. Limits are written so that they read back as the very same radians: the
    shortest such decimal in degrees (−155.0 for radians(−155)), else every digit
    (−2.70526034059 rad is not −155°: that would be 1.2e-12 rad past the URDF's)."""
    draft = dataclasses.replace(
        _draft([[1.0, 0.0, 0.0], [-4.9e-12, 0.0, -1.0], [0.0, 0.0, -1.0]], end=[7.7e-13, 0.0, 0.158]),
        lower=np.array([math.radians(-155.0), -2.70526034059, -1.0]),
        upper=np.array([1.0, 0.610865238198, 1.0]),
    )
    path = write_rig_template(tmp_path / "t.toml", draft, skeleton_path="arm.usda")
    data = tomllib.loads(path.read_text())
    assert data["end_segment"] == [0.0, 0.0, 0.158]
    assert data["joints"]["Bone.001"]["axis"] == "-Z"
    assert data["joints"]["Bone"]["min_deg"] == -155.0
    for k, nm in enumerate(draft.names):
        for side, want in (("min", draft.lower[k]), ("max", draft.upper[k])):
            back = math.radians(data["joints"][nm][f"{side}_deg"])
            assert back == want or (want < back if side == "min" else back < want) and abs(back - want) < 1e-15
