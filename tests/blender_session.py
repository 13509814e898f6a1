"""What the headless-Blender tests share: the skip mark, the session runner, the user-made
arm's chain, and the angle between two rotations written apart from erik.

Each test module runs itself as a Blender (bpy 5.0.1) subprocess — bpy bundles its own
OpenUSD, which must not share a process with usd-core — and reads the ``report.json`` its
child wrote.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import pathlib
import subprocess
import sys
from typing import Any

import numpy as np
import pytest

#: The user-made arm of the add-on's own-rig and motion tests: bones (with dots, as
#: Blender users name them), each bone's free IK axis and its IK limits [rad].
CHAIN = ["upper.arm", "fore.arm", "wrist", "hand", "claw"]
FREE = {"upper.arm": "Y", "fore.arm": "X", "wrist": "Z", "hand": "X", "claw": "Y"}
LIMITS = {
    "upper.arm": (-1.2, 1.2),
    "fore.arm": (-0.9, 1.1),
    "wrist": (-1.0, 0.8),
    "hand": (-1.3, 0.6),
    "claw": (-0.7, 1.0),
}


def build_arm(scene: Any) -> tuple[Any, Any]:  # pragma: no cover - runs inside a Blender session
    """Build the user-made arm in ``scene`` (inside a Blender session): bends, rolls, one free
    IK axis and IK limits per bone (``CHAIN``, ``FREE``, ``LIMITS``), a rotated, moved
    object. Returns (the armature object, ``set_angles(angles)`` which poses the chain
    from angles [rad] about each bone's free axis)."""
    import bpy
    import mathutils

    unit = {"X": (1, 0, 0), "Y": (0, 1, 0), "Z": (0, 0, 1)}
    arm_data = bpy.data.armatures.new("Arm")
    arm = bpy.data.objects.new("Arm", arm_data)
    scene.collection.objects.link(arm)
    arm.location, arm.rotation_euler = (0.3, -0.2, 0.1), (0.3, -0.2, 0.7)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    eb = arm_data.edit_bones
    heads = [(0, 0.1, 0.5), (0.05, 0.2, 1.4), (0.4, 0.0, 2.1), (0.9, -0.3, 2.5), (1.1, -0.2, 3.3), (1.5, 0.3, 3.7)]
    rolls = [0.3, 0.4, -0.7, 1.2, 0.3]
    prev = None
    for i, name in enumerate(CHAIN):
        b = eb.new(name)
        b.head, b.tail, b.roll, b.parent = heads[i], heads[i + 1], rolls[i], prev
        b.use_connect = prev is not None
        prev = b
    bpy.ops.object.mode_set(mode="OBJECT")
    for name in CHAIN:
        pb = arm.pose.bones[name]
        pb.rotation_mode = "XYZ" if name == "wrist" else "QUATERNION"
        for ax in "xyz":
            setattr(pb, f"lock_ik_{ax}", ax.upper() != FREE[name])
        a = FREE[name].lower()
        setattr(pb, f"use_ik_limit_{a}", True)
        setattr(pb, f"ik_min_{a}", LIMITS[name][0])
        setattr(pb, f"ik_max_{a}", LIMITS[name][1])

    def set_angles(angles: Any) -> None:
        for name, ang in zip(CHAIN, angles, strict=True):
            pb = arm.pose.bones[name]
            q = mathutils.Quaternion(unit[FREE[name]], ang)
            if pb.rotation_mode == "QUATERNION":
                pb.rotation_quaternion = q
            else:
                pb.rotation_euler = q.to_euler(pb.rotation_mode)

    return arm, set_angles


def bpy_available() -> bool:
    return importlib.util.find_spec("bpy") is not None


requires_bpy = pytest.mark.skipif(not bpy_available(), reason="bpy (Blender as a Python module) is not installed")


def run_session(script: str, out: pathlib.Path, **env: str) -> tuple[dict[str, Any], str]:
    """Run ``script out`` in a subprocess with ``env`` added; ``(report.json, stdout + stderr)``."""
    full = dict(os.environ, BLENDER_USER_RESOURCES=str(out / "user"), **env)
    proc = subprocess.run(
        [sys.executable, script, str(out)], cwd=str(out), env=full, capture_output=True, text=True, timeout=600
    )
    report = out / "report.json"
    if proc.returncode != 0 or not report.exists():
        raise AssertionError(
            f"Blender session failed (rc {proc.returncode}):\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}"
        )
    return json.loads(report.read_text()), proc.stdout + proc.stderr


def deg_between(q1: Any, q2: Any) -> float:
    """Angle [deg] between two rotations (w, x, y, z), q and −q alike: 4 asin(|q1 ∓ q2| / 2).

    (Not 2 acos(q1 · q2): near 1 that loses half the digits, 0.02° from float32 noise.)
    """
    a, b = np.asarray(q1, float), np.asarray(q2, float)
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    d = min(np.linalg.norm(a - b), np.linalg.norm(a + b))
    return math.degrees(4.0 * math.asin(min(1.0, d / 2.0)))
