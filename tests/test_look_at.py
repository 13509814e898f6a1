"""erik.look_at: the aim axis passes through the point as seen from the tip (issue 14 item 4).

Judged with forward kinematics written in this file (docs/conventions.md §1 for a
skeleton, §7 for a rig: the rest transforms composed here), never with erik's FK.
Reachable points are made by construction: random angles inside the limits, the tip
and its aim from this file's FK, a point on that aim ray.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest
from independent_maths import qaa as _qaa
from independent_maths import qmul as _qmul
from independent_maths import rot as _rot

import erik
from erik.errors import ErikError, TargetError
from erik.look_at import LOOK_AT_AIMED, LOOK_AT_INSIDE, LOOK_AT_UNREACHABLE, solve_look_at
from erik.random_rig import random_rig
from erik.rig_model import Rig

REPO = pathlib.Path(__file__).resolve().parents[1]


def _skeleton_tip(sk, th):
    """(end joint position, tip, aim direction) of a skeleton: Ω_k = Ω_{k-1} QAA(RA_k, θ_k), ρ_{k+1} = ρ_k + Ω_k σ_k."""
    q = np.array([1.0, 0.0, 0.0, 0.0])
    p = np.zeros(3)
    for k in range(sk.n_joints):
        q = _qmul(q, _qaa(sk.axes[k], th[k]))
        end = p
        p = p + _rot(q, sk.segments[k])
    seg = sk.segments[-1]
    aim = seg / np.linalg.norm(seg)
    return end, p, _rot(q, aim)


def _rig_tip(rig, th):
    """The same for a rig, from its rest transforms: q_k = q_{k-1} R_k QAA(a_k, θ_k), p_k = p_{k-1} + q_{k-1} t_k."""
    q = np.array([1.0, 0.0, 0.0, 0.0])
    p = np.zeros(3)
    for k in range(rig.n_joints):
        p = p + _rot(q, rig.rest_translations[k])
        q = _qmul(q, _qmul(rig.rest_rotations[k], _qaa(rig.local_axes[k], th[k])))
    return p, p + _rot(q, rig.end_segment), _rot(q, rig.aim_axis)


def _angle(u, v):
    return math.degrees(math.atan2(np.linalg.norm(np.cross(u, v)), np.dot(u, v)))


def _reachable_points(tip_fn, lower, upper, length, rng, count):
    """Points at 0.3–5 × the chain's length from the root, each on the aim ray of a pose inside the limits."""
    out = []
    while len(out) < count:
        th = rng.uniform(lower, upper)
        _, tip, aim = tip_fn(th)
        dist = length * rng.uniform(0.3, 5.0)
        b = tip @ aim
        disc = b * b - (tip @ tip - dist * dist)
        if disc < 0:
            continue
        s = -b + math.sqrt(disc)
        if s > 1e-3 * length:
            out.append(tip + s * aim)
    return out


def _lamp():
    from erik.io.usd import read_skeleton

    return read_skeleton(REPO / "assets" / "skeletons" / "lamp6.usda")


@pytest.mark.parametrize("which", ["lamp6", "random0", "random3"])
def test_aim_passes_through_reachable_points_within_a_tenth_of_a_degree(which):
    sk = _lamp() if which == "lamp6" else random_rig(np.random.default_rng(int(which[-1])))
    solver = erik.Solver(sk)
    length = float(np.linalg.norm(sk.segments, axis=1).sum())
    rng = np.random.default_rng(11)
    pts = _reachable_points(lambda th: _skeleton_tip(sk, th), sk.lower, sk.upper, length, rng, 12)
    for p in pts:
        r = solve_look_at(solver, sk, p, np.zeros(sk.n_joints))
        assert r.status == LOOK_AT_AIMED, r.message
        assert np.all(r.angles >= sk.lower) and np.all(r.angles <= sk.upper)
        end, tip, aim = _skeleton_tip(sk, r.angles)
        assert _angle(aim, p - tip) <= 0.1
        assert np.linalg.norm(p - end) > np.linalg.norm(tip - end)  # the point is beyond the tip
        assert math.degrees(r.aim_error_rad) == pytest.approx(_angle(aim, p - tip), abs=1e-6)


def test_parallax_a_near_point_is_aimed_at_from_the_tip_not_from_the_root():
    sk = _lamp()
    solver = erik.Solver(sk)
    p = np.array([0.25, 0.55, 0.35])
    true = solve_look_at(solver, sk, p, np.zeros(6))
    old = solve_look_at(solver, sk, p, np.zeros(6), from_root=True)
    _, tip, aim = _skeleton_tip(sk, true.angles)
    assert _angle(aim, p - tip) <= 0.1
    _, tip0, aim0 = _skeleton_tip(sk, old.angles)
    assert _angle(aim0, p) <= 0.1  # from the root: parallel to the root → point line
    assert _angle(aim0, p - tip0) > 5.0  # ... which misses the point seen from the tip


def test_a_rig_with_rest_rotations_aims_in_the_skeletons_space():
    rng = np.random.default_rng(5)
    n = 4
    rest = np.array([_qaa(rng.normal(size=3), rng.uniform(-0.8, 0.8)) for _ in range(n)])
    trans = np.array([[0.1, 0.2, -0.1], [0.0, 0.5, 0.0], [0.0, 0.4, 0.1], [0.0, 0.3, 0.0]])
    axes = np.array([[0, 1.0, 0], [1.0, 0, 0], [1.0, 0, 0], [0, 0, 1.0]])
    rig = Rig(
        ("a", "b", "c", "d"),
        rest,
        trans,
        axes,
        np.radians([-150, -80, -80, -80]),
        np.radians([150, 80, 80, 80]),
        np.array([0.0, 0.2, 0.0]),
    )
    solver = erik.Solver(rig.skeleton)
    pts = _reachable_points(lambda th: _rig_tip(rig, th), rig.lower, rig.upper, 1.6, rng, 8)
    for p in pts:
        r = solve_look_at(solver, rig, p, np.zeros(n))
        assert r.aimed, r.message
        _, tip, aim = _rig_tip(rig, r.angles)
        assert _angle(aim, p - tip) <= 0.1
        assert np.allclose(r.tip, tip, atol=1e-9)


def test_up_direction_fixes_the_roll():
    sk = _lamp()
    # the roll is the solver's to honour: with the symmetric end-point on (§3.9) a half-turn
    # about the aim scores alike, so a roll that matters needs it off (issue 14 item 3)
    solver = erik.Solver(sk, erik.Hyperparameters(symmetric_endpoint=False))
    p = np.array([0.8, 1.2, 0.6])
    up = np.array([0.0, 1.0, 0.0])
    r = solve_look_at(solver, sk, p, np.zeros(6), up=up, up_axis=[0.0, 0.0, 1.0])
    assert r.aimed
    # the end-point's +Z, from this file's FK, lies in the plane of the aim and ``up``, on up's side
    q = np.array([1.0, 0.0, 0.0, 0.0])
    for k in range(6):
        q = _qmul(q, _qaa(sk.axes[k], r.angles[k]))
    z = _rot(q, [0.0, 0.0, 1.0])
    d = r.direction
    want = up - (up @ d) * d
    want /= np.linalg.norm(want)
    assert _angle(z - (z @ d) * d, want) < 2.0  # the solver's own orientation residual allows a little


def test_without_up_the_roll_is_the_one_nearest_the_previous_frame():
    sk = _lamp()
    solver = erik.Solver(sk)
    a = solve_look_at(solver, sk, [0.6, 1.5, 0.4], np.zeros(6))
    b = solve_look_at(solver, sk, [0.9, 1.4, 0.2], np.zeros(6), previous=a.angles)
    assert b.aimed
    # the target aimed at is the previous end-point orientation turned by the shortest
    # rotation that carries its aim onto the new direction: no turn about the aim is added
    q = np.array([1.0, 0.0, 0.0, 0.0])
    for k in range(6):
        q = _qmul(q, _qaa(sk.axes[k], a.angles[k]))
    aim_prev = _rot(q, [0.0, 1.0, 0.0])
    tau = b.target_wxyz
    assert _angle(_rot(tau, [0.0, 1.0, 0.0]), b.direction) < 0.1  # the command: the direction + feedback
    rel = _qmul(tau, q * np.array([1.0, -1.0, -1.0, -1.0]))  # tau · q⁻¹: its axis is ⊥ to the previous aim
    assert abs(rel[1:] @ aim_prev) < 1e-9 * max(1.0, np.linalg.norm(rel[1:]))


def test_a_point_within_the_end_segment_stops_cleanly_and_says_so():
    # a pan-tilt head: both axes in one point (the root), a 0.3 long end segment; a point
    # 0.1 from the root lies within that segment's reach in every pose
    joints = (
        erik.Joint("pan", (0.0, 1.0, 0.0), (0.0, 0.0, 0.0), -math.pi, math.pi),
        erik.Joint("tilt", (1.0, 0.0, 0.0), (0.0, 0.3, 0.0), -1.5, 1.5),
    )
    sk = erik.Skeleton(joints, name="head")
    r = solve_look_at(erik.Solver(sk), sk, [0.0, 0.05, 0.08], np.zeros(2))
    assert r.status == LOOK_AT_INSIDE and not r.aimed
    assert "within the end-point's own segment" in r.message and "\n" not in r.message
    # the same head aims at a point outside that reach, from its tip
    r = solve_look_at(erik.Solver(sk), sk, [0.4, 0.5, 0.2], np.zeros(2))
    end, tip, aim = _skeleton_tip(sk, r.angles)
    assert r.aimed and _angle(aim, np.array([0.4, 0.5, 0.2]) - tip) <= 0.1


def test_a_point_the_limits_forbid_is_unreachable_and_says_so():
    joints = tuple(
        erik.Joint(f"j{k}", (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), math.radians(-10), math.radians(10)) for k in range(3)
    )
    sk = erik.Skeleton(joints, name="stiff")
    solver = erik.Solver(sk)
    r = solve_look_at(solver, sk, [0.0, -5.0, 0.0], np.zeros(3), max_iterations=10)
    assert r.status == LOOK_AT_UNREACHABLE and not r.aimed
    assert r.iterations <= 10
    assert "cannot pass through the point within the joint limits" in r.message
    assert np.all(np.abs(r.angles) <= math.radians(10) + 1e-12)


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        ({"point": [0.0, np.nan, 1.0]}, TargetError, r"look-at: point must be 3 finite numbers"),
        ({"point": [1.0, 2.0]}, TargetError, r"look-at: point must be 3 finite numbers"),
        ({"aim_axis": [0.0, 0.0, 0.0]}, TargetError, r"look-at: aim_axis must not be zero"),
        ({"up_axis": [0.0, 1.0, 0.0]}, TargetError, r"up_axis must not be parallel to the aim axis"),
        ({"point": [0.0, 0.0, 0.0], "from_root": True}, TargetError, r"coincides with the chain's root"),
        ({"max_iterations": 0}, ErikError, r"max_iterations must be >= 1"),
    ],
)
def test_refusals(kwargs, error, message):
    sk = erik.preset("C")
    args = {"point": [1.0, 3.0, 0.0], **kwargs}
    with pytest.raises(error, match=message) as exc:
        solve_look_at(erik.Solver(sk), sk, args.pop("point"), np.zeros(5), **args)
    assert "\n" not in str(exc.value)


def test_a_chain_that_is_not_the_solvers_is_refused():
    with pytest.raises(ErikError, match=r"the solver's skeleton 'C' is not the chain of 'D'"):
        solve_look_at(erik.Solver(erik.preset("C")), erik.preset("D"), [1.0, 2.0, 0.0], np.zeros(5))


def test_a_polished_result_reports_its_literal_orientation_error():
    sk = _lamp()
    solver = erik.Solver(sk)
    for p in ([0.25, 0.55, 0.35], [0.05, 0.2, 0.3], [1.5, 0.2, -1.0]):
        r = solve_look_at(solver, sk, p, np.zeros(6))
        lit = r.result.literal_orientation_error
        assert math.isfinite(lit) and lit >= r.result.orientation_error - 1e-12
        assert r.result.converged == (r.result.status == "converged")
