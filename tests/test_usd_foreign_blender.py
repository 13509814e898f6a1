"""A Blender armature no erik code wrote, through Blender's own USD exporter and importer (bpy 5.0.1).

``tests/data/usd_foreign/blender_arm.py`` builds a 5-bone arm (non-axis-aligned rest
orientations, non-zero rolls, an extra control bone, the object rotated, scaled and
parented, Blender's Z-up scene, three keyed poses about one bone-local axis each) and
exports it with ``bpy.ops.wm.usd_export``; Blender runs in a subprocess (bpy bundles its
own OpenUSD, which must not share a process with usd-core). The tests read it with
``read_usd_source`` and judge with an FK written here from the file's own bind matrices
and with the world matrices Blender reports; then write onto the user's rig and import
the result with ``bpy.ops.wm.usd_import``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("pxr")
if subprocess.run([sys.executable, "-c", "import bpy"], capture_output=True).returncode != 0:
    pytest.skip("bpy (Blender as a Python module) is not installed", allow_module_level=True)

from pxr import Usd, UsdGeom, UsdSkel  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from erik.io import usd  # noqa: E402

DATA = pathlib.Path(__file__).resolve().parent / "data" / "usd_foreign"
UNIT = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _json_line(stdout: str) -> dict:
    return json.loads(next(line[4:] for line in stdout.splitlines() if line.startswith("JSON")))


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("blender_arm")
    usda, info = out / "arm.usda", out / "arm.json"
    cmd = [sys.executable, str(DATA / "blender_arm.py"), str(usda), str(info)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return usda, json.loads(info.read_text())


def _rig(src, length):
    d = src.draft
    lim = np.full(d.n_joints, math.pi)
    return dataclasses.replace(d, lower=-lim, upper=lim, end_segment=np.array([0.0, length, 0.0])).complete()


def _rot_deg(a, b) -> float:
    """The turn [deg] between two 3×3 rotations (scipy, not erik)."""
    return float(np.degrees((Rotation.from_matrix(a).inv() * Rotation.from_matrix(b)).magnitude()))


def _own_fk_world(path: pathlib.Path, axes: list[str], angles_deg) -> np.ndarray:
    """The tip bone's world rotation (3×3, column vectors) from the file's bind matrices and the angles.

    Written apart from erik: USD row-vector matrices, local = B_k · B_parent⁻¹, the joint's
    pose local = QAA(axis, θ) · local (row order), the chain composed with the
    skeleton prim's local-to-world matrix.
    """
    stage = Usd.Stage.Open(str(path))
    skel = next(UsdSkel.Skeleton(p) for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton))
    bind = [np.array(m) for m in skel.GetBindTransformsAttr().Get()][: len(axes)]
    world = np.array(UsdGeom.Xformable(skel.GetPrim()).ComputeLocalToWorldTransform(Usd.TimeCode.EarliestTime()))
    m = np.eye(4)
    for k, (ax, deg) in enumerate(zip(axes, angles_deg, strict=True)):
        local = bind[k] if k == 0 else bind[k] @ np.linalg.inv(bind[k - 1])
        turn = np.eye(4)
        turn[:3, :3] = Rotation.from_rotvec(np.radians(deg) * np.array(UNIT[ax])).as_matrix().T  # row vectors
        m = turn @ local @ m
    full = m @ world
    r = full[:3, :3].T  # back to column vectors
    return r / np.linalg.norm(r, axis=0)


def test_keyed_angles_read_back_with_axes_guessed(exported):
    path, info = exported
    with pytest.warns(usd.UsdRestWarning, match="restTransforms and bindTransforms disagree"):
        src = usd.read_usd_source(path)
    d = src.draft
    assert d.names == tuple(info["arm"])  # the control bone is left out: the only unbranched chain
    assert src.joint_names_all == (*info["arm"], "control")
    assert d.zero_rule == "bind" and d.symmetric_endpoint is None
    assert d.axis_sources == ("animation",) * 5
    np.testing.assert_allclose(d.local_axes, [UNIT[a] for a in info["axes"]], atol=1e-6)
    assert d.frame.up_axis == "Z" and d.frame.meters_per_unit == 1.0
    assert d.frame.scale == pytest.approx(1.5, abs=1e-6)
    anim = src.read_animation(_rig(src, 0.59))
    got = np.degrees(anim.angles_rad)
    assert np.max(np.abs(got - np.array(info["angles_deg"]))) < 0.01
    assert list(anim.time_codes) == [1.0, 2.0, 3.0]


def test_tip_orientation_matches_blender_and_own_fk(exported):
    path, info = exported
    with pytest.warns(usd.UsdRestWarning):
        src = usd.read_usd_source(path)
    rig = _rig(src, 0.59)
    worst_blender = worst_own = 0.0
    for f, deg in enumerate(info["angles_deg"]):
        q_skel, _ = rig.forward(np.radians(deg))
        q_world = rig.frame.skeleton_to_world(q_skel)
        ours = Rotation.from_quat(np.roll(q_world, -1)).as_matrix()  # scipy is (x, y, z, w)
        blender = np.array(info["world"][f][-1])[:3, :3]
        blender = blender / np.linalg.norm(blender, axis=0)  # the object's scale 1.5
        worst_blender = max(worst_blender, _rot_deg(ours, blender))
        worst_own = max(worst_own, _rot_deg(ours, _own_fk_world(path, info["axes"], deg)))
    assert worst_blender < 0.05, worst_blender
    assert worst_own < 0.05, worst_own


def test_written_onto_the_rig_blender_imports_the_warped_poses(exported, tmp_path):
    path, info = exported
    with pytest.warns(usd.UsdRestWarning):
        src = usd.read_usd_source(path)
    rig = _rig(src, 0.59)
    new = np.radians([[20.0, -10.0, 45.0, 30.0, -60.0], [-40.0, 70.0, -15.0, -35.0, 25.0]])
    out = usd.write_joint_animation(tmp_path / "warped.usda", rig, new, source=src)
    stage = Usd.Stage.Open(str(out))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert stage.GetPrimAtPath(src.prim_path).IsA(UsdSkel.Skeleton)
    back = usd.read_joint_animation(out)  # reads back as the same rig: erik:chain, erik:zeroRule
    np.testing.assert_allclose(back.angles_rad, new, atol=1e-6)
    proc = subprocess.run(
        [sys.executable, str(DATA / "blender_import.py"), str(out)], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    data = _json_line(proc.stdout)
    assert data["bones"] == [*info["arm"], "control"]
    assert data["range"] == [1, 2]
    np.testing.assert_allclose(np.array(data["object_world"]), np.array(info["object_world"]), atol=1e-5)
    worst_local = worst_tip = 0.0
    for f, frame in enumerate(data["frames"]):
        for k, nm in enumerate(info["arm"]):
            want = Rotation.from_rotvec(new[f, k] * np.array(UNIT[info["axes"][k]]))
            w, x, y, z = frame[nm]["q"]
            got = Rotation.from_quat([x, y, z, w])  # Blender's (w, x, y, z) → scipy's (x, y, z, w)
            worst_local = max(worst_local, float(np.degrees((want.inv() * got).magnitude())))
        q_world = rig.frame.skeleton_to_world(rig.forward(new[f])[0])
        tip = np.array(frame[info["arm"][-1]]["world"])[:3, :3]
        tip = tip / np.linalg.norm(tip, axis=0)
        worst_tip = max(worst_tip, _rot_deg(Rotation.from_quat(np.roll(q_world, -1)).as_matrix(), tip))
    assert worst_local < 0.01, worst_local
    assert worst_tip < 0.05, worst_tip
