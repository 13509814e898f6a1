"""erik.sequence: one warm-started loop (solve_sequence) and its stepper, and the filter report.

Judged with maths written here: the jumps, the deviations and the filtered orientation
errors are recomputed from the angles with this file's own forward kinematics.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from independent_maths import end_orientation as _end_orientation
from independent_maths import qaa as _qaa
from independent_maths import qmul as _qmul

import erik
from erik.motion_filter import filter_trajectory
from erik.sequence import FilterSpec, SequenceError, Stepper, filter_report, solve_sequence


def _track(F: int, seed: int, step_deg: float = 1.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = np.array([1.0, 0.0, 0.0, 0.0])
    out = []
    for _ in range(F):
        q = _qmul(_qaa(rng.normal(size=3), math.radians(step_deg)), q)
        q /= np.linalg.norm(q)
        out.append(q)
    return np.array(out)


@pytest.fixture(scope="module")
def solver():
    return erik.Solver(erik.preset("C"))


def test_stepper_scrubbing_forward_equals_solve_sequence_bit_for_bit(solver):
    tq = _track(80, 1)
    postures = np.tile(np.radians([10.0, -5.0, 20.0, 0.0, 5.0]), (80, 1))
    for spec in (None, FilterSpec("Fast Smooth", 50.0), FilterSpec("Heavy", 24.0)):
        seq = solve_sequence(solver, tq, postures, filter=spec)
        st = Stepper(solver, spec)
        for i in range(80):
            f = st.step(tq[i], postures[i])
            assert f.index == i
            assert np.array_equal(f.angles, seq.angles[i])
            assert f.jump_rad == seq.jump_rad[i]
            assert f.error == seq.error[i] and f.status == seq.status[i]
            if spec is not None:
                assert np.array_equal(f.filtered, seq.filtered[i])
                assert f.filtered_error == seq.report.error[i]
                assert f.deviation_deg == seq.report.deviation_deg[i]
        # reset: the same again from the start
        st.reset()
        assert st.previous is None and st.frames == 0
        again = [st.step(tq[i], postures[i]) for i in range(5)]
        assert all(np.array_equal(a.output, seq.output[i]) for i, a in enumerate(again))


def test_solve_sequence_warm_starts_from_the_previous_solution(solver):
    tq = _track(30, 2)
    seq = solve_sequence(solver, tq, np.zeros(5))
    # the same loop written here: each solve given the previous frame's solution
    prev = None
    for i in range(30):
        r = solver.solve(tq[i], np.zeros(5), previous=prev)
        assert np.array_equal(r.angles, seq.angles[i])
        prev = np.array(r.angles)
    jumps = np.r_[0.0, np.abs(np.diff(seq.angles, axis=0)).max(axis=1)]
    assert np.array_equal(jumps, seq.jump_rad)
    assert seq.jumps_over(20.0) == int((jumps > math.radians(20.0)).sum())
    assert seq.filtered is None and seq.report is None and seq.warnings == ()
    assert np.array_equal(seq.output, seq.angles)
    assert not seq.angles.flags.writeable and len(seq) == 30


def test_previous_is_the_first_frames_warm_start_and_jump_reference(solver):
    tq = _track(5, 3)
    prev = np.radians([5.0, 5.0, 5.0, 5.0, 5.0])
    seq = solve_sequence(solver, tq, np.zeros(5), previous=prev)
    r0 = solver.solve(tq[0], np.zeros(5), previous=prev)
    assert np.array_equal(seq.angles[0], r0.angles)
    assert seq.jump_rad[0] == np.abs(r0.angles - prev).max()


def test_filtered_angles_equal_filter_trajectory_of_the_solutions(solver):
    tq = _track(120, 4, step_deg=3.0)
    sk = solver.skeleton
    seq = solve_sequence(solver, tq, np.zeros(5), filter=FilterSpec("Fast Smooth", 50.0))
    assert np.array_equal(seq.filtered, filter_trajectory(seq.angles, sk.lower, sk.upper, "Fast Smooth", 50.0))


def test_filter_report_measures_deviation_and_filtered_errors_independently():
    hp = erik.Hyperparameters(symmetric_endpoint=False)
    solver = erik.Solver(erik.preset("C"), hp)
    tq = _track(150, 5, step_deg=4.0)  # fast: the heavy filter lags behind
    seq = solve_sequence(solver, tq, np.zeros(5), filter=FilterSpec("Heavy", 50.0))
    rep = seq.report
    dev = np.degrees(np.abs(seq.filtered - seq.angles).max(axis=1))
    assert np.allclose(rep.deviation_deg, dev, rtol=0, atol=1e-12)
    assert rep.deviation_mean_deg == pytest.approx(dev.mean()) and rep.deviation_max_deg == pytest.approx(dev.max())
    assert rep.deviation_max_deg > 5.0
    # the filtered orientation error with FK written here (Eq. 20, no symmetric end-point)
    for f in range(0, 150, 7):
        om = _end_orientation(solver.skeleton, seq.filtered[f])
        z = min(np.linalg.norm(tq[f] - om), np.linalg.norm(tq[f] + om)) / math.sqrt(2)
        assert rep.orientation_error[f] == pytest.approx(z, abs=1e-9)
    assert np.array_equal(rep.over_threshold, rep.error > hp.threshold)
    assert rep.frames_over_threshold > 0
    assert len(seq.warnings) == 1 and "\n" not in seq.warnings[0]
    assert f"{rep.frames_over_threshold} of 150 filtered frames exceed the error threshold 0.04" in seq.warnings[0]
    assert "deviate from the solutions" in rep.summary()
    # the same report from the arrays, for callers that filter on their own
    again = filter_report(solver.skeleton, tq, np.zeros(5), seq.angles, seq.filtered, hyperparameters=hp)
    assert np.array_equal(again.error, rep.error) and np.array_equal(again.deviation_deg, rep.deviation_deg)
    assert again.warnings == rep.warnings


def test_a_gentle_track_through_the_filter_has_no_warnings(solver):
    tq = np.tile([1.0, 0.0, 0.0, 0.0], (40, 1))
    seq = solve_sequence(solver, tq, np.zeros(5), filter=FilterSpec("Fast Smooth", 50.0))
    assert seq.warnings == () and seq.report.frames_over_threshold == 0
    assert seq.report.deviation_max_deg == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda s: solve_sequence(s, np.zeros((3, 3)), np.zeros(5)), r"targets: expected shape \(F, 4\)"),
        (lambda s: solve_sequence(s, np.tile([1.0, 0, 0, 0], (3, 1)), np.zeros((2, 5))), r"postures: expected shape"),
        (
            lambda s: solve_sequence(s, np.tile([1.0, 0, 0, 0], (3, 1)), np.full(5, np.nan)),
            r"postures: frame 0 has NaN",
        ),
        (lambda s: solve_sequence(s, [[1.0, 0, 0, 0], [np.nan, 0, 0, 0]], np.zeros(5)), r"^frame 1: "),
        (lambda s: Stepper(s, filter="Heavy"), r"filter must be erik.sequence.FilterSpec"),
        (lambda s: Stepper(s, FilterSpec("Wobbly")), r"filter: unknown motion-filter preset 'Wobbly'"),
        (lambda s: FilterSpec("Heavy", 0.0), r"rate_hz must be a finite number of frames per second > 0"),
        (lambda s: Stepper(s, previous=np.zeros(4)), r"previous: expected shape \(5,\)"),
        (lambda s: Stepper(object()), r"Stepper needs a solver"),
    ],
)
def test_refusals_are_one_line_sequence_errors(solver, call, message):
    with pytest.raises(SequenceError, match=message) as exc:
        call(solver)
    assert "\n" not in str(exc.value)
    assert isinstance(exc.value, erik.ErikError)


def test_filter_report_refuses_mismatched_shapes(solver):
    sk = solver.skeleton
    with pytest.raises(SequenceError, match=r"filtered angles: expected shape \(3, 5\)"):
        filter_report(sk, np.tile([1.0, 0, 0, 0], (3, 1)), np.zeros(5), np.zeros((3, 5)), np.zeros((2, 5)))
    with pytest.raises(SequenceError, match=r"targets: expected shape \(3, 4\)"):
        filter_report(sk, np.zeros((2, 4)), np.zeros(5), np.zeros((3, 5)), np.zeros((3, 5)))


def _tip_and_aim(sk, th):
    """Tip (Superpoint) and aim direction with FK written here (docs/conventions.md §1)."""
    q = np.array([1.0, 0.0, 0.0, 0.0])
    p = np.zeros(3)
    for k in range(sk.n_joints):
        q = _qmul(q, _qaa(sk.axes[k], th[k]))
        seg = sk.segments[k]
        v = np.concatenate([[0.0], seg])
        qc = q * np.array([1.0, -1.0, -1.0, -1.0])
        p = p + _qmul(_qmul(q, v), qc)[1:]
    a = np.concatenate([[0.0], sk.segments[-1] / np.linalg.norm(sk.segments[-1])])
    return p, _qmul(_qmul(q, a), q * np.array([1.0, -1.0, -1.0, -1.0]))[1:]


def test_points_to_look_at_go_through_the_same_loop(solver):
    from erik.sequence import LookAtSpec

    sk = solver.skeleton
    t = np.linspace(0.0, 1.0, 25)
    pts = np.stack([2.0 * np.cos(2 * t), 4.0 + 0.5 * t, 2.0 * np.sin(2 * t)], axis=1)  # a slow arc
    spec = LookAtSpec(sk)
    seq = solve_sequence(solver, pts, np.zeros(5), look_at=spec, filter=FilterSpec("Fast Smooth", 25.0))
    st = Stepper(solver, FilterSpec("Fast Smooth", 25.0), look_at=spec)
    for i in range(len(pts)):
        f = st.step_point(pts[i], np.zeros(5))
        assert np.array_equal(f.angles, seq.angles[i]) and np.array_equal(f.filtered, seq.filtered[i])
        assert f.look_at.status == seq.look_at[i].status
        tip, aim = _tip_and_aim(sk, seq.angles[i])
        d = pts[i] - tip
        assert math.degrees(math.atan2(np.linalg.norm(np.cross(aim, d)), aim @ d)) <= 0.1
    assert seq.aim_error_deg.max() <= 0.1
    assert not any(w.startswith("look-at") for w in seq.warnings)
    assert seq.jump_rad.max() < math.radians(20.0)


def test_frames_that_miss_their_point_are_warned_about():
    from erik.sequence import LookAtSpec

    joints = tuple(erik.Joint(f"j{k}", (1.0, 0, 0), (0, 1.0, 0), math.radians(-10), math.radians(10)) for k in range(3))
    sk = erik.Skeleton(joints, name="stiff")
    seq = solve_sequence(erik.Solver(sk), [[0.0, 5.0, 0.5], [0.0, -5.0, 0.0]], np.zeros(3), look_at=LookAtSpec(sk))
    assert [r.status for r in seq.look_at] == ["aimed", "unreachable"]
    assert len(seq.warnings) == 1 and seq.warnings[0].startswith(
        "look-at: 1 of 2 frames do not aim through their point"
    )
    assert "\n" not in seq.warnings[0]


def test_points_need_a_look_at_spec(solver):
    with pytest.raises(SequenceError, match=r"step_point needs Stepper\(..., look_at="):
        Stepper(solver).step_point([0.0, 3.0, 1.0], np.zeros(5))
    with pytest.raises(SequenceError, match="up directions are for points to look at"):
        solve_sequence(solver, np.tile([1.0, 0, 0, 0], (2, 1)), np.zeros(5), up=[0.0, 1.0, 0.0])
    with pytest.raises(SequenceError, match=r"targets: expected shape \(F, 3\) of points"):
        from erik.sequence import LookAtSpec

        solve_sequence(solver, np.tile([1.0, 0, 0, 0], (2, 1)), np.zeros(5), look_at=LookAtSpec(solver.skeleton))


def test_a_fixed_joint_passes_the_filter_unchanged():
    joints = (
        erik.Joint("a", (0.0, 1.0, 0.0), (0.0, 1.0, 0.0), -2.0, 2.0),
        erik.Joint("fixed", (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), 0.3, 0.3),
        erik.Joint("b", (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), -2.0, 2.0),
    )
    sk = erik.Skeleton(joints, name="with a fixed joint")
    solver = erik.Solver(sk)
    tq = _track(30, 6)
    seq = solve_sequence(solver, tq, np.zeros(3), filter=FilterSpec(["Heavy", "Heavy", "Fast Smooth"], 50.0))
    assert np.all(seq.filtered[:, 1] == 0.3)
    moving = filter_trajectory(seq.angles[:, [0, 2]], [-2.0, -2.0], [2.0, 2.0], ["Heavy", "Fast Smooth"], 50.0)
    assert np.array_equal(seq.filtered[:, [0, 2]], moving)


def test_literal_orientation_error_and_half_turn_per_frame(solver):
    tq = _track(40, 7, step_deg=5.0)
    seq = solve_sequence(solver, tq, np.zeros(5))
    assert seq.literal_orientation_error.shape == (40,) and seq.half_turn_used.dtype == bool
    for f in range(40):
        om = _end_orientation(solver.skeleton, seq.angles[f])
        z = min(np.linalg.norm(tq[f] - om), np.linalg.norm(tq[f] + om)) / math.sqrt(2)  # Eq. 20, literal
        assert seq.literal_orientation_error[f] == pytest.approx(z, abs=1e-9)
        if not seq.half_turn_used[f]:
            assert seq.literal_orientation_error[f] == pytest.approx(seq.orientation_error[f], abs=1e-12)


def test_rewind_replaces_the_last_frame_like_live_re_solving_it(solver):
    tq = _track(12, 8)
    other = _track(12, 9)
    spec = FilterSpec("Fast Smooth", 50.0)
    seq = solve_sequence(solver, tq, np.zeros(5), filter=spec)
    st = Stepper(solver, spec)
    for i in range(12):
        st.step(other[i], np.zeros(5))  # the user drags the target somewhere else first ...
        st.rewind()  # ... then back: the frame is replaced, not added
        f = st.step(tq[i], np.zeros(5))
        assert f.index == i and np.array_equal(f.output, seq.output[i]) and f.jump_rad == seq.jump_rad[i]
    st.rewind()
    with pytest.raises(SequenceError, match=r"rewind: no step to undo \(one level only"):
        st.rewind()
    st.reset()
    with pytest.raises(SequenceError, match="rewind: no step to undo"):
        st.rewind()
