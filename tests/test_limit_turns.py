"""Limits written in another turn (docs/any-rig.md, "Limits written in another turn").

A range [lo, hi] and the same range written k turns away, [lo + 2πk, hi + 2πk], allow
the same poses. Before the kernels worked on each range moved by whole turns to start in
[−π − 10⁻⁴, π − 10⁻⁴) (``erik.joint_model.kernel_turns``), the two solved differently:
``benchmarks/limit_turns.py --rigs 300 --seed 4`` (random rigs, each joint moved by −1, 0
or +1 turn) found 54 paper-mode answers that differed, 23 of them by more than 0.005 in
combined error (206 and 11 with the defaults). Here the two must give the same solution,
moved by the same turns.

Exactly, not within a tolerance: the solver is sensitive to the last bit of its input (a
1-ulp change of the posture changes the default's answer on about half of those rigs),
so a test within a tolerance could not tell a rounding from a real difference. The rigs
are therefore built so that moving by whole turns is exact arithmetic: limits, postures
and previous solutions are multiples of 2⁻¹⁶ and every value stays below 8 in magnitude
(where 2π's last bit, 2⁻⁵⁰, fits in a double's 53); a joint is moved only where its
limits and angles, each less its kernel turn, then come to the same bits (``_same_bits``).
So the kernels see the same bits for both rigs, and a difference is a real one.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import erik
from erik.joint_model import kernel_turns
from erik.random_rig import random_rig
from erik.skeleton import Joint, Skeleton

TWO_PI = 2.0 * math.pi
Q = 2.0**-16


def _dyadic(x: np.ndarray | float) -> np.ndarray:
    return np.round(np.asarray(x, dtype=np.float64) / Q) * Q


def _rig(sk: Skeleton, lower: np.ndarray, upper: np.ndarray, name: str) -> Skeleton:
    joints = [
        Joint(j.name, j.axis, j.segment, float(a), float(b)) for j, a, b in zip(sk.joints, lower, upper, strict=True)
    ]
    return Skeleton(joints, name=name, aim=sk.aim)


def _same_bits(lo: float, values: np.ndarray, k: float) -> bool:
    """Whether ``values`` of a joint with lower limit ``lo``, moved by k turns, come to the
    same bits as unmoved once each is less its kernel turn (as erik_solve computes it)."""
    t0 = kernel_turns(np.array([lo]))[0]
    t1 = kernel_turns(np.array([lo + TWO_PI * k]))[0]
    return bool(np.array_equal((values + TWO_PI * k) - t1, values - t0))


def _pair(seed: int) -> tuple[Skeleton, Skeleton, np.ndarray, np.ndarray, np.ndarray]:
    """A random rig with dyadic limits, the same rig with some ranges moved by ±1 turn,
    the moves k (n,) [turns], a dyadic posture inside the limits and a unit target."""
    rng = np.random.default_rng(seed)
    base = random_rig(rng)
    lo, hi = _dyadic(base.lower), _dyadic(base.upper)
    hi = np.where(hi - lo > TWO_PI, hi - Q, hi)  # no range over a turn after rounding
    hi = np.maximum(hi, lo)
    sk = _rig(base, lo, hi, f"dyadic{seed}")
    psi = _dyadic(rng.uniform(sk.lower, sk.upper))
    psi = np.clip(psi, sk.lower, sk.upper)
    k = rng.integers(-1, 2, size=sk.n_joints).astype(np.float64)
    for j in range(sk.n_joints):
        if not _same_bits(lo[j], np.array([lo[j], hi[j], psi[j]]), k[j]):
            k[j] = 0.0
    moved = _rig(base, lo + TWO_PI * k, hi + TWO_PI * k, f"moved{seed}")  # the same axes' bits as sk
    t = rng.normal(size=4)
    return sk, moved, k, psi, t / np.linalg.norm(t)


def test_kernel_turns_moves_every_lower_limit_to_just_below_minus_pi_pi() -> None:
    """Whole turns only, and the moved lower limit in [−π − ε, π − ε), ε = 10⁻⁴ (0 where it
    already is); a lower limit of −π written a hair short — a float32 −π, a URDF's
    −3.1416 or −3.14159265359 — takes −π's turn (0), and so does π written 3.1416 or
    3.14159 take π's (a review found the seam at −π itself: the commonest lower limit)."""
    rng = np.random.default_rng(3)
    lo = rng.uniform(-12, 12, 500)
    lo[:3] = (-math.pi, 0.0, math.pi)
    t = kernel_turns(lo)
    m = t / TWO_PI
    assert np.all(np.abs(m - np.round(m)) < 1e-12)
    moved = lo - t
    eps = 1e-4
    assert np.all(moved >= -math.pi - eps - 1e-15) and np.all(moved < math.pi - eps)
    assert t[0] == 0.0 and t[1] == 0.0 and t[2] == TWO_PI
    assert not np.any(np.signbit(t[t == 0.0]))
    near = np.array([-math.pi, float(-np.float32(math.pi)), -3.1416, -3.14159265359, -3.14, -math.pi + 1e-9])
    assert np.all(kernel_turns(near) == 0.0)
    assert np.all(kernel_turns(np.array([math.pi, 3.1416, 3.14159])) == TWO_PI)


def test_a_lower_limit_of_minus_pi_written_a_hair_short_solves_as_minus_pi() -> None:
    """A rig with lower limits of −π, the same with float32 −π (−π − 8.7·10⁻⁸): the same
    turn, so no more apart than the nudge itself makes them. With the seam at −π, a review
    measured 94 of 143 random rigs' answers apart by more than 10⁻⁵ rad and 7 by more than
    0.005 in combined error (before the kernels' turns: 17 and 1)."""
    rng = np.random.default_rng(4)
    f32 = float(-np.float32(math.pi))
    far = picked = 0
    for seed in range(40):
        base = random_rig(rng)
        pick = (base.lower < -1.0) & (base.upper > -3.0) & (base.upper < math.pi - 1e-3)
        lo = np.where(pick, -math.pi, base.lower)
        hi = base.upper
        a_sk = _rig(base, lo, hi, "pi")
        b_sk = _rig(base, np.where(pick, f32, lo), hi, "f32")
        psi = np.clip(rng.uniform(lo, hi), b_sk.lower, b_sk.upper)
        t = rng.normal(size=4)
        a = erik.Solver(a_sk).solve(t / np.linalg.norm(t), psi)
        b = erik.Solver(b_sk).solve(t / np.linalg.norm(t), psi)
        far += abs(a.error - b.error) > 0.005
        picked += bool(np.any(pick))
        assert np.array_equal(kernel_turns(a_sk.lower), kernel_turns(b_sk.lower)), seed
    assert far <= 1
    assert picked >= 15


@pytest.mark.parametrize("hp", [{}, {"posture_refinement": False}], ids=["default", "paper"])
def test_a_rig_moved_by_whole_turns_solves_the_same(hp: dict[str, bool]) -> None:
    """Solver(rig) and Solver(rig with ranges moved by ±1 turn), the posture moved too:
    the same errors bit for bit, the same angles moved by the same turns (to the rounding
    of adding 2πk to the answer), on 60 random rigs, solve and solve_pairs."""
    H = erik.Hyperparameters(**hp)
    moved_any = 0
    for seed in range(60):
        sk, moved, k, psi, t = _pair(seed)
        moved_any += bool(np.any(k))
        a = erik.Solver(sk, H).solve(t, psi)
        b = erik.Solver(moved, H).solve(t, psi + TWO_PI * k)
        assert (b.error, b.orientation_error, b.posture_error) == (a.error, a.orientation_error, a.posture_error), seed
        assert np.all(np.abs(np.asarray(b.angles) - TWO_PI * k - np.asarray(a.angles)) <= 1e-14), seed
        assert np.all(b.angles >= moved.lower) and np.all(b.angles <= moved.upper)
        pa = erik.Solver(sk, H).solve_pairs(psi[None], t[None])
        pb = erik.Solver(moved, H).solve_pairs((psi + TWO_PI * k)[None], t[None])
        assert np.array_equal(pb.error, pa.error)
    assert moved_any >= 40  # most rigs had a range to move


def test_with_previous_a_moved_rig_tracks_the_same() -> None:
    """A tracking frame (``previous``, the continuity rule) on both rigs: the same errors
    bit for bit; the previous solution is a dyadic pose inside the limits."""
    for seed in range(40):
        sk, moved, k, psi, t = _pair(seed)
        rng = np.random.default_rng(1000 + seed)
        prev = np.clip(_dyadic(rng.uniform(sk.lower, sk.upper)), sk.lower, sk.upper)
        for j in range(sk.n_joints):
            if not _same_bits(sk.lower[j], np.array([prev[j]]), k[j]):
                prev[j] = psi[j]
        a = erik.Solver(sk).solve(t, psi, prev)
        b = erik.Solver(moved).solve(t, psi + TWO_PI * k, prev + TWO_PI * k)
        assert (b.error, b.orientation_error, b.posture_error) == (a.error, a.orientation_error, a.posture_error), seed
        assert np.all(np.abs(np.asarray(b.angles) - TWO_PI * k - np.asarray(a.angles)) <= 1e-14), seed


def test_a_full_turns_random_seeds_are_the_same_poses_wherever_its_seam_lies() -> None:
    """``random_seed`` on a full turn written [−π, π], [0, 2π] and [1, 1 + 2π]: the same
    poses (angles equal modulo 2π), each inside its range; on [−π, π] the draw is
    lo + (hi − lo)·u as before."""
    from erik._erik_base import hash01, make_scratch
    from erik._erik_rescue import random_seed

    polls = []
    for lo in (-math.pi, 0.0, 1.0):
        axes = [(0, 0, 1), (1, 0, 0), (0, 1, 0)]
        segs = [(0, 1, 0), (0, 0.5, 0), (0, 0.4, 0)]
        lim = [(lo, lo + TWO_PI), (-1.0, 1.0), (lo, lo + TWO_PI)]
        sk = Skeleton([Joint(f"j{i}", a, s, *r) for i, (a, s, r) in enumerate(zip(axes, segs, lim, strict=True))])
        chain = erik.Solver(sk)._chain
        s = make_scratch(3)
        s.posture[:] = (0.2, 0.3, -0.4)
        rows = []
        for i in range(12):
            random_seed(chain, s, 0.7, i, False)
            th = np.array(s.th)
            assert np.all(th >= sk.lower) and np.all(th <= sk.upper)
            rows.append(th)
        polls.append(np.array(rows))
    for other in polls[1:]:
        d = (other - polls[0] + math.pi) % TWO_PI - math.pi
        assert np.all(np.abs(d) < 1e-12)
    u = hash01(0.7 + 1.618 * 3, 0.731 * 0 + 0.1 * 3, 0.0, 0.0, 0.0)
    assert polls[0][3, 0] == -math.pi + (math.pi - (-math.pi)) * u


def test_with_the_defaults_a_posture_written_a_turn_away_is_the_same_pose() -> None:
    """The same rig, its posture angles moved by ±1 turn (dyadic, exact): with the
    defaults the answer is the same bit for bit (each angle is taken to its
    representative nearest its range first); the paper's algorithm clamps an angle as
    written (SafeAngle, §7.1), so it is not held to this."""
    changed = 0
    for seed in range(60):
        sk, _, _, psi, t = _pair(seed)
        rng = np.random.default_rng(2000 + seed)
        k = rng.integers(-1, 2, size=sk.n_joints).astype(np.float64)
        turn = kernel_turns(sk.lower)
        moved = psi + TWO_PI * k  # exact below 8 in magnitude, and so is its kernel turn's move
        k[(np.abs(moved) >= 8) | (np.abs(moved - turn) >= 8) | (np.abs(psi - turn) >= 8)] = 0.0
        changed += bool(np.any(k))
        solver = erik.Solver(sk)
        a = solver.solve(t, psi)
        b = solver.solve(t, psi + TWO_PI * k)
        assert (b.error, b.orientation_error, b.posture_error) == (a.error, a.orientation_error, a.posture_error), seed
        assert np.array_equal(np.asarray(b.angles), np.asarray(a.angles)), seed
    assert changed >= 40
