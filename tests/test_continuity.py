"""Continuity from frame to frame (issue 14 item 1), judged with maths written apart.

The rule (docs/erik-algorithm.md, "Continuity"): with ``previous``, of the solutions
whose combined error is within ``continuity_tolerance`` of the best, the nearest to
``previous`` wins; a slow target track has no jump the limits do not force.
"""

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


def _z(tau, q):
    return min(np.linalg.norm(tau - q), np.linalg.norm(tau + q)) / math.sqrt(2)


def _error(sk, th, tau, posture):
    """Combined error (w_o 1, w_p 0.2, α 1.2, symmetric end-point) of a preset (aim +Y,
    every segment non-zero): twisters (axis ∥ segment) are not counted."""
    q, pts = _fk(sk, th)
    flip = _qmul(np.r_[0.0, _rotate(q, np.array([0.0, 1.0, 0.0]))], q)  # half turn about the world aim
    z = min(_z(tau, q), _z(tau, flip))
    _, ref = _fk(sk, posture)
    s = t = np.asarray(sk.segments[0]) / np.linalg.norm(sk.segments[0])
    w, err, norm = 1.0, 0.0, 0.0
    for k in range(sk.n_joints):
        seg = np.asarray(sk.segments[k])
        ax = np.asarray(sk.axes[k]) / np.linalg.norm(sk.axes[k])
        if abs(ax @ seg) / np.linalg.norm(seg) > 1 - 1e-9:
            continue
        u, v = pts[k + 1] - pts[k], ref[k + 1] - ref[k]
        u, v = u / np.linalg.norm(u), v / np.linalg.norm(v)
        err += w * abs((1 - t @ v) / 2 - (1 - s @ u) / 2)
        norm += w
        w *= ALPHA
        s, t = u, v
    return z + 0.2 * (err / norm if norm else 0.0)


def _unit(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def _turn(q, rng, degrees):
    a = rng.normal(size=3)
    a /= np.linalg.norm(a)
    h = math.radians(degrees) / 2
    r = _qmul(np.r_[math.cos(h), math.sin(h) * a], q)
    return r / np.linalg.norm(r)


def test_an_exact_tie_goes_to_previous():
    """D ends in a twister: with the symmetric end-point its half-turn alternative has
    the same error (own maths); given it as ``previous``, the solver keeps it."""
    sk = erik.preset("D")
    s = erik.Solver(sk)
    rng = np.random.default_rng(3)
    tested = 0
    for _ in range(40):
        posture = rng.uniform(sk.lower, sk.upper)
        tau = _unit(rng)
        r = s.solve(tau, posture)
        alt = r.angles.copy()
        alt[-1] += math.pi if alt[-1] < 0 else -math.pi
        if not (sk.lower[-1] <= alt[-1] <= sk.upper[-1]):
            continue
        e, e_alt = _error(sk, r.angles, tau, posture), _error(sk, alt, tau, posture)
        assert e_alt == pytest.approx(e, abs=1e-9)  # a true tie
        w = s.solve(tau, posture, previous=alt)
        assert np.abs(w.angles - alt).max() < np.abs(w.angles - r.angles).max()
        tol = s.hyperparameters.continuity_tolerance
        # it stays at ``previous`` unless its refinement found a clearly lower error nearby
        assert np.abs(w.angles - alt).max() < 0.05 or _error(sk, w.angles, tau, posture) < e - tol
        assert _error(sk, w.angles, tau, posture) <= e + tol + 1e-12
        tested += 1
    assert tested >= 20


def test_the_cold_solve_keeps_its_answer():
    """Continuity only acts with ``previous``: without it results are those of a batch."""
    sk = erik.preset("C")
    s = erik.Solver(sk)
    rng = np.random.default_rng(4)
    P = rng.uniform(sk.lower, sk.upper, size=(20, sk.n_joints))
    T = np.array([_unit(rng) for _ in range(20)])
    b = s.solve_pairs(P, T)
    for i in range(20):
        assert np.array_equal(s.solve(T[i], P[i]).angles, b.angles[i])


@pytest.mark.parametrize("name", ["D", "E", "G"])
def test_a_slow_track_has_no_jump(name):
    """A target turning ≤ 1° per frame, solved with ``previous`` = the last frame: no
    joint jumps by more than 20° (these tracks have no jump the limits force: the
    warm solutions are never worse than the cold ones by more than the tolerance on
    average), and the mean error, by our own maths, is within 0.002 of the cold solves'."""
    sk = erik.preset(name)
    s = erik.Solver(sk)
    rng = np.random.default_rng(11)
    posture = rng.uniform(sk.lower, sk.upper)
    posture[-1] = 0.0
    tau = _unit(rng)
    prev = None
    warm, cold = [], []
    jumps = []
    for _ in range(120):
        tau = _turn(tau, rng, rng.uniform(0.5, 1.0))
        r = s.solve(tau, posture, previous=prev)
        c = s.solve(tau, posture)
        if prev is not None:
            jumps.append(math.degrees(np.abs(r.angles - prev).max()))
        prev = r.angles
        warm.append(_error(sk, r.angles, tau, posture))
        cold.append(_error(sk, c.angles, tau, posture))
    assert max(jumps) <= 20.0
    assert np.mean(warm) <= np.mean(cold) + 0.002


def test_tolerance_is_a_validated_hyperparameter():
    with pytest.raises(erik.ErikError):
        erik.Hyperparameters(continuity_tolerance=-1.0)
    with pytest.raises(erik.ErikError):
        erik.Hyperparameters(continuity_tolerance="0.001")
    assert erik.Hyperparameters(continuity_tolerance=np.float32(0.002)).continuity_tolerance == pytest.approx(0.002)


# --- the far-jump and small-step rules (erik/_erik_continuity.py, docs/erik-algorithm.md) ----


def _candidates(rows):
    """A scratch whose continuity candidates are ``rows`` = [(combined, distance [rad]), …]."""
    from erik._erik_base import ST_CANDIDATES, make_scratch

    s = make_scratch(3)
    for i, (e, d) in enumerate(rows):
        s.cand[i, :] = d
        s.cerr[i, 0], s.cerr[i, 3] = e, d
    s.state[ST_CANDIDATES] = len(rows)
    return s


@pytest.mark.parametrize(
    ("rows", "winner"),
    [
        ([(0.030, 0.01), (0.025, 1.0)], 0),  # the far one gains 0.005 < 0.01: stay
        ([(0.030, 0.01), (0.019, 1.0)], 1),  # it gains 0.011: jump
        ([(0.032, 0.01), (0.0295, 0.2), (0.025, 1.0)], 1),  # the best near one (0 is not tied with it)
        ([(0.041, 0.01), (0.035, 1.0)], 1),  # staying would leave the threshold (0.04): jump
        ([(0.0300, 0.01), (0.0295, 0.30)], 0),  # both near, within the tolerance: nearest
    ],
)
def test_a_far_jump_must_gain_more_than_the_far_gain(rows, winner):
    from erik._erik_continuity import _nearest

    prm = erik.Hyperparameters().kernel_params()
    assert _nearest(prm, _candidates(rows)) == winner


def _search_near(sk, prev, tau, posture, box):
    """Our own coordinate search for the lowest error within ``box`` [rad] of ``prev``."""
    lo = np.maximum(sk.lower, prev - box)
    hi = np.minimum(sk.upper, prev + box)
    x = np.clip(prev, lo, hi)
    f = _error(sk, x, tau, posture)
    h = 0.05
    while h > 1e-4:
        better = False
        for k in range(sk.n_joints):
            for sgn in (1.0, -1.0):
                y = x.copy()
                y[k] = min(max(y[k] + sgn * h, lo[k]), hi[k])
                fy = _error(sk, y, tau, posture)
                if fy < f - 1e-12:
                    x, f, better = y, fy, True
        if not better:
            h *= 0.5
    return f


@pytest.mark.parametrize("name", ["C", "E", "G"])
def test_a_yaw_sweep_jumps_only_when_staying_costs_more_than_the_far_gain(name):
    """The target turned about the world +Y (the presets' root axis) by 1° per frame: a
    jump of more than 20° is kept only when our own search finds nothing within 20° of
    the last frame whose error (our maths) is within 0.01 of the jump's."""
    sk = erik.preset(name)
    s = erik.Solver(sk)
    rng = np.random.default_rng(0)
    posture = rng.uniform(sk.lower, sk.upper)
    posture[-1] = 0.0
    q0 = _unit(rng)
    prev = None
    checked = 0
    for deg in range(0, 361, 1):
        h = math.radians(deg) / 2
        tau = _qmul(np.array([math.cos(h), 0.0, math.sin(h), 0.0]), q0)
        r = s.solve(tau, posture, previous=prev)
        if prev is not None and np.abs(r.angles - prev).max() > math.radians(20.0):
            e = _error(sk, r.angles, tau, posture)
            assert _search_near(sk, prev, tau, posture, math.radians(20.0)) > e + 0.01 - 1e-4
            checked += 1
        prev = r.angles
    assert checked <= 8


def test_a_track_near_a_singular_pose_moves_in_small_steps():
    """D near θ_1 ≈ −83° (its first and last twisters almost aligned): the optimum moves by
    up to 3° per frame for a target turning ≤ 1°, while poses 1.5° behind it are worse by
    only ~4e-4 — ties by the tolerance. With ``previous`` the steps stay small and the mean
    error (our maths) within 0.002 of the cold solves'."""
    sk = erik.preset("D")
    s = erik.Solver(sk)
    rng = np.random.default_rng(0)  # the track of benchmarks/continuity.py's seed 0
    q = _unit(rng)
    track = []
    for _ in range(300):
        track.append(q)
        a = rng.normal(size=3)
        h = math.radians(rng.uniform(0.5, 1.0)) / 2
        q = _qmul(np.r_[math.cos(h), math.sin(h) * a / np.linalg.norm(a)], q)
        q /= np.linalg.norm(q)
    posture = rng.uniform(sk.lower, sk.upper)
    posture[-1] = 0.0
    prev = None
    jumps, warm, cold = [], [], []
    tol = s.hyperparameters.continuity_tolerance
    for tau in track:
        r = s.solve(tau, posture, previous=prev)
        c = s.solve(tau, posture)
        warm.append(_error(sk, r.angles, tau, posture))
        cold.append(_error(sk, c.angles, tau, posture))
        if prev is not None:
            jumps.append(math.degrees(np.abs(r.angles - prev).max()))
        prev = r.angles
    assert np.percentile(jumps, 99) <= 2.0
    assert max(jumps) <= 20.0
    assert np.mean(warm) <= np.mean(cold) + 0.002
    assert max(w - c for w, c in zip(warm, cold, strict=True)) <= 0.01 + tol


def _seam_rig():
    """A bender, a full-turn twister ([−π, π]: its two limits are one pose), a bender and a
    short end twister."""
    J = erik.Joint
    return erik.Skeleton(
        (
            J("b0", np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.3]), -1.5, 1.5),
            J("t1", np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.1, 0.3]), -math.pi, math.pi),
            J("b2", np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.3]), -1.5, 1.5),
            J("t3", np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 0.1]), -0.5, 0.5),
        )
    )


def test_a_full_turn_tracks_across_its_seam():
    """A full turn has no limit to stop at: a target whose own pose turns θ_1 through the
    seam (π ≡ −π) by 0.01 rad per frame is followed there, the pose continuous (our own
    FK: orientation ≤ 1e-5 on every frame), the written angle wrapping inside the limits
    and ``jump_rad`` measured the short way round, as the continuity rule measures it."""
    sk = _seam_rig()
    posture = np.array([0.2, 2.9, 0.5, 0.0])
    st = erik.Stepper(erik.Solver(sk))
    crossed = False
    for i in range(50):
        pose = posture.copy()
        pose[1] = 2.9 + 0.01 * i
        tau, _ = _fk(sk, pose)
        fr = st.step(tau, posture)
        q, _ = _fk(sk, fr.angles)
        assert _z(tau, q) <= 1e-5, i
        assert np.all(sk.lower <= fr.angles) and np.all(fr.angles <= sk.upper)
        assert fr.jump_rad <= 0.05, (i, fr.jump_rad)
        crossed |= bool(fr.angles[1] < 0.0)
    assert crossed
    # a target dithering 0.01 rad about the seam: the pose stays put (the short way)
    prev = np.array([0.2, math.pi, 0.5, 0.0])  # exactly at the upper limit
    s = erik.Solver(sk)
    for i in range(20):
        pose[1] = math.pi + (0.01 if i % 2 else -0.01)
        tau, _ = _fk(sk, pose)
        r = s.solve(tau, posture, previous=prev)
        d = np.abs(r.angles - prev)
        d[1] = min(d[1] % (2 * math.pi), 2 * math.pi - d[1] % (2 * math.pi))
        assert d.max() < 0.05, (i, r.angles, prev)
        q, _ = _fk(sk, r.angles)
        assert _z(tau, q) <= 1e-5, i
        prev = r.angles


def _two_turn_rig(lo):
    """A new user's rig: two tilted full turns written as [lo, lo + 2π] and two benders."""
    J = erik.Joint
    t = 2.0 * math.pi
    return erik.Skeleton(
        (
            J("j0", np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.3, 0.0]), lo, lo + t),
            J("j1", np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.5, 0.0]), -1.5, 1.5),
            J("j2", np.array([0.0, 1.0, 0.2]), np.array([0.0, 0.4, 0.0]), lo, lo + t),
            J("j3", np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.3, 0.0]), -1.5, 1.5),
        )
    )


def test_where_a_full_turn_starts_does_not_change_tracking():
    """The same joints written as [−π, π] or as [0, 2π] track a yaw sweep with
    ``previous`` the same: equal poses (our FK) and equal errors frame by frame. (Taking
    the seam as a stop for the previous frame's candidate made [−π, π] worse: mean 0.00405
    against 0.00146 on this sweep, two branch jumps.)"""
    posture = np.array([0.3, 0.6, 0.2, 0.4])
    out = []
    for lo in (-math.pi, 0.0):
        sk = _two_turn_rig(lo)
        s, prev, rows = erik.Solver(sk), None, []
        for yaw in np.linspace(-2 * math.pi, 2 * math.pi, 181):
            h, g = yaw / 2, 0.45
            tau = _qmul(np.array([math.cos(h), 0.0, math.sin(h), 0.0]), np.array([math.cos(g), math.sin(g), 0.0, 0.0]))
            r = s.solve(tau, np.array(posture), previous=prev)
            q, _ = _fk(sk, r.angles)
            rows.append((q, r.error))
            prev = r.angles
        out.append(rows)
    for (qa, ea), (qb, eb) in zip(*out, strict=True):
        assert min(np.abs(qa - qb).max(), np.abs(qa + qb).max()) <= 1e-6 and abs(ea - eb) <= 1e-6


@pytest.mark.parametrize("seed", range(4))
def test_d_follows_a_yaw_sweep_without_a_half_turn_jump(seed):
    """D's twisters are full turns ([−π, π]). Measured the short way round (our own
    distance), a yaw sweep at 1° per frame with ``previous`` moves no joint by more than
    20° in a frame: the rule's distances cross the seam too. (Measured on the written
    angles, the code before jumped by ≈ 179° 1–3 times per sweep on these seeds.)"""
    sk = erik.preset("D")
    s = erik.Solver(sk)
    full = sk.upper - sk.lower >= 2 * math.pi - 1e-4
    assert full.any()
    rng = np.random.default_rng(seed)
    posture = rng.uniform(sk.lower, sk.upper)
    posture[-1] = 0.0
    q0 = _unit(rng)
    prev = None
    for deg in range(361):
        h = math.radians(deg) / 2
        tau = _qmul(np.array([math.cos(h), 0.0, math.sin(h), 0.0]), q0)
        r = s.solve(tau, posture, previous=prev)
        if prev is not None:
            d = np.abs(r.angles - prev)
            w = d % (2 * math.pi)
            d = np.where(full, np.minimum(w, 2 * math.pi - w), d)
            assert d.max() <= math.radians(20.0), (deg, r.angles, prev)
        prev = r.angles


def test_a_range_short_of_a_full_turn_holds_one_side_of_the_seam_under_noise():
    """docs/motion-filter.md's advice for a filtered joint: a target held on the seam with
    0.1° of noise makes a full turn's solution flip sides (its two limits are one pose);
    the same joint with a range 1e-3 rad short of a turn keeps one side (its limits are
    stops), and the filtered pose stays within 0.5° of the target (our own FK)."""
    J = erik.Joint
    flips = {}
    for margin in (0.0, 1e-3):
        lo, hi = -math.pi + margin, math.pi - margin
        sk = erik.Skeleton(
            (
                J("t0", np.array([0.0, 1.0, 0.0]), np.array([0.0, 1.0, 0.0]), lo, hi),
                J("b1", np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), -1.2, 1.4),
                J("t2", np.array([0.0, 1.0, 0.0]), np.array([0.0, 1.0, 0.0]), lo, hi),
            )
        )
        rng = np.random.default_rng(0)
        path = np.tile([math.pi - 2e-3, 0.5, 0.2], (200, 1))
        path[:, 0] += np.radians(rng.normal(0.0, 0.1, 200))
        targets = np.array([_fk(sk, p)[0] for p in path])
        seq = erik.solve_sequence(
            erik.Solver(sk), targets, np.clip(path[0], sk.lower, sk.upper), filter=erik.FilterSpec("Fast Smooth", 50.0)
        )
        flips[margin] = int((np.abs(np.diff(seq.angles[:, 0])) > 3.0).sum())
        if margin:
            worst = max(
                math.degrees(2 * math.asin(min(1.0, math.sqrt(2) * _z(t, _fk(sk, a)[0]))))
                for a, t in zip(seq.filtered, targets, strict=True)
            )
            assert worst <= 0.5
    assert flips[0.0] > 10 and flips[1e-3] == 0
