"""``erik stream``: play a joint animation on a serial robot through the bridge (click glue only).

Exit statuses (docs/robot.md): 0 done; 2 bad input or a port that cannot be opened;
130 Ctrl-C / SIGINT; 128 + N for signal N otherwise (143 SIGTERM, 129 SIGHUP). An
interrupted run eases to rest (unless --no-rest) and prints its summary; a second signal
stops at once and prints the last commanded pose.
"""

from __future__ import annotations

import math

import click
import numpy as np

from erik.motion_filter import DEFAULT_PRESET, DEFAULT_RATE_HZ, PRESETS
from erik.robot import PROTOCOL_NAMES
from erik.robot.calibration import Calibration
from erik.robot.calibration_zero import load_rig_to_check
from erik.robot.player import DryRun, dry_run, dry_run_schedule, load_stream
from erik.robot.session import Progress, StreamInterrupted, StreamSummary, signal_name, stream_animation
from erik.robot.stats import DEFAULT_DEVIATION_BOUND_DEG, BridgeStats, FilterDeviation, dry_run_deviation

from ._options import chain_options, echo_warnings


def _per_joint(calibration: Calibration, counts: tuple[int, ...]) -> str:
    return ", ".join(f"{n}: {c}" for n, c in zip(calibration.joint_names, counts, strict=False) if c)


def _summary_line(summary: StreamSummary, calibration: Calibration) -> str:
    stats = summary.stats
    parts = [f"{stats.frames_sent} frames sent"]
    if stats.clamped_requests:
        per = _per_joint(calibration, stats.clamped_requests_per_joint)
        parts.append(f"{stats.clamped_requests} requested values outside the joint limits were clamped ({per})")
    else:
        parts.append("no requested value needed clamping")
    if stats.clamped_commands:
        per = _per_joint(calibration, stats.clamped_commands_per_joint)
        parts.append(f"{stats.clamped_commands} commands clamped to the servo limits ({per})")
    parts.append(_deviation_part(stats.filter_deviation))
    return "; ".join(parts)


def _deviation_part(dev: FilterDeviation) -> str:
    """The motion filter's deviation from the requested poses, for a summary line (docs/robot.md)."""
    if not dev.frames:
        return "motion filter: no frame was sent toward a requested pose (no deviation to measure)"
    return (
        f"motion filter: deviation from the requested poses {dev.mean_deg:.2f}° mean / {dev.max_deg:.2f}° max "
        f"over {dev.frames} frames, {dev.over_bound} over the bound {dev.bound_deg:g}°"
    )


def _deviation_warnings(dev: FilterDeviation, filter_name: str) -> tuple[str, ...]:
    """One warning when frames deviated more than the bound from their requests, else none."""
    if not dev.over_bound:
        return ()
    return (
        f"{dev.over_bound} of {dev.frames} frames sent deviate more than {dev.bound_deg:g}° from the requested "
        f"poses (worst {dev.max_deg:.2f}° on {dev.max_joint} at t={dev.max_t_s:.2f} s): the motion filter "
        f"{filter_name!r} cannot follow the animation there; a lower --speed or a faster --filter preset "
        "brings them closer",
    )


def _rate_line(summary: StreamSummary) -> str:
    timing = summary.timing
    if timing is None:
        return "rate: too few frames to measure"
    return (
        f"rate: {timing.achieved_rate_hz:.2f} Hz achieved (requested {summary.rate_hz:g} Hz); frame interval "
        f"mean {timing.mean_interval_s * 1e3:.2f} ms, jitter (sd) {timing.sd_interval_s * 1e3:.2f} ms, "
        f"max {timing.max_interval_s * 1e3:.2f} ms"
    )


#: What each flow mode means, for the summary (BridgeStats.flow_mode).
_FLOW_MODES = {
    "ack": "the device's answers tell what it applied",
    "queue": "the port's output queue tells what left it",
    "none": "nothing tells: the device does not answer and the port does not report its queue; "
    "a frame counts as taken when written",
    "detect": "no answer seen yet",
}


def _flow_line(stats: BridgeStats) -> str:
    """The bridge's flow-control counters and latency, each saying what it counts."""
    mode = _FLOW_MODES.get(stats.flow_mode, stats.flow_mode)
    line = (
        f"flow control: {stats.flow_mode} ({mode}); {stats.frames_acked} frames acked, "
        f"{stats.frames_dropped_stale} ticks dropped as stale (device behind or stalled), "
        f"{stats.stalls_detected} stalls detected, {stats.write_timeouts} write timeouts"
    )
    if stats.frames_acked:
        line += (
            f"; latency written → taken mean {stats.latency_mean_s * 1e3:.1f} ms, "
            f"max {stats.latency_max_s * 1e3:.1f} ms"
        )
    else:
        line += "; latency not measured (nothing acked)"
    return line


def _start_line(stats: BridgeStats) -> str:
    """Where the bridge found the robot (one line, printed at start)."""
    return f"start: {stats.start_note or stats.start_pose}; moving to the animation's first pose before playing"


def _link(stats: BridgeStats, stalled: bool) -> str:
    """The link's state in a progress line: a stall (port open) is never called a lost port."""
    if stalled:
        return f"device stalled (port open, {stats.stalls_detected} stalls so far), waiting for it"
    if stats.connected:
        return "connected"
    return f"port lost, reconnecting ({stats.write_errors} write errors)"


def _left_at_line(summary: StreamSummary, calibration: Calibration) -> str:
    """Where a second signal left the robot: the last commanded pose [deg] per joint."""
    second = signal_name(summary.signals[1]) if len(summary.signals) > 1 else "Ctrl-C"
    pose = ", ".join(
        f"{n} {d:.2f}" for n, d in zip(calibration.joint_names, np.degrees(summary.final_rad), strict=True)
    )
    return f"second signal ({second}): stopped at once, NOT at rest; last commanded pose [deg]: {pose or 'none sent'}"


def _dry_run_line(result: DryRun, calibration: Calibration, rate_hz: float, dev: FilterDeviation) -> str:
    clamped = result.clamped_requests_per_joint
    line = f"dry run: {len(result.frames)} frames at {rate_hz:g} Hz"
    if any(clamped):
        per = _per_joint(calibration, clamped)
        line += f"; {sum(clamped)} requested values outside the joint limits were clamped ({per})"
    else:
        line += "; no requested value needed clamping"
    if any(result.clamped_commands_per_joint):
        line += f"; {sum(result.clamped_commands_per_joint)} commands clamped to the servo limits"
    return f"{line}; {_deviation_part(dev)}"


@click.command("stream")
@click.argument("animation", type=click.Path(dir_okay=False))
@click.option(
    "--calibration",
    "calibration_path",
    required=True,
    type=click.Path(dir_okay=False),
    help="Robot calibration TOML (docs/robot.md).",
)
@click.option("--protocol", default="ascii", show_default=True, help=f"Wire protocol: {', '.join(PROTOCOL_NAMES)}.")
@click.option(
    "--port",
    default=None,
    help="Serial device or pyserial URL (/dev/ttyACM0, COM3, loop://, spy://...). Not needed with --dry-run.",
)
@click.option(
    "--rate", "rate_hz", default=DEFAULT_RATE_HZ, show_default=True, type=float, help="Output frame rate [Hz]."
)
@click.option(
    "--filter",
    "filter_name",
    default=DEFAULT_PRESET,
    show_default=True,
    help=f"Motion-filter preset: {', '.join(PRESETS)}.",
)
@click.option(
    "--hold-timeout",
    "hold_timeout_s",
    default=0.5,
    show_default=True,
    type=click.FloatRange(min=0.0, min_open=True),
    help="Hold the pose if no new frame arrives for this long [s].",
)
@click.option(
    "--speed",
    default=1.0,
    show_default=True,
    type=click.FloatRange(min=0.0, min_open=True, max=1000.0),
    help="Playback speed factor.",
)
@click.option("--loops", default=1, show_default=True, type=click.IntRange(min=1), help="Times to play the animation.")
@click.option(
    "--baud", "baudrate", default=None, type=click.IntRange(min=1), help="Baud rate (default: the calibration's)."
)
@click.option("--no-rest", is_flag=True, help="Do not move to the rest pose when finished.")
@click.option(
    "--dry-run", "dry_run_flag", is_flag=True, help="Print the frames that would be sent (computed offline, no port)."
)
@click.option(
    "--skeleton",
    "skeleton_path",
    default=None,
    metavar="FILE",
    type=click.Path(dir_okay=False),
    help="Check the animation's recorded angle zero against this skeleton (a URDF, a USD file, a preset).",
)
@click.option(
    "--rig",
    "rig_path",
    default=None,
    metavar="RIG.toml",
    type=click.Path(dir_okay=False),
    help="Rig file completing --skeleton (default skeleton: the one the rig file names).",
)
@chain_options()
@click.option("--quiet", "-q", is_flag=True, help="Only print the summary.")
def stream(
    animation: str,
    calibration_path: str,
    protocol: str,
    port: str | None,
    rate_hz: float,
    filter_name: str,
    hold_timeout_s: float,
    speed: float,
    loops: int,
    baudrate: int | None,
    no_rest: bool,
    dry_run_flag: bool,
    skeleton_path: str | None,
    rig_path: str | None,
    root: str | None,
    tip: str | None,
    quiet: bool,
) -> None:
    """Stream ANIMATION (.csv or .usda) to a servo controller, filtered and clamped.

    \b
    Examples:
      erik stream assets/robot/gaze_sweep.csv \\
          --calibration assets/robot/erik-c5.calibration.toml \\
          --protocol maestro --port /dev/ttyACM0
      erik stream assets/robot/gaze_sweep.csv \\
          --calibration assets/robot/erik-c5.calibration.toml --dry-run

    Ctrl-C, SIGTERM and SIGHUP end the animation and ease to the rest pose (unless
    --no-rest), then print the summary; a second signal stops at once and prints where
    the robot was left. Exit status 130 for Ctrl-C, 128 + the signal number otherwise.

    Angle zero: a robot CSV that records the zero it was written against is refused when
    it differs from the calibration's [robot] rig_zero, or from the rig of --skeleton /
    --rig, before any port is opened; the zero played against is printed first.

    Docs: docs/robot.md.
    """
    if not (math.isfinite(rate_hz) and 1.0 <= rate_hz <= 1000.0):
        raise click.BadParameter(f"must be between 1 and 1000 Hz, got {rate_hz:g}", param_hint="--rate")
    if (root is not None or tip is not None) and skeleton_path is None and rig_path is None:
        raise click.UsageError("--root / --tip choose the chain of --skeleton (or of --rig's skeleton); give one")
    to_check = load_rig_to_check(skeleton_path, rig_path, root=root, tip=tip)
    rig, rig_source = to_check if to_check is not None else (None, "")
    source = load_stream(animation, calibration_path, protocol, filter_name, rig=rig, rig_source=rig_source)
    calibration, proto = source.calibration, source.protocol
    if not quiet:
        click.echo(
            f"{animation}: {source.n_frames} frames, {source.duration_s:.2f} s; robot {calibration.name!r} "
            f"({calibration.n_joints} joints), protocol {proto.name}, {rate_hz:g} Hz, filter {filter_name!r}"
        )
        if source.unused_joints:
            click.echo(f"note: animation joint(s) without calibration, not sent: {', '.join(source.unused_joints)}")
        click.echo(source.zero.line())

    if dry_run_flag:
        result = dry_run(
            calibration, proto, source.times_s, source.angles_rad, rate_hz, filter_name, speed=speed, loops=loops
        )
        if not quiet:
            for t, frame in zip(result.times_s, result.frames, strict=True):
                click.echo(f"t={t:8.3f}s  {proto.describe(frame)}")
        sched = dry_run_schedule(source.times_s, source.angles_rad, speed, loops)
        dev = dry_run_deviation(calibration, result.times_s, result.positions_rad, *sched, DEFAULT_DEVIATION_BOUND_DEG)
        echo_warnings(_deviation_warnings(dev, filter_name))
        click.echo(_dry_run_line(result, calibration, rate_hz, dev))
        return

    if port is None:
        raise click.UsageError("--port is required (or use --dry-run)")

    def progress(p: Progress) -> None:
        s = p.stats
        link = _link(s, p.stalled)
        click.echo(
            f"loop {p.loop_index + 1}/{p.n_loops} frame {p.frame_index + 1}/{p.n_frames}: "
            f"{s.frames_sent} frames sent, {s.achieved_rate_hz:.1f} Hz, {link}"
        )

    summary = stream_animation(
        calibration,
        proto,
        port,
        source.times_s,
        source.angles_rad,
        rate_hz=rate_hz,
        filter_params=filter_name,
        hold_timeout_s=hold_timeout_s,
        baudrate=baudrate,
        speed=speed,
        loops=loops,
        rest=not no_rest,
        on_progress=None if quiet else progress,
        on_rest=None if quiet else lambda: click.echo("moving to the rest pose…"),
        on_start=None if quiet else lambda s: click.echo(_start_line(s)),
    )
    # printed on Ctrl-C and signals too: what was sent, what had to be clamped, how far the filter lagged
    echo_warnings(_deviation_warnings(summary.stats.filter_deviation, filter_name))
    click.echo(_summary_line(summary, calibration))
    click.echo(_rate_line(summary))
    stats = summary.stats
    if stats.write_errors or stats.reconnects or stats.ticks_skipped:
        click.echo(
            f"link: {stats.write_errors} write errors, {stats.reconnects} reconnects, "
            f"{stats.ticks_skipped} ticks skipped (late)"
        )
    click.echo(_flow_line(stats))
    if not summary.start_reached and not summary.signals:
        click.echo(
            f"start: the animation's first pose was not reached in {summary.start_wait_s:.1f} s (a stall, a lost "
            "port or a slow servo); the animation played from where the robot was"
        )
    if stats.stop_timed_out:
        click.echo("stop: timed out before the rest pose was reached (the robot may not be at rest)")
    if summary.rest_aborted:
        click.echo(_left_at_line(summary, calibration))
    if isinstance(summary.error, StreamInterrupted):
        click.echo(f"erik: {summary.error}", err=True)
        raise click.exceptions.Exit(summary.error.signum + 128)
    if summary.error is not None:
        raise summary.error  # KeyboardInterrupt (Ctrl-C, SIGINT): "erik: interrupted", status 130


COMMANDS = [stream]
