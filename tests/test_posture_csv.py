"""Posture CSV: joint columns by name with a unit suffix each, and every refusal's one-line message."""

from __future__ import annotations

import csv
import math
import pathlib

import numpy as np
import pytest

from erik.errors import FileFormatError, ParameterError
from erik.io.posture_csv import check_library_path, looks_like_posture_csv, read_posture_csv
from erik.io.urdf import read_urdf

JOINTS = ["pan", "lift", "elbow"]
URDF = pathlib.Path(__file__).parent / "data" / "urdf" / "tilted_arm.urdf"


def _write(tmp_path, text):
    p = tmp_path / "postures.csv"
    p.write_text(text)
    return p


def test_units_per_column_any_order_and_names(tmp_path):
    p = _write(
        tmp_path,
        "# a posture library\nelbow_rad,name,pan_deg,lift_deg\n\n0.5,reach,90,-45\n-1.0, rest ,0,180\n",
    )
    names, post = read_posture_csv(p, JOINTS)
    assert names == ["reach", "rest"]
    np.testing.assert_allclose(post, [[math.pi / 2, -math.pi / 4, 0.5], [0.0, math.pi, -1.0]], rtol=0, atol=1e-15)
    assert post.shape == (2, 3) and post.dtype == np.float64


def test_default_names_by_row(tmp_path):
    p = _write(tmp_path, "pan_rad,lift_rad,elbow_rad\n0,0,0\n1,2,3\n")
    names, post = read_posture_csv(p, JOINTS)
    assert names == ["posture_1", "posture_2"]
    np.testing.assert_array_equal(post[1], [1, 2, 3])


def test_urdf_joint_names(tmp_path):
    """The columns name URDF joints; a joint name that itself ends in a suffix-like word is fine."""
    joints = read_urdf(URDF).draft.names
    header = ",".join(f"{j}_deg" for j in joints)
    p = _write(tmp_path, f"name,{header}\nwave,10,20,-30,40,5\n")
    names, post = read_posture_csv(p, joints)
    np.testing.assert_allclose(np.degrees(post[0]), [10, 20, -30, 40, 5])
    p2 = _write(tmp_path, "a_deg_rad,b_deg\n1,90\n")
    np.testing.assert_allclose(read_posture_csv(p2, ["a_deg", "b"])[1], [[1.0, math.pi / 2]])


EXPECT = "expected columns <joint>_deg or <joint>_rad for pan, lift, elbow (optional: name)"


@pytest.mark.parametrize(
    "text, where, problem",
    [
        ("10,20,30\n1,2,3\n", "line 1", f"the first row must be a header naming the joints: {EXPECT}; got numbers"),
        ("reach,10,20,30\n", "line 1", f"the first row must be a header naming the joints: {EXPECT}; got numbers"),
        ("# only a comment\n", "line 1", "empty: expected a header with columns <joint>_deg or <joint>_rad"),
        ("pan_deg,lift,elbow_deg\n1,2,3\n", "line 1, column 2", f"column 'lift' has no unit suffix: {EXPECT}"),
        ("pan_deg,wrist_deg,lift_deg,elbow_deg\n", "line 1, column 2", "column 'wrist_deg': no joint 'wrist'"),
        (
            "pan_deg,pan_rad,lift_deg,elbow_deg\n",
            "line 1, column 2",
            "joint 'pan' has a second column (first: column 1)",
        ),
        ("name,pan_deg,name,lift_deg,elbow_deg\n", "line 1, column 3", "a second 'name' column (first: column 1)"),
        ("pan_deg\n1\n", "line 1", f"no column for joint(s) lift, elbow: {EXPECT}"),
        ("name,w,x,y,z\na,1,0,0,0\n", "line 1", f"this is a target CSV, not a posture library: {EXPECT}"),
        ("pan_deg,lift_deg,elbow_deg\n", "line 2", "no posture rows after the header"),
        ("pan_deg,lift_deg,elbow_deg\n1,2\n", "line 2, column 3", "expected 3 values (one per header column), found 2"),
        ("pan_deg,lift_deg,elbow_deg\n1,2,3,4\n", "line 2, column 4", "expected 3 values"),
        ("pan_deg,lift_deg,elbow_deg\n1,2,3\n1,x,3\n", "line 3, column 2", "lift_deg: not a number: 'x'"),
        ("pan_deg,lift_deg,elbow_deg\n1,inf,3\n", "line 2, column 2", "lift_deg: not a finite number: 'inf'"),
        (
            "name,pan_deg,lift_deg,elbow_deg\na,1,2,3\na,1,2,3\n",
            "line 3, column 1",
            "posture name 'a' repeats (first: line 2)",
        ),
    ],
)
def test_refusals_name_file_line_and_column(tmp_path, text, where, problem):
    p = _write(tmp_path, text)
    with pytest.raises(FileFormatError) as info:
        read_posture_csv(p, JOINTS)
    err = info.value
    assert (err.path, err.where) == (str(p), where)
    assert problem in err.problem
    assert "\n" not in str(err) and str(err).startswith(str(p))


def test_not_text(tmp_path):
    p = tmp_path / "postures.csv"
    p.write_bytes(b"\xff\xfe\x00\x81binary")
    with pytest.raises(FileFormatError, match="not a UTF-8 text file: expected a posture CSV"):
        read_posture_csv(p, JOINTS)


def test_empty_joint_list_is_a_parameter_error(tmp_path):
    with pytest.raises(ParameterError, match="joint_names is empty"):
        read_posture_csv(_write(tmp_path, "a_deg\n1\n"), [])


def test_csv_library_needs_a_skeleton(tmp_path):
    assert looks_like_posture_csv("lib.CSV") and not looks_like_posture_csv("lib.usda")
    check_library_path("lib.usda", None)
    check_library_path("lib.csv", "robot.urdf")
    with pytest.raises(ParameterError) as info:
        check_library_path("lib.csv", None)
    assert str(info.value) == (
        "lib.csv: a posture CSV names joints but holds no skeleton: give the skeleton with --skeleton ROBOT.urdf "
        "(or a USD skeleton); its columns are <joint>_deg or <joint>_rad (optional: name)"
    )


def test_a_warp_csv_reads_back_as_a_library(tmp_path):
    """erik's own warp output is a library again: posture/target names, error columns read past."""
    from erik.cli.main import main
    from erik.io import usd

    assets = pathlib.Path(__file__).resolve().parent.parent / "assets"
    lib = assets / "libraries" / "lamp6_expressive.usda"
    out = tmp_path / "warped.csv"
    args = ["warp", str(lib), "-t", str(assets / "targets" / "yaw_sweep.csv"), "--csv", str(out), "-q"]
    assert main([*args, "--degrees"]) == 0
    sk = usd.read_skeleton(lib)
    names, postures = read_posture_csv(out, sk.names)
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert names == [f"{r['posture']}/{r['target']}" for r in rows]
    expect = np.radians([[float(r[f"{j}_deg"]) for j in sk.names] for r in rows])
    np.testing.assert_allclose(postures, expect, rtol=0, atol=1e-12)
    again = tmp_path / "again.csv"
    rewarp = ["warp", str(out), "--skeleton", str(lib), "-t", str(assets / "targets" / "yaw_sweep.csv")]
    assert main([*rewarp, "--csv", str(again), "-q", "--posture", names[0]]) == 0


def test_a_target_csv_given_as_the_library_is_told_apart(tmp_path):
    f = tmp_path / "targets.csv"
    f.write_text("name,w,x,y,z\na,1,0,0,0\n", encoding="utf-8")
    for skeleton in (None, "C"):
        with pytest.raises(ParameterError) as exc:
            check_library_path(f, skeleton)
        msg = str(exc.value)
        assert "\n" not in msg and "this is a target CSV (name,w,x,y,z), not a posture library" in msg
        assert "give it with --targets" in msg
