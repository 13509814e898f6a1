"""Options shared by ``erik warp``, ``erik animate`` and ``erik rig``; progress display; first-run notice."""

from __future__ import annotations

import os
import pathlib
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TypeVar

import click

from erik._jit import JIT_ENABLED
from erik.io.formats import USD_WRITE_SUFFIXES, describe
from erik.io.rig_loader import TARGET_SPACES
from erik.jobs.look_at_targets import LOOK_AT_MODES
from erik.jobs.outputs import interruptible as interruptible
from erik.jobs.outputs import wrote as wrote

F = TypeVar("F", bound=Callable[..., Any])

_FILE = click.Path(dir_okay=False, path_type=pathlib.Path)

#: ``--out``'s list of suffixes in help texts.
USD_OUT = f"({describe(USD_WRITE_SUFFIXES)})"


def targets_option(help: str) -> Callable[[F], F]:
    return click.option("--targets", "-t", "targets_path", required=True, type=_FILE, help=help)


def out_option(help: str, required: bool = True) -> Callable[[F], F]:
    return click.option("--out", "-o", "out", required=required, default=None, type=_FILE, help=help)


def csv_option(help: str) -> Callable[[F], F]:
    return click.option("--csv", "out_csv", type=_FILE, default=None, help=help)


def robot_csv_option(help: str) -> Callable[[F], F]:
    return click.option("--robot-csv", "robot_csv", type=_FILE, default=None, help=help)


def degrees_option(help: str) -> Callable[[F], F]:
    return click.option("--degrees", is_flag=True, help=help)


def quiet_option() -> Callable[[F], F]:
    return click.option("--quiet", "-q", is_flag=True, help="No progress bar (the summary line is still printed).")


def chain_options() -> Callable[[F], F]:
    """``--root JOINT --tip JOINT``: the chain among a skeleton's bones (USD joint names, URDF link names)."""

    def deco(f: F) -> F:
        f = click.option(
            "--tip",
            default=None,
            metavar="JOINT",
            help="Last joint of the chain (USD joint name; URDF link name). Default: the file's only chain.",
        )(f)
        return click.option(
            "--root",
            default=None,
            metavar="JOINT",
            help="First joint of the chain (USD joint name; URDF link name). Default: the skeleton's root.",
        )(f)

    return deco


def rig_options(library: str) -> Callable[[F], F]:
    """``--rig``, ``--skeleton``, ``--root`` / ``--tip``, ``--target-space`` (docs/own-rig.md)."""

    def deco(f: F) -> F:
        f = click.option(
            "--target-space",
            type=click.Choice(TARGET_SPACES),
            default="skeleton",
            show_default=True,
            help="Targets are the tip bone's (tip link's) orientation in the skeleton's space, or in the world.",
        )(f)
        f = chain_options()(f)
        f = click.option(
            "--skeleton",
            "skeleton_path",
            type=_FILE,
            default=None,
            metavar="FILE",
            help=f"The skeleton (a URDF or a USD file) when {library} is a CSV.",
        )(f)
        return click.option(
            "--rig",
            "rig_path",
            type=_FILE,
            default=None,
            metavar="RIG.toml",
            help="Rig file with the axes, limits and end segment the skeleton does not store (erik rig init).",
        )(f)

    return deco


def symmetric_option() -> Callable[[F], F]:
    """``--symmetric-endpoint/--no-symmetric-endpoint`` (default: the rig's declaration, docs/own-rig.md)."""
    return click.option(
        "--symmetric-endpoint/--no-symmetric-endpoint",
        "symmetric_endpoint",
        default=None,
        help=(
            "Count the end-point rolled 180° about its aim as reached (paper §3.9). Default: the rig's "
            "declaration; erik's own files and the presets: on; a Blender export or a URDF: off unless declared."
        ),
    )


def look_at_option() -> Callable[[F], F]:
    """``--look-at from-end|from-root``: how points to look at are solved (docs/warp.md, "Look-at targets")."""
    return click.option(
        "--look-at",
        "look_at",
        type=click.Choice(LOOK_AT_MODES),
        default=None,
        help=(
            "For targets given as points (point_x,point_y,point_z, a USD lookAt track): from-end (the default) "
            "aims the end-point through the point as seen from the end-point itself; from-root aims parallel "
            "to the root → point line."
        ),
    )


def echo_warnings(lines: tuple[str, ...]) -> None:
    """Each line on stderr as ``erik: warning: <line>`` (a job's warnings are data; the CLI prints them)."""
    for line in lines:
        click.echo(f"erik: warning: {line}", err=True)


def look_at_note(mode: str | None, inside: int, unreachable: int, solves: int) -> str:
    """``"; look-at from-end: 2 of 40 stopped short (…)"`` for a summary line; "" for orientation targets."""
    if mode is None:
        return ""
    short = inside + unreachable
    why = f" ({inside} inside the end segment, {unreachable} not reachable within the limits)" if short else ""
    return f"; look-at {mode}: {short} of {solves} stopped short{why}"


def with_symmetric_flag(hyper: tuple[str, ...], flag: bool | None) -> tuple[str, ...]:
    """``erik evaluate``'s ``-H`` changes with the flag as ``symmetric_endpoint=…`` (None: unchanged).

    The flag and ``-H symmetric_endpoint=…`` are the same explicit choice: both given is refused.
    """
    if flag is None:
        return hyper
    if any(h.split("=", 1)[0].strip() == "symmetric_endpoint" for h in hyper):
        raise click.UsageError(
            "--symmetric-endpoint/--no-symmetric-endpoint and -H symmetric_endpoint=… both given; keep one"
        )
    return (*hyper, f"symmetric_endpoint={'true' if flag else 'false'}")


#: Printed on stderr before the first kernel compile of a fresh install (issue 13 item 9).
COMPILE_NOTICE = "compiling solver kernels (first run only) …"

#: The kernels whose compiled index files (``<module>.<function>-<line>.py<ver>.nbi``) the
#: first solve of warp / evaluate / demo (the batch kernel) and animate (one call) needs.
_KERNELS = ("_erik_batch.erik_solve_many", "solver_call.solve_call")


def kernels_cached(cache_dir: str | None = None) -> bool:
    """Whether numba's cache folder holds index files of the solver's kernels (no compile needed).

    ``cache_dir`` defaults to ``NUMBA_CACHE_DIR`` (set by ``erik._jit`` at import), else
    numba's own default next to the sources. True when the kernels are not compiled at all
    (``NUMBA_DISABLE_JIT=1``, no numba): nothing to wait for.
    """
    if not JIT_ENABLED:
        return True
    folder = cache_dir or os.environ.get("NUMBA_CACHE_DIR")
    root = pathlib.Path(folder) if folder else pathlib.Path(__file__).resolve().parent.parent / "erik" / "__pycache__"
    try:
        names = {f.name.rsplit("-", 1)[0] for f in root.rglob("*.nbi")}
    except OSError:
        return False
    return all(k in names for k in _KERNELS)


def compile_notice(cache_dir: str | None = None) -> None:
    """Print ``COMPILE_NOTICE`` on stderr when the kernels are not cached yet (``kernels_cached``)."""
    if not kernels_cached(cache_dir):
        click.echo(COMPILE_NOTICE, err=True)


@contextmanager
def progress(header: str, length: int, quiet: bool) -> Iterator[Callable[[int], None] | None]:
    """Print ``header`` on stderr, then a progress bar of ``length`` steps unless ``quiet``.

    Yields the bar's ``update`` (None when quiet), for a job's ``progress`` argument. The
    first-run notice (``compile_notice``) comes first: the job compiles its kernels next.
    """
    click.echo(header, err=True)
    compile_notice()
    if quiet:
        yield None
        return
    with click.progressbar(length=length, label="solving", file=sys.stderr, show_pos=True) as bar:
        yield bar.update


def removed_note(removed: tuple[pathlib.Path, ...]) -> str:
    """One line (newline included) naming how many stale temporary files a job removed; "" for none."""
    n = len(removed)
    return f"removed {n} temporary file{'s' if n != 1 else ''} left by killed runs\n" if n else ""
