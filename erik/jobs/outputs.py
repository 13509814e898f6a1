"""The outputs of a job: checks on their paths before any work starts, the warp's writers, and what a signal left.

``erik warp`` and ``erik animate`` (and any caller of ``erik.jobs``) check their output
paths with ``check_usd_and_csv_outputs`` before solving, and run the job inside
``interruptible`` so that SIGTERM / SIGHUP remove the temporary files and say which
outputs, if any, were already in place. ``write_warp_outputs`` writes ``erik warp``'s
USD, CSV and robot CSV together, ``write_animate_outputs`` ``erik animate``'s USD, robot
CSV and frames CSV (docs/warp.md).
"""

from __future__ import annotations

import os
import pathlib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import ExitStack, contextmanager
from typing import Any

import numpy as np

from .._atomic import Terminated, atomic_path, terminate_as_interrupt
from .._types import AnyArray, ArrayLike, IntArray
from ..errors import ErikError
from ..io.formats import CSV_SUFFIXES, USD_WRITE_SUFFIXES
from ..io.robot_csv import write_robot_csv
from ..io.warp_csv import HasBatchResult, write_warp_csv
from ..rig_model import Rig
from ..skeleton import Skeleton

#: timeCodesPerSecond of ``erik warp``'s USD output (and its robot CSV's frame rate) when not given.
DEFAULT_FPS = 24.0


def check_output(
    path: pathlib.Path, suffixes: Iterable[str], what: str, inputs: Iterable[pathlib.Path | None] = ()
) -> None:
    """Refuse an output path that cannot work, before solving anything.

    ``what`` is the option's name (``--out``); ``inputs`` are the command's input
    files, which an output must never overwrite. A missing parent folder is created
    when the output is written; a parent that exists as a file, or a folder that
    cannot be written, is refused here.
    """
    suffixes = tuple(suffixes)
    if path.suffix.lower() not in suffixes:
        raise ErikError(f"{what} {path}: must end in {' or '.join(suffixes)}")
    if path.is_dir():
        raise ErikError(f"{what} {path}: is a folder")
    resolved = path.resolve()
    for inp in inputs:
        if inp is not None and pathlib.Path(inp).resolve() == resolved:
            raise ErikError(f"{what} {path}: is also an input of this command (it would be overwritten)")
    parent = resolved.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ErikError(f"{what} {path}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ErikError(f"{what} {path}: cannot write in {parent}")


def check_usd_and_csv_outputs(
    out: pathlib.Path | None,
    out_csv: pathlib.Path | None,
    inputs: Iterable[pathlib.Path | None],
    robot_csv: pathlib.Path | None = None,
    frames_csv: pathlib.Path | None = None,
) -> None:
    """``--out`` (a USD file), ``--csv``, ``--robot-csv`` and ``--frames-csv`` of ``erik warp`` / ``erik animate``.

    At least one of them is needed (``--out`` may be left out when a CSV is written, e.g.
    for a URDF robot); no two name the same file.
    """
    inputs = tuple(inputs)
    named = (("--out", out), ("--csv", out_csv), ("--robot-csv", robot_csv), ("--frames-csv", frames_csv))
    given = [(o, p) for o, p in named if p is not None]
    if not given:
        raise ErikError("nothing to write: give --out (a USD file) or a CSV output (--csv)")
    for opt, path in given:
        check_output(path, USD_WRITE_SUFFIXES if opt == "--out" else CSV_SUFFIXES, opt, inputs=inputs)
    for i, (oa, pa) in enumerate(given):
        for ob, pb in given[i + 1 :]:
            if pa.resolve() == pb.resolve():
                raise ErikError(f"{ob} and {oa} name the same file")


def wrote(outputs: tuple[pathlib.Path, ...]) -> str:
    """``"a.usda and a.csv"``: the files a job wrote, for its summary line."""
    return " and ".join(str(p) for p in outputs)


def _stamp(path: pathlib.Path) -> tuple[int, int, int, int] | None:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_dev, st.st_ino, st.st_mtime_ns, st.st_size


@contextmanager
def interruptible(*outputs: pathlib.Path | None) -> Iterator[None]:
    """SIGTERM and SIGHUP raise ``Terminated`` in the block (its temporary files are removed).

    The exception's ``note`` says which ``outputs`` the block had already renamed into
    place before the signal arrived (a file that is new or replaced since the block began)
    — normally none: ``erik: interrupted (SIGTERM); no output written``. cli/main.py
    prints that line and exits with 128 + the signal's number.
    """
    paths = [p for p in outputs if p is not None]
    before = [_stamp(p) for p in paths]
    try:
        with terminate_as_interrupt():
            yield
    except Terminated as exc:
        written = tuple(p for p, s in zip(paths, before, strict=True) if _stamp(p) != s)
        exc.note = f"wrote {wrote(written)} before it arrived" if written else "no output written"
        raise


def frame_order(n_postures: int, n_targets: int) -> tuple[IntArray, IntArray]:
    """(posture index, target index) of each output frame: posture-major, shape (P·T,) each."""
    pi, ti = np.meshgrid(np.arange(n_postures), np.arange(n_targets), indexing="ij")
    return pi.reshape(-1), ti.reshape(-1)


def _literal_frame_data(b: Any) -> dict[str, AnyArray]:
    """``erik:literalOrientationError`` / ``erik:halfTurnUsed`` per frame, when ``b`` carries them."""
    out: dict[str, AnyArray] = {}
    for attr, name in (
        ("literal_orientation_error", "erik:literalOrientationError"),
        ("half_turn_used", "erik:halfTurnUsed"),
    ):
        v = getattr(b, attr, None)
        if v is not None:
            out[name] = np.asarray(v).reshape(-1)
    return out


def _per_frame_targets(targets_wxyz: ArrayLike, pi: IntArray, ti: IntArray) -> AnyArray:
    """(P·T, 4) targets of the frames: rows of a (T, 4) set, or the (P, T, 4) per-solve targets."""
    q = np.asarray(targets_wxyz, dtype=np.float64)
    return q[pi, ti] if q.ndim == 3 else q[ti]


def write_warp_usd(
    path: str | pathlib.Path,
    skeleton: Skeleton,
    posture_names: Sequence[str],
    target_names: Sequence[str],
    targets_wxyz: ArrayLike,
    run: HasBatchResult,
    fps: float = DEFAULT_FPS,
    rig: Any = None,
    extra_frame_data: Mapping[str, Any] | None = None,
) -> pathlib.Path:
    """USD output: one time code per (posture, target), 1 … P·T, posture-major.

    Every frame carries time-sampled ``erik:postureName``, ``erik:targetName``,
    ``erik:target`` (quatd), ``erik:error``, ``erik:orientationError``,
    ``erik:postureError`` and ``erik:converged`` on the Animation prim (``erik:target``:
    the tip's target orientation in the skeleton's space, docs/own-rig.md), and
    ``erik:sampleNames`` reads ``"<posture>|<target>"``. ``rig`` (``JointAnimation.rig``
    of the library) writes onto the library's own joints and rest transforms.
    ``targets_wxyz`` is (T, 4), one per target, or (P, T, 4), one per solve (points
    looked at: each solve aimed with its own). ``extra_frame_data`` adds per-frame
    attributes (P·T values each, posture-major), e.g. a look-at's ``erik:aimErrorDeg``.
    """
    from ..io.usd import write_joint_animation

    b = run.result
    nP, nT = b.error.shape
    pi, ti = frame_order(nP, nT)
    pn = [str(posture_names[i]) for i in pi]
    tn = [str(target_names[j]) for j in ti]
    return write_joint_animation(
        path,
        skeleton,
        b.angles.reshape(nP * nT, -1),
        names=[f"{a}|{c}" for a, c in zip(pn, tn, strict=False)],
        time_codes_per_second=fps,
        frame_data={
            "erik:postureName": pn,
            "erik:targetName": tn,
            "erik:target": _per_frame_targets(targets_wxyz, pi, ti),
            "erik:error": b.error.reshape(-1),
            "erik:orientationError": b.orientation_error.reshape(-1),
            "erik:postureError": b.posture_error.reshape(-1),
            "erik:converged": b.converged.reshape(-1),
            **_literal_frame_data(b),
            **(extra_frame_data or {}),
        },
        stage_data={
            "erik:kind": "warpResult",
            "erik:postureNames": [str(s) for s in posture_names],
            "erik:targetNames": [str(s) for s in target_names],
        },
        doc=f"erik warp of {nP} postures × {nT} targets on {skeleton.name!r}: one time code per pair (docs/warp.md)",
        rig=rig,
    )


def write_warp_outputs(
    out_usd: str | pathlib.Path | None,
    out_csv: str | pathlib.Path | None,
    skeleton: Skeleton,
    posture_names: Sequence[str],
    target_names: Sequence[str],
    targets_wxyz: ArrayLike,
    run: HasBatchResult,
    degrees: bool = False,
    fps: float = DEFAULT_FPS,
    rig: Any = None,
    robot_csv: str | pathlib.Path | None = None,
    zero_rig: Rig | None = None,
    extra_frame_data: Mapping[str, Any] | None = None,
) -> None:
    """Write the USD, CSV and robot CSV outputs asked for; all appear together or none does.

    The robot CSV (docs/robot.md; ``erik stream`` plays it) holds one row per frame of the
    USD output, ``time_s`` = (frame − 1) / ``fps``, one column per joint of the chain, and
    records the zero of ``zero_rig`` (docs/urdf.md, "Robot CSV: the zero it was written against").
    """
    with ExitStack() as stack:
        if out_usd is not None:
            tmp_usd = stack.enter_context(atomic_path(out_usd))
            write_warp_usd(
                tmp_usd, skeleton, posture_names, target_names, targets_wxyz, run, fps, rig, extra_frame_data
            )
        if out_csv is not None:
            tmp_csv = stack.enter_context(atomic_path(out_csv))
            write_warp_csv(tmp_csv, skeleton, posture_names, target_names, run, degrees, extra_columns=True)
        if robot_csv is not None:
            tmp_robot = stack.enter_context(atomic_path(robot_csv))
            angles = run.result.angles.reshape(-1, skeleton.n_joints)
            write_robot_csv(
                tmp_robot, np.arange(len(angles)) / fps, angles, skeleton.names, degrees=degrees, rig=zero_rig
            )


#: The columns of ``erik animate --frames-csv`` (docs/warp.md): per output frame, the
#: solve's errors, the filtered pose's errors, the filter's deviation, the literal error
#: and half-turn flag (issue 14 item 3), the look-at's aim error and status. Errors are the
#: paper's dimensionless measures in [0, 1] (Eq. 19–21), ``*_deg`` angles in degrees
#: (``erik.io.warp_csv.z_to_degrees``), flags 1 or 0; a column that does not apply (no
#: filter, a solver that does not report the literal error, orientation targets) is empty.
FRAMES_CSV_COLUMNS = (
    "time_s",
    "error",
    "orientation_error",
    "orientation_error_deg",
    "posture_error",
    "converged",
    "filtered_error",
    "filtered_orientation_error",
    "filtered_orientation_error_deg",
    "filtered_posture_error",
    "filtered_over_threshold",
    "deviation_deg",
    "literal_orientation_error",
    "literal_orientation_error_deg",
    "half_turn_used",
    "aim_error_deg",
    "look_at_status",
)


def _g(v: float) -> str:
    return "" if v != v else f"{v:.9g}"  # NaN: empty


def write_frames_csv(path: str | pathlib.Path, run: Any) -> pathlib.Path:
    """``erik animate --frames-csv``: one row per output frame, ``FRAMES_CSV_COLUMNS``.

    Args:
        run: An ``erik.jobs.animate.AnimateRun`` (its ``sequence`` holds the filter
            report and the look-ats).
    """
    import csv

    from ..io.warp_csv import z_to_degrees

    seq = run.sequence
    rep = None if seq is None else seq.report
    looks = None if seq is None else seq.look_at
    lit = run.literal_orientation_error
    p = pathlib.Path(path)
    with open(p, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(FRAMES_CSV_COLUMNS)
        for f in range(len(run)):
            row: list[str | int] = [f"{run.times_s[f]:.9g}", _g(run.error[f]), _g(run.orientation_error[f])]
            row += [_g(z_to_degrees(float(run.orientation_error[f]))), _g(run.posture_error[f]), int(run.converged[f])]
            if rep is None:
                row += [""] * 6
            else:
                o = float(rep.orientation_error[f])
                row += [_g(rep.error[f]), _g(o), _g(z_to_degrees(o)), _g(rep.posture_error[f])]
                row += [int(rep.over_threshold[f]), _g(rep.deviation_deg[f])]
            if lit is None or run.half_turn_used is None:
                row += ["", "", ""]
            else:
                row += [_g(lit[f]), _g(z_to_degrees(float(lit[f]))), int(run.half_turn_used[f])]
            row += ["", ""] if looks is None else [_g(np.degrees(looks[f].aim_error_rad)), looks[f].status]
            w.writerow(row)
    return p


def _animate_frame_data(run: Any, tip_targets: AnyArray) -> dict[str, Any]:
    """The per-frame ``erik:`` attributes of ``erik animate``'s USD output (docs/warp.md)."""
    seq = run.sequence
    rep = None if seq is None else seq.report
    data: dict[str, Any] = {
        "erik:target": tip_targets,
        "erik:error": run.error,
        "erik:orientationError": run.orientation_error,
        "erik:postureError": run.posture_error,
        "erik:converged": run.converged,
    }
    if run.literal_orientation_error is not None and run.half_turn_used is not None:
        data["erik:literalOrientationError"] = run.literal_orientation_error
        data["erik:halfTurnUsed"] = run.half_turn_used
    if rep is not None:  # the filtered pose's errors (issue 14 item 5): what the animation shows
        data["erik:filteredError"] = rep.error
        data["erik:filteredOrientationError"] = rep.orientation_error
        data["erik:filteredPostureError"] = rep.posture_error
        data["erik:filterDeviationDeg"] = rep.deviation_deg
    if seq is not None and seq.look_at is not None:
        data["erik:aimErrorDeg"] = np.array([np.degrees(r.aim_error_rad) for r in seq.look_at])
        data["erik:lookAtStatus"] = [r.status for r in seq.look_at]
    return data


def write_animate_outputs(
    out_usd: str | pathlib.Path | None,
    out_csv: str | pathlib.Path | None,
    skeleton: Skeleton,
    run: Any,
    degrees: bool = False,
    rig: Any = None,
    tip_targets: ArrayLike | None = None,
    zero_rig: Rig | None = None,
    frames_csv: str | pathlib.Path | None = None,
) -> None:
    """``erik animate``'s USD animation (time code = time · rate), robot CSV and frames CSV: all or none.

    ``run`` is an ``erik.jobs.animate.AnimateRun``. ``rig`` (``JointAnimation.rig`` of the
    keyframes) writes onto their joints and rest transforms. ``erik:target`` holds
    ``tip_targets`` (the tip's target orientation in the skeleton's space, (F, 4); default
    the solver's targets); with a filter the USD also carries per frame the filtered
    pose's errors (``erik:filteredError`` …) and the deviation ``erik:filterDeviationDeg``
    [deg]. The robot CSV records the zero of ``zero_rig`` (docs/urdf.md, "Robot CSV: the
    zero it was written against"); ``frames_csv``: ``write_frames_csv``.
    """
    with ExitStack() as stack:
        if out_usd is not None:
            from ..io.usd import write_joint_animation

            tmp_usd = stack.enter_context(atomic_path(out_usd))
            rep = None if run.sequence is None else run.sequence.report
            write_joint_animation(
                tmp_usd,
                skeleton,
                run.filtered_rad,
                names=[f"frame_{i:05d}" for i in range(len(run))],
                time_codes=run.times_s * run.rate_hz,
                time_codes_per_second=run.rate_hz,
                frame_data=_animate_frame_data(
                    run, run.targets_wxyz if tip_targets is None else np.asarray(tip_targets)
                ),
                stage_data={
                    "erik:kind": "animation",
                    "erik:filter": "none" if run.params is None else repr(run.params),
                    **(
                        {}
                        if rep is None
                        else {
                            "erik:filterDeviationMeanDeg": rep.deviation_mean_deg,
                            "erik:filterDeviationMaxDeg": rep.deviation_max_deg,
                        }
                    ),
                },
                doc=f"erik animate on {skeleton.name!r}: {len(run)} frames at {run.rate_hz:g} Hz (docs/warp.md)",
                rig=rig,
            )
        if out_csv is not None:
            tmp_csv = stack.enter_context(atomic_path(out_csv))
            write_robot_csv(tmp_csv, run.times_s, run.filtered_rad, skeleton.names, degrees=degrees, rig=zero_rig)
        if frames_csv is not None:
            write_frames_csv(stack.enter_context(atomic_path(frames_csv)), run)


# --- the same per-frame data on a file another program exported (the Blender add-on) -----


def animation_frame_data(run: Any, tip_targets: ArrayLike) -> dict[str, Any]:
    """``erik animate``'s per-frame ``erik:`` attributes for any run of the same shape (the add-on's exports).

    ``run`` has an ``AnimateRun``'s ``error``, ``orientation_error``, ``posture_error``,
    ``converged`` (F,), ``literal_orientation_error`` / ``half_turn_used`` (F,) or None and
    ``sequence`` (or None) with ``report`` (a ``FilterReport`` or None) and ``look_at``;
    ``tip_targets`` (F, 4) (w, x, y, z). docs/blender.md, "The per-frame errors".
    """
    return _animate_frame_data(run, np.asarray(tip_targets, dtype=np.float64))


def filter_stage_data(report: Any) -> dict[str, float]:
    """``erik:filterDeviationMeanDeg`` / ``erik:filterDeviationMaxDeg`` [deg] of a ``FilterReport`` ({} for None)."""
    if report is None:
        return {}
    return {
        "erik:filterDeviationMeanDeg": report.deviation_mean_deg,
        "erik:filterDeviationMaxDeg": report.deviation_max_deg,
    }


def add_frame_data_to_usd(
    path: str | pathlib.Path, time_codes: ArrayLike, frame_data: Mapping[str, Any], stage_data: Mapping[str, Any]
) -> pathlib.Path:
    """Add ``erik:`` attributes to the bound SkelAnimation of a file another program wrote (Blender's export).

    ``frame_data`` time-sampled at ``time_codes`` (F,) (the file's own), ``stage_data``
    constant (``erik.io.usd.extras.write_extras``); the file is rewritten in place through a
    temporary file, nothing else in it changes. ErikError unless exactly one animation is bound.
    """
    from ..io.usd import export_stage, open_stage
    from ..io.usd.extras import write_extras

    p, stage = open_stage(path)
    rels = [prim.GetRelationship("skel:animationSource") for prim in stage.Traverse()]
    bound = sorted({str(t) for r in rels if r for t in r.GetTargets()})
    prim = stage.GetPrimAtPath(bound[0]) if len(bound) == 1 else None
    if prim is None or not prim or prim.GetTypeName() != "SkelAnimation":
        raise ErikError(f"{p}: needs one bound SkelAnimation, found {bound or 'none'} (export one animated armature)")
    write_extras(prim, np.asarray(time_codes, dtype=np.float64).reshape(-1), frame_data, stage_data)
    return export_stage(stage, p)
