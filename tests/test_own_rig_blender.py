"""A rig no erik code wrote, in and out of real Blender (issue "own rig", done-when 1).

Blender (bpy 5.0.1) builds a 5-bone arm with non-axis-aligned rest orientations, non-zero
bone rolls and an extra control bone; the armature object is rotated, uniformly scaled and
parented to a rotated empty, in Blender's Z-up scene; three poses are keyed, each bone
turning about one of its own axes. Blender's own exporter writes the USD. Then, as a
user would: ``erik rig init`` (only the generated rig file's limits are edited),
``erik warp`` toward world-space targets made from poses inside the limits (symmetric
end-point off), and Blender's own importer reads the result back. Measured: the tip
bone's world orientation in Blender against erik's FK of the written angles (≤ 0.05°) and
against the targets (≤ 0.5°); the keyed postures read back (≤ 0.01°).

Blender runs in subprocesses (bpy bundles its own OpenUSD, which must not share a
process with usd-core). Angles between orientations are computed here:
``2·acos(|q₁·q₂|)``.
"""

from __future__ import annotations

import csv
import json
import math
import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("pxr")
if subprocess.run([sys.executable, "-c", "import bpy"], capture_output=True).returncode != 0:
    pytest.skip("bpy (Blender as a Python module) is not installed", allow_module_level=True)

from erik.cli.main import main  # noqa: E402
from erik.io.rig_loader import load_rig  # noqa: E402

NAMES = ["shoulder", "upper", "elbow", "fore", "claw"]
AXES = {"shoulder": "Z", "upper": "X", "elbow": "X", "fore": "Z", "claw": "X"}
KEYED_DEG = [[10, 40, 30, -20, 0], [-25, 15, 60, 35, -30], [5, -30, 10, 50, 45]]
LIMIT_DEG = 100.0  # the only hand edit: every joint's limits in the generated rig file
TARGET_POSES = 6  # targets: the tip's world orientation at random poses inside ±80°

BUILD = r"""
import json, math, sys
import bpy
from mathutils import Quaternion, Vector

out_path, spec = sys.argv[1], json.loads(sys.argv[2])
names, axes, keyed, extra = spec["names"], spec["axes"], spec["keyed"], spec["extra"]
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
bpy.ops.object.empty_add(location=(0.3, -0.2, 0.1))
parent = bpy.context.object
parent.rotation_euler = (0.2, -0.1, 0.4)
bpy.ops.object.armature_add(enter_editmode=True, location=(0.5, 0.25, -0.3))
arm = bpy.context.object
arm.name, arm.data.name = "MyArm", "MyArmData"
eb = arm.data.edit_bones
heads = [(0, 0, 0), (0.1, 0.05, 0.9), (0.3, -0.2, 1.6), (0.35, 0.3, 2.2), (0.2, 0.5, 2.7)]
tails = heads[1:] + [(0.15, 0.8, 2.95)]
rolls = [0.3, -0.7, 1.1, 0.0, 2.0]
bones = []
for k, nm in enumerate(names):
    b = eb[0] if k == 0 else eb.new(nm)
    b.name = nm
    b.head, b.tail, b.roll = Vector(heads[k]), Vector(tails[k]), rolls[k]
    if k:
        b.parent, b.use_connect = bones[-1], True
    bones.append(b)
ctrl = eb.new("claw_ctrl")  # an extra control bone, off the chain
ctrl.head, ctrl.tail, ctrl.parent = Vector((0.6, 0.2, 2.0)), Vector((0.6, 0.2, 2.4)), bones[1]
bpy.ops.object.mode_set(mode="POSE")
arm.parent = parent
arm.rotation_euler = (0.5, 0.3, -0.8)
arm.scale = (1.5, 1.5, 1.5)
for pb in arm.pose.bones:
    pb.rotation_mode = "QUATERNION"
unit = {"X": (1, 0, 0), "Y": (0, 1, 0), "Z": (0, 0, 1)}

def pose(deg):
    for k, nm in enumerate(names):
        arm.pose.bones[nm].rotation_quaternion = Quaternion(Vector(unit[axes[nm]]), math.radians(deg[k]))
    bpy.context.view_layer.update()
    return list((arm.matrix_world @ arm.pose.bones[names[-1]].matrix).to_quaternion())

targets = [pose(p) for p in extra]          # not keyed: only their tip orientations are kept
for f, p in enumerate(keyed, start=1):
    pose(p)
    for nm in names:
        arm.pose.bones[nm].keyframe_insert("rotation_quaternion", frame=f)
    cp = arm.pose.bones["claw_ctrl"]
    cp.rotation_quaternion = Quaternion((0, 1, 0), 0.3 * f)
    cp.keyframe_insert("rotation_quaternion", frame=f)
scene.frame_start, scene.frame_end = 1, len(keyed)
bpy.ops.object.mode_set(mode="OBJECT")
assert bpy.ops.wm.usd_export(filepath=out_path, export_animation=True) == {"FINISHED"}
print("JSON" + json.dumps({"targets_world": targets}))
"""

MEASURE = r"""
import json, sys
import bpy
bpy.ops.wm.read_factory_settings(use_empty=True)
assert bpy.ops.wm.usd_import(filepath=sys.argv[1], set_frame_range=True) == {"FINISHED"}
arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
scene = bpy.context.scene
tips = []
for f in range(scene.frame_start, scene.frame_end + 1):
    scene.frame_set(f)
    tips.append(list((arm.matrix_world @ arm.pose.bones[sys.argv[2]].matrix).to_quaternion()))
print("JSON" + json.dumps({"tips_world": tips, "bones": [b.name for b in arm.data.bones]}))
"""


def _blender(script: str, *args: str) -> dict:
    r = subprocess.run([sys.executable, "-c", script, *args], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("JSON"))
    return json.loads(line[4:])


def _deg_between(a: np.ndarray, b: np.ndarray) -> float:
    """Angle [deg] of the rotation between two unit quaternions (either sign)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = abs(float(np.dot(a / np.linalg.norm(a), b / np.linalg.norm(b))))
    return math.degrees(2.0 * math.acos(min(1.0, d)))


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    d = tmp_path_factory.mktemp("own_rig")
    rng = np.random.default_rng(7)
    extra = rng.uniform(-80.0, 80.0, (TARGET_POSES, len(NAMES))).round(3).tolist()
    spec = {"names": NAMES, "axes": AXES, "keyed": KEYED_DEG, "extra": extra}
    out = _blender(BUILD, str(d / "arm.usda"), json.dumps(spec))
    return d, out["targets_world"]


@pytest.fixture(scope="module")
def rig_path(exported) -> pathlib.Path:
    d, _ = exported
    rig = d / "arm.rig.toml"
    assert main(["rig", "init", str(d / "arm.usda"), "--root", "shoulder", "--tip", "claw", "-o", str(rig)]) == 0
    text = rig.read_text(encoding="utf-8")
    # the one hand edit: the limits (every generated min_deg / max_deg line)
    text = re.sub(r"(?m)^(\s*min_deg\s*=\s*)\S+", rf"\g<1>{-LIMIT_DEG}", text)
    text = re.sub(r"(?m)^(\s*max_deg\s*=\s*)\S+", rf"\g<1>{LIMIT_DEG}", text)
    rig.write_text(text, encoding="utf-8")
    return rig


def test_keyed_postures_read_back(exported, rig_path):
    d, _ = exported
    loaded = load_rig(d / "arm.usda", rig_file=rig_path, root="shoulder", tip="claw")
    assert list(loaded.rig.names) == NAMES
    anim = loaded.source.read_animation(loaded.rig)
    got = np.degrees(np.asarray(anim.angles_rad))
    assert got.shape == (len(KEYED_DEG), len(NAMES))
    print(f"keyed postures read back: max {np.abs(got - np.array(KEYED_DEG)).max():.2e}°")
    assert np.abs(got - np.array(KEYED_DEG)).max() <= 0.01


def test_warp_onto_the_users_rig_and_back_into_blender(exported, rig_path):
    d, targets_world = exported
    tcsv = d / "targets.csv"
    with open(tcsv, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["w", "x", "y", "z"])
        w.writerows(targets_world)
    out_usd, out_csv = d / "warped.usda", d / "warped.csv"
    args = ["warp", str(d / "arm.usda"), "--rig", str(rig_path), "--root", "shoulder", "--tip", "claw"]
    args += ["--targets", str(tcsv), "--target-space", "world", "--no-symmetric-endpoint"]
    args += ["--out", str(out_usd), "--csv", str(out_csv)]
    assert main(args) == 0
    with open(out_csv, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(KEYED_DEG) * len(targets_world)
    cols = [c for c in rows[0] if c.rsplit("_", 1)[0] in NAMES]
    to_rad = (lambda v: math.radians(v)) if cols[0].endswith("_deg") else (lambda v: v)
    angles = np.array([[to_rad(float(r[c])) for c in cols] for r in rows])

    measured = _blender(MEASURE, str(out_usd), "claw")
    assert set(NAMES) <= set(measured["bones"])  # the user's bones, by their names
    tips = np.array(measured["tips_world"])
    assert len(tips) == len(rows)

    rig = load_rig(d / "arm.usda", rig_file=rig_path, root="shoulder", tip="claw").rig
    fk_err, target_err = [], []
    for f in range(len(rows)):  # posture-major: row f is posture f // T, target f % T
        q_skel, _ = rig.forward(angles[f])
        q_world = rig.frame.skeleton_to_world(q_skel)
        fk_err.append(_deg_between(tips[f], q_world))
        target_err.append(_deg_between(tips[f], targets_world[int(f % len(targets_world))]))
    print(f"tip vs erik FK: max {max(fk_err):.2e}°; tip vs targets: max {max(target_err):.2e}° ({len(rows)} frames)")
    assert max(fk_err) <= 0.05
    assert max(target_err) <= 0.5
