"""Yaw/pitch/roll CSV targets turn about the skeleton's up axis (docs/own-rig.md "Frames")."""

from __future__ import annotations

import math
import pathlib

import numpy as np

from erik.io.rig_loader import read_targets_for
from erik.io.urdf import read_urdf
from erik.presets import preset
from erik.rig_model import Rig

DATA = pathlib.Path(__file__).parent / "data" / "urdf"


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    return r @ v


def _sweep(tmp_path: pathlib.Path) -> pathlib.Path:
    f = tmp_path / "sweep.csv"
    rows = [f"y{yaw},{yaw},90,0" for yaw in range(-90, 91, 30)]
    f.write_text("name,yaw_deg,pitch_deg,roll_deg\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return f


def test_a_yaw_sweep_is_horizontal_on_a_z_up_rig_and_on_a_y_up_one(tmp_path):
    sweep = _sweep(tmp_path)
    draft = read_urdf(DATA / "tilted_arm.urdf").draft
    z_up = Rig(
        draft.names,
        draft.rest_rotations,
        draft.rest_translations,
        np.nan_to_num(draft.local_axes, nan=1.0),
        np.full(draft.n_joints, -math.pi),
        np.full(draft.n_joints, math.pi),
        np.zeros(3) if draft.end_segment is None else draft.end_segment,
        frame=draft.frame,
    )
    assert z_up.frame.up_axis == "Z"
    y_up = Rig.canonical(preset("C"))
    for rig, up in ((z_up, np.array([0.0, 0.0, 1.0])), (y_up, np.array([0.0, 1.0, 0.0]))):
        q = read_targets_for(sweep, rig).wxyz
        aims = np.array([_rotate(qi, np.array([0.0, 1.0, 0.0])) for qi in q])  # +Y aims at zero
        assert np.abs(aims @ up).max() < 1e-12  # every look is horizontal
        yaws = np.degrees(np.arctan2(*(np.cross(up, aims[0]) @ aims.T, aims[0] @ aims.T)))
        assert np.allclose(yaws, np.arange(-90, 91, 30) - (-90), atol=1e-9)  # and turns about up
