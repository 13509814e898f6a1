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
