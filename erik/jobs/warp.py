"""The warp job: every posture of a library × every target, solved and written out.

``run_warp`` is the whole of ``erik warp`` (cli/warp.py parses, calls it and prints
its ``WarpSummary``); ``warp`` is the solving step alone. A target set of points to look
at is solved with ``erik.look_at`` instead (``erik.jobs.look_at_targets``, issue 14
item 4). docs/warp.md describes the command and its output formats.
"""

from __future__ import annotations

import pathlib
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass

import numpy as np

from .._atomic import clean_output_folders
from .._jit import set_num_threads
from .._types import AnyArray, ArrayLike, FloatArray
from ..errors import ErikError
from ..hyperparameters import Hyperparameters
from ..io.rig_loader import load_library, read_targets_for, resolve_symmetric_endpoint, solver_targets
from ..io.warp_csv import write_warp_csv as write_warp_csv
from ..result import BatchResult
from ..rig_model import Rig
from ..solver import Solver
from .look_at_targets import (
    LOOK_AT_FROM_END,
    LOOK_AT_INSIDE,
    LOOK_AT_UNREACHABLE,
    LookAtBatch,
    look_at_batch,
    look_at_mode,
)
from .look_at_targets import look_at_spec as look_at_spec
from .look_at_targets import points_in_skeleton as points_in_skeleton
from .outputs import DEFAULT_FPS as DEFAULT_FPS
from .outputs import frame_order as frame_order
from .outputs import write_warp_outputs as write_outputs
from .outputs import write_warp_usd as write_warp_usd

#: Solves per ``solve_batch`` call: large enough to keep every thread busy, small
#: enough for a progress bar that moves.
CHUNK = 2048


#: ``progress(n_done_since_last_call)``.
Progress = Callable[[int], None]


@dataclass(frozen=True, eq=False)
class WarpRun:
    """Results of ``warp``.

    Attributes:
        result: BatchResult, arrays shape (P, T, …).
        seconds: Wall-clock time of the solves alone [s] (kernel loading excluded).
        threads: numba threads used.
    """

    result: BatchResult
    seconds: float
    threads: int

    @property
    def solves(self) -> int:
        return len(self.result)


@dataclass(frozen=True)
class WarpPlan:
    """What ``run_warp`` is about to solve, known once its inputs are read.

    Attributes:
        library: The posture library's path.
        skeleton: The skeleton's name.
        n_joints: Joints of the chain.
        n_postures: Postures warped (after ``only``).
        n_targets: Target orientations.
        removed_temporaries: Temporary files of killed runs removed from the output
            folders at start (``erik._atomic.clean_output_folders``).
        symmetric_endpoint: Whether the solves count the end-point rolled 180° about its
            aim as reached (``resolve_symmetric_endpoint``: flag > rig > off).
        target_space: "skeleton" or "world" (docs/own-rig.md, "Frames").
        look_at: "from-end" or "from-root" when the targets are points to look at, else None.
    """

    library: pathlib.Path
    skeleton: str
    n_joints: int
    n_postures: int
    n_targets: int
    removed_temporaries: tuple[pathlib.Path, ...] = ()
    symmetric_endpoint: bool = True
    target_space: str = "skeleton"
    look_at: str | None = None

    @property
    def solves(self) -> int:
        """P · T."""
        return self.n_postures * self.n_targets


@dataclass(frozen=True)
class WarpSummary:
    """What ``run_warp`` did: counts, mean errors, times and the files written.

    Attributes:
        plan: The inputs' sizes.
        converged: Solves whose combined error is ≤ ``threshold``.
        mean_error, mean_orientation_error, mean_posture_error: Means over all solves
            (the posture error raw, before w_p).
        threshold: Acceptance threshold on the combined error.
        error_aggravation: α of Eq. 21–22 the posture error depends on.
        solve_seconds: Wall-clock time of the solves alone [s].
        threads: numba threads used.
        total_seconds: Wall-clock time of the whole job, reading and writing included [s].
        outputs: The files written: the USD animation, the CSV, the robot CSV (those asked for).
        look_at_inside, look_at_unreachable: Look-at solves that stopped short of their
            point: inside the end-point's own segment, or not aimed at within the limits.
    """

    plan: WarpPlan
    converged: int
    mean_error: float
    mean_orientation_error: float
    mean_posture_error: float
    threshold: float
    error_aggravation: float
    solve_seconds: float
    threads: int
    total_seconds: float
    outputs: tuple[pathlib.Path, ...]
    look_at_inside: int = 0
    look_at_unreachable: int = 0

    @property
    def look_at_short(self) -> int:
        """Look-at solves that do not aim through their point (0 for orientation targets)."""
        return self.look_at_inside + self.look_at_unreachable

    @property
    def solves(self) -> int:
        return self.plan.solves

    @property
    def converged_fraction(self) -> float:
        """Converged solves / all solves, in [0, 1]."""
        return self.converged / self.solves

    @property
    def solves_per_second(self) -> float:
        """Solving rate [1/s] (inf when too fast to time)."""
        return self.solves / self.solve_seconds if self.solve_seconds > 0 else float("inf")


def use_threads(threads: int | None) -> int:
    """Limit the solvers' numba threads to ``threads`` (None: leave as is); the count in use."""
    if threads is not None:
        set_num_threads(threads)
    return Solver.threads()


def select_postures(
    names: Sequence[str], postures_rad: ArrayLike, only: Sequence[str] = (), source: str = "library"
) -> tuple[list[str], FloatArray]:
    """The postures to warp: all of them, or those named in ``only`` (in its order, once each).

    Args:
        names: Posture names, length P.
        postures_rad: shape (P, n) [rad].
        only: Names to keep; empty keeps all.
        source: The library, for messages.
    Returns:
        (names, postures) of the kept postures, postures shape (P', n) [rad] (a copy).
    Raises:
        ErikError: a name repeats in the library, or a name of ``only`` is not in it.
    """
    names = list(names)
    postures = np.array(postures_rad)
    if len(set(names)) != len(names):
        raise ErikError(f"{source}: posture names repeat: {sorted({s for s in names if names.count(s) > 1})}")
    if only:
        missing = [o for o in only if o not in names]
        if missing:
            raise ErikError(
                f"{source}: no posture named {', '.join(map(repr, missing))}; the library has: {', '.join(names)}"
            )
        keep = [names.index(o) for o in dict.fromkeys(only)]
        names, postures = [names[i] for i in keep], postures[keep]
    return names, postures


def _blocks(P: int, T: int, chunk: int) -> Iterator[tuple[slice, slice]]:
    tb = max(1, min(T, chunk))
    pb = max(1, chunk // tb)
    for i0 in range(0, P, pb):
        for j0 in range(0, T, tb):
            yield slice(i0, min(P, i0 + pb)), slice(j0, min(T, j0 + tb))


def warp(
    solver: Solver,
    postures_rad: ArrayLike,
    targets_wxyz: ArrayLike,
    progress: Progress | None = None,
    chunk: int = CHUNK,
) -> WarpRun:
    """Solve every posture × every target with ``solver.solve_batch``, in chunks.

    Args:
        postures_rad: shape (P, n) [rad].
        targets_wxyz: shape (T, 4), unit (w, x, y, z).
        progress: Optional callable ``progress(n_done_in_this_chunk)``.
    Returns:
        WarpRun with a BatchResult of shape (P, T, …).
    """
    P = np.asarray(postures_rad, dtype=np.float64)
    Tq = np.asarray(targets_wxyz, dtype=np.float64)
    if P.ndim != 2 or len(P) == 0:
        raise ErikError(f"warp needs at least one posture, shape (P, n); got {P.shape}")
    if Tq.ndim != 2 or len(Tq) == 0:
        raise ErikError(f"warp needs at least one target, shape (T, 4); got {Tq.shape}")
    first = solver.solve_batch(P[:1], Tq[:1])  # load / compile the kernels outside the timing
    nP, nT, n = len(P), len(Tq), solver.skeleton.n_joints
    fields = [
        ("angles", (n,), np.float64),
        ("error", (), np.float64),
        ("orientation_error", (), np.float64),
        ("posture_error", (), np.float64),
        ("iterations", (), np.int64),
        ("converged", (), np.bool_),
        ("status", (), np.int8),
        ("seconds", (), np.float64),
    ]
    # the literal error and the half-turn flag (issue 14), when the solver reports them
    fields += [
        (k, (), d)
        for k, d in (("literal_orientation_error", np.float64), ("half_turn_used", np.bool_))
        if getattr(first, k, None) is not None
    ]
    out: dict[str, AnyArray] = {k: np.empty((nP, nT) + s, dtype=d) for k, s, d in fields}
    t0 = time.perf_counter()
    for ps, ts in _blocks(nP, nT, chunk):
        b = solver.solve_batch(P[ps], Tq[ts])
        for k in out:
            out[k][ps, ts] = getattr(b, k)
        if progress is not None:
            progress(len(b))
    wall = time.perf_counter() - t0
    return WarpRun(BatchResult(**out), wall, Solver.threads())


def solver_for(
    rig: Rig,
    symmetric_endpoint: bool | None = None,
    threshold: float | None = None,
    posture_weight: float | None = None,
) -> Solver:
    """ERIK for ``rig``: the symmetric end-point by ``resolve_symmetric_endpoint`` (flag > rig > off)."""
    hp = Hyperparameters(symmetric_endpoint=resolve_symmetric_endpoint(rig, symmetric_endpoint))
    if threshold is not None:
        hp = hp.replace(threshold=threshold)
    if posture_weight is not None:
        hp = hp.replace(posture_weight=posture_weight)
    return Solver(rig.skeleton, hp)


def run_warp(
    library: pathlib.Path,
    targets: pathlib.Path,
    out: pathlib.Path | None,
    *,
    out_csv: pathlib.Path | None = None,
    robot_csv: pathlib.Path | None = None,
    degrees: bool = False,
    only: Sequence[str] = (),
    threads: int | None = None,
    threshold: float | None = None,
    posture_weight: float | None = None,
    fps: float = DEFAULT_FPS,
    skeleton: pathlib.Path | None = None,
    rig_file: pathlib.Path | None = None,
    root: str | None = None,
    tip: str | None = None,
    target_space: str = "skeleton",
    symmetric_endpoint: bool | None = None,
    look_at: str | None = None,
    solving: Callable[[WarpPlan], AbstractContextManager[Progress | None]] | None = None,
) -> WarpSummary:
    """``erik warp``: read a posture library and a target set, solve P × T, write USD / CSV / robot CSV.

    Args:
        library: USD posture library (docs/usd.md; a foreign export with ``rig_file``), or a
            posture CSV with ``skeleton`` (docs/own-rig.md).
        targets: Target set, ``.csv`` or USD (``erik.io.targets.read_targets``): the tip
            bone's (tip link's) orientations, or points to look at, in ``target_space``.
        out: USD animation to write, one time code per (posture, target), onto the
            library's own rig (None: no USD output).
        out_csv: Also write one CSV row per (posture, target).
        robot_csv: Also write a robot CSV of the same frames (``erik stream`` plays it).
        degrees: CSV angles in degrees.
        only: Warp only the postures of these names.
        threads: numba threads (None: as they are).
        threshold, posture_weight: Override ``Hyperparameters`` fields (None: the default).
        fps: timeCodesPerSecond of the USD output (and the robot CSV's frame rate).
        skeleton, rig_file, root, tip: as ``erik.io.rig_loader.load_library``.
        target_space: "skeleton" (default) or "world" (``erik.io.rig_loader.solver_targets``).
        symmetric_endpoint: The CLI flag (None: the rig's declaration, else off).
        look_at: For points: "from-end" (true look-at, ``erik.look_at``; None: this) or
            "from-root" (the aim parallel to the root → point line), ``erik.jobs.look_at_targets``;
            refused for orientations.
        solving: Called once the inputs are read and the solver is built; the context
            it returns spans the solves and yields an optional ``progress`` callable.
    Returns:
        WarpSummary (the files are written).
    """
    t_start = time.perf_counter()
    outputs = tuple(p for p in (out, out_csv, robot_csv) if p is not None)
    if not outputs:
        raise ErikError("nothing to write: give --out (a USD file) or a CSV output (--csv, --robot-csv)")
    look_at_spec(LOOK_AT_FROM_END if look_at is None else look_at)  # the mode checked before any reading
    removed = clean_output_folders(*outputs)
    lib = load_library(library, skeleton=skeleton, rig_file=rig_file, root=root, tip=tip)
    rig = lib.rig
    names, postures = select_postures(lib.names, lib.angles_rad, only, str(library))
    target_set = read_targets_for(targets, rig)
    tip_q = rig.frame.world_to_skeleton(target_set.wxyz) if target_space == "world" else target_set.wxyz
    tau = solver_targets(rig, target_set.wxyz, target_space)
    use_threads(threads)
    solver = solver_for(rig, symmetric_endpoint, threshold, posture_weight)
    hp = solver.hyperparameters
    sk = rig.skeleton
    mode = look_at_mode(look_at, target_set)
    points = None if mode is None else points_in_skeleton(rig, target_set, target_space)
    plan = WarpPlan(
        library,
        sk.name,
        sk.n_joints,
        len(names),
        len(target_set),
        removed,
        hp.symmetric_endpoint,
        target_space,
        mode,
    )
    looked: LookAtBatch | None = None
    with solving(plan) if solving is not None else nullcontext(None) as progress:
        if points is None:
            run: WarpRun | LookAtBatch = warp(solver, postures, tau, progress=progress)
        else:
            assert mode is not None
            spec = look_at_spec(mode)(rig)
            run = looked = look_at_batch(solver, spec, postures, points[0], points[1], progress=progress)
            tip_q = rig.tip_orientation(looked.targets_wxyz)  # (P, T, 4): each solve aimed with its own
    write_outputs(
        out,
        out_csv,
        sk,
        names,
        target_set.names,
        tip_q,
        run,
        degrees=degrees,
        fps=fps,
        rig=lib.usd_rig_for_output() if out is not None else None,
        robot_csv=robot_csv,
        zero_rig=rig,
        extra_frame_data=None if looked is None else looked_frame_data(looked),
    )
    b = run.result
    return WarpSummary(
        plan=plan,
        converged=int(b.converged.sum()),
        mean_error=float(b.error.mean()),
        mean_orientation_error=float(b.orientation_error.mean()),
        mean_posture_error=float(b.posture_error.mean()),
        threshold=hp.threshold,
        error_aggravation=hp.error_aggravation,
        solve_seconds=run.seconds,
        threads=run.threads if isinstance(run, WarpRun) else 1,  # the look-ats run one after another
        total_seconds=time.perf_counter() - t_start,
        outputs=outputs,
        look_at_inside=0 if looked is None else looked.count(LOOK_AT_INSIDE),
        look_at_unreachable=0 if looked is None else looked.count(LOOK_AT_UNREACHABLE),
    )


def looked_frame_data(looked: LookAtBatch) -> dict[str, AnyArray | list[str]]:
    """Per output frame (posture-major) of a look-at warp: ``erik:aimErrorDeg`` [deg] and ``erik:lookAtStatus``."""
    return {
        "erik:aimErrorDeg": np.degrees(looked.aim_error_rad).reshape(-1),
        "erik:lookAtStatus": [str(s) for s in looked.status.reshape(-1)],
    }
