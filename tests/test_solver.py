"""The ERIK solver: limits, zero warp, LALUT, extension switches, determinism, errors."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import erik
from erik import Hyperparameters, Joint, Skeleton, Solver, TargetError
from erik.evaluation.samples import orientation_cloud, posture_sweep
from erik.joint_model import build_joint_model, lalut_query, latitude
from erik.rotations import qaa, qrot

AXES = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (0.6, 0.8, 0.0), (0.0, 0.28, 0.96), (0.48, 0.6, 0.64)]


@st.composite
def skeletons(draw):
    n = draw(st.integers(2, 7))
    joints = []
    for i in range(n):
        axis = draw(st.sampled_from(AXES))
        seg = draw(st.sampled_from([(0, 1, 0), (0, 0.5, 0), (0, 0, 0), (0.3, 1, 0), (0, 2, 0.5)]))
        lo = draw(st.floats(-math.pi, 0.0))
        hi = draw(st.floats(0.0, math.pi))
        joints.append(Joint(f"j{i}", axis, seg, lo, hi))
    return Skeleton(tuple(joints), name="random")


def unit_quaternions(draw_floats):
    return draw_floats


quats = (
    st.lists(st.floats(-1, 1), min_size=4, max_size=4)
    .filter(lambda q: np.linalg.norm(q) > 0.1)
    .map(lambda q: list(np.asarray(q) / np.linalg.norm(q)))
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(sk=skeletons(), target=quats, data=st.data())
def test_every_solution_inside_every_limit(sk, target, data):
    posture = np.array(
        data.draw(st.lists(st.floats(-4.0, 4.0), min_size=len(sk), max_size=len(sk)))
    )  # also outside the limits
    r = Solver(sk).solve(target, posture)
    assert np.all(np.isfinite(r.angles))
    assert np.all(r.angles >= sk.lower) and np.all(r.angles <= sk.upper)
    assert 0.0 <= r.orientation_error <= 1.0 and 0.0 <= r.posture_error <= 1.0
    # the reported errors are the error function of the returned angles
    e = erik.score(sk, r.angles, target, posture, error_aggravation=Hyperparameters().error_aggravation)
    assert r.error == pytest.approx(e.combined, abs=1e-9)
    assert r.orientation_error == pytest.approx(e.orientation, abs=1e-9)


def test_batch_inside_limits_and_equal_to_single_solves(rng):
    sk = erik.preset("G")
    solver = Solver(sk)
    postures = rng.uniform(-2.5, 2.5, (6, len(sk)))
    targets = orientation_cloud(5)[::7]
    b = solver.solve_batch(postures, targets)
    assert b.angles.shape == (6, len(targets), len(sk)) and b.error.shape == (6, len(targets))
    assert np.all((b.angles >= sk.lower) & (b.angles <= sk.upper))
    for i, j in [(0, 0), (3, 5), (5, len(targets) - 1)]:
        r = solver.solve(targets[j], postures[i])
        np.testing.assert_array_equal(r.angles, b.angles[i, j])
        assert r.error == b.error[i, j] and r.iterations == b.iterations[i, j]


@pytest.mark.parametrize("name", ["C", "C-DH", "G", "D"])
def test_zero_warp_keeps_the_posture(name, rng):
    sk = erik.preset(name)
    solver = Solver(sk)
    for _ in range(25):
        posture = rng.uniform(sk.lower * 0.95, sk.upper * 0.95)
        target = erik.forward_kinematics(sk, posture).orientations[-1]
        r = solver.solve(target, posture)
        assert r.converged and r.iterations <= 1
        assert r.orientation_error < 1e-5
        assert r.posture_error < 1e-5
        # the shape is kept: every joint position matches the posture's (unit links)
        np.testing.assert_allclose(
            erik.forward_kinematics(sk, r.angles).positions,
            erik.forward_kinematics(sk, posture).positions,
            atol=1e-3 * sk.segments.max(),
        )


@pytest.mark.parametrize("name", ["C", "D", "C-DH"])
def test_lalut_returns_the_angle(name):
    sk = erik.preset(name)
    jm = build_joint_model(sk, math.pi / 360)
    for k in range(len(sk)):
        if sk.is_twister[k]:
            continue
        for a in np.linspace(sk.lower[k] * 0.999, sk.upper[k] * 0.999, 41):
            u = qrot(qaa(tuple(sk.axes[k]), float(a)), tuple(jm.s_dir[k]))
            lam = latitude(u, tuple(jm.p_dir[k]), tuple(jm.poa[k]))
            got = lalut_query(jm.lut_lat, jm.lut_ang, jm.lut_len, k, lam)
            # interpolation error stays below the table step (π/360 ≈ 0.0087 rad)
            assert got == pytest.approx(a, abs=0.0088), (k, a)


def test_lalut_clamps_latitudes_beyond_the_table():
    # a joint that can only bend one way: the other hemisphere falls back to the nearest edge
    sk = Skeleton((Joint("r", (0, 1, 0), (0, 1, 0)), Joint("p", (1, 0, 0), (0, 1, 0), 0.0, math.pi / 3)))
    jm = build_joint_model(sk)
    assert jm.lut_len[1, 1] <= 1  # (almost) nothing in the negative hemisphere
    assert lalut_query(jm.lut_lat, jm.lut_ang, jm.lut_len, 1, 0.01) == pytest.approx(math.pi / 3)  # south: clamp
    assert lalut_query(jm.lut_lat, jm.lut_ang, jm.lut_len, 1, -0.99) == pytest.approx(0.0, abs=1e-9)


def _first_difference(hp_on, hp_off, sk, postures, targets):
    a = Solver(sk, hp_on).solve_batch(postures, targets)
    b = Solver(sk, hp_off).solve_batch(postures, targets)
    return a, b


def test_symmetric_endpoint_switch():
    sk = erik.preset("C")
    posture = np.radians([0, 30, -20, 10, 0])
    end = erik.forward_kinematics(sk, posture).orientations[-1]
    aim = qrot(tuple(end), (0.0, 1.0, 0.0))
    flipped = np.array(erik.rotations.qmul(qaa(aim, math.pi), tuple(end)))  # same aim, rolled by π
    on = Solver(sk, Hyperparameters(symmetric_endpoint=True)).solve(flipped, posture)
    off = Solver(sk, Hyperparameters(symmetric_endpoint=False)).solve(flipped, posture)
    assert on.orientation_error < 1e-6 and on.posture_error < 1e-6  # the flipped end counts as reached
    assert off.orientation_error > 0.01 or off.posture_error > 0.01 or not np.allclose(on.angles, off.angles)
    assert erik.score(sk, posture, flipped, posture, symmetric_endpoint=False).orientation > 0.5


def test_avoid_edges_switch():
    sk = erik.preset("C")
    posture = np.array([0.0, math.pi / 2, -math.pi / 2, 0.3, 0.0])  # two joints on their limits
    target = erik.forward_kinematics(sk, posture).orientations[-1]
    # the paper's pipeline (the refinement after it may move a joint back onto its limit when
    # that lowers the combined error: the extension is a pipeline step, tested as such)
    on = Solver(sk, Hyperparameters(avoid_edges=True, posture_refinement=False)).solve(target, posture)
    off = Solver(sk, Hyperparameters(avoid_edges=False, posture_refinement=False)).solve(target, posture)
    np.testing.assert_allclose(off.angles, posture, atol=1e-6)  # exact without the extension
    assert abs(on.angles[1]) < math.pi / 2 - 1e-4 and abs(on.angles[2]) < math.pi / 2 - 1e-4  # stepped off the edges


def _hard_cases():
    sk = erik.preset("A")  # one pitch joint ±90°: most targets below the horizon are unreachable
    return sk, posture_sweep(sk, 5), orientation_cloud(7)


def test_nonconv_ccd_trick_switch():
    sk, P, T = _hard_cases()
    on = Solver(sk, Hyperparameters(nonconv_ccd_trick=True)).solve_batch(P, T)
    off = Solver(sk, Hyperparameters(nonconv_ccd_trick=False)).solve_batch(P, T)
    assert not np.array_equal(on.angles, off.angles)
    assert on.error.mean() <= off.error.mean()  # best-solution tracking: the trick can only help


def test_nonconv_offset_trick_switch():
    sk, P, T = _hard_cases()
    on = Solver(sk, Hyperparameters(nonconv_offset_trick=True)).solve_batch(P, T)
    off = Solver(sk, Hyperparameters(nonconv_offset_trick=False)).solve_batch(P, T)
    assert not np.array_equal(on.angles, off.angles)
    assert on.iterations.sum() > off.iterations.sum()  # the trick buys extra iterations


def test_deterministic_run_after_run():
    sk = erik.preset("C")
    P, T = posture_sweep(sk, 3), orientation_cloud(5)
    a = Solver(sk).solve_batch(P, T)
    b = Solver(sk).solve_batch(P, T)
    np.testing.assert_array_equal(a.angles, b.angles)
    np.testing.assert_array_equal(a.error, b.error)
    np.testing.assert_array_equal(a.iterations, b.iterations)


def test_warm_start_never_worse_than_previous():
    sk = erik.preset("C")
    s = Solver(sk)
    posture = np.radians([0, 40, 30, -20, 0])
    t = orientation_cloud(5)[17]
    first = s.solve(t, posture)
    again = s.solve(t, posture, previous=first.angles)
    assert again.error <= first.error + 1e-12


@pytest.mark.parametrize(
    "target, message",
    [
        ([1, 0, 0], "4 components"),
        ([float("nan"), 0, 0, 1], "NaN"),
        ([2, 0, 0, 0], "unit length"),
        ("abc", "real numbers, got text"),
        ([[1, 0], [0, 0]], r"shape \(2, 2\)"),
    ],
)
def test_bad_targets(target, message):
    with pytest.raises(TargetError, match=message):
        Solver(erik.preset("C")).solve(target, np.zeros(5))


def test_bad_postures_and_batches():
    s = Solver(erik.preset("C"))
    with pytest.raises(TargetError, match="expected 5 joint angles"):
        s.solve([1, 0, 0, 0], np.zeros(4))
    with pytest.raises(TargetError, match="NaN"):
        s.solve([1, 0, 0, 0], [0, 0, float("nan"), 0, 0])
    with pytest.raises(TargetError, match="row 1"):
        s.solve_batch(np.zeros((2, 5)), [[1, 0, 0, 0], [0, 0, 0, 0]])
    with pytest.raises(erik.SolverError, match="unknown hyperparameter"):
        Hyperparameters().replace(bogus=1)
    # the constructor names the same error, not Python's TypeError
    with pytest.raises(erik.SolverError, match=r"unknown hyperparameter\(s\) \['thresh'\]; known: \[.*'threshold'"):
        Hyperparameters(thresh=0.04)
    with pytest.raises(erik.SolverError, match="given both by position and by name"):
        Hyperparameters(1.0, orientation_weight=1.0)
    with pytest.raises(erik.SolverError, match="at most 18 values by position"):
        Hyperparameters(*([1.0] * 19))
    assert Hyperparameters(1.0, 0.3).posture_weight == 0.3
    with pytest.raises(erik.SolverError, match="max_iterations"):
        Hyperparameters(max_iterations=0)


def test_registry_knows_erik():
    sk = erik.preset("C")
    s = erik.registry.get("erik", sk)
    assert isinstance(s, Solver)
    with pytest.raises(erik.SolverError, match="unknown solver 'nope'"):
        erik.registry.get("nope", sk)


def test_chain_without_end_twister_reaches_reachable_orientations(rng):
    # outside the paper's skeletons (all end in a twister): the end roll must come from
    # the other joints (orientation CCD in the non-convergence trick)
    ax = {"X": (1, 0, 0), "Y": (0, 1, 0), "Z": (0, 0, 1)}
    sk = Skeleton(tuple(Joint(f"j{i}", ax[a], (0, 1, 0), -math.pi / 2, math.pi / 2) for i, a in enumerate("YXZXZ")))
    assert not sk.is_twister[-1]
    P = rng.uniform(-1.2, 1.2, (20, 5))
    T = np.array([erik.forward_kinematics(sk, rng.uniform(-1.5, 1.5, 5)).orientations[-1] for _ in range(30)])
    b = Solver(sk).solve_batch(P, T)
    assert b.converged.mean() >= 0.8
    assert b.orientation_error.mean() < 0.01
