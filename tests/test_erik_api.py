"""The exact API of issue 12 (item 4): batch = loop of solve, solve_pairs, validation, status."""

from __future__ import annotations

import math

import numpy as np
import pytest

import erik
from erik import Hyperparameters, Solver
from erik.joint_model import nearest_turn, safe_angle
from erik.result import STATUSES


def _samples(sk: erik.Skeleton, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    P = rng.uniform(1.2 * sk.lower, 1.2 * sk.upper, size=(n, sk.n_joints))
    T = rng.normal(size=(n, 4))
    T /= np.linalg.norm(T, axis=1, keepdims=True)
    return P, T


@pytest.mark.parametrize("name", erik.presets.PRESET_NAMES)
def test_batch_and_pairs_equal_a_loop_of_solve_bit_for_bit(name):
    sk = erik.preset(name)
    solver = Solver(sk)
    P, T = _samples(sk, 20, 3)
    b = solver.solve_batch(P[:10], T)  # 10 × 20 = 200 pairs
    pairs = solver.solve_pairs(P, T)
    for i in range(10):
        for j in range(20):
            r = solver.solve(T[j], P[i])
            assert np.array_equal(r.angles, b.angles[i, j])
            assert (r.error, r.orientation_error, r.posture_error) == (
                b.error[i, j],
                b.orientation_error[i, j],
                b.posture_error[i, j],
            )
            assert r.iterations == b.iterations[i, j]
            assert STATUSES[b.status[i, j]] == r.status
    for i in range(20):
        r = solver.solve(T[i], P[i])
        assert np.array_equal(r.angles, pairs.angles[i])
        assert r.error == pairs.error[i]
    assert pairs.angles.shape == (20, sk.n_joints) and pairs.error.shape == (20,)


def test_solve_pairs_refuses_unequal_counts():
    sk = erik.preset("C")
    with pytest.raises(erik.SolverError, match="one target per posture"):
        Solver(sk).solve_pairs(np.zeros((3, 5)), [[1.0, 0, 0, 0]] * 2)


def test_previous_is_validated_like_the_posture():
    sk = erik.preset("E")
    s = Solver(sk)
    with pytest.raises(erik.TargetError, match=r"previous: expected shape \(5,\)"):
        s.solve([1.0, 0, 0, 0], np.zeros(5), previous=np.zeros((1, 5)))
    with pytest.raises(erik.TargetError, match="previous: contains NaN"):
        s.solve([1.0, 0, 0, 0], np.zeros(5), previous=np.full(5, np.nan))
    with pytest.raises(erik.TargetError, match="posture: contains NaN"):
        s.solve([1.0, 0, 0, 0], np.array([0.0, np.inf, 0, 0, 0]))
    with pytest.raises(erik.TargetError, match="previous: expected 5 joint angles"):
        s.solve([1.0, 0, 0, 0], np.zeros(5), previous=[0.0, 1.0])
    # a list, an int array and a read-only array are all fine
    r = s.solve([1, 0, 0, 0], [0, 0, 0, 0, 0], previous=s.solve([1.0, 0, 0, 0], np.zeros(5)).angles)
    assert r.converged


@pytest.mark.parametrize(
    "bad",
    [np.array([1 + 1j, 0, 0, 0]), np.array([True, False, False, False]), [1.0, 0.0, 0.0, 1j]],
)
def test_complex_and_bool_targets_refused(bad):
    s = Solver(erik.preset("C"))
    with pytest.raises(erik.ErikError, match="real numbers"):
        s.solve(bad, np.zeros(5))
    with pytest.raises(erik.ErikError, match="real numbers"):
        s.solve_batch(np.zeros((1, 5)), [bad])


@pytest.mark.parametrize(
    "bad",
    ["1000", None, ["1", "0", "0", "0"], np.array([1.0, 0, 0, None], dtype=object), np.array(["1", "0", "0", "0"])],
)
def test_text_and_none_targets_refused(bad):
    s = Solver(erik.preset("C"))
    with pytest.raises(erik.ErikError, match="real numbers"):
        s.solve(bad, np.zeros(5))


def test_a_target_of_another_shape_is_refused_and_one_row_is_taken():
    s = Solver(erik.preset("C"))
    with pytest.raises(erik.ErikError, match=r"shape \(2, 2\)"):
        s.solve(np.array([[1.0, 0], [0, 0]]), np.zeros(5))
    with pytest.raises(erik.ErikError, match="masked"):
        s.solve(np.ma.array([1.0, 0, 0, 0], mask=[0, 1, 0, 0]), np.zeros(5))
    one = s.solve([1.0, 0, 0, 0], np.zeros(5))
    row = s.solve([[1.0, 0, 0, 0]], np.zeros(5))
    column = s.solve([[1.0], [0], [0], [0]], np.zeros(5))
    assert np.array_equal(np.asarray(one.angles), np.asarray(column.angles))
    unmasked = s.solve(np.ma.array([1.0, 0, 0, 0]), np.zeros(5))
    assert np.array_equal(np.asarray(one.angles), np.asarray(row.angles))
    assert np.array_equal(np.asarray(one.angles), np.asarray(unmasked.angles))


@pytest.mark.parametrize(
    "limits, axis",
    [((False, True), (1, 0, 0)), ((1j, 2), (1, 0, 0)), ((None, 1), (1, 0, 0)), (("-1", "1"), (1, 0, 0))]
    + [((-1, 1), ("1", "0", "0")), ((-1, 1), (True, False, False)), (([-1], 1), (1, 0, 0))],
)
def test_joints_refuse_what_is_not_a_real_number(limits, axis):
    with pytest.raises(erik.SkeletonError, match="joint 'a'"):
        erik.Joint("a", axis, (0, 1, 0), *limits)


def test_joints_take_numpy_scalars_and_skeletons_refuse_what_is_not_joints():
    j = erik.Joint("a", np.array([1, 0, 0], dtype=np.int32), (0, 1, 0), np.float32(-1), np.int64(1))
    assert (j.min_angle, j.max_angle) == (-1.0, 1.0) and type(j.min_angle) is float
    for bad in (None, j, "ab"):
        with pytest.raises(erik.SkeletonError, match="sequence of erik.Joint"):
            erik.Skeleton(bad)


@pytest.mark.parametrize("bad", [np.zeros(5, dtype=complex), np.zeros(5, dtype=bool), [0, 0, True, 0, 0]])
def test_complex_and_bool_angles_refused(bad):
    s = Solver(erik.preset("C"))
    with pytest.raises(erik.ErikError, match="real numbers"):
        s.solve([1.0, 0, 0, 0], bad)
    with pytest.raises(erik.ErikError, match="real numbers"):
        s.solve([1.0, 0, 0, 0], np.zeros(5), previous=bad)
    with pytest.raises(erik.ErikError, match="real numbers"):
        s.solve_pairs([bad], [[1.0, 0, 0, 0]])


def test_status_tells_converged_stuck_and_max_iterations():
    sk = erik.preset("B")
    P, T = _samples(sk, 60, 5)
    for hp in (Hyperparameters(posture_refinement=False), Hyperparameters()):
        b = Solver(sk, hp).solve_pairs(P, T)
        names = {STATUSES[c] for c in b.status}
        assert "stuck" in names and "converged" in names
        assert np.array_equal(b.converged, b.status == 0)
        assert np.all(b.converged == (b.error <= hp.threshold))
    b = Solver(sk, Hyperparameters(posture_refinement=False, max_iterations=1)).solve_pairs(P, T)
    assert "max_iterations" in {STATUSES[c] for c in b.status}


@pytest.mark.parametrize(
    "field, value",
    [
        ("seed", "x"),
        ("seed", 1.5),
        ("symmetric_endpoint", "no"),
        ("symmetric_endpoint", 1),
        ("posture_refinement", None),
        ("error_aggravation", True),
        ("threshold", "0.04"),
        ("max_iterations", np.bool_(True)),
        ("threshold", float("nan")),
        ("max_iterations", 2**63),
        ("max_ccd_iterations", 10**6 + 1),
        ("seed", 2**31),
    ],
)
def test_hyperparameters_refuse_wrong_types(field, value):
    with pytest.raises(erik.SolverError, match=field):
        Hyperparameters(**{field: value})


def test_hyperparameters_accept_numpy_scalars():
    hp = Hyperparameters(threshold=np.float32(0.04), max_iterations=np.int32(7), avoid_edges=np.bool_(False))
    assert type(hp.threshold) is float and hp.threshold == float(np.float32(0.04))
    assert type(hp.max_iterations) is int and hp.max_iterations == 7
    assert hp.avoid_edges is False
    assert Hyperparameters(seed=np.int64(3)).seed == 3


def test_safe_angle_wraps_into_the_joints_own_range():
    # a servo range of 0..270°: −2 rad is the same turn as 2π − 1, inside the range
    assert safe_angle(0.0, 1.5 * math.pi, -2.0, True) == pytest.approx(2 * math.pi - 2.0)
    assert safe_angle(0.0, 1.5 * math.pi, -1.0, True) == 1.5 * math.pi  # 0.57 rad from 270°, 1 from 0
    # [−0.5, 1.0] shifted by 2π
    assert safe_angle(-0.5 + 2 * math.pi, 1.0 + 2 * math.pi, 0.3, True) == pytest.approx(0.3 + 2 * math.pi)
    assert safe_angle(-0.5 + 2 * math.pi, 1.0 + 2 * math.pi, 0.3, False) == pytest.approx(0.3 + 2 * math.pi)
    # no turn inside: the limit nearest in angle, not in number
    assert safe_angle(-3.0, -2.0, 3.0, True) == -3.0
    # symmetric ranges: the paper's SafeAngle bit for bit
    for th in np.linspace(-7, 7, 57):
        two_pi = 2 * math.pi
        w = two_pi * (th / two_pi - math.floor(th / two_pi + 0.5))
        assert safe_angle(-1.0, 1.0, th, True) == min(max(w, -1.0), 1.0)
        assert safe_angle(-1.0, 1.0, th, False) == min(max(th, -1.0), 1.0)
    assert nearest_turn(-1.0, 1.0, math.pi) == math.pi


def test_twister_with_a_range_outside_pi_is_not_pinned():
    # the same physical range, written as [−135°, 135°] or as [0°, 270°] shifted by −135°
    def chain(lo: float, hi: float) -> erik.Skeleton:
        j = [
            erik.Joint("a", (1, 0, 0), (0, 1, 0), -1.5, 1.5),
            erik.Joint("b", (0, 0, 1), (0, 1, 0), -1.5, 1.5),
            erik.Joint("tw", (0, 1, 0), (0, 1, 0), lo, hi),
        ]
        return erik.Skeleton(tuple(j))

    r = 0.75 * math.pi
    centred = Solver(chain(-r, r))
    shifted = Solver(chain(-r + 2 * math.pi, r + 2 * math.pi))
    P, T = _samples(chain(-r, r), 80, 9)
    P[:, 2] = 0.0
    a = centred.solve_pairs(P, T)
    b = shifted.solve_pairs(P + np.array([0, 0, 2 * math.pi]), T)
    assert np.mean(b.converged) >= np.mean(a.converged) - 0.05
    assert np.mean(b.error) <= np.mean(a.error) + 0.01
    assert np.all(b.angles[..., 2] >= -r + 2 * math.pi) and np.all(b.angles[..., 2] <= r + 2 * math.pi)


def test_fast_and_full_call_paths_agree_bit_for_bit():
    """Issue 12 item 5: float64 1-D arrays (contiguous, strided, reversed, read-only)
    take the compiled fast path; lists and 2-D arrays take the full validation; same bits."""
    sk = erik.preset("C")
    s = Solver(sk)
    P, T = _samples(sk, 12, 7)
    for i in range(len(P)):
        t, p = T[i], P[i]
        ref = s.solve(t, p)
        prev = ref.angles
        others = [
            s.solve(list(t), list(p)),
            s.solve(np.repeat(t, 2)[::2], np.repeat(p, 2)[::2]),  # strided views
            s.solve(t.reshape(1, 4), p),
            s.solve(t[::-1].copy()[::-1], p[::-1].copy()[::-1]),  # negative strides
            s.solve(np.stack([t, t], axis=1)[:, 0], np.asfortranarray(np.stack([p, p]))[0]),  # columns
        ]
        ro = t.copy()
        ro.setflags(write=False)
        others.append(s.solve(ro, p))
        for r in others:
            assert np.array_equal(r.angles, ref.angles) and r.error == ref.error and r.status == ref.status
        warm_fast = s.solve(t, p, previous=prev)
        warm_full = s.solve(t, p, previous=list(prev))
        warm_strided = s.solve(t, p, previous=np.repeat(prev, 3)[1::3])
        for r in (warm_full, warm_strided):
            assert np.array_equal(warm_fast.angles, r.angles) and warm_fast.error == r.error


def test_results_are_frozen_read_only_and_independent():
    sk = erik.preset("C")
    s = Solver(sk)
    P, T = _samples(sk, 70, 8)  # more than one block of result rows
    rs = [s.solve(T[i], P[i]) for i in range(len(P))]
    b = s.solve_pairs(P, T)
    for i, r in enumerate(rs):
        assert np.array_equal(r.angles, b.angles[i])  # not overwritten by later solves
        assert not r.angles.flags.writeable
        with pytest.raises(ValueError):
            r.angles[0] = 1.0
    with pytest.raises(AttributeError):
        rs[0].error = 0.0  # type: ignore[misc]
    assert not np.shares_memory(rs[0].angles, rs[1].angles)


def test_targets_near_the_unit_tolerance_follow_the_full_check():
    s = Solver(erik.preset("C"))
    p = np.zeros(5)
    inside = np.array([1.0 + 0.9995e-3, 0.0, 0.0, 0.0])  # outside the fast path's band, inside 1e-3
    assert s.solve(inside, p).error == s.solve([1.0, 0.0, 0.0, 0.0], p).error
    with pytest.raises(erik.TargetError, match="unit length"):
        s.solve(np.array([1.0 + 1.001e-3, 0.0, 0.0, 0.0]), p)
    with pytest.raises(erik.TargetError, match="NaN or infinity"):
        s.solve(np.array([np.inf, 0.0, 0.0, 0.0]), p)
    with pytest.raises(erik.TargetError, match="expected 5 joint angles"):
        s.solve(np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(6))


# --- issue 14 item 3: the literal orientation error and whether the half-turn was used ----


def _own_end_orientation(sk: erik.Skeleton, th: np.ndarray) -> np.ndarray:
    """The end-point's world orientation by our own FK (Ω_k = Ω_{k−1}·QAA(RA_k, θ_k))."""
    q = np.array([1.0, 0.0, 0.0, 0.0])
    for k in range(sk.n_joints):
        a = np.asarray(sk.axes[k]) / np.linalg.norm(sk.axes[k])
        h = th[k] / 2
        w1, x1, y1, z1 = q
        w2, (x2, y2, z2) = math.cos(h), math.sin(h) * a
        q = np.array(
            [
                w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            ]
        )
    return q


@pytest.mark.parametrize("symmetric", [True, False])
@pytest.mark.parametrize("refined", [True, False])
def test_literal_orientation_error_and_half_turn_flag(symmetric, refined):
    sk = erik.preset("C")
    hp = Hyperparameters(symmetric_endpoint=symmetric, posture_refinement=refined)
    s = Solver(sk, hp)
    P, T = _samples(sk, 60, 17)
    b = s.solve_pairs(P, T)
    used = 0
    for i in range(len(P)):
        r = s.solve(T[i], P[i])
        tau = T[i] / np.linalg.norm(T[i])
        q = _own_end_orientation(sk, r.angles)
        literal = min(np.linalg.norm(tau - q), np.linalg.norm(tau + q)) / math.sqrt(2)
        assert r.literal_orientation_error == pytest.approx(literal, abs=1e-12)
        assert b.literal_orientation_error[i] == r.literal_orientation_error
        assert bool(b.half_turn_used[i]) == r.half_turn_used
        if not symmetric:
            assert not r.half_turn_used
            assert r.orientation_error == pytest.approx(literal, abs=1e-12)
        elif r.half_turn_used:
            used += 1
            assert r.orientation_error < literal
        else:
            assert r.orientation_error == pytest.approx(literal, abs=1e-12)
    if symmetric:
        assert 0 < used < len(P)  # both happen on uniform random targets
