"""The outputs of a job: checks on their paths before any work starts, and what a signal left.

``erik warp`` and ``erik animate`` (and any caller of ``erik.jobs``) check their output
paths with ``check_usd_and_csv_outputs`` before solving, and run the job inside
``interruptible`` so that SIGTERM / SIGHUP remove the temporary files and say which
outputs, if any, were already in place.
"""

from __future__ import annotations

import os
import pathlib
from collections.abc import Iterable, Iterator
from contextlib import contextmanager

from .._atomic import Terminated, terminate_as_interrupt
from ..errors import ErikError
from ..io.formats import CSV_SUFFIXES, USD_WRITE_SUFFIXES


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
) -> None:
    """``--out`` (a USD file), ``--csv`` and ``--robot-csv`` of ``erik warp`` / ``erik animate``.

    At least one of them is needed (``--out`` may be left out when a CSV is written, e.g.
    for a URDF robot); no two name the same file.
    """
    inputs = tuple(inputs)
    given = [(o, p) for o, p in (("--out", out), ("--csv", out_csv), ("--robot-csv", robot_csv)) if p is not None]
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
