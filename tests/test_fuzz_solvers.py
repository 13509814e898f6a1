"""Fuzzing every solver on random rigs of erik.random_rig (issue 12, docs/any-rig.md).

- ≥ 100 000 seeded ERIK solves over random chains of 1–10 joints (tilted axes, segments
  in any direction, zero-length segments, twisters anywhere, limits asymmetric / not
  containing 0 / beyond ±π / tiny / zero-width), postures inside and outside the
  limits, uniform targets, in several hyperparameter settings: no exception, no NaN,
  every angle inside its limits (exactly), errors in range, and on a subsample the
  reported error equal to this file's own FK and error function (docs/conventions.md
  §1–2, written apart from erik's kinematics and error_function).
- A smaller fuzz of every classic solver of the registry: limits respected, no NaN.
- A hypothesis property test on small random rigs: the same for single solves, and
  determinism.

Batches go through ``solve_pairs`` (one target per posture) when the solver has it,
else ``solve_batch``; the counts are chosen so the file runs in tens of seconds.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import erik
from erik.random_rig import random_posture, random_rig, random_target

HAS_REFINEMENT = "posture_refinement" in erik.Hyperparameters.__dataclass_fields__


# ---------------------------------------------------------------- own maths (conventions §1–2)
def own_errors(
    sk: erik.Skeleton,
    angles: np.ndarray,
    posture: np.ndarray,
    target: np.ndarray,
    hp: erik.Hyperparameters | None = None,
) -> np.ndarray:
    """Combined error (Eq. 19; w_o, w_p, α and SymmetricEndpoint of ``hp``, the defaults when
    None) of angles (N, n) for posture (N, n) and target (N, 4), with numpy:
    Ω_k = Ω_{k-1}·QAA(RA_k, θ_k), ρ_{k+1} = ρ_k + Ω_k σ_k (docs/conventions.md §1–2)."""
    hp = erik.Hyperparameters() if hp is None else hp
    axes, segs = np.asarray(sk.axes), np.asarray(sk.segments)
    n = len(axes)
    L = np.linalg.norm(segs, axis=1)
    eff = np.zeros((n, 3))
    below = np.array([0.0, 1.0, 0.0])
    for k in range(n - 1, -1, -1):
        if L[k] > 1e-12:
            below = segs[k] / L[k]
        eff[k] = below
    twister = np.abs(np.sum(axes * eff, axis=1)) > 1 - 1e-6
    counted = ~twister & (L > 1e-12)
    for k in np.flatnonzero(twister & (L > 1e-12)):  # a twister right below zero-length benders
        above = range(k - 1, -1, -1)
        zeros = [j for j in above if all(L[i] <= 1e-12 for i in range(j, k))]
        counted[k] = any(not twister[j] for j in zeros)

    def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        w1, x1, y1, z1 = np.moveaxis(a, -1, 0)
        w2, x2, y2, z2 = np.moveaxis(b, -1, 0)
        return np.stack(
            [
                w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            ],
            axis=-1,
        )

    def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
        p = np.concatenate([np.zeros(q.shape[:-1] + (1,)), np.broadcast_to(v, q.shape[:-1] + (3,))], axis=-1)
        conj = q * np.array([1.0, -1.0, -1.0, -1.0])
        return qmul(qmul(q, p), conj)[..., 1:]

    def chain(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q = np.zeros(theta.shape[:-1] + (4,))
        q[..., 0] = 1.0
        dirs = []
        for k in range(n):
            h = theta[..., k : k + 1] / 2
            q = qmul(q, np.concatenate([np.cos(h), np.sin(h) * axes[k]], axis=-1))
            dirs.append(rotate(q, segs[k]))
        return q, np.stack(dirs, axis=-2)

    end, du = chain(angles)
    _, dv = chain(posture)
    t = target / np.linalg.norm(target, axis=-1, keepdims=True)

    def z(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.minimum(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1)) / math.sqrt(2)

    half = qmul(
        end, np.concatenate([np.zeros(end.shape[:-1] + (1,)), np.broadcast_to(eff[-1], end.shape[:-1] + (3,))], -1)
    )
    eo = np.minimum(z(t, end), z(t, half)) if hp.symmetric_endpoint else z(t, end)
    s = np.broadcast_to(eff[0], du.shape[:-2] + (3,))
    tt = s
    err = np.zeros(du.shape[:-2])
    norm, w = 0.0, 1.0
    for k in np.flatnonzero(counted):
        u = du[..., k, :] / L[k]
        v = dv[..., k, :] / L[k]
        err = err + w * np.abs((1 - np.sum(tt * v, -1)) / 2 - (1 - np.sum(s * u, -1)) / 2)
        norm += w
        w *= hp.error_aggravation
        s, tt = u, v
    ep = err / norm if norm > 0 else err
    out: np.ndarray = hp.orientation_weight * eo + hp.posture_weight * ep
    return out


class Pairs(NamedTuple):
    """Results of N independent pairs: angles (N, n) [rad], error, orientation_error, posture_error (N,)."""

    angles: np.ndarray
    error: np.ndarray
    orientation_error: np.ndarray
    posture_error: np.ndarray


def many(solver: erik.IKSolver, postures: np.ndarray, targets: np.ndarray) -> Pairs:
    """Posture i with target i: ``solve_pairs`` when the solver has it, else ``solve`` in a loop."""
    pairs = getattr(solver, "solve_pairs", None)
    if pairs is not None:
        b = pairs(postures, targets)
        return Pairs(b.angles, b.error, b.orientation_error, b.posture_error)
    rs = [solver.solve(t, p) for p, t in zip(postures, targets, strict=True)]
    return Pairs(*(np.array([getattr(r, f) for r in rs]) for f in Pairs._fields))


def _fuzz_rigs(seed: int, count: int) -> list[erik.Skeleton]:
    rng = np.random.default_rng(seed)
    rigs = [random_rig(rng, None if i % 10 else int(rng.integers(1, 3)), name=f"fuzz{i}") for i in range(count)]
    # the extremes: everything zero-length, every limit locked, every joint a twister beyond ±π
    rigs.append(random_rig(rng, 6, p_zero_segment=1.0, name="all_zero_segments"))
    rigs.append(random_rig(rng, 6, p_zero_width=1.0, p_full_turn=0, p_asymmetric=0, p_excludes_zero=0,
                           p_beyond_pi=0, p_tiny=0, name="all_locked"))  # fmt: skip
    rigs.append(random_rig(rng, 6, p_twister=1.0, p_beyond_pi=1.0, p_full_turn=0, p_asymmetric=0,
                           p_excludes_zero=0, p_tiny=0, p_zero_width=0, name="twisters_beyond_pi"))  # fmt: skip
    return rigs


def _settings() -> list[tuple[str, erik.Hyperparameters, int]]:
    """(label, hyperparameters, solves per rig): the defaults first, then the paper's
    algorithm and variants of it (cheaper: no rescue, which the defaults exercise)."""
    paper: dict[str, bool] = {"posture_refinement": False} if HAS_REFINEMENT else {}
    out = [("default", erik.Hyperparameters(), 400)]
    if HAS_REFINEMENT:
        out.append(("paper", erik.Hyperparameters(**paper), 1000))
    variant = erik.Hyperparameters(
        max_iterations=3, error_aggravation=2.0, threshold=0.01, disturbance=0.1, seed=7, **paper
    )
    bare = erik.Hyperparameters(
        symmetric_endpoint=False, avoid_edges=False, nonconv_offset_trick=False, nonconv_ccd_trick=False, **paper
    )
    out += [("variant", variant, 400), ("no_extensions", bare, 200 if HAS_REFINEMENT else 1200)]
    return out


def _check(sk: erik.Skeleton, r: Pairs | erik.BatchResult, what: str) -> None:
    a = np.asarray(r.angles)
    assert np.all(np.isfinite(a)), f"{what}: NaN/inf angles"
    assert np.all((a >= sk.lower) & (a <= sk.upper)), f"{what}: angle outside the limits"
    for e in (r.error, r.orientation_error, r.posture_error):
        assert np.all(np.isfinite(e)) and np.all(e >= 0), f"{what}: bad error values"
    assert np.all(r.orientation_error <= 1 + 1e-12) and np.all(r.posture_error <= 1 + 1e-12)


def test_erik_fuzz_100k_solves_on_random_rigs():
    rigs = _fuzz_rigs(2024, 50)
    rng = np.random.default_rng(99)
    total = 0
    for label, hp, per_rig in _settings():
        for i, sk in enumerate(rigs):
            solver = erik.Solver(sk, hp)
            inside = i % 3 != 0  # a third of the rigs get postures partly outside the limits
            P = np.array([random_posture(rng, sk, inside=inside) for _ in range(per_rig)])
            T = np.array([random_target(rng) for _ in range(per_rig)])
            r = many(solver, P, T)
            what = f"{label} on {sk.name} ({sk.n_joints} joints)"
            _check(sk, r, what)
            total += r.error.size
            if i % 4 == 0:  # the reported error is the returned angles' error
                own = own_errors(sk, r.angles[:20], P[:20], T[:20], hp)
                assert np.allclose(r.error[:20], own, rtol=0, atol=1e-9), what
    assert total >= 100_000


def test_erik_regression_rig_of_issue_12_is_solved_inside_its_limits():
    axes = [(0.914873, -0.323977, -0.240929), (-0.722669, -0.575152, -0.38334),
            (-0.100423, 0.935378, 0.339093), (0.578568, -0.337987, -0.74231)]  # fmt: skip
    segs = [(0.485587, -0.206554, 0.324645), (0.379326, 0.099689, -0.050665),
            (0.607986, -0.340757, 1.234393), (0.157102, -0.091776, -0.201564)]  # fmt: skip
    limits = [(-1.724039, 0.097794), (-math.pi, math.pi), (-0.3, 2.0), (-math.pi, math.pi)]
    sk = erik.Skeleton(
        tuple(erik.Joint(f"j{k}", a, s, *lim) for k, (a, s, lim) in enumerate(zip(axes, segs, limits, strict=True)))
    )
    posture = np.array([-1.504072, 0.206999, 0.095324, -2.997043])
    target = np.array([0.106813, 0.944676, 0.233378, -0.204236])
    # the issue's feasible point scores 0.023 by the paper's error (own maths)
    known = np.array([[-1.724039, 1.73296, -0.140943, 2.204924]])
    assert abs(own_errors(sk, known, posture[None], target[None])[0] - 0.023) < 0.0005
    for label, hp, _ in _settings():
        r = erik.Solver(sk, hp).solve(target, posture)
        assert np.all((r.angles >= sk.lower) & (r.angles <= sk.upper)) and np.isfinite(r.error), label
        assert abs(r.error - own_errors(sk, r.angles[None], posture[None], target[None], hp)[0]) < 1e-9, label


CLASSIC = sorted(n for n in erik.registry.available() if n != "erik")


@pytest.mark.parametrize("name", CLASSIC)
def test_classic_solver_fuzz_limits_and_no_nan(name):
    rigs = _fuzz_rigs(7, 12)
    rng = np.random.default_rng(5)
    for i, sk in enumerate(rigs):
        solver = erik.registry.get(name, sk)
        P = np.array([random_posture(rng, sk, inside=i % 2 == 0) for _ in range(5)])
        T = np.array([random_target(rng) for _ in range(5)])
        r = solver.solve_batch(P, T)
        _check(sk, r, f"{name} on {sk.name} ({sk.n_joints} joints)")


@st.composite
def small_problem(draw: st.DrawFn) -> tuple[erik.Skeleton, np.ndarray, np.ndarray]:
    seed = draw(st.integers(0, 2**32 - 1))
    n = draw(st.integers(1, 5))
    p = {
        "p_twister": draw(st.floats(0, 1)),
        "p_zero_segment": draw(st.floats(0, 1)),
        "p_tilted": draw(st.floats(0, 1)),
        # limit kinds: at most 1 in sum, the rest symmetric
        "p_full_turn": 0.0,
        "p_asymmetric": draw(st.floats(0, 0.2)),
        "p_excludes_zero": draw(st.floats(0, 0.1)),
        "p_beyond_pi": draw(st.floats(0, 0.3)),
        "p_zero_width": draw(st.floats(0, 0.2)),
        "p_tiny": draw(st.floats(0, 0.2)),
    }
    rng = np.random.default_rng(seed)
    sk = random_rig(rng, n, **p)
    posture = random_posture(rng, sk, inside=draw(st.booleans()), margin=draw(st.floats(0, 4)))
    q = np.array([draw(st.floats(-1, 1)) for _ in range(4)])
    target = q / np.linalg.norm(q) if np.linalg.norm(q) > 1e-3 else random_target(rng)
    return sk, posture, target


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(small_problem())
def test_property_erik_on_small_random_rigs(problem):
    sk, posture, target = problem
    for _, hp, _ in _settings()[:2]:
        solver = erik.Solver(sk, hp)
        r = solver.solve(target, posture)
        assert np.all(np.isfinite(r.angles)) and np.all((r.angles >= sk.lower) & (r.angles <= sk.upper))
        assert abs(r.error - own_errors(sk, r.angles[None], posture[None], target[None], hp)[0]) < 1e-9
        again = solver.solve(target, posture)
        assert np.array_equal(again.angles, r.angles) and again.error == r.error
