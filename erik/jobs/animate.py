"""Animation warping (paper §6, future work): posture keyframes + a target track over time.

One solve per output frame through ``erik.sequence.Stepper`` — the project's one
warm-start + filter loop (docs/motion.md): each frame warm-started from the previous
frame's solution, then the Nutty Motion Filter (paper §3.7, Eq. 23; ``erik.motion_filter``)
at the fixed output rate, and the filter's report (deviation from the solutions, filtered
errors, issue 14 item 5). Points to look at (issue 14 item 4) are solved with
``erik.look_at`` in the same loop (``Stepper.step_point``). ``run_animate`` is the whole
of ``erik animate`` (cli/animate.py parses, calls it and prints its ``AnimateSummary``);
``animate`` is the solving and filtering alone. docs/warp.md describes the command.
"""

from __future__ import annotations

import pathlib
import time
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass

import numpy as np

from .._atomic import clean_output_folders
from .._types import ArrayLike, BoolArray, FloatArray
from ..errors import ErikError
from ..io.rig_loader import load_library, read_targets_for, solver_targets
from ..io.targets import TargetSet
from ..look_at import LOOK_AT_INSIDE, LOOK_AT_UNREACHABLE
from ..motion_filter import DEFAULT_PRESET, FilterParams
from ..motion_filter import DEFAULT_RATE_HZ as DEFAULT_RATE_HZ
from ..sequence import FilterSpec, LookAtSpec, SequenceResult, Stepper
from ..sequence_types import collect
from ..solver import Solver
from .animate_frames import TimedSolver
from .animate_frames import animation_span as animation_span
from .animate_frames import filter_params as filter_params
from .animate_frames import frame_times as frame_times
from .animate_frames import interpolate_postures as interpolate_postures
from .look_at_targets import LOOK_AT_FROM_END, look_at_mode, look_at_spec, points_in_skeleton
from .outputs import write_animate_outputs as write_outputs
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
        targets_wxyz: The solver's target orientation per frame, shape (F, 4) (for points:
            the orientation the look-at aimed with, ``LookAtResult.target_wxyz``).
        solved_rad: The solutions (unfiltered) [rad], shape (F, n).
        filtered_rad: Motion-filter output [rad], shape (F, n) (the animation written).
        error, orientation_error, posture_error: Errors of the solutions, shape (F,).
        converged: shape (F,), bool (of the solutions, before the filter).
        solve_seconds: Wall-clock time of the solves alone (every ``solve`` call of the
            frame loop; for points, every look-at's solves) [s].
        filter_seconds: The rest of the frame loop [s]: the filter steps, the filtered
            poses' errors (the filter's report) and, for points, the look-at's own work.
        rate_hz: Output rate.
        params: The filter parameters used (None: no filter).
        literal_orientation_error, half_turn_used: Per frame, shape (F,): the orientation
            error against the literal target and whether the symmetric end-point's half-turn
            was used (``Result``'s fields, issue 14); None when the solver does not report them.
        sequence: The ``erik.sequence.SequenceResult`` of the frames (its ``report``: the
            filter's deviation and the filtered errors; ``look_at``: per frame for points).
        look_at: "from-end" or "from-root" for points to look at, None for orientations.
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
    sequence: SequenceResult | None = None
    look_at: str | None = None

    def __len__(self) -> int:
        return len(self.times_s)

    @property
    def filtered_error(self) -> FloatArray | None:
        """Combined error (Eq. 19) of the filtered pose per frame, shape (F,); None without a filter."""
        rep = None if self.sequence is None else self.sequence.report
        return None if rep is None else rep.error

    @property
    def deviation_deg(self) -> FloatArray | None:
        """Per frame ``max_k |filtered_k − solved_k|`` [deg], shape (F,); None without a filter."""
        rep = None if self.sequence is None else self.sequence.report
        return None if rep is None else rep.deviation_deg

    @property
    def warnings(self) -> tuple[str, ...]:
        """One-line warnings for the caller to print (``SequenceResult.warnings``)."""
        return () if self.sequence is None else self.sequence.warnings

    def look_at_count(self, status: str) -> int:
        """Frames whose look-at ended with ``status`` (``erik.look_at.LOOK_AT_STATUSES``); 0 for orientations."""
        looks = None if self.sequence is None else self.sequence.look_at
        return 0 if looks is None else sum(r.status == status for r in looks)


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
        look_at: "from-end" or "from-root" when the track gives points to look at, else None.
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
    look_at: str | None = None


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
        outputs: The files written: the USD animation, the robot CSV, the frames CSV (those asked for).
        deviation_mean_deg, deviation_max_deg: The filter's deviation from the solutions
            (``erik.sequence.FilterReport``) [deg]; None without a filter.
        filtered_over_threshold: Filtered frames whose error exceeds ``threshold``; None without a filter.
        mean_filtered_error: Mean combined error of the filtered poses; None without a filter.
        warnings: One-line warnings for the caller to print (filtered frames over the
            threshold, look-at frames that stop short).
        look_at_inside, look_at_unreachable: Look-at frames that stopped short: the point
            inside the end-point's own segment, or not aimed at within the limits (0 for orientations).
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
    deviation_mean_deg: float | None = None
    deviation_max_deg: float | None = None
    filtered_over_threshold: int | None = None
    mean_filtered_error: float | None = None
    warnings: tuple[str, ...] = ()
    look_at_inside: int = 0
    look_at_unreachable: int = 0

    @property
    def look_at_short(self) -> int:
        """Look-at frames that stopped short of their point (inside the end segment or unreachable)."""
        return self.look_at_inside + self.look_at_unreachable

    @property
    def converged_fraction(self) -> float:
        """Converged frames / all frames, in [0, 1]."""
        return self.converged / self.frames

    @property
    def frames_per_second(self) -> float:
        """Solving rate [frames/s] (inf when too fast to time)."""
        return self.frames / self.solve_seconds if self.solve_seconds > 0 else float("inf")


def animate(
    solver: Solver,
    key_times_s: ArrayLike,
    key_angles_rad: ArrayLike,
    targets: TargetSet,
    rate_hz: float = DEFAULT_RATE_HZ,
    params: FilterParams | None = None,
    progress: Progress | None = None,
    *,
    look_at: LookAtSpec | None = None,
) -> AnimateRun:
    """Solve one frame per 1/rate_hz over the span of the keyframes and the target track.

    Each frame is one ``erik.sequence.Stepper.step`` (``step_point`` for points): the same
    numbers as ``erik.sequence.solve_sequence`` on the per-frame targets and postures.

    Args:
        key_times_s: Keyframe times [s], shape (K,), increasing.
        key_angles_rad: Keyframe postures [rad], shape (K, n).
        targets: A target track (``times_s`` set); slerped between its samples, or, with
            ``look_at``, its points (and up directions) interpolated linearly.
        rate_hz: Output rate [Hz] of the solves, the filter and the outputs.
        params: Motion-filter parameters; None writes the raw solutions.
        progress: Optional callable ``progress(n_frames_done_since_last_call)``.
        look_at: Solve the track's points (``TargetSet.points``, in ``look_at.chain``'s
            space) with ``erik.look_at`` (``LookAtSpec``); None: its orientations.
    """
    where = targets.source or "targets"
    if targets.times_s is None:
        raise ErikError(f"{where}: animate needs a target track with times (a time_s column or a USD animation)")
    if look_at is not None and targets.points is None:
        raise ErikError(f"{where}: look-at needs points to look at (columns point_x,point_y,point_z)")
    kt = np.asarray(key_times_s, dtype=np.float64).reshape(-1)
    ka = np.asarray(key_angles_rad, dtype=np.float64)
    if ka.ndim != 2 or ka.shape[0] != len(kt) or len(kt) == 0:
        raise ErikError(f"keyframes: need K times and (K, n) angles, got {kt.shape} and {ka.shape}")
    times = frame_times(*animation_span(kt, targets.times_s), float(rate_hz))
    postures = interpolate_postures(kt, ka, times)
    tq = np.array([targets.at(t) for t in times])
    pts = None if look_at is None else np.array([targets.point_at(t) for t in times])
    ups = None if look_at is None or targets.up is None else np.array([targets.up_at(t) for t in times])
    F = len(times)
    # load / compile the kernel outside the timing (both the cold and the warm-start path)
    solver.solve(tq[0], postures[0], previous=np.array(solver.solve(tq[0], postures[0]).angles))
    timed = TimedSolver(solver)
    stepper = Stepper(timed, None if params is None else FilterSpec(params, float(rate_hz)), look_at=look_at)
    step = max(1, F // 100)
    frames = []
    t0 = time.perf_counter()
    for i in range(F):
        if pts is None:
            frames.append(stepper.step(tq[i], postures[i]))
        else:
            frames.append(stepper.step_point(pts[i], postures[i], None if ups is None else ups[i]))
        if progress is not None and (i + 1) % step == 0:
            progress(step)
    loop_s = time.perf_counter() - t0
    if progress is not None and F % step:
        progress(F % step)
    seq = collect(frames, solver.skeleton.n_joints, solver.hyperparameters.threshold)
    literal = seq.literal_orientation_error
    reported = not np.isnan(literal).all()
    aimed_with = tq if seq.look_at is None else np.array([r.target_wxyz for r in seq.look_at])
    return AnimateRun(
        times,
        postures,
        aimed_with,
        seq.angles,
        seq.output,
        seq.error,
        seq.orientation_error,
        seq.posture_error,
        seq.converged,
        timed.seconds,
        loop_s - timed.seconds,
        float(rate_hz),
        params,
        literal if reported else None,
        seq.half_turn_used if reported else None,
        seq,
        None if look_at is None else ("from-root" if look_at.from_root else LOOK_AT_FROM_END),
    )


def run_animate(
    keyframes: pathlib.Path,
    targets: pathlib.Path,
    out: pathlib.Path | None,
    *,
    out_csv: pathlib.Path | None = None,
    frames_csv: pathlib.Path | None = None,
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
    look_at: str | None = None,
    solving: Callable[[AnimatePlan], AbstractContextManager[Progress | None]] | None = None,
) -> AnimateSummary:
    """``erik animate``: keyframes along a target track → filtered USD animation (+ CSVs).

    Args:
        keyframes: USD joint animation of posture keyframes (docs/usd.md; a foreign export
            with ``rig_file``), or a robot CSV (``time_s`` + the chain's joints) with
            ``skeleton`` (refused when its recorded zero is another rig's).
        targets: Target track with times: USD, or a CSV with a ``time_s`` column; the tip
            bone's (tip link's) orientations, or points to look at, in ``target_space``.
        out: USD animation to write, one time code per output frame (None: none).
        out_csv: Also write the robot CSV (docs/robot.md), in the chain's joint names.
        frames_csv: Also write one row per frame of errors (solved and filtered), the
            filter's deviation and, for points, the aim error (docs/warp.md).
        degrees: Robot CSV angles in degrees.
        rate_hz: Output rate [Hz].
        filter_name, max_velocity_deg, max_acceleration_deg: as ``filter_params``.
        skeleton, rig_file, root, tip: as ``erik.io.rig_loader.load_library``.
        target_space: "skeleton" (default) or "world" (``erik.io.rig_loader.solver_targets``;
            points: ``RigFrame.point_to_skeleton``).
        symmetric_endpoint: The CLI flag (None: the rig's declaration, else off).
        look_at: For points: "from-end" (true look-at, ``erik.look_at``; None: this) or
            "from-root" (the aim parallel to the root → point line); refused for orientations.
        solving: Called once the inputs are read and the solver is built; the context
            it returns spans the solves and yields an optional ``progress`` callable.
    Returns:
        AnimateSummary (the files are written).
    """
    params = filter_params(filter_name, max_velocity_deg, max_acceleration_deg)
    t_start = time.perf_counter()
    outputs = tuple(p for p in (out, out_csv, frames_csv) if p is not None)
    if not outputs:
        raise ErikError("nothing to write: give --out (a USD file) or a CSV output (--csv)")
    look_at_spec(LOOK_AT_FROM_END if look_at is None else look_at)  # the mode checked before any reading
    removed = clean_output_folders(*outputs)
    keys = load_library(keyframes, skeleton=skeleton, rig_file=rig_file, root=root, tip=tip, timed=True)
    assert keys.times_s is not None
    rig = keys.rig
    sk = rig.skeleton
    given = read_targets_for(targets, rig)
    # τ = W⁻¹ q · M⁻¹ commutes with the slerp between samples (docs/own-rig.md, "Frames")
    tau = solver_targets(rig, given.wxyz, target_space)
    spec = None
    mode = look_at_mode(look_at, given)
    if mode is None:
        track = TargetSet(given.names, tau, given.times_s, given.source)
    else:
        pts, ups = points_in_skeleton(rig, given, target_space)
        track = TargetSet(given.names, tau, given.times_s, given.source, pts, ups)
        spec = look_at_spec(mode)(rig)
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
        mode,
    )
    with solving(plan) if solving is not None else nullcontext(None) as progress:
        run = animate(solver, keys.times_s, keys.angles_rad, track, rate_hz, params, progress=progress, look_at=spec)
    write_outputs(
        out,
        out_csv,
        sk,
        run,
        degrees=degrees,
        rig=keys.usd_rig_for_output() if out is not None else None,
        tip_targets=rig.tip_orientation(run.targets_wxyz),
        zero_rig=rig,
        frames_csv=frames_csv,
    )
    F = len(run)
    hp = solver.hyperparameters
    speed = float(np.abs(np.diff(run.filtered_rad, axis=0)).max() / (1.0 / run.rate_hz)) if F > 1 else 0.0
    rep = None if run.sequence is None else run.sequence.report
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
        deviation_mean_deg=None if rep is None else rep.deviation_mean_deg,
        deviation_max_deg=None if rep is None else rep.deviation_max_deg,
        filtered_over_threshold=None if rep is None else rep.frames_over_threshold,
        mean_filtered_error=None if rep is None else float(rep.error.mean()),
        warnings=run.warnings,
        look_at_inside=run.look_at_count(LOOK_AT_INSIDE),
        look_at_unreachable=run.look_at_count(LOOK_AT_UNREACHABLE),
    )
