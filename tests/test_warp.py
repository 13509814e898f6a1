"""``erik warp``: outputs match solve_batch, metadata, CSV columns, bad input → exit 2, no output."""

from __future__ import annotations

import csv
import pathlib
from contextlib import nullcontext

import numpy as np
import pytest

pytest.importorskip("pxr")
from pxr import Sdf, Usd  # noqa: E402

import erik  # noqa: E402
from erik.cli.main import main  # noqa: E402
from erik.io import usd  # noqa: E402
from erik.io.targets import read_targets  # noqa: E402

ASSETS = pathlib.Path(__file__).resolve().parent.parent / "assets"
LIB = ASSETS / "libraries" / "lamp6_expressive.usda"
YAW = ASSETS / "targets" / "yaw_sweep.csv"


def run(*args):
    return main([str(a) for a in args])


@pytest.fixture(scope="module")
def warped(tmp_path_factory):
    d = tmp_path_factory.mktemp("warp")
    out, out_csv = d / "w.usda", d / "w.csv"
    assert run("warp", LIB, "--targets", YAW, "--out", out, "--csv", out_csv, "-q") == 0
    return out, out_csv


def test_usd_output_matches_solve_batch_frame_by_frame(warped):
    out, _ = warped
    sk, names, postures = usd.read_library(LIB)
    targets = read_targets(YAW)
    b = erik.Solver(sk).solve_batch(postures, targets.wxyz)
    anim = usd.read_joint_animation(out)
    P, T = len(names), len(targets)
    assert anim.skeleton == sk and len(anim) == P * T
    np.testing.assert_allclose(anim.time_codes, np.arange(1, P * T + 1))
    np.testing.assert_allclose(anim.angles_rad, b.angles.reshape(P * T, -1), atol=2e-6)
    assert anim.names[0] == f"{names[0]}|{targets.names[0]}" and anim.names[-1] == f"{names[-1]}|{targets.names[-1]}"
    stage = Usd.Stage.Open(str(out))
    prim = stage.GetPrimAtPath(f"/{sk.name}/Animation")
    for f in (0, T + 3, P * T - 1):
        i, j = divmod(f, T)
        tc = Usd.TimeCode(f + 1)
        assert prim.GetAttribute("erik:postureName").Get(tc) == names[i]
        assert prim.GetAttribute("erik:targetName").Get(tc) == targets.names[j]
        assert prim.GetAttribute("erik:error").Get(tc) == pytest.approx(b.error[i, j])
        assert prim.GetAttribute("erik:converged").Get(tc) == bool(b.converged[i, j])
        q = prim.GetAttribute("erik:target").Get(tc)
        np.testing.assert_allclose([q.GetReal(), *q.GetImaginary()], targets.wxyz[j], atol=1e-12)
    assert list(prim.GetAttribute("erik:postureNames").Get()) == names
    assert usd.check_compliance(out) == []


def test_csv_has_one_row_per_result_with_documented_columns(warped, tmp_path):
    _, out_csv = warped
    sk, names, postures = usd.read_library(LIB)
    rows = list(csv.reader(out_csv.open()))
    header, data = rows[0], rows[1:]
    assert header == ["posture", "target"] + [f"{j}_rad" for j in sk.names] + [
        "error",
        "orientation_error",
        "posture_error",
        "converged",
        "orientation_error_deg",
        "literal_orientation_error",
        "literal_orientation_error_deg",
        "half_turn_used",
    ]
    targets = read_targets(YAW)
    assert len(data) == len(names) * len(targets)
    anim = usd.read_joint_animation(warped[0])
    angles = np.array([[float(v) for v in r[2 : 2 + sk.n_joints]] for r in data])
    np.testing.assert_allclose(angles, anim.angles_rad, atol=2e-6)
    assert all(np.all(a >= sk.lower) and np.all(a <= sk.upper) for a in angles)
    # --degrees: same solutions, degree columns
    d = tmp_path / "deg.csv"
    assert (
        run("warp", LIB, "-t", YAW, "-o", tmp_path / "deg.usda", "--csv", d, "--degrees", "--posture", names[2], "-q")
        == 0
    )
    rows = list(csv.reader(d.open()))
    assert rows[0][2].endswith("_deg") and len(rows) == 1 + len(targets)
    deg = np.array([[float(v) for v in r[2 : 2 + sk.n_joints]] for r in rows[1:]])
    np.testing.assert_allclose(np.radians(deg), angles[2 * len(targets) : 3 * len(targets)], atol=1e-9)


def test_summary_line(tmp_path, capsys):
    assert run("warp", LIB, "-t", YAW, "-o", tmp_path / "s.usda", "--posture", "shy", "-q") == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1
    assert (
        "1 postures × 13 targets = 13 solves" in out[0]
        and "converged" in out[0]
        and "mean error" in out[0]
        and "solves/s" in out[0]
    )


def _broken_library(tmp_path, edit):
    p = tmp_path / "lib.usda"
    p.write_bytes(LIB.read_bytes())
    layer = Sdf.Layer.FindOrOpen(str(p))
    stage = Usd.Stage.Open(layer)
    edit(stage.GetPrimAtPath("/lamp6/Skeleton"))
    layer.Save()
    return p


@pytest.mark.parametrize(
    "make, match",
    [
        # issue 13: a skeleton without erik:axes is a foreign one: the fix is a rig file
        (
            lambda d: _broken_library(d, lambda pr: pr.RemoveProperty("erik:axes")),
            "lib.usda: the skeleton does not say everything erik needs (joint 'base_yaw': no ",
        ),
        (
            lambda d: _broken_library(d, lambda pr: pr.GetAttribute("erik:upperLimits").Set([1.0, 1.0])),
            "erik:upperLimits: has 2 entries, expected 6",
        ),
        (lambda d: d / "absent.usda", "no such file"),
    ],
)
def test_bad_library_exit_2_one_line_no_output(tmp_path, capsys, make, match):
    lib = make(tmp_path)
    out, out_csv = tmp_path / "o.usda", tmp_path / "o.csv"
    assert run("warp", lib, "-t", YAW, "-o", out, "--csv", out_csv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("erik: error: ") and match in err[-1] and "Traceback" not in "".join(err)
    if "erik needs" in match:
        assert err[-1].endswith("lib.usda` and pass --rig RIG.toml")
    assert not out.exists() and not out_csv.exists()
    assert {p.name for p in tmp_path.iterdir()} <= {"lib.usda"}  # no output, no temporary file


@pytest.mark.parametrize(
    "text, match",
    [
        ("name,w,x,y,z\na,1,0,0,0\nb,nan,0,0,0\n", "line 3, column w: not a finite number"),
        ("name,yaw_deg,pitch_deg,roll_deg\na,0,0\n", "line 2: has 3 fields"),
    ],
)
def test_bad_targets_exit_2_no_output(tmp_path, capsys, text, match):
    t = tmp_path / "t.csv"
    t.write_text(text)
    out = tmp_path / "o.usda"
    assert run("warp", LIB, "-t", t, "-o", out) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert match in err[-1] and str(t) in err[-1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv"]


def test_bad_options(tmp_path, capsys):
    assert run("warp", LIB, "-t", YAW, "-o", tmp_path / "o.txt") == 2
    assert "must end in .usd" in capsys.readouterr().err
    assert run("warp", LIB, "-t", YAW, "-o", tmp_path / "o.usda", "--posture", "grumpy") == 2
    assert "no posture named 'grumpy'" in capsys.readouterr().err
    for fps, match in (("nan", "finite number"), ("inf", "10000"), ("3e6", "10000"), ("0", "--fps")):
        assert run("warp", LIB, "-t", YAW, "-o", tmp_path / "o.usda", "--fps", fps) == 2
        err = capsys.readouterr().err
        assert "--fps" in err and match in err
    assert list(tmp_path.iterdir()) == []


def test_help_has_examples(capsys):
    assert run("warp", "--help") == 0
    text = capsys.readouterr().out
    assert "Examples:" in text and "erik warp assets/libraries/lamp6_expressive.usda" in text


def test_select_postures_keeps_the_named_ones_in_order_once():
    from erik.jobs.warp import select_postures

    P = np.arange(12.0).reshape(4, 3)
    names, kept = select_postures(["a", "b", "c", "d"], P, ("c", "a", "c"))
    assert names == ["c", "a"]
    np.testing.assert_array_equal(kept, P[[2, 0]])
    names, kept = select_postures(["a", "b"], P[:2])
    assert names == ["a", "b"] and kept is not P
    with pytest.raises(erik.ErikError, match="lib: no posture named 'x', 'y'; the library has: a, b"):
        select_postures(["a", "b"], P[:2], ("x", "a", "y"), "lib")
    with pytest.raises(erik.ErikError, match=r"lib: posture names repeat: \['a'\]"):
        select_postures(["a", "b", "a"], P[:3], (), "lib")


def test_run_warp_returns_the_summary_values(tmp_path):
    from erik.jobs import WarpPlan, run_warp

    plans = []

    def solving(plan):
        plans.append(plan)
        return nullcontext(None)

    out, out_csv = tmp_path / "w.usda", tmp_path / "w.csv"
    s = run_warp(LIB, YAW, out, out_csv=out_csv, only=("shy", "proud"), threshold=0.05, solving=solving)
    sk, names, postures = usd.read_library(LIB)
    keep = [names.index("shy"), names.index("proud")]
    b = erik.Solver(sk, erik.Hyperparameters(threshold=0.05)).solve_batch(postures[keep], read_targets(YAW).wxyz)
    assert plans == [WarpPlan(LIB, sk.name, sk.n_joints, 2, 13)] and s.plan == plans[0]
    assert s.solves == 26 and s.converged == int(b.converged.sum())
    assert s.converged_fraction == s.converged / 26 and s.threshold == 0.05
    assert s.mean_error == pytest.approx(b.error.mean()) and s.outputs == (out, out_csv)
    assert s.solve_seconds <= s.total_seconds and s.solves_per_second > 0 and s.threads == erik.Solver.threads()
    assert out.exists() and out_csv.exists()
