"""``erik warp``: a posture library × a target set → USD animation (+ CSV)."""

from __future__ import annotations

import pathlib

import click

from erik.hyperparameters import Hyperparameters
from erik.jobs.outputs import check_usd_and_csv_outputs
from erik.jobs.warp import DEFAULT_FPS, WarpPlan, WarpSummary, run_warp

from ._options import (
    USD_OUT,
    csv_option,
    degrees_option,
    interruptible,
    look_at_note,
    look_at_option,
    out_option,
    progress,
    quiet_option,
    removed_note,
    rig_options,
    robot_csv_option,
    symmetric_option,
    targets_option,
    wrote,
)

_HP = Hyperparameters()


#: The largest --fps: the CSV output's time_s column has 6 decimals, so results 1/MAX_FPS
#: apart stay distinct (at 3e6 two rows would both read 0.000000 and erik stream refuses).
MAX_FPS = 10_000.0


def _finite_fps(ctx: click.Context, param: click.Parameter, value: float) -> float:
    """click's FloatRange lets NaN through (every comparison with it is false)."""
    if value != value:
        raise click.BadParameter("must be a finite number > 0, got nan")
    return value


def _header(plan: WarpPlan) -> str:
    return (
        f"warp: {plan.library.name} ({plan.skeleton}, {plan.n_joints} joints): "
        f"{plan.n_postures} postures × {plan.n_targets} targets = {plan.solves} solves"
        + ("" if plan.symmetric_endpoint else "; symmetric end-point off")
        + ("" if plan.target_space == "skeleton" else "; targets in world space")
        + ("" if plan.look_at is None else f"; points looked at {plan.look_at}")
    )


def _summary(s: WarpSummary) -> str:
    p = s.plan
    N = s.solves
    return (
        f"{p.n_postures} postures × {p.n_targets} targets = {N} solves: {s.converged} converged "
        f"({100.0 * s.converged / N:.1f}%, error ≤ {s.threshold}); "
        f"mean error {s.mean_error:.4f} (orientation {s.mean_orientation_error:.4f}, "
        f"posture {s.mean_posture_error:.4f} raw, α={s.error_aggravation}); "
        f"{s.solve_seconds:.3f} s, {s.solves_per_second:,.0f} solves/s "
        f"on {s.threads} thread{'s' if s.threads != 1 else ''}"
        f"{look_at_note(p.look_at, s.look_at_inside, s.look_at_unreachable, N)}"
        f"; total {s.total_seconds:.2f} s; wrote {wrote(s.outputs)}"
    )


@click.command("warp")
@click.argument("library", type=click.Path(dir_okay=False, path_type=pathlib.Path))
@targets_option("Target set: .csv (w,x,y,z | yaw_deg,pitch_deg,roll_deg | point_x,point_y,point_z) or a USD track.")
@out_option(
    f"Output USD animation {USD_OUT}: one time code per (posture, target), onto the library's rig.", required=False
)
@csv_option("Also write one CSV row per (posture, target): angles and the three errors.")
@robot_csv_option("Also write a robot CSV of the same frames, 1/FPS s apart, in the chain's joint names (erik stream).")
@rig_options("LIBRARY")
@symmetric_option()
@look_at_option()
@degrees_option("CSV joint angles in degrees (columns *_deg) instead of radians (*_rad).")
@click.option("--posture", "only", multiple=True, metavar="NAME", help="Warp only this posture (repeatable).")
@click.option("--threads", type=click.IntRange(min=1), default=None, help="Solver threads (default: all cores).")
@click.option(
    "--threshold",
    type=click.FloatRange(min=0.0),
    default=_HP.threshold,
    help=f"Acceptance threshold on the combined error (default {_HP.threshold}, the paper's).",
)
@click.option(
    "--posture-weight",
    type=click.FloatRange(min=0.0),
    default=_HP.posture_weight,
    help=f"w_p of Eq. 19 (default {_HP.posture_weight}, the paper's).",
)
@click.option(
    "--fps",
    type=click.FloatRange(min=0.0, min_open=True, max=MAX_FPS),
    default=DEFAULT_FPS,
    show_default=True,
    callback=_finite_fps,
    help=(
        "timeCodesPerSecond of the USD output (how fast a viewer flips through the results), "
        f"at most {MAX_FPS:g} (the CSV's time_s has microseconds)."
    ),
)
@quiet_option()
def warp(
    library: pathlib.Path,
    targets_path: pathlib.Path,
    out: pathlib.Path | None,
    out_csv: pathlib.Path | None,
    robot_csv: pathlib.Path | None,
    rig_path: pathlib.Path | None,
    skeleton_path: pathlib.Path | None,
    root: str | None,
    tip: str | None,
    target_space: str,
    symmetric_endpoint: bool | None,
    look_at: str | None,
    degrees: bool,
    only: tuple[str, ...],
    threads: int | None,
    threshold: float,
    posture_weight: float,
    fps: float,
    quiet: bool,
) -> None:
    """Warp every posture of LIBRARY toward every target orientation.

    LIBRARY is a USD posture library (a UsdSkel.Animation whose time samples are the
    postures; docs/usd.md) — erik's own, or a Blender / Maya export with --rig — or a
    posture CSV with --skeleton ROBOT.urdf (docs/own-rig.md). Targets are the tip
    bone's orientation in the skeleton's space (--target-space world: in the scene).
    All postures × targets are solved in parallel; the USD output holds one time code
    per (posture, target), with the names of both and the errors as time-sampled erik:
    attributes. Ends with a summary line: how many converged, mean errors, time.
    Targets given as points (point_x,point_y,point_z) are looked at (--look-at); the
    summary says how many look-ats stopped short of their point.

    \b
    Examples:
      erik warp assets/libraries/lamp6_expressive.usda --targets assets/targets/yaw_sweep.csv --out warped.usda
      erik warp assets/libraries/lamp6_expressive.usda -t assets/targets/sphere.csv -o sphere.usda --csv sphere.csv --degrees
      erik warp assets/libraries/lamp6_expressive.usda -t assets/targets/look_at.usda -o look.usda --posture curious --posture shy
      erik warp arm.usda --rig arm.rig.toml -t targets.csv -o warped.usda
      erik warp postures.csv --skeleton robot.urdf -t targets.csv --robot-csv robot.csv --no-symmetric-endpoint
    """  # noqa: E501 (the examples print as they are written)
    check_usd_and_csv_outputs(
        out, out_csv, inputs=(library, targets_path, rig_path, skeleton_path), robot_csv=robot_csv
    )
    with interruptible(out, out_csv, robot_csv):
        summary = run_warp(
            library,
            targets_path,
            out,
            out_csv=out_csv,
            robot_csv=robot_csv,
            skeleton=skeleton_path,
            rig_file=rig_path,
            root=root,
            tip=tip,
            target_space=target_space,
            symmetric_endpoint=symmetric_endpoint,
            look_at=look_at,
            degrees=degrees,
            only=only,
            threads=threads,
            threshold=threshold,
            posture_weight=posture_weight,
            fps=fps,
            solving=lambda plan: progress(removed_note(plan.removed_temporaries) + _header(plan), plan.solves, quiet),
        )
    click.echo(_summary(summary))


COMMANDS = [warp]
