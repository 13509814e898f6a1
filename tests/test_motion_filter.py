"""The Nutty Motion Filter (paper §3.7, Eq. 23): bounds, position limits, character."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from erik.errors import ErikError
from erik.motion_filter import PRESETS, FilterParams, MotionFilter, filter_trajectory, get_preset, stabilizer

EPS = 1e-9


def _derivatives(x0, xs, rate):
    """Backward-difference velocity and acceleration of an output sequence (F, n)."""
    x = np.vstack([np.atleast_2d(x0), xs])
    v = np.diff(x, axis=0) * rate
    a = np.diff(np.vstack([np.zeros((1, x.shape[1])), v]), axis=0) * rate
    return v, a


@pytest.mark.parametrize("name", list(PRESETS))
@pytest.mark.parametrize("soft", [True, False])
def test_step_respects_velocity_and_acceleration_bounds_and_converges(name, soft):
    params = PRESETS[name].replace(soft_limits=soft)
    rate = 50.0
    lower, upper = np.array([-2.0, -1.0]), np.array([2.0, 3.0])
    x0 = np.array([0.0, 2.5])
    target = np.array([1.2, -0.8])  # a step in opposite directions on the two joints
    out = filter_trajectory(np.tile(target, (3000, 1)), lower, upper, params, rate, initial_rad=x0)
    v, a = _derivatives(x0, out, rate)
    assert np.abs(v).max() <= params.max_velocity * (1 + EPS)
    assert np.abs(a).max() <= params.max_acceleration * (1 + EPS)
    # it really moves at speed (the bound is used, not trivially satisfied by standing still)
    assert np.abs(v).max() > 0.5 * params.max_velocity
    np.testing.assert_allclose(out[-1], target, atol=2e-3)


def test_acceleration_bound_holds_at_high_rate_and_under_erratic_setpoints():
    rng = np.random.default_rng(0)
    params = get_preset("light snappy")
    rate = 400.0
    lower, upper = np.full(3, -1.5), np.full(3, 1.5)
    # a set-point that jumps every 0.1 s, sometimes beyond the limits
    jumps = rng.uniform(-2.5, 2.5, size=(40, 3))
    sp = np.repeat(jumps, 40, axis=0)
    out = filter_trajectory(sp, lower, upper, params, rate, initial_rad=np.zeros(3))
    v, a = _derivatives(np.zeros(3), out, rate)
    assert np.abs(v).max() <= params.max_velocity * (1 + EPS)
    assert np.abs(a).max() <= params.max_acceleration * (1 + EPS)
    assert np.all(out >= lower) and np.all(out <= upper)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    preset=st.sampled_from(sorted(PRESETS)),
    rate=st.sampled_from([20.0, 50.0, 120.0]),
    beta=st.sampled_from([0.5, 1.0, 3.0]),
    soft=st.booleans(),
)
def test_output_never_leaves_position_limits(seed, preset, rate, beta, soft):
    rng = np.random.default_rng(seed)
    n = 3
    lower = rng.uniform(-3.0, 0.0, n)
    upper = lower + rng.uniform(0.05, 3.0, n)
    params = PRESETS[preset].replace(beta=beta, soft_limits=soft)
    # random set-points, many far outside the limits, held for random spans
    values = rng.uniform(-6.0, 6.0, size=(30, n))
    spans = rng.integers(1, 25, size=30)
    sp = np.repeat(values, spans, axis=0)
    initial = rng.uniform(lower, upper)
    out = filter_trajectory(sp, lower, upper, params, rate, initial_rad=initial)
    assert np.all(out >= lower) and np.all(out <= upper)
    v, a = _derivatives(initial, out, rate)
    # the braking cap keeps even the approach to a limit inside the acceleration bound
    assert np.abs(a).max() <= params.max_acceleration * (1 + EPS)


def test_joint_pushed_against_limit_approaches_it_softly():
    f = MotionFilter([-0.5], [0.5], "Light Snappy", 100.0, [0.0])
    out = np.array([f.step([5.0])[0] for _ in range(1000)])
    assert out.max() <= 0.5
    assert np.all(np.diff(out) >= 0.0)  # no bounce off the limit
    assert out[-1] == pytest.approx(0.5, abs=1e-2)  # Ω: slows near the limit, gets close


def _settle_time(params, rate=50.0, tol=0.02):
    """Seconds until a 1 rad step stays within tol of the set-point."""
    out = filter_trajectory(np.ones((2000, 1)), [-2.0], [2.0], params, rate, initial_rad=[0.0])[:, 0]
    outside = np.flatnonzero(np.abs(out - 1.0) > tol)
    return (outside[-1] + 1) / rate if outside.size else 0.0


def test_character_parameters_change_the_response_measurably():
    base = FilterParams.from_degrees(65.0, 700.0, 100000.0, smoothness=0.93, responsiveness=0.92)
    t_base = _settle_time(base)
    t_more_responsive = _settle_time(base.replace(responsiveness=0.99))
    t_less_responsive = _settle_time(base.replace(responsiveness=0.5))
    t_less_smooth = _settle_time(base.replace(smoothness=0.6))
    assert t_more_responsive < 0.9 * t_base
    assert t_less_responsive > 1.1 * t_base
    assert abs(t_less_smooth - t_base) > 0.1 * t_base


def test_stabilizer_shape():
    v = np.array([-5.0, -0.1, 0.0, 0.1, 5.0])
    h = stabilizer(v, 0.93, 0.92)
    assert h[2] == 0.0
    assert np.all(np.sign(h) == np.sign(v))
    assert np.all(np.abs(h) < np.abs(v) + 1e-15)  # the gain is in [0, 1]
    np.testing.assert_allclose(h, -h[::-1])  # odd function
    # Eq. 23 written out for one value (deg/s, see module docstring)
    vd = 5.0 * 180 / math.pi
    expected = 5.0 * (math.tanh((vd / 0.08) ** 0.07 - math.pi) + 1) / 2
    assert h[-1] == pytest.approx(expected)


def test_step_and_reset_state():
    f = MotionFilter([-1, -1], [1, 1], "Fast Smooth", 50.0, [0.0, 0.0])
    for _ in range(10):
        f.step([0.8, -0.8])
    assert np.all(f.velocity[0] > 0) and np.all(f.velocity[1] < 0)
    f.reset([0.3, 2.0])
    np.testing.assert_array_equal(f.position, [0.3, 1.0])  # clamped into the limits
    np.testing.assert_array_equal(f.velocity, [0.0, 0.0])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(max_velocity=0.0, max_acceleration=1.0, max_jerk=1.0), "max_velocity"),
        (dict(max_velocity=1.0, max_acceleration=math.nan, max_jerk=1.0), "max_acceleration"),
        (dict(max_velocity=1.0, max_acceleration=1.0, max_jerk=1.0, smoothness=1.5), "smoothness"),
        (dict(max_velocity=1.0, max_acceleration=1.0, max_jerk=1.0, responsiveness=1.0), "responsiveness"),
        (dict(max_velocity=1.0, max_acceleration=1.0, max_jerk=1.0, beta=0.1), "beta"),
    ],
)
def test_bad_parameters_are_rejected(kwargs, match):
    with pytest.raises(ErikError, match=match):
        FilterParams(**kwargs)


def test_bad_inputs_are_rejected():
    with pytest.raises(ErikError, match="upper limit"):
        MotionFilter([0.0], [0.0])
    with pytest.raises(ErikError, match="preset"):
        MotionFilter([0.0], [1.0], "nope")
    f = MotionFilter([0.0, 0.0], [1.0, 1.0])
    with pytest.raises(ErikError, match="shape"):
        f.step([0.5])
    with pytest.raises(ErikError, match="finite"):
        f.step([0.5, math.inf])
    with pytest.raises(ErikError, match="rate_hz"):
        MotionFilter([0.0], [1.0], rate_hz=0)


def test_params_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        PRESETS["Fast Smooth"].max_velocity = 3.0
    assert PRESETS["Fast Smooth"].max_velocity == pytest.approx(math.radians(65.0))


def test_stopping_point_is_where_braking_ends():
    params = get_preset("Fast Smooth")
    f = MotionFilter([-3.0], [3.0], params, 100.0, [0.0])
    for _ in range(60):
        f.step([2.5])
    v = f.velocity[0]
    assert v > 0.5 * params.max_velocity
    stop = f.stopping_point()[0]
    assert stop == pytest.approx(f.position[0] + v * v / (2 * params.braking_fraction * params.max_acceleration))
    # holding that set-point: the joint slows down and stays near it, never runs past the limit
    out = np.array([f.step([stop])[0] for _ in range(300)])
    assert abs(out[-1] - stop) < 0.02
    assert np.ptp(out[-50:]) < 1e-3


def test_filter_trajectory_starts_at_the_first_setpoint():
    sp = np.tile([0.4, -0.2], (5, 1))
    out = filter_trajectory(sp, [-1, -1], [1, 1], "Heavy", 50.0)
    np.testing.assert_allclose(out, sp)


def test_per_joint_parameters():
    slow = FilterParams.from_degrees(20.0, 200.0, 10000.0)
    fast = FilterParams.from_degrees(120.0, 1200.0, 100000.0, soft_limits=False)
    rate = 100.0
    out = filter_trajectory(np.ones((400, 2)), [-2, -2], [2, 2], [slow, fast], rate, initial_rad=[0.0, 0.0])
    v, a = _derivatives([0.0, 0.0], out, rate)
    for k, p in enumerate((slow, fast)):
        assert np.abs(v[:, k]).max() <= p.max_velocity * (1 + EPS)
        assert np.abs(v[:, k]).max() > 0.5 * p.max_velocity
        assert np.abs(a[:, k]).max() <= p.max_acceleration * (1 + EPS)
    f = MotionFilter([-1, -1], [1, 1], ["Heavy", "Light Snappy"])
    assert f.params == (PRESETS["Heavy"], PRESETS["Light Snappy"])
    np.testing.assert_allclose(f.max_velocity, [PRESETS["Heavy"].max_velocity, PRESETS["Light Snappy"].max_velocity])
    with pytest.raises(ErikError, match="expected 2"):
        MotionFilter([-1, -1], [1, 1], [slow])
