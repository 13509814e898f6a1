"""Posture libraries as CSV: one row per posture, one column per joint (docs/urdf.md, "Posture CSV").

Format::

    name,joint_a1_deg,joint_a2_deg,joint_a3_rad
    reach,10,45,0.5
    rest,0,0,0

The first non-comment line is the header. Each joint column is ``<joint>_deg`` (degrees)
or ``<joint>_rad`` (radians), the unit chosen per column; ``<joint>`` is a joint name of
the skeleton the library is read for (URDF joint names, USD joint names), every joint of
the chain exactly once, in any order. An optional ``name`` column names the postures
(default ``posture_1``, ``posture_2``, … by row). erik's own warp CSV reads as a library
too: ``posture`` names the row (``posture/target``), its error columns are read past.
Blank lines and lines starting with
``#`` are ignored. Reading returns radians, columns in the skeleton's joint order.
Errors name the file, the line and the column (1-based) and say what was expected.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Sequence

import numpy as np

from .._types import FloatArray
from ..errors import FileFormatError, ParameterError
from .formats import is_csv

__all__ = ["POSTURE_UNIT_SUFFIXES", "check_library_path", "looks_like_posture_csv", "read_posture_csv"]

#: Column suffixes and the factor to radians.
POSTURE_UNIT_SUFFIXES: dict[str, float] = {"_deg": math.pi / 180.0, "_rad": 1.0}
_NAME = "name"
#: Columns of erik's own warp CSV (erik.io.warp_csv) that are not joints: read past, so a
#: warp's output is a library again ("posture" names the row, with its "target" after a "/").
_WARP_COLUMNS = frozenset(
    {
        "error",
        "orientation_error",
        "posture_error",
        "converged",
        "orientation_error_deg",
        "literal_orientation_error",
        "literal_orientation_error_deg",
        "half_turn_used",
    }
)
_TARGET_COLUMNS = ({"w", "x", "y", "z"}, {"yaw_deg", "pitch_deg", "roll_deg"}, {"point_x", "point_y", "point_z"})


def _expected(joint_names: Sequence[str]) -> str:
    shown = ", ".join(joint_names[:8]) + (", …" if len(joint_names) > 8 else "")
    return f"columns <joint>_deg or <joint>_rad for {shown} (optional: name)"


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _data_lines(path: str) -> list[tuple[int, list[str]]]:
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            text = fh.read()
    except UnicodeDecodeError:
        raise FileFormatError(path, "", "not a UTF-8 text file: expected a posture CSV") from None
    out = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        if line.strip() and not line.lstrip().startswith("#"):
            out.append((lineno, [f.strip() for f in next(csv.reader([line]))]))
    return out


def _header(
    path: str, lineno: int, fields: list[str], joint_names: Sequence[str]
) -> tuple[int, int, list[tuple[int, float]]]:
    """``(name column or -1, target column or -1, [(joint index, factor to rad) per column])``;
    joint index -1 for a column that is not a joint (name, target, a warp CSV's error columns)."""
    expected = _expected(joint_names)
    if any(_is_number(f) for f in fields):  # no header column is a number: this is a data row
        raise FileFormatError(
            path,
            f"line {lineno}",
            f"the first row must be a header naming the joints: expected {expected}; got numbers",
        )
    if any(set(fields) >= cols for cols in _TARGET_COLUMNS):
        raise FileFormatError(
            path, f"line {lineno}", f"this is a target CSV, not a posture library: expected {expected}"
        )
    index = {n: k for k, n in enumerate(joint_names)}
    seen: dict[int, int] = {}
    cols: list[tuple[int, float]] = []
    name_col = target_col = -1
    warp_csv = "posture" in fields and "target" in fields and _NAME not in fields
    for col, field in enumerate(fields, start=1):
        where = f"line {lineno}, column {col}"
        if field == _NAME or (warp_csv and field == "posture"):
            if name_col >= 0:
                raise FileFormatError(path, where, f"a second 'name' column (first: column {name_col + 1})")
            name_col = col - 1
            cols.append((-1, 0.0))
            continue
        if warp_csv and (field == "target" or field in _WARP_COLUMNS):
            target_col = col - 1 if field == "target" else target_col
            cols.append((-1, 0.0))
            continue
        suffix = next((s for s in POSTURE_UNIT_SUFFIXES if field.endswith(s)), None)
        if suffix is None:
            raise FileFormatError(path, where, f"column {field!r} has no unit suffix: expected {expected}")
        joint = field[: -len(suffix)]
        if joint not in index:
            raise FileFormatError(
                path, where, f"column {field!r}: no joint {joint!r} in the skeleton; expected {expected}"
            )
        k = index[joint]
        if k in seen:
            raise FileFormatError(path, where, f"joint {joint!r} has a second column (first: column {seen[k]})")
        seen[k] = col
        cols.append((k, POSTURE_UNIT_SUFFIXES[suffix]))
    missing = [n for k, n in enumerate(joint_names) if k not in seen]
    if missing:
        raise FileFormatError(
            path,
            f"line {lineno}",
            f"no column for joint(s) {', '.join(missing)}: expected {expected}",
        )
    return name_col, target_col, cols


def read_posture_csv(path: str | os.PathLike[str], joint_names: Sequence[str]) -> tuple[list[str], FloatArray]:
    """Read a posture library CSV for a skeleton with joints ``joint_names``.

    Args:
        path: The CSV file (module docstring).
        joint_names: The chain's joint names, root to tip, length n.
    Returns:
        ``(names, postures_rad)``: P posture names (unique) and angles [rad], shape (P, n),
        columns in ``joint_names`` order.
    Raises:
        FileFormatError: one line naming the file, line and column: a headerless file,
            a column without a unit suffix, an unknown, repeated or missing joint, a row of
            the wrong length, a value that is not a finite number, a repeated posture name,
            no rows.
        OSError: the file cannot be opened.
    """
    p = os.fspath(path)
    names_in = [str(n) for n in joint_names]
    if not names_in:
        raise ParameterError("read_posture_csv: joint_names is empty")
    lines = _data_lines(p)
    if not lines:
        raise FileFormatError(
            p, "line 1", f"empty: expected a header with {_expected(names_in)}, then one row per posture"
        )
    hline, hfields = lines[0]
    name_col, target_col, cols = _header(p, hline, hfields, names_in)
    header = list(hfields)
    names: list[str] = []
    rows: list[FloatArray] = []
    first_line: dict[str, int] = {}
    for lineno, fields in lines[1:]:
        if len(fields) != len(cols):
            col = min(len(fields), len(cols)) + 1
            raise FileFormatError(
                p,
                f"line {lineno}, column {col}",
                f"expected {len(cols)} values (one per header column), found {len(fields)}",
            )
        row = np.empty(len(names_in))
        for col, (field, (k, factor)) in enumerate(zip(fields, cols, strict=True), start=1):
            if k < 0:
                continue
            try:
                value = float(field)
            except ValueError:
                value = math.nan
                problem = "not a number"
            else:
                problem = "not a finite number"
            if not math.isfinite(value):
                raise FileFormatError(p, f"line {lineno}, column {col}", f"{header[col - 1]}: {problem}: {field!r}")
            row[k] = value * factor
        name = fields[name_col] if name_col >= 0 and fields[name_col] else f"posture_{len(rows) + 1}"
        if target_col >= 0:  # a warp CSV: one row per (posture, target)
            name = f"{name}/{fields[target_col]}"
        if name in first_line:
            raise FileFormatError(
                p,
                f"line {lineno}, column {name_col + 1}",
                f"posture name {name!r} repeats (first: line {first_line[name]})",
            )
        first_line[name] = lineno
        names.append(name)
        rows.append(row)
    if not rows:
        raise FileFormatError(p, f"line {hline + 1}", "no posture rows after the header")
    return names, np.array(rows, dtype=np.float64)


def looks_like_posture_csv(path: str | os.PathLike[str]) -> bool:
    """Whether a posture library path is a CSV (read with ``read_posture_csv`` and a skeleton), by suffix."""
    return is_csv(os.fspath(path))


def check_library_path(path: str | os.PathLike[str], skeleton_path: str | os.PathLike[str] | None) -> None:
    """Refuse a CSV posture library given without the skeleton whose joints it names.

    Raises:
        ParameterError: ``path`` is a CSV and ``skeleton_path`` is None; the message says
            what is expected (``--skeleton`` and the column format).
    """
    if not looks_like_posture_csv(path):
        return
    try:
        lines = _data_lines(os.fspath(path))
    except (OSError, FileFormatError):
        lines = []  # the reader says what is wrong with the file itself
    if lines and any(set(lines[0][1]) >= cols for cols in _TARGET_COLUMNS):
        raise ParameterError(
            f"{os.fspath(path)}: this is a target CSV ({','.join(lines[0][1])}), not a posture library: "
            "give it with --targets; the library is a USD posture library, or a posture CSV "
            "(<joint>_deg / <joint>_rad columns) with --skeleton"
        )
    if skeleton_path is None:
        raise ParameterError(
            f"{os.fspath(path)}: a posture CSV names joints but holds no skeleton: give the skeleton with "
            "--skeleton ROBOT.urdf (or a USD skeleton); its columns are <joint>_deg or <joint>_rad (optional: name)"
        )
