"""Posture refinement and rescue (issue 12 items 1–2), judged with maths written apart."""

from __future__ import annotations

import math

import numpy as np
import pytest
from independent_maths import fk as _fk
from independent_maths import qmul as _qmul
from independent_maths import rotate as _rotate

import erik

ALPHA = 1.2


# --- an FK and the paper's error function of our own (docs/conventions.md §1–2) -------------


def _error(sk, th, tau, posture, counted, aim, wo=1.0, wp=0.2):
    q, pts = _fk(sk, th)
    z = min(np.linalg.norm(tau - q), np.linalg.norm(tau + q)) / math.sqrt(2)
    flip = _qmul(np.r_[0.0, _rotate(q, aim)], q)  # a half turn about the world aim axis
    z = min(z, min(np.linalg.norm(tau - flip), np.linalg.norm(tau + flip)) / math.sqrt(2))
    _, ref = _fk(sk, posture)
    # the root's rest direction: its segment, or the next non-zero one at the zero pose
    root = next((g / np.linalg.norm(g) for g in sk.segments if np.linalg.norm(g) > 1e-12), np.array([0.0, 1, 0]))
    s = t = root
    w, err, norm = 1.0, 0.0, 0.0
    for k in range(sk.n_joints):
        u, v = pts[k + 1] - pts[k], ref[k + 1] - ref[k]
        if not counted[k] or np.linalg.norm(u) < 1e-12 or np.linalg.norm(v) < 1e-12:
            continue
        u, v = u / np.linalg.norm(u), v / np.linalg.norm(v)
        err += w * abs((1 - t @ v) / 2 - (1 - s @ u) / 2)
        norm += w
        w *= ALPHA
        s, t = u, v
    return wo * z + wp * (err / norm if norm else 0.0)


def _random_chain(rng, n):
    joints = []
    for k in range(n):
        seg = rng.normal(size=3) * (0.0 if rng.random() < 0.15 else 1.0)
        lo = float(rng.uniform(-3.0, 0.5))
        hi = float(min(lo + rng.uniform(0.0, 2 * math.pi), lo + 2 * math.pi))
        joints.append(erik.Joint(f"j{k}", rng.normal(size=3), seg, lo, hi))
    return erik.Skeleton(tuple(joints))


def _cases():
    rng = np.random.default_rng(21)
    out = []
    for name in ("C", "D", "G"):
        out.append(erik.preset(name))
    for _ in range(4):
        out.append(_random_chain(rng, int(rng.integers(3, 8))))
    return out


@pytest.mark.parametrize("sk", _cases(), ids=lambda s: f"{s.name}{s.n_joints}")
def test_refined_result_is_a_local_optimum(sk):
    from erik.error_function import aim_axis, counted_joints

    rng = np.random.default_rng(sk.n_joints)
    s = erik.Solver(sk)
    aim, counted = aim_axis(sk), counted_joints(sk)
    for _ in range(12):
        posture = rng.uniform(sk.lower, sk.upper)
        tau = rng.normal(size=4)
        tau /= np.linalg.norm(tau)
        r = s.solve(tau, posture)
        assert np.all(r.angles >= sk.lower) and np.all(r.angles <= sk.upper)
        e0 = _error(sk, r.angles, tau, posture, counted, aim)
        assert e0 == pytest.approx(r.error, abs=1e-12)
        for k in range(sk.n_joints):
            for h in (1e-4, -1e-4):
                th = r.angles.copy()
                th[k] = min(max(th[k] + h, sk.lower[k]), sk.upper[k])
                assert _error(sk, th, tau, posture, counted, aim) >= e0 - 1e-9


def test_refinement_off_and_on_differ_and_on_is_not_worse():
    sk = erik.preset("C")
    rng = np.random.default_rng(4)
    P = rng.uniform(sk.lower, sk.upper, size=(150, 5))
    P[:, -1] = 0.0
    T = rng.normal(size=(150, 4))
    T /= np.linalg.norm(T, axis=1, keepdims=True)
    off = erik.Solver(sk, erik.Hyperparameters(posture_refinement=False)).solve_pairs(P, T)
    on = erik.Solver(sk).solve_pairs(P, T)
    assert np.all(on.error <= off.error + 1e-15)
    assert on.error.mean() < off.error.mean()
    assert on.orientation_error.mean() <= off.orientation_error.mean()


def test_issue_example_is_rescued():
    """Issue 12's example: ERIK returned 0.468 (orientation 0.415); a posture inside
    every limit scores 0.023."""
    axes = [(0.914873, -0.323977, -0.240929), (-0.722669, -0.575152, -0.38334), (-0.100423, 0.935378, 0.339093)]
    axes.append((0.578568, -0.337987, -0.74231))
    segs = [(0.485587, -0.206554, 0.324645), (0.379326, 0.099689, -0.050665), (0.607986, -0.340757, 1.234393)]
    segs.append((0.157102, -0.091776, -0.201564))
    lims = [(-1.724039, 0.097794), (-math.pi, math.pi), (-0.3, 2.0), (-math.pi, math.pi)]
    sk = erik.Skeleton(
        tuple(erik.Joint(f"j{i}", a, s, *lim) for i, (a, s, lim) in enumerate(zip(axes, segs, lims, strict=True)))
    )
    posture = np.array([-1.504072, 0.206999, 0.095324, -2.997043])
    tau = np.array([0.106813, 0.944676, 0.233378, -0.204236])
    tau /= np.linalg.norm(tau)
    reference = erik.score(sk, [-1.724039, 1.73296, -0.140943, 2.204924], tau, posture).combined
    assert reference == pytest.approx(0.0233, abs=5e-4)
    paper = erik.Solver(sk, erik.Hyperparameters(posture_refinement=False)).solve(tau, posture)
    assert paper.error > 0.4  # the paper's algorithm alone stays stuck
    r = erik.Solver(sk).solve(tau, posture)
    assert r.error <= reference
    assert r.converged and r.status == "converged"
    assert _error(sk, r.angles, tau, posture, [1, 1, 1, 0], np.array(segs[-1]) / np.linalg.norm(segs[-1])) == (
        pytest.approx(r.error, abs=1e-12)
    )
