"""Frames in sequence: Bake = ``erik.sequence.solve_sequence``, Live = an ``erik.sequence.Stepper``.

Issue 14 items 2 and 5, docs/blender.md ("Live, Bake and the filter report"),
docs/motion.md. The add-on has no warm-start or filter loop of its own: Bake gathers each
frame's target and posture (``engine.frame_problem``) and hands the whole range to
``solve_sequence`` with the panel's motion filter (paper §3.7, Eq. 23) at the scene's
frame rate; Live steps a ``Stepper`` with the same solver and filter (``live.py``), so
scrubbing forward from a frame gives Bake's poses from that frame, bit for bit.

Converged, honestly: with the symmetric end-point off (a user's rig, paper §3.9) a frame
counts as converged only when the solver says so *and* the literal orientation error —
the tip against the target itself, not rolled half a turn — is within the threshold
(``honest_converged``). Angles [rad]; deviations in degrees (for people).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import bpy
import numpy as np

from erik._types import BoolArray, FloatArray, IntArray
from erik.error_function import score
from erik.errors import ErikError
from erik.result import Result
from erik.sequence import FilterSpec, FrameResult, SequenceResult, solve_sequence

from . import actions, engine, rigmap, state

#: How many over-threshold frame numbers a report lists before "…".
SHOWN_FRAMES = 8


def scene_fps(scene: bpy.types.Scene) -> float:
    """The scene's frame rate [Hz] (``render.fps / render.fps_base``)."""
    return float(scene.render.fps) / float(scene.render.fps_base)


def filter_spec(settings: Any, scene: bpy.types.Scene) -> FilterSpec | None:
    """The panel's motion filter at the scene's frame rate, or None ("None" in the panel).

    The same spec for Live and Bake, so the two step the same filter (docs/motion.md).
    """
    if settings.filter_preset == "NONE":
        return None
    return FilterSpec(str(settings.filter_preset), scene_fps(scene))


def literal_orientation_error(
    su: engine.Setup, result: Result, target_wxyz: FloatArray, posture_rad: FloatArray
) -> float:
    """Z(τ, Ω_EE) of ``result.angles`` against the literal target, without the §3.9 half-turn.

    The solver's own figure (``Result.literal_orientation_error``) when it reports one,
    else scored here with the symmetric end-point off (``erik.error_function.score``).
    """
    lit = float(getattr(result, "literal_orientation_error", math.nan))
    if math.isfinite(lit):
        return lit
    sk = su.rig_map.skeleton
    hp = su.solver.hyperparameters
    e = score(sk, result.angles, target_wxyz, posture_rad, hyperparameters=hp, symmetric_endpoint=False)
    return float(e.orientation)


def honest_converged(su: engine.Setup, result: Result, target_wxyz: FloatArray, posture_rad: FloatArray) -> bool:
    """``result.converged``, and with the symmetric end-point off also the literal
    orientation error within the threshold: never "converged" with the tip rolled 180°."""
    if not result.converged:
        return False
    hp = su.solver.hyperparameters
    if hp.symmetric_endpoint:
        return True  # declared symmetric (a lamp head, an eye): the half-turn counts as reached
    return literal_orientation_error(su, result, target_wxyz, posture_rad) <= hp.threshold


def shown_converged(converged: bool, frame: FrameResult | None) -> bool:
    """Whether the pose *shown* meets the threshold: the solution converged (honestly) and,
    when filtered, the filtered pose's error (Eq. 19, the solver's switches) is within it too."""
    return converged and (frame is None or not frame.over_threshold)


def status_line(converged: bool, frame: FrameResult | None, result: Result, note: str = "") -> str:
    """The panel's one line for the pose shown: its error, converged or not (``shown_converged``),
    and with a filter how far the filtered pose is from the solution."""
    ok = shown_converged(converged, frame)
    filtered = frame is not None and frame.filtered is not None
    err = frame.filtered_error if frame is not None and frame.filtered is not None else result.error
    text = f"error {err:.4f} ({'converged' if ok else 'not converged'})"
    if filtered:
        assert frame is not None
        text += f"; filtered pose, {frame.deviation_deg:.2f}° off the solution (solution error {result.error:.4f})"
    return text + note


@dataclass
class RangeSolution:
    """A frame range solved by ``erik.sequence.solve_sequence`` (warm-started, optionally filtered).

    Attributes:
        names: Chain bone names, root to tip.
        rig_map: The chain's rig map.
        frames: Scene frame numbers, shape (F,), int.
        times_s: Seconds from the first frame, shape (F,) [s].
        angles_rad: The poses to key or write, shape (F, n) [rad] (after the motion filter).
        raw_angles_rad: The solver's solutions, shape (F, n) [rad].
        errors: Combined error of the solutions, shape (F,).
        converged: ``honest_converged`` per frame, shape (F,), bool.
        targets_wxyz: The solver's targets τ, shape (F, 4); postures_rad: Ψ, shape (F, n) [rad].
        sequence: ``solve_sequence``'s result (its ``report`` when filtered).
        filter: The filter spec used, or None.
    """

    names: list[str]
    rig_map: rigmap.RigMap
    frames: IntArray
    times_s: FloatArray
    angles_rad: FloatArray
    raw_angles_rad: FloatArray
    errors: FloatArray
    converged: BoolArray
    targets_wxyz: FloatArray
    postures_rad: FloatArray
    sequence: SequenceResult
    filter: FilterSpec | None


def solve_range(
    context: bpy.types.Context,
    settings: Any,
    frame_start: int,
    frame_end: int,
    progress: Callable[[int, int], None] | None = None,
) -> RangeSolution:
    """Solve every frame of ``[frame_start, frame_end]`` with ``erik.sequence.solve_sequence``.

    The scene is stepped through the range (Live suspended) to read each frame's target
    and posture; then the one sequence loop solves them in order, each warm-started from
    the previous frame's solution, and filters the solutions with the panel's preset at
    the scene's frame rate (``filter_spec``).

    Raises:
        ErikError: an empty range, or the chain / target / posture problem of a frame.
    """
    if frame_end < frame_start:
        raise ErikError(f"frame range is empty: start {frame_start} > end {frame_end}")
    scene = context.scene
    su = engine.setup(settings)
    frames = np.arange(frame_start, frame_end + 1)
    F, n = len(frames), len(su.names)
    targets = np.zeros((F, 4))
    postures = np.zeros((F, n))
    original = scene.frame_current
    with state.live_suspended():
        try:
            for i, f in enumerate(frames):
                scene.frame_set(int(f))
                problem = engine.frame_problem(settings, su, context.evaluated_depsgraph_get(), float(f))
                targets[i] = problem.target_wxyz
                postures[i] = problem.posture_rad
                if progress is not None:
                    progress(i + 1, F)
        finally:
            scene.frame_set(original)
    spec = filter_spec(settings, scene)
    seq = solve_sequence(su.solver, targets, postures, filter=spec)
    conv = np.array([honest_converged(su, seq.results[i], targets[i], postures[i]) for i in range(F)], dtype=bool)
    fps = scene_fps(scene)
    return RangeSolution(
        su.names,
        su.rig_map,
        frames,
        (frames - frames[0]) / fps,
        np.array(seq.output),
        np.array(seq.angles),
        np.array(seq.error),
        conv,
        targets,
        postures,
        seq,
        spec,
    )


@dataclass(frozen=True)
class BakeSummary:
    """What the last Bake did, for the panel (``state.STATE.bake``).

    Attributes:
        action: The baked action's name.
        frames: Frames baked; not_converged: of them, solutions not converged (honestly).
        filter: The preset's name, or "" without a filter.
        deviation_mean_deg, deviation_max_deg: Filtered vs solved [deg] (0 without a filter).
        frames_over: Scene frame numbers whose filtered pose's error exceeds the threshold.
        threshold: The error threshold.
        message: The operator's report line.
    """

    action: str
    frames: int
    not_converged: int
    filter: str
    deviation_mean_deg: float
    deviation_max_deg: float
    frames_over: tuple[int, ...]
    threshold: float
    message: str


def frame_list(frames: Sequence[int]) -> str:
    """``"10, 11, 12, … (15 frames)"``: the first ``SHOWN_FRAMES`` frame numbers of a report."""
    shown = ", ".join(str(f) for f in frames[:SHOWN_FRAMES])
    return shown + (f", … ({len(frames)} frames)" if len(frames) > SHOWN_FRAMES else "")


def filter_text(sol: RangeSolution, threshold: float) -> tuple[str, float, float, tuple[int, ...]]:
    """The filter's part of a report: ``(text, deviation mean [deg], max [deg], frames over)``.

    The text names the preset, the deviation of the filtered poses from the solutions
    (mean and max over the frames of ``max_k |θ̃_k − θ_k|``, degrees; ``erik.sequence_report``)
    and the scene frames whose filtered error (Eq. 19) exceeds the threshold.
    """
    rep = sol.sequence.report
    if rep is None or sol.filter is None:
        return "no motion filter (the solutions are keyed)", 0.0, 0.0, ()
    F = len(sol.frames)
    mean, mx = rep.deviation_mean_deg, rep.deviation_max_deg
    over = tuple(int(sol.frames[i]) for i in np.flatnonzero(rep.over_threshold))
    text = (
        f"motion filter {str(sol.filter.params)!r}: filtered poses deviate from the solutions by {mean:.2f}° mean, "
        f"{mx:.2f}° max; {len(over)} of {F} filtered frames exceed the error threshold {threshold:g}"
    )
    if over:
        text += f" (frames {frame_list(over)})"
    return text, mean, mx, over


def bake_summary(sol: RangeSolution, action_name: str, threshold: float) -> BakeSummary:
    """The Bake's report: frames, non-converged solutions, the filter's deviation (mean and
    max, degrees, filtered vs solved) and the frames whose filtered error exceeds the threshold."""
    F = len(sol.frames)
    bad = int((~sol.converged).sum())
    text = f"baked {F} frames × {len(sol.names)} bones into action {action_name!r}"
    if bad:
        text += f"; {bad} frames did not converge"
    ftext, mean, mx, over = filter_text(sol, threshold)
    name = "" if sol.filter is None else str(sol.filter.params)
    return BakeSummary(action_name, F, bad, name, mean, mx, over, float(threshold), f"{text}; {ftext}")


def bake_record(sol: RangeSolution) -> actions.BakeRecord:
    """The per-frame data of a solved range that a Bake keeps on its action and an export writes
    (``erik.jobs.outputs.animation_frame_data``): the solutions' errors, honest convergence, the
    literal error and half-turn flag when the solver reports them, the filter report."""
    seq = sol.sequence
    lit = np.asarray(seq.literal_orientation_error, dtype=np.float64)
    reported = not np.isnan(lit).all()
    return actions.BakeRecord(
        tuple(sol.names),
        np.asarray(sol.frames, dtype=np.int64),
        np.asarray(sol.times_s, dtype=np.float64),
        np.asarray(sol.rig_map.rig.tip_orientation(sol.targets_wxyz), dtype=np.float64),
        np.asarray(seq.error, dtype=np.float64),
        np.asarray(seq.orientation_error, dtype=np.float64),
        np.asarray(seq.posture_error, dtype=np.float64),
        np.asarray(sol.converged, dtype=bool),
        lit if reported else None,
        np.asarray(seq.half_turn_used, dtype=bool) if reported else None,
        "" if sol.filter is None else str(sol.filter.params),
        seq.report if sol.filter is not None else None,
    )
