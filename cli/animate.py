"""``erik animate``: posture keyframes + a target track → filtered USD animation + robot CSV."""

from __future__ import annotations

import math
import pathlib

import click

from erik.jobs.animate import DEFAULT_FILTER, DEFAULT_RATE_HZ, AnimatePlan, AnimateSummary, run_animate
from erik.jobs.outputs import check_usd_and_csv_outputs
from erik.motion_filter import preset_names

from ._options import (
    USD_OUT,
    csv_option,
    degrees_option,
    echo_warnings,
    interruptible,
    look_at_note,
    look_at_option,
    out_option,
    progress,
    quiet_option,
    removed_note,
    rig_options,
    symmetric_option,
    targets_option,
    wrote,
)


def _header(plan: AnimatePlan) -> str:
    label = "no filter" if plan.filter_name is None else f"filter {plan.filter_name!r}"
    return (
        f"animate: {plan.keyframes.name} ({plan.skeleton}, {plan.n_keyframes} keyframes) along "
        f"{plan.targets.name} ({plan.n_samples} samples) at {plan.rate_hz:g} Hz, {label}"
        + ("" if plan.symmetric_endpoint else "; symmetric end-point off")
        + ("" if plan.target_space == "skeleton" else "; targets in world space")
        + ("" if plan.look_at is None else f"; points looked at {plan.look_at}")
    )


def _summary(s: AnimateSummary) -> str:
    F = s.frames
    filt = (
        "no filter"
        if s.max_speed is None or s.velocity_limit is None
        else f"filter max speed {math.degrees(s.max_speed):.1f}°/s (limit {math.degrees(s.velocity_limit):.1f}°/s)"
    )
    if s.deviation_mean_deg is not None and s.deviation_max_deg is not None:
        filt += (
            f", deviation from the solutions {s.deviation_mean_deg:.2f}° mean / {s.deviation_max_deg:.2f}° max, "
            f"{s.filtered_over_threshold} filtered frames over the threshold"
        )
    return (
        f"{F} frames at {s.plan.rate_hz:g} Hz ({s.duration_s:.2f} s): {s.converged} converged "
        f"({100.0 * s.converged / F:.1f}%, error ≤ {s.threshold}); "
        f"mean error {s.mean_error:.4f} (orientation {s.mean_orientation_error:.4f}, "
        f"posture {s.mean_posture_error:.4f} raw, α={s.error_aggravation}); "
        f"solved {s.frames_per_second:,.0f} frames/s (warm-started, {s.solve_seconds:.3f} s); {filt}"
        f"{look_at_note(s.plan.look_at, s.look_at_inside, s.look_at_unreachable, F)}"
        f"; total {s.total_seconds:.2f} s; wrote {wrote(s.outputs)}"
    )


@click.command("animate")
@click.argument("keyframes", type=click.Path(dir_okay=False, path_type=pathlib.Path))
@targets_option("Target track over time: a USD file with a time-sampled transform, or a CSV with a time_s column.")
@out_option(f"Output USD animation {USD_OUT}, one time code per output frame, onto the keyframes' rig.", required=False)
@csv_option("Also write the robot CSV: time_s and one column per joint of the chain (docs/robot.md).")
@click.option(
    "--frames-csv",
    "frames_csv",
    type=click.Path(dir_okay=False, path_type=pathlib.Path),
    default=None,
    help="Also write one row per frame: the solve's and the filtered pose's errors, the filter's deviation [deg].",
)
@rig_options("KEYFRAMES")
@symmetric_option()
@look_at_option()
@degrees_option("Robot CSV angles in degrees (columns *_deg) instead of radians.")
@click.option(
    "--rate",
    "rate_hz",
    type=click.FloatRange(min=1.0, max=10000.0),
    default=DEFAULT_RATE_HZ,
    show_default=True,
    help="Output rate [Hz]: one solve and one filter step per frame.",
)
@click.option(
    "--filter",
    "filter_name",
    default=DEFAULT_FILTER,
    show_default=True,
    metavar="PRESET",
    help=f"Nutty Motion Filter preset ({', '.join(preset_names())}), or 'none' for the raw solutions.",
)
@click.option(
    "--max-velocity",
    "max_velocity_deg",
    type=click.FloatRange(min=0.0, min_open=True),
    default=None,
    help="Override the preset's velocity limit [deg/s].",
)
@click.option(
    "--max-acceleration",
    "max_acceleration_deg",
    type=click.FloatRange(min=0.0, min_open=True),
    default=None,
    help="Override the preset's acceleration limit [deg/s²].",
)
@quiet_option()
def animate(
    keyframes: pathlib.Path,
    targets_path: pathlib.Path,
    out: pathlib.Path | None,
    out_csv: pathlib.Path | None,
    frames_csv: pathlib.Path | None,
    rig_path: pathlib.Path | None,
    skeleton_path: pathlib.Path | None,
    root: str | None,
    tip: str | None,
    target_space: str,
    symmetric_endpoint: bool | None,
    look_at: str | None,
    degrees: bool,
    rate_hz: float,
    filter_name: str,
    max_velocity_deg: float | None,
    max_acceleration_deg: float | None,
    quiet: bool,
) -> None:
    """Warp posture KEYFRAMES (a USD joint animation) along a target track over time.

    KEYFRAMES is a USD joint animation (erik's own, or a Blender export with --rig) or a
    robot CSV (time_s and the chain's joints) with --skeleton ROBOT.urdf. Targets are
    the tip bone's orientation in the skeleton's space (--target-space world: the scene).

    The keyframe postures are interpolated linearly and the target track is slerped to
    one frame every 1/RATE s over the span of both; each frame is solved by ERIK,
    warm-started from the previous frame's solution, and then passed through the Nutty
    Motion Filter at the output rate, so that no joint moves faster than the filter's
    velocity limit. Writes a USD animation and, with --csv, a robot joint-angle CSV.
    The summary gives the filter's deviation from the solutions (mean and max); a warning
    line says when filtered frames miss the error threshold. A track of points
    (point_x,point_y,point_z) is looked at (--look-at).

    \b
    Examples:
      erik animate assets/animations/lamp6_performance.usda --targets assets/targets/look_at.usda --out take.usda
      erik animate assets/animations/lamp6_performance.usda -t assets/targets/look_at.usda -o take.usda --csv take.csv --rate 100
      erik animate assets/animations/lamp6_performance.usda -t assets/targets/look_at.usda -o take.usda --filter Heavy --max-velocity 40
    """  # noqa: E501 (the examples print as they are written)
    check_usd_and_csv_outputs(
        out, out_csv, inputs=(keyframes, targets_path, rig_path, skeleton_path), frames_csv=frames_csv
    )
    with interruptible(out, out_csv, frames_csv):
        summary = run_animate(
            keyframes,
            targets_path,
            out,
            out_csv=out_csv,
            frames_csv=frames_csv,
            look_at=look_at,
            skeleton=skeleton_path,
            rig_file=rig_path,
            root=root,
            tip=tip,
            target_space=target_space,
            symmetric_endpoint=symmetric_endpoint,
            degrees=degrees,
            rate_hz=rate_hz,
            filter_name=filter_name,
            max_velocity_deg=max_velocity_deg,
            max_acceleration_deg=max_acceleration_deg,
            solving=lambda plan: progress(removed_note(plan.removed_temporaries) + _header(plan), plan.frames, quiet),
        )
    echo_warnings(summary.warnings)
    click.echo(_summary(summary))


COMMANDS = [animate]
