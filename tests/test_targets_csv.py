"""Target CSVs: points stay points (issue 14 item 4), a headerless file is told the header (issue 13 item 8).

Hand-written files; the root-direction orientations are checked with maths written here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from independent_maths import qmul as _qmul
from independent_maths import rot as _rot

from erik.errors import ErikError, FileFormatError, TargetError
from erik.io.targets import TargetSet, read_targets, write_targets_csv


def _write(tmp_path, text, name="t.csv"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


@pytest.mark.parametrize("first", ["1,0,0,0", "0.5, 0.5, 0.5, 0.5", "10,20,30", "0,0,0,0,0"])
def test_a_file_without_header_is_told_which_header_is_expected(tmp_path, first):
    p = _write(tmp_path, f"{first}\n{first}\n")
    with pytest.raises(FileFormatError) as exc:
        read_targets(p)
    msg = str(exc.value)
    assert "\n" not in msg and str(p) in msg and "line 1" in msg
    assert "no header line" in msg
    assert "w,x,y,z | yaw_deg,pitch_deg,roll_deg | point_x,point_y,point_z" in msg
    assert "repeated column" not in msg


def test_points_stay_points_and_keep_the_old_orientations(tmp_path):
    p = _write(
        tmp_path,
        "# a look-at track\nname,time_s,point_x,point_y,point_z\na,0,0,2,1\nb,0.5,1,2,1\nc,1.0,1,2,-1\n",
    )
    s = read_targets(p)
    assert s.kind == "points"
    assert np.array_equal(s.points, [[0, 2, 1], [1, 2, 1], [1, 2, -1]])
    assert s.up is None and not s.points.flags.writeable
    # the old meaning, for callers that take orientations: +Y along the root → point direction
    for q, pt in zip(s.wxyz, s.points, strict=True):
        assert np.allclose(_rot(q, [0, 1, 0]), pt / np.linalg.norm(pt), atol=1e-12)
    assert np.allclose(s.point_at(0.25), [0.5, 2, 1]) and np.allclose(s.point_at(9.0), [1, 2, -1])
    assert s.up_at(0.25) is None


def test_up_columns_are_read_and_written_back(tmp_path):
    p = _write(tmp_path, "point_x,point_y,point_z,up_x,up_y,up_z\n0,2,1,0,0,2\n1,2,1,0,1,1\n")
    s = read_targets(p)
    assert np.allclose(s.up, [[0, 0, 1], [0, math.sqrt(0.5), math.sqrt(0.5)]])
    back = read_targets(write_targets_csv(tmp_path / "back.csv", s))
    assert back.kind == "points"
    assert np.array_equal(back.points, s.points) and np.allclose(back.up, s.up, atol=1e-15)
    assert np.allclose(back.wxyz, s.wxyz)


def test_orientation_files_read_as_before(tmp_path):
    p = _write(tmp_path, "name,w,x,y,z\na,1,0,0,0\n")
    s = read_targets(p)
    assert s.kind == "orientations" and s.points is None and s.up is None
    with pytest.raises(TargetError, match="holds orientations, not points to look at"):
        s.point_at(0.0)


@pytest.mark.parametrize(
    "text, message",
    [
        ("point_x,point_y,point_z,up_x,up_y\n0,1,0,0,1\n", r"up directions need all three columns up_x,up_y,up_z"),
        ("point_x,point_y,point_z,up_x,up_y,up_z\n0,1,0,0,0,0\n", r"line 2: up direction \(up_x, up_y, up_z\) is zero"),
        ("w,x,y,z,up_x,up_y,up_z\n1,0,0,0,0,1,0\n", r"unknown column\(s\) \['up_x', 'up_y', 'up_z'\]"),
        ("point_x,point_y,point_z\n0,0,0\n", r"point 0 to look at coincides with the chain's base"),
        ("name,name,w,x,y,z\n", r"repeated column\(s\) \['name'\]"),
    ],
)
def test_refusals_name_the_file_and_the_place(tmp_path, text, message):
    p = _write(tmp_path, text)
    with pytest.raises(FileFormatError, match=message) as exc:
        read_targets(p)
    assert "\n" not in str(exc.value) and str(p) in str(exc.value)


def test_target_set_checks_its_points():
    q = np.array([[1.0, 0, 0, 0]])
    with pytest.raises(TargetError, match=r"points must be 1 finite \(x, y, z\) rows"):
        TargetSet(("a",), q, points=np.array([[np.nan, 0, 0]]))
    with pytest.raises(TargetError, match="up directions need points to look at"):
        TargetSet(("a",), q, up=np.array([[0.0, 1.0, 0.0]]))
    with pytest.raises(ErikError, match="up direction of target 0 is zero"):
        TargetSet.from_points(("a",), [[0.0, 1.0, 0.0]], up=[[0.0, 0.0, 0.0]])


def test_warp_csv_columns_keep_their_names_and_the_extra_ones_carry_degrees(tmp_path):
    import csv
    from types import SimpleNamespace

    import erik
    from erik.io.warp_csv import EXTRA_COLUMNS, write_warp_csv

    sk = erik.preset("C")
    solver = erik.Solver(sk, erik.Hyperparameters(symmetric_endpoint=False))
    rng = np.random.default_rng(2)
    targets = rng.normal(size=(4, 4))
    targets /= np.linalg.norm(targets, axis=1)[:, None]
    postures = np.zeros((2, 5))
    b = solver.solve_batch(postures, targets)
    run = SimpleNamespace(result=b)
    old = list(csv.reader(write_warp_csv(tmp_path / "old.csv", sk, ["p0", "p1"], list("abcd"), run).open()))
    assert old[0][-4:] == ["error", "orientation_error", "posture_error", "converged"]  # unchanged by default
    new = list(
        csv.reader(write_warp_csv(tmp_path / "new.csv", sk, ["p0", "p1"], list("abcd"), run, extra_columns=True).open())
    )
    assert new[0] == old[0] + list(EXTRA_COLUMNS)
    assert [r[: len(old[0])] for r in new[1:]] == old[1:]
    col = {h: k for k, h in enumerate(new[0])}
    for r in new[1:]:
        i, j = ["p0", "p1"].index(r[0]), "abcd".index(r[1])
        th = b.angles[i, j]
        q = np.array([1.0, 0.0, 0.0, 0.0])
        for k in range(5):
            a = sk.axes[k] / np.linalg.norm(sk.axes[k])
            q = _qmul(q, np.concatenate([[math.cos(th[k] / 2)], math.sin(th[k] / 2) * a]))
        phi = math.degrees(2 * math.acos(min(1.0, abs(float(q @ targets[j])))))  # the angle between them
        assert float(r[col["orientation_error_deg"]]) == pytest.approx(phi, abs=1e-5)
        if r[col["literal_orientation_error"]]:  # reported by the solver
            assert float(r[col["literal_orientation_error_deg"]]) == pytest.approx(phi, abs=1e-5)
            assert r[col["half_turn_used"]] == "0"
