"""``erik rig init``: write a commented rig file for a USD or URDF skeleton (docs/own-rig.md)."""

from __future__ import annotations

import pathlib
import warnings

import click

from erik.io.rig_file_write import AXIS_HOW
from erik.jobs.rig_init import RIG_SUFFIX, RigInitSummary, run_rig_init

from ._options import chain_options


@click.group("rig")
def rig() -> None:
    """Rig files: the axes, limits and end segment a skeleton file does not store."""


def _names(names: tuple[str, ...]) -> str:
    return ", ".join(names) if names else "none"


def _report(s: RigInitSummary) -> list[str]:
    n = len(s.names)
    lines = [f"wrote {s.out}: {n} joint{'s' if n != 1 else ''}, {s.names[0]} → {s.names[-1]} (from {s.skeleton})"]
    by_how: dict[str, list[str]] = {}
    for nm, how in s.axes:
        by_how.setdefault(how or "the file", []).append(nm)
    for how, nms in by_how.items():
        word = "guessed from the animation (it turns each about that axis only)" if how == "animation" else None
        lines.append(f"  axes {word or AXIS_HOW.get(how, 'from ' + how)}: {_names(tuple(nms))}")
    if s.blank:
        lines.append(f"  axes BLANK (fill them in before --rig accepts the file): {_names(s.blank)}")
    if s.unset_limits:
        lines.append(f"  limits written as ±180° (set your limits): {_names(s.unset_limits)}")
    lines += [f"  note: {note}" for note in s.notes]
    return lines


@rig.command("init")
@click.argument("skeleton", type=click.Path(dir_okay=False, path_type=pathlib.Path))
@chain_options()
@click.option(
    "--out",
    "-o",
    "out",
    type=click.Path(dir_okay=False, path_type=pathlib.Path),
    default=None,
    help=f"Rig file to write (default: next to SKELETON, <stem>{RIG_SUFFIX}).",
)
@click.option("--force", is_flag=True, help="Overwrite an existing rig file.")
def init(skeleton: pathlib.Path, root: str | None, tip: str | None, out: pathlib.Path | None, force: bool) -> None:
    """Write a commented rig file for SKELETON (a USD export or a URDF) to finish by hand.

    Axes the file gives (a URDF's, erik's own) are filled in; an axis is guessed where
    the animation turns a joint about one axis only, else left blank ("") for you to
    fill in; limits the file does not give are written as ±180° (set your limits). Pass
    the finished file to erik warp / erik animate with --rig.

    \b
    Examples:
      erik rig init arm.usda --root Shoulder --tip Claw -o arm.rig.toml
      erik rig init robot.urdf --root base_link --tip tool0
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        summary = run_rig_init(skeleton, out=out, root=root, tip=tip, force=force)
    for line in _report(summary):
        click.echo(line)
    for w in caught:  # the reader's warnings not already among its notes
        if str(w.message) not in summary.notes:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


COMMANDS = [rig]
