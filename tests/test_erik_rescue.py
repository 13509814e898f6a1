"""The rescue's seeds (issue 12 item 1), judged with maths written apart from erik.

The samples below are uniform preset samples (benchmarks/oracle_gap.py's kind: a root and
an end-point twister at 0, uniform unit quaternions) and one random rig
(``erik.random_rig``: tilted axes, a zero-length segment, a zero-width range, a range
beyond ±π) on which ERIK's refined result was more than 0.005 above the best point
benchmarks/oracle.py found — the D and G ones before the mirror seeds, the F and rig ones
before the sign seeds of every bender, three more F ones before the pair seeds
(docs/erik-algorithm.md, "Posture refinement and rescue"). Further down: the samples on
which a classic solver beat ERIK by more than 0.01 (before the zero-pose and the branch
seeds), the seeds themselves, and a rig for the half-turn seeds' band. The oracle's best
point is kept as a witness; every error here is computed by this file's own FK (tests/independent_maths.py)
and its own reading of the paper's error (Eq. 19–22, docs/conventions.md §2).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from independent_maths import fk as _fk
from independent_maths import qmul as _qmul
from independent_maths import rotate as _rotate

import erik
from erik.random_rig import random_rig

ALPHA, W_O, W_P = 1.2, 1.0, 0.2

#: (preset, posture Ψ [rad], target τ (w, x, y, z), the oracle's best point [rad])
CASES = [
    (
        "D",
        [0.0, 1.603604, -2.730679, -2.097295, 0.0],
        [-0.236675, -0.627429, 0.004724, -0.741819],
        [-1.092139, 1.620245, 2.955584, 2.097295, 0.828915],
    ),
    (
        "G",
        [0.0, -1.185871, 1.463442, 0.600972, 1.046261, -0.4478, 1.397682, 0.0],
        [0.135407, 0.046461, 0.141485, -0.979535],
        [-0.096496, 1.184468, 1.463442, 0.603849, 0.87873, 0.325528, 1.397682, 0.739908],
    ),
    (
        "G",
        [0.0, 0.39139, 0.257426, -1.345706, 0.382239, 0.792357, -1.125151, 0.0],
        [0.398963, 0.147557, -0.468426, 0.774359],
        [1.570424, 0.652259, -0.21876, -1.28688, 1.027138, 0.815183, -1.127441, 1.570796],
    ),
    (
        "F",
        [0.0, 1.492791, -0.751935, -0.540893, -1.329826, 0.0],
        [0.23494, -0.650371, -0.454306, 0.561629],
        [-0.521422, -1.492743, 0.78391, 0.540666, -1.329826, -1.345212],
    ),
    (
        "F",
        [0.0, -0.775815, 0.47559, -0.651009, 0.413994, 0.0],
        [-0.519722, 0.357675, -0.715915, 0.299038],
        [-0.51286, -0.775824, -0.475599, 0.651006, 0.356361, -1.269638],
    ),
    # F samples 11, 13, 42 of benchmarks/oracle_gap.py --seed 9: with the sign seeds but no
    # pair seeds ERIK scored 0.0165, 0.0182, 0.0191 against the oracle's 0.0045, 0.0036,
    # 0.0079; with the pair seeds (Ψ with two benders negated) it is within 0.005
    (
        "F",
        [0.0, -0.558505, 1.256677, -1.109831, -1.341934, 0.0],
        [-0.285455, 0.157313, -0.550741, 0.768409],
        [-0.065898, 0.915892, -1.256677, -1.109826, -1.341934, 1.411407],
    ),
    (
        "F",
        [0.0, -0.987311, -0.561052, -1.510481, 1.137915, 0.0],
        [0.082713, 0.470101, 0.65295, -0.588065],
        [-1.236667, -0.736412, 0.562008, 1.512947, -1.137915, -1.148361],
    ),
    (
        "F",
        [0.0, -0.142568, -1.34698, -1.559809, 1.231039, 0.0],
        [0.062396, 0.54423, 0.822523, -0.152892],
        [-1.0021, -0.957536, 1.347066, -1.5598, -1.226288, -0.47719],
    ),
    (
        "rig",
        [1.398541, 1.396783, 0.981574, -1.325742, 0.193093, 1.697916, 0.946465, 0.028309, 8.185454],
        [-0.321843, 0.366684, 0.779419, 0.393022],
        [1.398541, 1.551551, 0.715178, -1.325761, -0.340664, 1.697916, 2.440973, 0.463613, 6.573653],
    ),
]

#: The random rig of CASES (benchmarks/oracle_gap.py's generator, seed 3, sample 73): axes,
#: segments and limits [rad] — tilted axes, a zero-length segment (joint 6), a zero-width
#: range (joint 5) and one beyond ±π (joint 8, 4.68..10.52).
RIG = (
    [
        (0.230542, -0.972959, 0.014188),
        (0.187095, 0.312094, -0.931446),
        (0.0, 0.0, 1.0),
        (-0.972295, 0.157184, -0.17302),
        (-0.835175, -0.03036, -0.549146),
        (0.0, -1.0, 0.0),
        (0.866211, 0.442162, 0.232745),
        (1.0, 0.0, 0.0),
        (0.59326, -0.786712, -0.170667),
    ],
    [
        (0.618099, 0.049408, 0.014276),
        (-0.412604, -0.161604, -0.290841),
        (0.0, 0.717412, 0.0),
        (0.0, 0.72792, 0.0),
        (0.0, 1.097648, 0.0),
        (0.0, 0.461261, 0.0),
        (0.0, 0.0, 0.0),
        (0.275971, 0.140871, 0.074151),
        (-0.192718, 0.255561, 0.055441),
    ],
    [
        (-math.pi, math.pi),
        (-0.539718, 3.05926),
        (0.147785, 1.400819),
        (-1.630692, 1.259694),
        (-1.492004, 1.492004),
        (1.697916, 1.697916),
        (-0.947404, 2.795695),
        (-0.503012, 0.503012),
        (4.683904, 10.518647),
    ],
)


def _rig(rig: tuple, name: str = "rig") -> erik.Skeleton:
    """A skeleton of (axes, segments, limits [rad]), joints j0, j1, …"""
    joints = (erik.Joint(f"j{i}", a, s, lo, hi) for i, (a, s, (lo, hi)) in enumerate(zip(*rig, strict=True)))
    return erik.Skeleton(tuple(joints), name=name)


def _skeleton(name: str) -> erik.Skeleton:
    return erik.preset(name) if name != "rig" else _rig(RIG, "random73")


def _directions(sk: erik.Skeleton) -> np.ndarray:
    """(n, 3) each segment's direction; a zero segment takes the next non-zero one's (+Y at the end)."""
    out, below = [], np.array([0.0, 1.0, 0.0])
    for seg in reversed(np.asarray(sk.segments, float)):
        if np.linalg.norm(seg) > 1e-12:
            below = seg / np.linalg.norm(seg)
        out.append(below)
    return np.array(out[::-1])


def _counted(sk: erik.Skeleton) -> np.ndarray:
    """Joints the posture term counts: not twisters (axis ∥ segment direction), non-zero
    segment; and a twister with a non-zero segment whose run of zero-length segments
    just above holds a bender (docs/conventions.md §2)."""
    axes = np.asarray(sk.axes, float)
    axes = axes / np.linalg.norm(axes, axis=1, keepdims=True)
    twister = np.abs((axes * _directions(sk)).sum(axis=1)) > 1 - 1e-6
    nonzero = np.linalg.norm(np.asarray(sk.segments, float), axis=1) > 1e-12
    counted = ~twister & nonzero
    for k in np.flatnonzero(twister & nonzero):
        j = k - 1
        while j >= 0 and not nonzero[j]:
            counted[k] |= not twister[j]
            j -= 1
    return counted


def _orientation(sk: erik.Skeleton, th: np.ndarray, tau: np.ndarray) -> float:
    """Z(τ, Ω) = min(|τ − Ω|, |τ + Ω|)/√2, SymmetricEndpoint: also against Ω half-turned about its aim."""
    q, _ = _fk(sk, th)
    aim = _directions(sk)[-1]
    flip = _qmul(np.r_[0.0, _rotate(q, aim)], q)  # QAA(Ω aim, π) · Ω
    return min(min(np.linalg.norm(tau - w), np.linalg.norm(tau + w)) / math.sqrt(2) for w in (q, flip))


def _posture(sk: erik.Skeleton, th: np.ndarray, psi: np.ndarray) -> float:
    """Algorithm 6: |bend of Θ − bend of Ψ| over counted segments, weights α^i, normalised."""
    _, pts = _fk(sk, th)
    _, ref = _fk(sk, psi)
    counted = _counted(sk)
    s = t = _directions(sk)[0]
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
    return err / norm if norm else 0.0


def _combined(sk: erik.Skeleton, th: np.ndarray, tau: np.ndarray, psi: np.ndarray) -> float:
    return W_O * _orientation(sk, th, tau) + W_P * _posture(sk, th, psi)


def _finds_the_witness(sk: erik.Skeleton, psi: list, tau: list, witness: list) -> tuple[np.ndarray, np.ndarray]:
    """Asserts that the refinement alone ends more than 0.005 above the oracle's witness
    (another basin) and the default, inside every limit, within 0.005 of it; returns Ψ
    and the unit τ as arrays."""
    psi_a, tau_a = np.array(psi), np.array(tau) / np.linalg.norm(tau)
    best = _combined(sk, np.clip(witness, sk.lower, sk.upper), tau_a, psi_a)
    alone = np.array(erik.Solver(sk, erik.Hyperparameters(rescue=False)).solve(tau_a, psi_a).angles)
    assert _combined(sk, alone, tau_a, psi_a) > best + 0.005
    got = np.array(erik.Solver(sk).solve(tau_a, psi_a).angles)
    assert np.all(got >= sk.lower) and np.all(got <= sk.upper)
    assert _combined(sk, got, tau_a, psi_a) <= best + 0.005
    return psi_a, tau_a


@pytest.mark.parametrize("case", range(len(CASES)))
def test_the_sign_seeds_find_what_the_oracle_found(case: int) -> None:
    name, psi, tau, witness = CASES[case]
    sk = _skeleton(name)
    psi, tau = _finds_the_witness(sk, psi, tau, witness)
    # and it reports that error exactly
    res = erik.Solver(sk).solve(tau, psi)
    assert abs(res.error - _combined(sk, np.array(res.angles), tau, psi)) < 1e-12


def test_solve_pairs_equals_solve_on_the_rescued_samples() -> None:
    for name in ("D", "F", "G"):
        sk = erik.preset(name)
        rows = [c for c in CASES if c[0] == name]
        P = np.array([c[1] for c in rows])
        T = np.array([c[2] for c in rows])
        T = T / np.linalg.norm(T, axis=1, keepdims=True)
        solver = erik.Solver(sk)
        batch = solver.solve_pairs(P, T)
        for i in range(len(rows)):
            one = solver.solve(T[i], P[i])
            assert np.array_equal(np.asarray(one.angles), batch.angles[i])
            assert one.error == batch.error[i]


@pytest.mark.parametrize("name", list("ABCDEFG"))
def test_a_mirrored_bender_costs_no_posture_error_on_the_presets(name: str) -> None:
    """The seeds' premise (docs/erik-algorithm.md): on every preset the posture term depends
    on each bend's size only, so Ψ with one bender negated scores ≈ 0 posture error."""
    sk = erik.preset(name)
    rng = np.random.default_rng(12)
    counted = _counted(sk)
    for _ in range(20):
        psi = sk.lower + (sk.upper - sk.lower) * rng.random(sk.n_joints)
        for k in np.nonzero(counted)[0]:
            th = psi.copy()
            th[k] = -th[k]
            assert _posture(sk, th, psi) < 1e-12


#: Samples of benchmarks/oracle_gap.py on which a classic solver beat ERIK by more than
#: 0.01 (docs/erik-algorithm.md, "Posture refinement and rescue"): seed 8's B sample 58
#: and random rig 72 (``dls400_nopost``) before the zero-pose seed, seed 9's random rig 73
#: (``dls100``–``dls400``) before the branch seeds, seed 11's random rig 100 (``dls400``)
#: before the lower branch seed was refined in full; posture Ψ, target τ, and for a rig
#: its axes, segments and limits [rad].
CLASSIC_CASES = [
    ("B", [0.0, 0.624009452, -2.176656015, 0.0], [0.800882062, -0.526503529, 0.234633653, 0.16226215], None),
    (
        "rig",
        [-0.683914153, 1.726800272, 0.042790052],
        [-0.787213264, -0.323046981, -0.515131885, 0.102835137],
        (
            [(0.0, 1.0, 0.0), (-0.206565852, 0.659728434, 0.722557224), (1.0, 0.0, 0.0)],
            [(0.0, 1.413869675, 0.0), (-0.193177292, 0.616968152, 0.675724696), (0.0, 1.398878779, 0.0)],
            [(-2.101828546, 2.101828546), (-2.64242996, 2.64242996), (0.037465302, 0.044051675)],
        ),
    ),
    # seed 9, rig 73: two twisters about one axis (j0, j1, j1's range a full turn shifted
    # below −π), j3 a bender with a zero segment; dls400 scored 0.2144, ERIK 0.2880
    (
        "rig",
        [0.172382849, -4.805849636, -0.717029311, 2.584204259, 0.125184287],
        [0.028182844, 0.595499902, -0.696248679, -0.399779153],
        (
            [
                (0.0, -1.0, 0.0),
                (0.0, -1.0, 0.0),
                (0.863123517, -0.489744919, 0.123157253),
                (-1.0, 0.0, 0.0),
                (0.0, 1.0, 0.0),
            ],
            [
                (0.0, 1.014935162, 0.0),
                (0.0, 0.0, 0.0),
                (0.0, 1.200061875, 0.0),
                (0.0, 0.0, 0.0),
                (0.0, 1.173486803, 0.0),
            ],
            [
                (-1.39752283, 1.39752283),
                (-8.807181926, -2.523996619),
                (-0.996617014, 0.996617014),
                (-math.pi, math.pi),
                (-0.107602582, 0.155521608),
            ],
        ),
    ),
    # seed 11, rig 100: an unreachable target, j2's range beyond π, the last two segments
    # zero; dls400 0.3503, ERIK 0.3614 until the lower branch seed was refined in full
    (
        "rig",
        [-1.09978578, -2.005097608, 3.268573709, -0.30646206],
        [-0.348101839, 0.891753322, 0.278540068, -0.077566446],
        (
            [(0.0, 0.0, 1.0), (-0.535819206, -0.789797562, -0.298525695)]
            + [(0.397042592, 0.871615504, 0.287477987), (-0.224356812, -0.692967834, -0.685171221)],
            [(0.119596712, -0.215292724, -0.053891716), (0.0, 1.495667445, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)],
            [(-1.35876536, 1.35876536), (-2.902637247, 2.902637247), (0.11022119, 6.393406497)]
            + [(-0.437311483, 0.437311483)],
        ),
    ),
    # seed 12, rig 105: an unreachable target on 3 joints (a zero end segment, ranges not
    # containing 0); fabrik 0.4675, ERIK 0.4909 until the far seeds (oracle 0.4589)
    (
        "rig",
        [-1.764406136, 0.966346325, 0.801715114],
        [-0.580700164, 0.224513797, -0.577516682, -0.528067569],
        (
            [(0.0, 0.0, -1.0), (0.122296652, -1.3322e-05, -0.992493591), (-0.359201368, -0.586618064, 0.725846833)],
            [(0.451252272, -0.65213669, 0.279926667), (0.0, 1.152957672, 0.0), (0.0, 0.0, 0.0)],
            [(-2.022031763, 2.022031763), (0.158961574, 3.048706569), (0.128958037, 1.118574906)],
        ),
    ),
]


def _classic_case(case: int) -> tuple[erik.Skeleton, np.ndarray, np.ndarray]:
    name, psi, tau, rig = CLASSIC_CASES[case]
    sk = erik.preset(name) if rig is None else _rig(rig)
    return sk, np.array(psi), np.array(tau) / np.linalg.norm(tau)


@pytest.mark.parametrize("case", range(len(CLASSIC_CASES)))
def test_no_classic_solver_beats_erik_on_the_rescued_samples(case: int) -> None:
    sk, psi, tau = _classic_case(case)
    got = np.array(erik.Solver(sk).solve(tau, psi).angles)
    assert np.all(got >= sk.lower) and np.all(got <= sk.upper)
    mine = _combined(sk, got, tau, psi)
    for classic in ("dls400_nopost", "dls400", "ccd", "pinv", "fabrik"):
        other = np.clip(np.array(erik.registry.get(classic, sk).solve(tau, psi).angles), sk.lower, sk.upper)
        assert mine <= _combined(sk, other, tau, psi) + 1e-3, classic


def _dls_steps(sk: erik.Skeleton, psi: np.ndarray, goal: np.ndarray, steps: int) -> np.ndarray:
    """A classic DLS on the orientation alone, written here: e the rotation vector of
    goal·Ω⁻¹ (the shorter way), J's columns the joints' world axes, dθ = Jᵀ(J Jᵀ + λ²I)⁻¹ e
    with λ² = 1e-6, each step's norm at most 0.5 rad, clipped into the limits (a
    full-turn range, whose ends are one pose, wrapped by whole turns first)."""
    lo, hi = np.asarray(sk.lower), np.asarray(sk.upper)
    full = hi - lo >= 2 * math.pi - 1e-9
    th = np.clip(psi, sk.lower, sk.upper)
    for _ in range(steps):
        q = np.array([1.0, 0.0, 0.0, 0.0])
        axes = []
        for k in range(sk.n_joints):
            a = np.asarray(sk.axes[k]) / np.linalg.norm(sk.axes[k])
            axes.append(_rotate(q, a))  # world axis: the frame above joint k
            q = _qmul(q, np.r_[math.cos(th[k] / 2), math.sin(th[k] / 2) * a])
        d = _qmul(goal, q * np.array([1, -1, -1, -1]))
        d = -d if d[0] < 0 else d
        v = np.linalg.norm(d[1:])
        e = 2 * math.atan2(v, d[0]) / v * d[1:]
        J = np.array(axes).T
        step = J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(3), e)
        step *= min(1.0, 0.5 / np.linalg.norm(step))
        th = th + step
        th = np.clip(np.where(full, lo + np.mod(th - lo, 2 * math.pi), th), lo, hi)
    return th


def test_a_branch_seed_is_the_posture_after_eight_dls_steps() -> None:
    """``branch_seed`` (erik/_erik_rescue.py): Ψ clamped into the limits, then 8 steps of
    the orientation-only DLS above toward the quaternion given — on the seed-9 rig,
    toward τ and toward τ rolled by π about the aim."""
    from erik._erik_base import make_scratch
    from erik._erik_rescue import branch_seed

    sk, psi, tau = _classic_case(2)
    solver = erik.Solver(sk)
    turn = np.array(solver._chain.turn)  # the kernels' ranges: the user's moved by whole turns
    s = make_scratch(sk.n_joints)
    s.posture[:] = psi - turn
    aim = _directions(sk)[-1]
    flip = _qmul(tau, np.r_[0.0, aim])  # τ·QAA(aim, π)
    for goal in (tau, flip):
        branch_seed(solver._chain, s, tuple(goal))
        th = np.array(s.th) + turn
        assert np.all(th >= sk.lower) and np.all(th <= sk.upper)
        assert np.allclose(th, _dls_steps(sk, psi, goal, 8), atol=1e-7, rtol=0)
    assert not np.allclose(th, np.clip(psi, sk.lower, sk.upper), atol=0.1)  # it moved


def test_a_pair_seed_is_the_posture_with_two_benders_negated() -> None:
    """``pair_seed`` (erik/_erik_rescue.py): Θ = Ψ clamped with benders k1 and k2 negated,
    every other joint Ψ's own; no seed when a negated angle clamps back."""
    from erik._erik_base import make_scratch
    from erik._erik_rescue import pair_seed

    sk = erik.preset("F")  # benders 1–4, twisters 0 and 5, limits ±π/2
    solver = erik.Solver(sk)
    s = make_scratch(sk.n_joints)
    psi = np.array([0.3, -0.4, 0.5, -2.0, 0.0, 0.2])  # joint 3 beyond its limit
    s.posture[:] = psi
    assert pair_seed(solver._chain, s, 1, 2)
    lim = sk.upper[3]  # π/2 as the preset stores it
    assert np.allclose(s.th, [0.3, 0.4, -0.5, -lim, 0.0, 0.2], atol=1e-12, rtol=0)
    assert pair_seed(solver._chain, s, 2, 3)  # −ψ_3 = 2.0 clamps to +π/2, not back to −π/2
    assert s.th[2] == -0.5 and abs(s.th[3] - lim) < 1e-12 and s.th[1] == -0.4
    assert not pair_seed(solver._chain, s, 1, 4)  # ψ_4 = 0: negating it changes nothing
    assert not pair_seed(solver._chain, s, 4, 1)


#: benchmarks/oracle_gap.py's seed 10, random rig 99 (docs/any-rig.md, "Seeds 10 and 11"):
#: axes, segments, limits [rad], posture Ψ, target τ and the oracle's best point. The
#: refinement alone ends between 0.01 and 0.02, below the rescue's level; the best point is
#: a half-turn of the twister j3 away.
BAND_RIG = (
    [(0.0, -1.0, 0.0), (0.51346495, 0.390526968, 0.764095827), (-0.342145185, 0.370849336, -0.863369818)]
    + [(0.0, -1.0, 0.0), (1.0, 0.0, 0.0)],
    [(0.0, 0.400833268, 0.0), (0.0, 0.864643732, 0.0), (-0.365946316, 0.396647254, -0.923429637)]
    + [(0.0, 0.877297607, 0.0), (0.0, 1.221480353, 0.0)],
    [(-2.088472849, 2.088472849), (-1.983703095, -1.974436012), (-1.798788354, 1.207960047)]
    + [(-2.774941431, 2.774941431), (-0.4829105, 0.081730516)],
)
BAND_PSI = [-0.114926982, -1.979168919, -1.457368627, 1.225003504, -0.065758743]
BAND_TAU = [-0.849880695, 0.292229176, -0.162821967, -0.407177996]
BAND_WITNESS = [-1.549952895, -1.976903456, -1.236304773, -2.632659543, -0.147632518]


def test_the_half_turn_seeds_run_from_half_the_rescue_level() -> None:
    sk = _rig(BAND_RIG)
    psi, tau = np.array(BAND_PSI), np.array(BAND_TAU) / np.linalg.norm(BAND_TAU)
    best = _combined(sk, np.clip(BAND_WITNESS, sk.lower, sk.upper), tau, psi)
    hp = erik.Hyperparameters()
    alone = _combined(
        sk, np.array(erik.Solver(sk, erik.Hyperparameters(rescue=False)).solve(tau, psi).angles), tau, psi
    )
    # the refinement alone: above half the rescue's level, below the level itself
    assert 0.5 * hp.rescue_fraction * hp.threshold < alone < hp.rescue_fraction * hp.threshold
    assert alone > best + 0.005
    got = np.array(erik.Solver(sk).solve(tau, psi).angles)
    assert np.all(got >= sk.lower) and np.all(got <= sk.upper)
    assert _combined(sk, got, tau, psi) <= best + 0.005


#: Samples of fresh oracle seeds on which ERIK ended more than 0.005 above the oracle's best
#: point until the random seeds (docs/erik-algorithm.md, "Random seeds"): four uniform F
#: samples of seed 14 and two random rigs (seed 12 rig 119, seed 13 rig 62). Per case:
#: the preset's name or a rig (axes, segments, limits [rad]), posture Ψ, target τ, the
#: oracle's best point [rad] (a witness: its error is computed here).
RANDOM_CASES = [
    (
        "F",
        [0.0, -0.317754676, -0.817173176, -1.001138438, -1.351986842, 0.0],
        [0.885204474, -0.354766976, 0.275254526, 0.121607473],
        [0.897714976, -0.116720932, 0.817173186, -1.001138441, -1.351986842, -1.212259346],
    ),
    (
        "F",
        [0.0, 0.561826853, 0.647846135, 1.004002758, -0.745838755, 0.0],
        [0.449274087, 0.150142169, 0.750236455, 0.461254143],
        [0.59368597, 0.43472997, -0.648027488, 1.003486702, 0.745850577, 0.955621858],
    ),
    (
        "F",
        [0.0, 0.921998766, -1.206889036, -0.547394132, 1.456717088, 0.0],
        [0.079563385, -0.028131554, -0.977550578, -0.193062555],
        [0.070472938, 0.654834216, 1.206888979, -0.547394139, -1.456717118, -0.464214219],
    ),
    (
        "F",
        [0.0, 1.328554349, -1.522601773, 0.363847985, 1.081531143, 0.0],
        [0.374178394, 0.597282997, -0.708894738, -0.026679622],
        [-0.835542191, -1.366415038, 1.522592186, 0.428017643, 1.081531093, 1.569802023],
    ),
    # seed 12, rig 119: three parallel axes (j1–j3), a zero end segment; ERIK 0.0842, best 0.0115
    (
        (
            [(-0.602141319, 0.684012192, -0.411768325), (0.0, 0.0, -1.0), (0.0, 0.0, -1.0)]
            + [(0.0, 0.0, -1.0), (0.0, 1.0, 0.0)],
            [(0.0, 0.832159456, 0.0), (-0.159523653, -0.871925863, -0.465348818), (0.0, 0.819245298, 0.0)]
            + [(-0.149376519, 0.139607707, -0.105310987), (0.0, 0.0, 0.0)],
            [(-1.983723074, 1.198313553), (-2.507723601, 2.507723601), (-math.pi, math.pi)]
            + [(-0.305159787, 0.305159787), (-1.481479713, 0.584042746)],
        ),
        [-1.975021506, 2.131187976, -0.348428717, -0.067345449, 0.574848693],
        [-0.337507537, -0.823792663, -0.140084435, -0.433394348],
        [1.18076543, 2.14193725, 0.96243401, -0.067343402, -1.289915754],
    ),
    # seed 13, rig 62: an unreachable target, asymmetric limits; ERIK 0.1345, best 0.0845
    (
        (
            [(0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (-0.810524444, 0.432243142, -0.395241688), (0.0, 0.0, 1.0)],
            [(0.0, 1.311366775, 0.0), (-0.685878646, 0.301488189, 0.638697214)]
            + [(0.0, 1.449318316, 0.0), (1.084063592, -0.1049861, -0.137252826)],
            [(-2.367164865, 2.367164865), (-2.414113452, 0.225919484), (-1.098540124, 1.756014936)]
            + [(-0.943124081, 0.943124081)],
        ),
        [1.890080206, -0.544408619, 1.113783159, 0.223161381],
        [0.522049525, -0.602642374, 0.415899707, 0.437394441],
        [-0.109988563, -2.243790061, -0.686389293, 0.943124081],
    ),
]


@pytest.mark.parametrize("case", range(len(RANDOM_CASES)))
def test_the_random_seeds_find_what_the_oracle_found(case: int) -> None:
    rig, psi, tau, witness = RANDOM_CASES[case]
    _finds_the_witness(erik.preset(rig) if isinstance(rig, str) else _rig(rig), psi, tau, witness)


def test_random_seeds_are_drawn_inside_the_limits_and_half_keep_the_bends() -> None:
    """``random_seed`` (erik/_erik_rescue.py): every joint inside its limits; with
    ``keep_bends`` each bender is ±ψ_k clamped and the twisters are drawn; the same
    draws for the same inputs; other inputs, other draws."""
    from erik._erik_base import make_scratch
    from erik._erik_rescue import random_seed

    sk = erik.preset("F")  # twisters 0 and 5, benders 1–4, limits ±π/2
    chain = erik.Solver(sk)._chain
    s = make_scratch(sk.n_joints)
    psi = np.array([0.3, -0.4, 0.5, -2.0, 0.0, 0.2])  # ψ_3 beyond its limit
    s.posture[:] = psi
    bends = np.clip(psi, sk.lower, sk.upper)[1:5]
    draws = []
    for i in range(16):
        for keep in (False, True):
            random_seed(chain, s, 0.25, i, keep)
            th = np.array(s.th)
            assert np.all(th >= sk.lower) and np.all(th <= sk.upper)
            if keep:
                assert np.allclose(np.abs(th[1:5]), np.abs(bends), atol=1e-12, rtol=0)
            draws.append(th)
            random_seed(chain, s, 0.25, i, keep)
            assert np.array_equal(np.array(s.th), th)
    uniform = np.array(draws[0::2])
    assert len({tuple(np.round(r, 9)) for r in uniform}) == 16
    # uniform draws spread over each range (16 draws: each joint's span beyond half its range)
    assert np.all(uniform.max(axis=0) - uniform.min(axis=0) > 0.5 * (sk.upper - sk.lower))
    signs = np.sign(np.array(draws[1::2])[:, 1:5])
    assert np.any(signs != signs[0])  # the benders' signs vary from seed to seed


#: A user's rig (a new-user trial, 2026-12-15): tilted axes, a zero-length segment, a
#: range that excludes 0 and one beyond π. Before the posture seed the default returned a
#: non-zero error for 90 of 150 postures given their own end orientation (up to 0.0013).
OWN_RIG = (
    [(0, 1, 0), (1, 0.2, 0.1), (0, 0, 1), (0.3, -0.7, 0.2)],
    [(0, 0.3, 0), (0.1, 0.5, -0.2), (0, 0, 0), (0.7, -0.1, 0.3)],
    [(-math.pi, math.pi), (-0.3, 1.7), (0.4, 1.2), (0.0, 1.5 * math.pi)],
)


@pytest.mark.parametrize("which", ["own", "random"])
def test_a_target_the_posture_already_faces_gives_the_posture_back(which: str) -> None:
    """τ = Ω(Ψ) with Ψ inside the limits: Ψ itself scores 0, so the refined result must
    score 0 too (the posture seed, docs/erik-algorithm.md), on a user's rig and on random
    rigs of ``erik.random_rig.random_rig``; judged with this file's FK and error."""
    rng = np.random.default_rng(21)
    rigs = [_rig(OWN_RIG)] if which == "own" else [random_rig(rng) for _ in range(12)]
    worst = 0.0
    for sk in rigs:
        psi = rng.uniform(sk.lower, sk.upper, (60 if which == "own" else 10, sk.n_joints))
        tau = np.array([_fk(sk, p)[0] for p in psi])
        got = np.array(erik.Solver(sk).solve_pairs(psi, tau).angles)
        for p, t, g in zip(psi, tau, got, strict=True):
            assert np.all(g >= sk.lower) and np.all(g <= sk.upper)
            worst = max(worst, _combined(sk, g, t, p))
    assert worst < 1e-9


def _full_turn_rig(lo: float) -> erik.Skeleton:
    """Three tilted full-turn joints [lo, lo + 2π] and a bender: one rig for every lo."""
    axes = [(0, 0, 1), (1, 0.3, 0), (0, 0.3, 1), (1, 0, 0)]
    segments = [(0, 1, 0), (0.3, 1, 0.2), (0.2, 0.5, 0), (0, 0.4, 0)]
    limits = [(lo, lo + 2 * math.pi)] * 3 + [(-1.0, 1.0)]
    return _rig((axes, segments, limits), f"turn{lo}")


@pytest.mark.parametrize("lo", [0.0, -2 * math.pi, 1.0])
def test_where_a_full_turn_range_starts_does_not_change_the_answer(lo: float) -> None:
    """A full-turn range [lo, lo + 2π] has no limit (its ends are one pose): the refined
    error must not depend on lo (step_into, docs/any-rig.md, "Full turns and the posture seed"). Before it, with
    lo = 0 44 of 300 pairs ended more than 1e-3 worse than with lo = −π; judged with this
    file's error on the same poses (angles mapped into each range by whole turns)."""
    rng = np.random.default_rng(9)
    tau = rng.normal(size=(150, 4))
    tau /= np.linalg.norm(tau, axis=1, keepdims=True)
    psi = rng.uniform(-math.pi, math.pi, (150, 4))
    psi[:, 3] = rng.uniform(-1, 1, 150)
    ref_sk, sk = _full_turn_rig(-math.pi), _full_turn_rig(lo)
    mapped = psi.copy()
    mapped[:, :3] = lo + np.mod(psi[:, :3] - lo, 2 * math.pi)
    ref = np.array(erik.Solver(ref_sk).solve_pairs(psi, tau).angles)
    got = np.array(erik.Solver(sk).solve_pairs(mapped, tau).angles)
    assert np.all(got >= sk.lower) and np.all(got <= sk.upper)
    e_ref = np.array([_combined(ref_sk, a, t, p) for a, t, p in zip(ref, tau, psi, strict=True)])
    e_got = np.array([_combined(sk, a, t, p) for a, t, p in zip(got, tau, mapped, strict=True)])
    assert np.mean(np.abs(e_got - e_ref) > 1e-3) <= 0.02
    assert abs(e_got.mean() - e_ref.mean()) <= 2e-4


#: A D sample (full turns, ±π) the sign seeds were added for: the refinement alone ended
#: more than 0.005 above the oracle's witness while it clamped at ±π. With step_into it
#: wraps there, and the refinement alone reaches the witness's basin.
WRAP_CASE = (
    [0.0, -1.562832, -2.669027, 2.908264, 0.0],
    [-0.086819, -0.467513, -0.56745, -0.672231],
    [-2.2145, -1.562832, 2.669027, -2.786597, -0.763353],
)


def test_on_full_turns_the_refinement_alone_crosses_the_seam() -> None:
    """WRAP_CASE with ``rescue=False``: within 0.005 of the oracle's witness, every angle
    inside its limits (this file's FK and error)."""
    sk = erik.preset("D")
    psi, tau, witness = (np.array(v, float) for v in WRAP_CASE)
    tau /= np.linalg.norm(tau)
    got = np.array(erik.Solver(sk, erik.Hyperparameters(rescue=False)).solve(tau, psi).angles)
    assert np.all(got >= sk.lower) and np.all(got <= sk.upper)
    assert _combined(sk, got, tau, psi) <= _combined(sk, witness, tau, psi) + 0.005


def _iiwa() -> erik.Skeleton:
    """A KUKA LBR iiwa 14 R820 as its URDF writes it (rtb-data's lbr_iiwa_14_r820.urdf,
    through erik's URDF reader): each bending joint has a zero-length segment and the
    twister after it carries the link's offset along its own axis."""
    d = math.radians
    axes = [(0, 0, 1), (0, 1, 0), (0, 0, 1), (0, -1, 0), (0, 0, 1), (0, 1, 0), (0, 0, 1)]
    segments = [(0, 0, 0.36), (0, 0, 0), (0, 0, 0.42), (0, 0, 0), (0, 0, 0.4), (0, 0, 0), (0, 0, 0.126)]
    limits = [(-d(170), d(170)), (-d(120), d(120))] * 3 + [(-d(175), d(175))]
    return _rig((axes, segments, limits), "iiwa")


def test_a_zero_length_benders_bend_counts_in_the_twister_below_it() -> None:
    """docs/conventions.md §2: on the iiwa the bends of joints a2, a4, a6 show only in the
    segments of a3, a5, a7; those count (and C-DH's joint 3 in joint 4's). On the paper's
    presets the mask is Algorithm 6's."""
    from erik.error_function import counted_joints

    sk = _iiwa()
    assert _counted(sk).tolist() == [False, False, True, False, True, False, True]
    assert counted_joints(sk).tolist() == [0, 0, 1, 0, 1, 0, 1]
    assert counted_joints(erik.preset("C-DH")).tolist() == [0, 1, 1, 0, 1]  # joint 3's bend, in 4's segment
    for name in "ABCDEFG":  # no zero-length segment: Algorithm 6's mask
        p = erik.preset(name)
        plain = ~p.is_twister & (np.linalg.norm(p.segments, axis=1) > 1e-12)
        assert np.array_equal(counted_joints(p).astype(bool), plain) and np.array_equal(_counted(p), plain)
    psi = np.radians([0, 30, 0, -40, 0, 20, 0])
    bent = np.radians([0, -99.8, 0, -40, 0, 20, 0])
    tau = _fk(sk, bent)[0]
    e = erik.score(sk, bent, target_wxyz=tau, posture_angles=psi)
    assert e.posture > 0.05 and abs(e.posture - _posture(sk, bent, psi)) < 1e-12


def test_on_the_iiwa_a_target_the_posture_faces_keeps_its_bends() -> None:
    """Before the iiwa's posture term counted anything, any orientation solution scored 0
    and the solver returned the pipeline's, bends changed (a2 30° → −99.8° in a user's
    warp). Now the result scores 0 with this file's error: every bend as Ψ's."""
    sk = _iiwa()
    rng = np.random.default_rng(4)
    psi = rng.uniform(sk.lower, sk.upper, (40, 7))
    tau = np.array([_fk(sk, p)[0] for p in psi])
    got = np.array(erik.Solver(sk).solve_pairs(psi, tau).angles)
    assert max(_combined(sk, g, t, p) for g, t, p in zip(got, tau, psi, strict=True)) < 1e-9


def test_a_posture_past_pi_on_a_full_turn_is_its_own_pose() -> None:
    """Two full-turn benders written as exactly [−π, π], Ψ's angles up to 0.8 rad past ±π
    (the same pose as one inside, as a library angle of 190° on a URDF continuous joint):
    τ = Ω(Ψ) must give error 0 — the seeds take Ψ by whole turns (posture_into), not
    clamped to another pose (a review: 72 of 100 non-zero before, up to 0.0045)."""
    axes = [(0, 0, 1), (1, 0.3, 0), (0, 0.3, 1), (1, 0, 0)]
    segments = [(0, 1, 0), (0.3, 1, 0.2), (0.2, 0.5, 0), (0, 0.4, 0)]
    limits = [(-math.pi, math.pi)] * 2 + [(-1.0, 1.0)] * 2
    sk = _rig((axes, segments, limits), "past_pi")
    rng = np.random.default_rng(3)
    psi = rng.uniform(sk.lower, sk.upper, (100, 4))
    psi[:, :2] = rng.uniform(math.pi - 0.8, math.pi + 0.8, (100, 2))
    tau = np.array([_fk(sk, p)[0] for p in psi])
    got = np.array(erik.Solver(sk).solve_pairs(psi, tau).angles)
    assert np.all(got >= sk.lower) and np.all(got <= sk.upper)
    assert max(_combined(sk, g, t, p) for g, t, p in zip(got, tau, psi, strict=True)) < 1e-9
