"""Robot joint-angle CSV: one row per frame, one column per joint (pure Python, no pxr).

Format (documented in docs/robot.md)::

    time_s,base,shoulder,elbow,wrist,head            angles in radians
    0.000000,0.0,0.3490658504,...

    time_s,base_deg,shoulder_deg,elbow_deg,...       angles in degrees (``degrees=True``)
    0.000000,0.0,20.0,...

Rules: the first line is the header; its first column is ``time_s`` (seconds); every
other column is a joint name, either all plain (radians) or all ending in ``_deg``
(degrees; the suffix is not part of the joint name). Joint names are unique and not
empty. Every data row has one value per column, all finite numbers, and times strictly
increase. Blank lines and lines starting with ``#`` are ignored. Reading always returns
radians.

**Angle zero** (docs/urdf.md, "Robot CSV: the zero it was written against"). A joint's
zero angle is defined by the rig (its rest rotation ``R_k`` and axis ``a_k``, docs/
conventions.md §7); a file written with ``rig=`` records it in comment lines before the
header, which older readers skip::

    # erik-zero: rule=urdf joints=2 digest=3f1c0a9b27de rig=tilted_arm
    # erik-zero-joint: rest_wxyz=1.0,0.0,0.0,0.0 axis=0.0,0.0,1.0 joint=pan
    # erik-zero-joint: rest_wxyz=0.7071067811865476,0.7071067811865475,0.0,0.0 axis=1.0,0.0,0.0 joint=lift
    time_s,pan,lift

``check_robot_csv_zero(path, rig)`` refuses a file whose recorded zero differs from the
rig it is played against, naming each joint and the difference (``check_robot_csv_digest``
does the same against a calibration's recorded digest). A file without these lines (every
file written before them) records no zero: its angles are relative to the rest pose of
whatever rig wrote it, and nothing can be checked.
"""

from __future__ import annotations

import csv
import hashlib
import math
import os
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from .._atomic import atomic_open
from .._types import ArrayLike, FloatArray
from ..errors import FileFormatError, ParameterError
from ..rig_model import Rig

__all__ = [
    "ZERO_TOL_RAD",
    "RigZero",
    "check_robot_csv_digest",
    "check_robot_csv_zero",
    "read_robot_csv",
    "read_robot_csv_zero",
    "write_robot_csv",
]

_TIME = "time_s"
_DEG = "_deg"
_ZERO = "# erik-zero:"
_ZERO_JOINT = "# erik-zero-joint:"
#: Rest rotations or axes closer than this [rad] are the same zero (float32 sources round at ~1e-7).
ZERO_TOL_RAD = 1e-6


def write_robot_csv(
    path: str | os.PathLike[str],
    times_s: ArrayLike,
    angles_rad: ArrayLike,
    joint_names: Iterable[object],
    degrees: bool = False,
    *,
    rig: Rig | None = None,
) -> None:
    """Write a joint-angle animation as CSV, atomically (temporary file + rename).

    Args:
        path: Output file.
        times_s: Frame times [s], shape (F,), strictly increasing.
        angles_rad: Joint angles [rad], shape (F, n).
        joint_names: n unique, non-empty names (no commas, quotes or newlines).
        degrees: Write angles in degrees with ``_deg`` header suffixes.
        rig: The rig the angles belong to: its zero (rule, rest rotations, axes of the
            named joints) is recorded in ``# erik-zero`` lines (module docstring).
    Raises:
        ValueError: on inconsistent shapes, non-finite values or bad names, a radian file
        with a name ending in ``_deg`` (it would read as degrees), a name that is not a
        joint of ``rig`` (nothing is written then).
    """
    times = np.asarray(times_s, dtype=np.float64).reshape(-1)
    angles = np.asarray(angles_rad, dtype=np.float64)
    names = [str(n) for n in joint_names]
    if angles.ndim != 2 or angles.shape != (times.size, len(names)):
        raise ParameterError(f"angles_rad must have shape (F, n) = ({times.size}, {len(names)}), got {angles.shape}")
    _check_names(names, "joint_names")
    if not (np.all(np.isfinite(times)) and np.all(np.isfinite(angles))):
        raise ParameterError("times_s and angles_rad must be finite")
    if times.size > 1 and not np.all(np.diff(times) > 0):
        raise ParameterError("times_s must be strictly increasing")
    ambiguous = [n for n in names if n.endswith(_DEG)] if not degrees else []
    if ambiguous:
        raise ParameterError(
            f"joint_names: {ambiguous} end in {_DEG!r}: a radian header would read as degrees; write with degrees=True"
        )
    meta = RigZero.of_rig(rig, names).lines() if rig is not None else []
    values = np.degrees(angles) if degrees else angles
    header = [_TIME] + [n + _DEG if degrees else n for n in names]
    with atomic_open(path, "w", newline="", encoding="utf-8") as fh:
        for line in meta:
            fh.write(line + "\n")
        fh.write(",".join(header) + "\n")
        for t, row in zip(times, values, strict=False):
            fh.write(f"{t:.6f}," + ",".join(repr(float(v)) for v in row) + "\n")


def _check_names(names: list[str], what: str) -> None:
    seen = set()
    for name in names:
        if not name or name != name.strip():
            raise ParameterError(f"{what}: empty or padded joint name {name!r}")
        if any(c in name for c in ',"\n\r#'):
            raise ParameterError(f"{what}: joint name {name!r} contains a comma, quote, '#' or newline")
        if name in seen:
            raise ParameterError(f"{what}: duplicate joint name {name!r}")
        seen.add(name)


def read_robot_csv(path: str | os.PathLike[str]) -> tuple[tuple[str, ...], FloatArray, FloatArray]:
    """Read and validate a joint-angle CSV written by ``write_robot_csv`` (or by hand).

    Returns:
        (joint_names, times_s shape (F,) [s], angles_rad shape (F, n) [rad]).
    Raises:
        FileFormatError: naming the file, ``line L, column C`` and the problem.
        OSError: if the file cannot be opened.
    """
    path = os.fspath(path)
    with open(path, newline="", encoding="utf-8-sig") as fh:
        lines = fh.read().splitlines()
    header = None
    rows: list[list[float]] = []
    times: list[float] = []
    for lineno, text in enumerate(lines, start=1):
        if not text.strip() or text.lstrip().startswith("#"):
            continue
        fields = next(csv.reader([text]))
        fields = [f.strip() for f in fields]
        if header is None:
            header = _parse_header(path, lineno, fields)
            degrees, names = header
            continue
        if len(fields) != len(names) + 1:
            col = len(fields) + 1 if len(fields) < len(names) + 1 else len(names) + 2
            raise FileFormatError(
                path,
                f"line {lineno}, column {col}",
                f"expected {len(names) + 1} values (time_s and {len(names)} joints), found {len(fields)}",
            )
        values = []
        for col, field in enumerate(fields, start=1):
            what = "time_s" if col == 1 else f"joint {names[col - 2]!r}"
            try:
                value = float(field)
            except ValueError:
                raise FileFormatError(
                    path, f"line {lineno}, column {col}", f"{what}: not a number: {field!r}"
                ) from None
            if not math.isfinite(value):
                raise FileFormatError(path, f"line {lineno}, column {col}", f"{what}: not a finite number: {field!r}")
            values.append(value)
        if times and not values[0] > times[-1]:
            raise FileFormatError(
                path,
                f"line {lineno}, column 1",
                f"time_s {values[0]!r} does not increase (previous row: {times[-1]!r})",
            )
        times.append(values[0])
        rows.append(values[1:])
    if header is None:
        raise FileFormatError(path, "line 1", "empty file: expected a header 'time_s,<joint>,...'")
    if not rows:
        raise FileFormatError(path, f"line {len(lines) + 1}", "no data rows after the header")
    angles = np.array(rows, dtype=np.float64)
    if degrees:
        angles = np.radians(angles)
    return tuple(names), np.array(times, dtype=np.float64), angles


def _parse_header(path: str, lineno: int, fields: list[str]) -> tuple[bool, list[str]]:
    if not fields or fields[0] != _TIME:
        raise FileFormatError(
            path, f"line {lineno}, column 1", f"header must start with {_TIME!r}, found {fields[0] if fields else ''!r}"
        )
    if len(fields) < 2:
        raise FileFormatError(path, f"line {lineno}, column 2", "header names no joint columns")
    joint_cols = fields[1:]
    with_deg = [c.endswith(_DEG) for c in joint_cols]
    degrees = all(with_deg)
    if any(with_deg) and not degrees:
        col = with_deg.index(not with_deg[0]) + 2
        raise FileFormatError(
            path, f"line {lineno}, column {col}", "mix of radian and '_deg' columns; use one unit for all joints"
        )
    names = [c[: -len(_DEG)] if degrees else c for c in joint_cols]
    seen: dict[str, int] = {}
    for col, name in enumerate(names, start=2):
        if not name:
            raise FileFormatError(path, f"line {lineno}, column {col}", "empty joint name")
        if name == _TIME:
            raise FileFormatError(path, f"line {lineno}, column {col}", f"{_TIME!r} may only be the first column")
        if name in seen:
            raise FileFormatError(
                path, f"line {lineno}, column {col}", f"duplicate joint name {name!r} (also column {seen[name]})"
            )
        seen[name] = col
    return degrees, names


def _vec(v: FloatArray) -> str:
    return ",".join(repr(float(x)) for x in v)


def _canonical(q: FloatArray) -> FloatArray:
    """q or −q, whichever has its first non-zero component positive (one sign per rotation)."""
    nz = np.flatnonzero(np.abs(q) > 1e-12)
    return -q if nz.size and q[nz[0]] < 0 else q


@dataclass(frozen=True, eq=False)
class RigZero:
    """The zero of each joint a robot CSV's angles are measured from (module docstring).

    Attributes:
        rule: The rig's ``zero_rule`` ("rest", "bind", "urdf", "canonical").
        rig_name: The rig's name.
        joints: Joint names, length n (the CSV's columns).
        rest_rotations: Each joint's rest rotation ``R_k`` (w, x, y, z) in its parent's frame, shape (n, 4).
        axes: Each joint's axis ``a_k`` in its rest frame, unit, shape (n, 3).
    """

    rule: str
    rig_name: str
    joints: tuple[str, ...]
    rest_rotations: FloatArray
    axes: FloatArray

    @staticmethod
    def of_rig(rig: Rig, joints: Iterable[str] | None = None) -> RigZero:
        """The zero of ``rig``'s joints ``joints`` (default: all, in the rig's order)."""
        names = tuple(rig.names) if joints is None else tuple(joints)
        index = {n: k for k, n in enumerate(rig.names)}
        unknown = [n for n in names if n not in index]
        if unknown:
            raise ParameterError(f"joint_names: {unknown} are not joints of rig {rig.name!r} ({list(rig.names)})")
        ks = [index[n] for n in names]
        return RigZero(rig.zero_rule, rig.name, names, np.array(rig.rest_rotations[ks]), np.array(rig.local_axes[ks]))

    @property
    def digest(self) -> str:
        """12 hex digits of SHA-256 over the joint names, rest rotations and axes rounded to 1e-6 (not the rule)."""
        h = hashlib.sha256()
        for name, q, a in zip(self.joints, self.rest_rotations, self.axes, strict=True):
            vals = np.round(np.concatenate([_canonical(np.asarray(q)), a]), 6) + 0.0  # + 0.0: no "-0.0"
            h.update((name + ":" + ",".join(f"{v:.6f}" for v in vals) + "\n").encode())
        return h.hexdigest()[:12]

    def lines(self) -> list[str]:
        """The comment lines a robot CSV records this zero in."""
        out = [f"{_ZERO} rule={self.rule} joints={len(self.joints)} digest={self.digest} rig={self.rig_name}"]
        for name, q, a in zip(self.joints, self.rest_rotations, self.axes, strict=True):
            out.append(f"{_ZERO_JOINT} rest_wxyz={_vec(q)} axis={_vec(a)} joint={name}")
        return out

    def differences(self, other: RigZero) -> list[str]:
        """How ``other``'s zero differs from this one, joint by joint (empty when the same within ZERO_TOL_RAD)."""
        out = []
        theirs = {n: k for k, n in enumerate(other.joints)}
        for k, name in enumerate(self.joints):
            j = theirs.get(name)
            if j is None:
                out.append(f"joint {name!r} is not in the rig")
                continue
            axis_angle = math.acos(max(-1.0, min(1.0, float(np.dot(self.axes[k], other.axes[j])))))
            # D = R_file⁻¹ · R_rig, split into the turn about the axis (a zero shift) and the rest.
            w0, v0 = self.rest_rotations[k][0], self.rest_rotations[k][1:]
            w1, v1 = other.rest_rotations[j][0], other.rest_rotations[j][1:]
            dw = w0 * w1 + float(np.dot(v0, v1))
            dv = w0 * v1 - w1 * v0 - np.cross(v0, v1)
            if dw < 0:
                dw, dv = -dw, -dv
            total = 2.0 * math.atan2(float(np.linalg.norm(dv)), dw)
            twist = 2.0 * math.atan2(float(np.dot(dv, self.axes[k])), dw)
            parts = []
            if abs(twist) > ZERO_TOL_RAD:
                parts.append(f"zero shifted by {math.degrees(twist):.3f}° about its axis")
            if total - abs(twist) > ZERO_TOL_RAD:
                parts.append(f"rest frame turned by {math.degrees(total):.3f}°")
            if axis_angle > ZERO_TOL_RAD:
                parts.append(f"axis differs by {math.degrees(axis_angle):.3f}°")
            if parts:
                out.append(f"joint {name!r}: {', '.join(parts)}")
        return out


def _floats(path: str, lineno: int, text: str, n: int, what: str) -> FloatArray:
    try:
        v = np.array([float(x) for x in text.split(",")], dtype=np.float64)
    except ValueError:
        v = np.zeros(0)
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise FileFormatError(path, f"line {lineno}", f"erik-zero: {what} must be {n} numbers, got {text!r}")
    return v


def read_robot_csv_zero(path: str | os.PathLike[str]) -> RigZero | None:
    """The zero recorded in a robot CSV's ``# erik-zero`` lines, or None (a file that records none).

    Raises:
        FileFormatError: malformed ``# erik-zero`` lines (line named).
    """
    p = os.fspath(path)
    with open(p, newline="", encoding="utf-8-sig") as fh:
        lines = fh.read().splitlines()
    head: tuple[int, dict[str, str]] | None = None
    joints: list[str] = []
    rots: list[FloatArray] = []
    axes: list[FloatArray] = []
    for lineno, text in enumerate(lines, start=1):
        t = text.strip()
        if t.startswith(_ZERO):
            rest = t[len(_ZERO) :].strip()
            keys, _, rig_name = rest.partition(" rig=")
            fields = dict(kv.split("=", 1) for kv in keys.split() if "=" in kv)
            if not {"rule", "joints", "digest"} <= fields.keys() or not rig_name:
                raise FileFormatError(p, f"line {lineno}", "erik-zero: expected 'rule=R joints=N digest=D rig=NAME'")
            fields["rig"] = rig_name
            head = (lineno, fields)
        elif t.startswith(_ZERO_JOINT):
            rest = t[len(_ZERO_JOINT) :].strip()
            keys, _, name = rest.partition(" joint=")
            fields = dict(kv.split("=", 1) for kv in keys.split() if "=" in kv)
            if "rest_wxyz" not in fields or "axis" not in fields or not name:
                raise FileFormatError(
                    p, f"line {lineno}", "erik-zero-joint: expected 'rest_wxyz=w,x,y,z axis=x,y,z joint=NAME'"
                )
            joints.append(name)
            rots.append(_floats(p, lineno, fields["rest_wxyz"], 4, "rest_wxyz"))
            axes.append(_floats(p, lineno, fields["axis"], 3, "axis"))
        elif t and not t.startswith("#"):
            break  # the header: metadata comes before it
    if head is None:
        if joints:
            raise FileFormatError(p, "", "erik-zero-joint lines without their '# erik-zero:' line")
        return None
    lineno, fields = head
    if str(len(joints)) != fields["joints"]:
        raise FileFormatError(
            p, f"line {lineno}", f"erik-zero: joints={fields['joints']} but {len(joints)} erik-zero-joint lines follow"
        )
    zero = RigZero(fields["rule"], fields["rig"], tuple(joints), np.array(rots), np.array(axes))
    if zero.digest != fields["digest"]:
        raise FileFormatError(
            p,
            f"line {lineno}",
            f"erik-zero: digest={fields['digest']} does not match its erik-zero-joint lines ({zero.digest}): "
            "edited by hand? write the file again",
        )
    return zero


def check_robot_csv_zero(path: str | os.PathLike[str], rig: Rig) -> RigZero | None:
    """Refuse a robot CSV whose recorded zero differs from ``rig``'s (module docstring).

    Returns:
        The recorded zero, or None for a file that records none (nothing to check: its
        angles are relative to the rest pose of the rig that wrote it).
    Raises:
        FileFormatError: one line naming the file, the rule of each side and every joint
            whose zero differs (a shift about its axis [deg], a turned rest frame, another axis).
    """
    p = os.fspath(path)
    recorded = read_robot_csv_zero(p)
    if recorded is None:
        return None
    mine = RigZero.of_rig(rig, [n for n in recorded.joints if n in rig.names])
    diffs = recorded.differences(mine)
    if diffs:
        raise FileFormatError(
            p,
            "erik-zero",
            f"the recorded zero (rig {recorded.rig_name!r}, rule {recorded.rule!r}) differs from rig {rig.name!r} "
            f"(rule {rig.zero_rule!r}): {'; '.join(diffs)}; a servo calibrated against one zero would move by the "
            "difference: write the file again with this rig, or play it against the rig that wrote it",
        )
    return recorded


def check_robot_csv_digest(
    path: str | os.PathLike[str], digest: str, *, what: str = "the calibration"
) -> RigZero | None:
    """Refuse a robot CSV whose recorded zero digest is not ``digest`` (e.g. a calibration's ``rig_zero``).

    Returns:
        The recorded zero, or None for a file that records none.
    Raises:
        FileFormatError: one line naming both digests and rules.
    """
    p = os.fspath(path)
    recorded = read_robot_csv_zero(p)
    if recorded is not None and recorded.digest != digest:
        raise FileFormatError(
            p,
            "erik-zero",
            f"written against zero {recorded.digest} (rig {recorded.rig_name!r}, rule {recorded.rule!r}), but {what} "
            f"was made against zero {digest}: the joints' zero differs; write the file again with the calibrated rig",
        )
    return recorded
