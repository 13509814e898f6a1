"""Animation warping (paper §6, future work): posture keyframes + a target track over time.

One ERIK solve per output frame, each warm-started from the previous frame's solution,
then the Nutty Motion Filter (``erik.motion_filter``) at the fixed output rate.
``run_animate`` is the whole of ``erik animate`` (cli/animate.py parses, calls it and
prints its ``AnimateSummary``); ``animate`` is the solving and filtering alone.
docs/warp.md describes the command.
"""

from __future__ import annotations

import math
import pathlib
import time
from collections.abc import Callable
from contextlib import AbstractContextManager, ExitStack, nullcontext
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._atomic import atomic_path, clean_output_folders
from .._types import ArrayLike, BoolArray, FloatArray
from ..errors import ErikError
from ..io.rig_loader import load_library, read_targets_for, solver_targets
from ..io.targets import TargetSet
from ..motion_filter import DEFAULT_PRESET, FilterParams, MotionFilter, get_preset
from ..motion_filter import DEFAULT_RATE_HZ as DEFAULT_RATE_HZ
from ..rig_model import Rig
from ..skeleton import Skeleton
from ..solver import Solver
from .warp import Progress, solver_for

#: ``erik animate``'s motion-filter preset when not given (its output rate [Hz] when not
#: given is ``DEFAULT_RATE_HZ``): the motion filter's own defaults.
DEFAULT_FILTER = DEFAULT_PRESET


@dataclass(frozen=True, eq=False)
class AnimateRun:
    """Results of ``animate``.

    Attributes:
        times_s: Output frame times [s], shape (F,), spaced 1 / rate_hz.
        postures_rad: Interpolated keyframe posture per frame [rad], shape (F, n).
        targets_wxyz: Target orientation per frame, shape (F, 4).
        solved_rad: ERIK solutions (unfiltered) [rad], shape (F, n).
        filtered_rad: Motion-filter output [rad], shape (F, n) (the animation written).
        error, orientation_error, posture_error: Errors of the solutions, shape (F,).
        converged: shape (F,), bool.
        solve_seconds: Wall-clock time of the F solves [s].
        filter_seconds: Wall-clock time of the filter [s].
        rate_hz: Output rate.
        params: The filter parameters used (None: no filter).
        literal_orientation_error, half_turn_used: Per frame, shape (F,): the orientation
            error against the literal target and whether the symmetric end-point's half-turn
            was used (``Result``'s fields, issue 14); None when the solver does not report them.
    """

    times_s: FloatArray
    postures_rad: FloatArray
    targets_wxyz: FloatArray
    solved_rad: FloatArray
    filtered_rad: FloatArray
    error: FloatArray
    orientation_error: FloatArray
    posture_error: FloatArray
    converged: BoolArray
    solve_seconds: float
    filter_seconds: float
    rate_hz: float
    params: FilterParams | None
    literal_orientation_error: FloatArray | None = None
    half_turn_used: BoolArray | None = None

    def __len__(self) -> int:
        return len(self.times_s)


@dataclass(frozen=True)
class AnimatePlan:
    """What ``run_animate`` is about to solve, known once its inputs are read.

    Attributes:
        keyframes: The keyframes' path.
        targets: The target track's path.
        skeleton: The skeleton's name.
        n_keyframes: Keyframes K.
        n_samples: Samples of the target track.
        rate_hz: Output rate [Hz].
        filter_name: The motion-filter preset as given, or None for no filter.
        frames: Output frames F.
        removed_temporaries: Temporary files of killed runs removed from the output
            folders at start (``erik._atomic.clean_output_folders``).
        symmetric_endpoint: Whether the solves count the end-point rolled 180° about its
            aim as reached (flag > rig > off, docs/own-rig.md).
        target_space: "skeleton" or "world".
    """

    keyframes: pathlib.Path
    targets: pathlib.Path
    skeleton: str
    n_keyframes: int
    n_samples: int
    rate_hz: float
    filter_name: str | None
    frames: int
    removed_temporaries: tuple[pathlib.Path, ...] = ()
    symmetric_endpoint: bool = True
    target_space: str = "skeleton"


@dataclass(frozen=True)
class AnimateSummary:
    """What ``run_animate`` did: counts, mean errors, speeds, times and the files written.

    Attributes:
        plan: The inputs' sizes.
        frames: Output frames F.
        converged: Frames whose combined error is ≤ ``threshold``.
        duration_s: Time from the first to the last frame [s].
        mean_error, mean_orientation_error, mean_posture_error: Means over the frames'
            solves (the posture error raw, before w_p).
        threshold: Acceptance threshold on the combined error.
        error_aggravation: α of Eq. 21–22 the posture error depends on.
        solve_seconds: Wall-clock time of the warm-started solves alone [s].
        max_speed: Fastest joint speed of the filtered animation [rad/s] (None: no filter).
        velocity_limit: The filter's velocity limit [rad/s] (None: no filter).
        total_seconds: Wall-clock time of the whole job, reading and writing included [s].
        outputs: The files written: the USD animation, then the robot CSV if any.
    """

    plan: AnimatePlan
    frames: int
    converged: int
    duration_s: float
    mean_error: float
    mean_orientation_error: float
    mean_posture_error: float
    threshold: float
    error_aggravation: float
    solve_seconds: float
    max_speed: float | None
    velocity_limit: float | None
    total_seconds: float
    outputs: tuple[pathlib.Path, ...]

    @property
    def converged_fraction(self) -> float:
        """Converged frames / all frames, in [0, 1]."""
        return self.converged / self.frames

    @property
    def frames_per_second(self) -> float:
        """Solving rate [frames/s] (inf when too fast to time)."""
        return self.frames / self.solve_seconds if self.solve_seconds > 0 else float("inf")


def filter_params(
    name: str, max_velocity_deg: float | None = None, max_acceleration_deg: float | None = None
) -> FilterParams | None:
    """The motion-filter parameters of preset ``name`` (``"none"``: no filter, None).

    Args:
        max_velocity_deg: Override the preset's velocity limit [deg/s].
        max_acceleration_deg: Override the preset's acceleration limit [deg/s²].
    Raises:
        ErikError: an unknown preset, or an override without a filter.
    """
    if name.strip().lower() == "none":
        if max_velocity_deg is not None or max_acceleration_deg is not None:
            raise ErikError("--max-velocity / --max-acceleration need a filter (not --filter none)")
        return None
    params = get_preset(name)
    if max_velocity_deg is not None:
        params = params.replace(max_velocity=math.radians(max_velocity_deg))
    if max_acceleration_deg is not None:
        params = params.replace(max_acceleration=math.radians(max_acceleration_deg))
    return params


def animation_span(key_times_s: FloatArray, track_times_s: FloatArray | None) -> tuple[float, float]:
    """First and last output time [s]: the span of the keyframes and the target track together.

    Args:
        key_times_s: Keyframe times [s], shape (K,), increasing.
        track_times_s: Target track times [s], shape (T,), increasing; None (a set
            without times, which ``animate`` refuses) counts as one sample at 0 s.
    """
    tt = np.zeros(1) if track_times_s is None else track_times_s
    return float(min(key_times_s[0], tt[0])), float(max(key_times_s[-1], tt[-1]))


def frame_times(start_s: float, end_s: float, rate_hz: float) -> FloatArray:
    """Output frame times ``start + i / rate`` up to ``end`` (inclusive), shape (F,)."""
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ErikError(f"output rate must be > 0 Hz, got {rate_hz!r}")
    n = int(math.floor((end_s - start_s) * rate_hz + 1e-9)) + 1
    return start_s + np.arange(n) / rate_hz


def interpolate_postures(key_times_s: ArrayLike, key_angles_rad: ArrayLike, times_s: ArrayLike) -> FloatArray:
    """Joint angles linearly interpolated between keyframes (held before / after), (F, n)."""
    kt = np.asarray(key_times_s, dtype=np.float64)
    ka = np.asarray(key_angles_rad, dtype=np.float64)
    t = np.asarray(times_s, dtype=np.float64)
    return np.stack([np.interp(t, kt, ka[:, k]) for k in range(ka.shape[1])], axis=1)


def animate(
    solver: Solver,
    key_times_s: ArrayLike,
    key_angles_rad: ArrayLike,
    targets: TargetSet,
    rate_hz: float = DEFAULT_RATE_HZ,
    params: FilterParams | None = None,
    progress: Progress | None = None,
) -> AnimateRun:
    """Solve one frame per 1/rate_hz over the span of the keyframes and the target track.

    Args:
        key_times_s: Keyframe times [s], shape (K,), increasing.
        key_angles_rad: Keyframe postures [rad], shape (K, n).
        targets: A target track (``times_s`` set); slerped between its samples.
        rate_hz: Output rate [Hz] of the solves, the filter and the outputs.
        params: Motion-filter parameters; None writes the raw solutions.
        progress: Optional callable ``progress(n_frames_done_since_last_call)``.
    """
    if targets.times_s is None:
        raise ErikError(
            f"{targets.source or 'targets'}: animate needs a target track with times "
            "(a time_s column or a USD animation)"
        )
    kt = np.asarray(key_times_s, dtype=np.float64).reshape(-1)
    ka = np.asarray(key_angles_rad, dtype=np.float64)
    if ka.ndim != 2 or ka.shape[0] != len(kt) or len(kt) == 0:
        raise ErikError(f"keyframes: need K times and (K, n) angles, got {kt.shape} and {ka.shape}")
    times = frame_times(*animation_span(kt, targets.times_s), float(rate_hz))
    postures = interpolate_postures(kt, ka, times)
    tq = np.array([targets.at(t) for t in times])
    F, n = postures.shape
    solved = np.empty((F, n))
    errs = np.empty((F, 4))
    half = np.zeros(F, dtype=bool)
    conv = np.empty(F, dtype=bool)
    # load / compile the kernel outside the timing (both the cold and the warm-start path)
    solver.solve(tq[0], postures[0], previous=np.array(solver.solve(tq[0], postures[0]).angles))
    step = max(1, F // 100)
    prev = None
    t0 = time.perf_counter()
    for i in range(F):
        # warm start: the previous frame's solution is scored first and kept if best
        r = solver.solve(tq[i], postures[i], previous=prev)
        solved[i] = r.angles
        errs[i] = (r.error, r.orientation_error, r.posture_error, getattr(r, "literal_orientation_error", math.nan))
        half[i] = bool(getattr(r, "half_turn_used", False))
        conv[i] = r.converged
        prev = np.array(r.angles)  # a writable copy: a read-only array would make numba compile a second variant
        if progress is not None and (i + 1) % step == 0:
            progress(step)
    solve_s = time.perf_counter() - t0
    if progress is not None and F % step:
        progress(F % step)
    sk = solver.skeleton
    t1 = time.perf_counter()
    if params is None:
        filtered = solved.copy()
    else:
        filt = MotionFilter(sk.lower, sk.upper, params, float(rate_hz), solved[0])
        filtered = np.empty_like(solved)
        for i in range(F):
            filtered[i] = filt.step(solved[i])
    filter_s = time.perf_counter() - t1
    return AnimateRun(
        times,
        postures,
        tq,
        solved,
        filtered,
        errs[:, 0],
        errs[:, 1],
        errs[:, 2],
        conv,
        solve_s,
        filter_s,
        float(rate_hz),
        params,
        None if np.isnan(errs[:, 3]).all() else errs[:, 3].copy(),
        None if np.isnan(errs[:, 3]).all() else half,
    )


def write_outputs(
    out_usd: str | pathlib.Path | None,
    out_csv: str | pathlib.Path | None,
    skeleton: Skeleton,
    run: AnimateRun,
    degrees: bool = False,
    rig: Any = None,
    tip_targets: ArrayLike | None = None,
    zero_rig: Rig | None = None,
) -> None:
    """USD animation (time code = time · rate) and the robot CSV, those asked for; all or none.

    ``rig`` (``JointAnimation.rig`` of the keyframes) writes onto their joints and rest
    transforms. ``erik:target`` holds ``tip_targets`` (the tip's target orientation in the
    skeleton's space, (F, 4); default the solver's targets). The robot CSV records the zero
    of ``zero_rig`` (docs/urdf.md, "Robot CSV: the zero it was written against").
    """
    from ..io.robot_csv import write_robot_csv

    with ExitStack() as stack:
        if out_usd is not None:
            from ..io.usd import write_joint_animation

            tmp_usd = stack.enter_context(atomic_path(out_usd))
            write_joint_animation(
                tmp_usd,
                skeleton,
                run.filtered_rad,
                names=[f"frame_{i:05d}" for i in range(len(run))],
                time_codes=run.times_s * run.rate_hz,
                time_codes_per_second=run.rate_hz,
                frame_data={
                    "erik:target": run.targets_wxyz if tip_targets is None else np.asarray(tip_targets),
                    "erik:error": run.error,
                    "erik:orientationError": run.orientation_error,
                    "erik:postureError": run.posture_error,
                    "erik:converged": run.converged,
                    **(
                        {}
                        if run.literal_orientation_error is None or run.half_turn_used is None
                        else {
                            "erik:literalOrientationError": run.literal_orientation_error,
                            "erik:halfTurnUsed": run.half_turn_used,
                        }
                    ),
                },
                stage_data={
                    "erik:kind": "animation",
                    "erik:filter": "none" if run.params is None else repr(run.params),
                },
                doc=f"erik animate on {skeleton.name!r}: {len(run)} frames at {run.rate_hz:g} Hz (docs/warp.md)",
                rig=rig,
            )
        if out_csv is not None:
            tmp_csv = stack.enter_context(atomic_path(out_csv))
            write_robot_csv(tmp_csv, run.times_s, run.filtered_rad, skeleton.names, degrees=degrees, rig=zero_rig)


def run_animate(
    keyframes: pathlib.Path,
    targets: pathlib.Path,
    out: pathlib.Path | None,
    *,
    out_csv: pathlib.Path | None = None,
    degrees: bool = False,
    rate_hz: float = DEFAULT_RATE_HZ,
    filter_name: str = DEFAULT_FILTER,
    max_velocity_deg: float | None = None,
    max_acceleration_deg: float | None = None,
    skeleton: pathlib.Path | None = None,
    rig_file: pathlib.Path | None = None,
    root: str | None = None,
    tip: str | None = None,
    target_space: str = "skeleton",
    symmetric_endpoint: bool | None = None,
    solving: Callable[[AnimatePlan], AbstractContextManager[Progress | None]] | None = None,
) -> AnimateSummary:
    """``erik animate``: keyframes along a target track → filtered USD animation (+ robot CSV).

    Args:
        keyframes: USD joint animation of posture keyframes (docs/usd.md; a foreign export
            with ``rig_file``), or a robot CSV (``time_s`` + the chain's joints) with ``skeleton``.
        targets: Target track with times: USD, or a CSV with a ``time_s`` column; the tip
            bone's (tip link's) orientations in ``target_space``.
        out: USD animation to write, one time code per output frame (None: none).
        out_csv: Also write the robot CSV (docs/robot.md), in the chain's joint names.
        degrees: Robot CSV angles in degrees.
        rate_hz: Output rate [Hz].
        filter_name, max_velocity_deg, max_acceleration_deg: as ``filter_params``.
        skeleton, rig_file, root, tip: as ``erik.io.rig_loader.load_library``.
        target_space: "skeleton" (default) or "world" (``erik.io.rig_loader.solver_targets``).
        symmetric_endpoint: The CLI flag (None: the rig's declaration, else off).
        solving: Called once the inputs are read and the solver is built; the context
            it returns spans the solves and yields an optional ``progress`` callable.
    Returns:
        AnimateSummary (the files are written).
    """
    params = filter_params(filter_name, max_velocity_deg, max_acceleration_deg)
    t_start = time.perf_counter()
    outputs = tuple(p for p in (out, out_csv) if p is not None)
    if not outputs:
        raise ErikError("nothing to write: give --out (a USD file) or a CSV output (--csv)")
    removed = clean_output_folders(*outputs)
    keys = load_library(keyframes, skeleton=skeleton, rig_file=rig_file, root=root, tip=tip, timed=True)
    assert keys.times_s is not None
    rig = keys.rig
    sk = rig.skeleton
    given = read_targets_for(targets, rig)
    # τ = W⁻¹ q · M⁻¹ commutes with the slerp between samples (docs/own-rig.md, "Frames")
    track = TargetSet(given.names, solver_targets(rig, given.wxyz, target_space), given.times_s, given.source)
    solver = solver_for(rig, symmetric_endpoint)
    plan = AnimatePlan(
        keyframes,
        targets,
        sk.name,
        len(keys.names),
        len(track),
        rate_hz,
        None if params is None else filter_name,
        len(frame_times(*animation_span(keys.times_s, track.times_s), rate_hz)),
        removed,
        solver.hyperparameters.symmetric_endpoint,
        target_space,
    )
    with solving(plan) if solving is not None else nullcontext(None) as progress:
        run = animate(solver, keys.times_s, keys.angles_rad, track, rate_hz, params, progress=progress)
    write_outputs(
        out,
        out_csv,
        sk,
        run,
        degrees=degrees,
        rig=keys.usd_rig_for_output() if out is not None else None,
        tip_targets=rig.tip_orientation(run.targets_wxyz),
        zero_rig=rig,
    )
    F = len(run)
    hp = solver.hyperparameters
    speed = float(np.abs(np.diff(run.filtered_rad, axis=0)).max() / (1.0 / run.rate_hz)) if F > 1 else 0.0
    return AnimateSummary(
        plan=plan,
        frames=F,
        converged=int(run.converged.sum()),
        duration_s=float(run.times_s[-1] - run.times_s[0]),
        mean_error=float(run.error.mean()),
        mean_orientation_error=float(run.orientation_error.mean()),
        mean_posture_error=float(run.posture_error.mean()),
        threshold=hp.threshold,
        error_aggravation=hp.error_aggravation,
        solve_seconds=run.solve_seconds,
        max_speed=None if params is None else speed,
        velocity_limit=None if params is None else params.max_velocity,
        total_seconds=time.perf_counter() - t_start,
        outputs=outputs,
    )
