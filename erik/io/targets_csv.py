"""Target sets as CSV (docs/usd.md, "Target sets"); numpy only.

A header line, then one row per target; lines starting with ``#`` are comments. An
optional ``name`` and ``time_s`` [s] column, and exactly one of ``w,x,y,z``
(quaternions), ``yaw_deg,pitch_deg,roll_deg`` (degrees, composed
QAA(Ŷ, yaw) · QAA(X̂, pitch) · QAA(Ẑ, roll), in a Y-up world where the end-point aims
along +Y at zero — yaw turns about the up axis; for a Z-up skeleton the
rig loader turns them onto Z up like a USD track, docs/own-rig.md "Frames") or ``point_x,point_y,point_z`` (points to
look at, in the skeleton's frame and length unit, kept as points: ``TargetSet.points``;
with them optional ``up_x,up_y,up_z`` up directions). Errors name the file, line and
column; a file without a header line is told which header is expected.
"""

from __future__ import annotations

import csv
import math
import pathlib

import numpy as np

from .._atomic import atomic_open
from .._types import ArrayLike
from ..errors import FileFormatError, TargetError
from ..rotations import ypr_quaternion
from .target_set import Y_AXIS, TargetSet

PathLike = str | pathlib.Path

_COLUMN_SETS = {
    "quaternion": ("w", "x", "y", "z"),
    "ypr": ("yaw_deg", "pitch_deg", "roll_deg"),
    "points": ("point_x", "point_y", "point_z"),
}


def _to_float(path: pathlib.Path, where: str, text: str) -> float:
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise FileFormatError(path, where, f"not a number: {text!r}") from None
    if not math.isfinite(v):
        raise FileFormatError(path, where, f"not a finite number: {text!r}")
    return v


def _data_lines(p: pathlib.Path) -> list[tuple[int, str]]:
    """``(line number, text)`` of the non-blank, non-comment lines of the file."""
    try:
        text = p.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise FileFormatError(p, "", "no such file") from None
    except UnicodeDecodeError:
        raise FileFormatError(p, "", "not a UTF-8 text file") from None
    rows = [
        (lineno, line)
        for lineno, line in enumerate(text.splitlines(), start=1)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not rows:
        raise FileFormatError(p, "", "empty: expected a header line and one row per target")
    return rows


_UP = ("up_x", "up_y", "up_z")
_EXPECTED = " | ".join(",".join(c) for c in _COLUMN_SETS.values())


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _kind(p: pathlib.Path, header: list[str], hline: int) -> str:
    """The one target kind whose columns the header has (``_COLUMN_SETS``)."""
    if header and all(_is_number(h) for h in header):
        raise FileFormatError(
            p,
            f"line {hline}",
            f"no header line (the first line holds numbers); start the file with the column names: {_EXPECTED} "
            "(plus optional name, time_s)",
        )
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise FileFormatError(p, f"line {hline}", f"repeated column(s) {dup}")
    kinds = [k for k, cols in _COLUMN_SETS.items() if all(c in header for c in cols)]
    if len(kinds) != 1:
        expect = " or ".join(",".join(c) for c in _COLUMN_SETS.values())
        what = "several target kinds" if kinds else "no target columns"
        raise FileFormatError(
            p, f"line {hline} (header)", f"{what}: expected columns {expect} (plus optional name, time_s)"
        )
    known = set(_COLUMN_SETS[kinds[0]]) | {"name", "time_s"} | (set(_UP) if kinds[0] == "points" else set())
    has_up = [c for c in _UP if c in header]
    if has_up and len(has_up) != 3:
        raise FileFormatError(p, f"line {hline} (header)", "up directions need all three columns up_x,up_y,up_z")
    unknown = [h for h in header if h not in known]
    if unknown:
        raise FileFormatError(p, f"line {hline} (header)", f"unknown column(s) {unknown}; known: {sorted(known)}")
    return kinds[0]


def csv_target_kind(path: PathLike) -> str:
    """``"quaternion"``, ``"ypr"`` or ``"points"``: which target columns a CSV's header has."""
    p = pathlib.Path(path)
    rows = _data_lines(p)
    header = [h.strip().lower() for h in next(csv.reader([rows[0][1]]))]
    return _kind(p, header, rows[0][0])


def read_targets_csv(path: PathLike, aim: ArrayLike = Y_AXIS) -> TargetSet:
    """Read a target CSV (module docstring). Errors name the file, line and column.

    Args:
        path: The ``.csv`` file.
        aim: The end-point's pointing axis, shape (3,), for points to look at.
    """
    p = pathlib.Path(path)
    rows = _data_lines(p)
    parsed = list(csv.reader([line for _, line in rows]))
    header = [h.strip().lower() for h in parsed[0]]
    kind = _kind(p, header, rows[0][0])
    cols = _COLUMN_SETS[kind]
    idx = {h: i for i, h in enumerate(header)}
    names: list[str] = []
    values: list[list[float]] = []
    times: list[float] = []
    ups: list[list[float]] = []
    has_up = kind == "points" and "up_x" in idx
    for (lineno, _), row in zip(rows[1:], parsed[1:], strict=False):
        if len(row) != len(header):
            raise FileFormatError(p, f"line {lineno}", f"has {len(row)} fields, the header has {len(header)}")
        vals = [_to_float(p, f"line {lineno}, column {c}", row[idx[c]].strip()) for c in cols]
        if kind == "quaternion":
            n = math.sqrt(sum(v * v for v in vals))
            if abs(n - 1.0) > 1e-3:
                raise FileFormatError(
                    p, f"line {lineno}", f"quaternion (w, x, y, z) is not unit length (|q| = {n:.6g})"
                )
        values.append(vals)
        if has_up:
            up = [_to_float(p, f"line {lineno}, column {c}", row[idx[c]].strip()) for c in _UP]
            if math.sqrt(sum(u * u for u in up)) < 1e-12:
                raise FileFormatError(p, f"line {lineno}", "up direction (up_x, up_y, up_z) is zero")
            ups.append(up)
        names.append(row[idx["name"]].strip() if "name" in idx else f"target_{len(names) + 1:04d}")
        if "name" in idx and not names[-1]:
            raise FileFormatError(p, f"line {lineno}, column name", "empty name")
        if "time_s" in idx:
            times.append(_to_float(p, f"line {lineno}, column time_s", row[idx["time_s"]].strip()))
    if not values:
        raise FileFormatError(p, "", "has a header but no targets")
    seen: dict[str, int] = {}
    for (lineno, _), nm in zip(rows[1:], names, strict=False):
        if nm in seen:
            raise FileFormatError(p, f"line {lineno}, column name", f"name {nm!r} already used on line {seen[nm]}")
        seen[nm] = lineno
    for k in range(1, len(times)):
        if times[k] <= times[k - 1]:
            raise FileFormatError(p, f"line {rows[k + 1][0]}, column time_s", "times must increase strictly")
    v = np.array(values)
    t = np.array(times) if times else None
    if kind == "points":
        try:
            return TargetSet.from_points(tuple(names), v, t, str(p), up=np.array(ups) if has_up else None, aim=aim)
        except TargetError as exc:
            raise FileFormatError(p, "", str(exc).removeprefix(f"{p}: ")) from None
    q = v if kind == "quaternion" else np.array([ypr_quaternion(*np.radians(r)) for r in v])
    return TargetSet(tuple(names), q, t, str(p))


def write_targets_csv(path: PathLike, targets: TargetSet) -> pathlib.Path:
    """Write ``targets`` as ``name[,time_s],w,x,y,z`` (atomically); a set of points as
    ``name[,time_s],point_x,point_y,point_z[,up_x,up_y,up_z]`` (points stay points)."""
    p = pathlib.Path(path)
    if targets.points is None:
        cols, rows = ["w", "x", "y", "z"], targets.wxyz
    else:
        cols = list(_COLUMN_SETS["points"]) + (list(_UP) if targets.up is not None else [])
        rows = targets.points if targets.up is None else np.hstack([targets.points, targets.up])
    with atomic_open(p, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["name"] + (["time_s"] if targets.times_s is not None else []) + cols)
        for i, (nm, q) in enumerate(zip(targets.names, rows, strict=False)):
            t = [f"{targets.times_s[i]:.6f}"] if targets.times_s is not None else []
            w.writerow([nm] + t + [f"{v:.9f}" if targets.points is None else repr(float(v)) for v in q])
    return p
