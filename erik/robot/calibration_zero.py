"""The angle zero a robot is calibrated against, and the check before anything is sent.

A joint's angle 0 is defined by the rig (its rest rotation ``R_k`` and axis ``a_k``,
docs/conventions.md §7, docs/own-rig.md "Angle zero"); a robot CSV written with ``rig=``
records that zero in ``# erik-zero`` lines (erik.io.robot_csv, docs/urdf.md "Robot CSV:
the zero it was written against"), and a calibration records the digest of the zero its
servos were calibrated against as ``[robot] rig_zero = "<12 hex digits>"`` (optional).
A servo calibrated against one zero and sent angles measured from another moves by the
difference, so ``check_stream_zero`` refuses, before a port is opened:

1. a rig given to check against (``erik stream --skeleton FILE [--rig RIG.toml]``) whose
   zero differs from the calibration's ``rig_zero``;
2. a robot CSV whose recorded zero differs from that rig's, joint by joint
   (``erik.io.robot_csv.check_robot_csv_zero``: which joint, by how many degrees);
3. a robot CSV whose recorded zero differs from the calibration's ``rig_zero``.

A CSV or a calibration without the records (every file written before them) is accepted
as before, and the result (``StreamZero``) says "zero not recorded".

The calibration's digest is ``RigZero.digest`` over the **calibrated** joints, in the
rig's (the CSV's) order: when the calibration names every joint of the CSV it equals the
CSV's own ``digest=``, which is accepted too. ``rig_zero_of(rig, calibration)`` computes it,
``StreamZero.paste_line`` is the line ``erik stream`` prints to paste under ``[robot]``,
and ``set_rig_zero(path, digest)`` writes it into a calibration file, comments kept.
"""

from __future__ import annotations

import dataclasses
import os
import re
from collections.abc import Iterable

from .._atomic import atomic_open
from ..errors import CalibrationError, FileFormatError
from ..io.formats import is_csv
from ..io.rig_file import read_rig_file
from ..io.rig_loader import load_rig
from ..io.robot_csv import RigZero, check_robot_csv_zero, read_robot_csv_zero
from ..rig_model import Rig
from .calibration import Calibration
from .calibration_file import parse_calibration

__all__ = ["StreamZero", "check_stream_zero", "load_rig_to_check", "rig_zero_of", "set_rig_zero", "zero_of_joints"]

#: How the calibration's key is written (docs/robot.md, "Angle zero").
KEY = "rig_zero"


def zero_of_joints(zero: RigZero, joints: Iterable[str]) -> RigZero:
    """``zero`` restricted to the joints in ``joints``, in ``zero``'s own order (a CSV's or a rig's)."""
    keep = set(joints)
    ks = [k for k, name in enumerate(zero.joints) if name in keep]
    return RigZero(zero.rule, zero.rig_name, tuple(zero.joints[k] for k in ks), zero.rest_rotations[ks], zero.axes[ks])


def rig_zero_of(rig: Rig, calibration: Calibration | Iterable[str]) -> str:
    """The ``rig_zero`` digest of ``rig``'s zero for a calibration's joints (12 hex digits).

    Args:
        rig: The rig the servos are calibrated against (``erik.io.rig_loader.load_rig``).
        calibration: A Calibration, or the names of its joints.
    Raises:
        CalibrationError: a calibrated joint that is not a joint of ``rig``.
    """
    names = calibration.joint_names if isinstance(calibration, Calibration) else tuple(calibration)
    unknown = [n for n in names if n not in rig.names]
    if unknown:
        raise CalibrationError(
            f"calibrated joint(s) {', '.join(map(repr, unknown))} are not joints of rig {rig.name!r} "
            f"({', '.join(rig.names)}): its zero cannot be recorded for them"
        )
    return zero_of_joints(RigZero.of_rig(rig), names).digest


@dataclasses.dataclass(frozen=True)
class StreamZero:
    """The zero a stream plays against (``check_stream_zero``), for the CLI's line.

    Attributes:
        digest: The zero of the calibrated joints (12 hex digits), or None: not recorded.
        rig_name, rule: The rig and zero rule it was recorded with ("" when not recorded).
        where: Who recorded it: "the CSV", "the rig", "" (nobody).
        calibration_zero: The calibration's ``rig_zero``, or None.
        calibration_source: The calibration's file ("" when built in Python).
        checked_rig: The rig the CSV was checked against ("" when none was given).
    """

    digest: str | None
    rig_name: str = ""
    rule: str = ""
    where: str = ""
    calibration_zero: str | None = None
    calibration_source: str = ""
    checked_rig: str = ""

    @property
    def paste_line(self) -> str | None:
        """``rig_zero = "…"``: the line to add under ``[robot]`` (None when known already or unknown)."""
        if self.digest is None or self.calibration_zero is not None:
            return None
        return f'{KEY} = "{self.digest}"'

    def line(self) -> str:
        """One line: the zero played against and what was checked (or why nothing could be)."""
        cal = self.calibration_source or "the calibration"
        if self.digest is None:
            if self.calibration_zero is None:
                return "zero not recorded (neither the animation nor the calibration records one): played as it is"
            return (
                f"zero not recorded in the animation: it cannot be checked against {cal}'s {KEY} "
                f"{self.calibration_zero}; played as it is"
            )
        if self.where == "the rig":
            text = (
                f"zero not recorded in the animation: its angles are taken as measured from zero {self.digest} "
                f"of rig {self.checked_rig} (rule {self.rule!r})"
            )
        else:
            checked = f", checked against rig {self.checked_rig}" if self.checked_rig else ""
            text = f"zero {self.digest} (rig {self.rig_name!r}, rule {self.rule!r}), recorded in {self.where}{checked}"
        if self.calibration_zero is not None:
            return f"{text}; matches {cal}'s {KEY}"
        return (
            f"{text}; {cal} records no zero: add `{self.paste_line}` under [robot] to refuse animations made "
            "against another zero"
        )


def check_stream_zero(
    animation: str | os.PathLike[str],
    calibration: Calibration,
    rig: Rig | None = None,
    *,
    rig_source: str = "",
) -> StreamZero:
    """Refuse an animation whose angles are measured from another zero than the servos' (module docstring).

    Args:
        animation: The animation file (a robot CSV records its zero; a USD animation does not).
        calibration: The robot; its ``rig_zero`` (optional) is the zero it was calibrated against.
        rig: A rig to check against (``erik stream --skeleton``), or None.
        rig_source: How to name ``rig`` in messages (its skeleton and rig file).
    Returns:
        StreamZero: the zero played against (``digest`` None: not recorded).
    Raises:
        CalibrationError: ``rig``'s zero differs from the calibration's ``rig_zero``.
        FileFormatError: the CSV's recorded zero differs from ``rig``'s (which joint, how many
            degrees) or from the calibration's ``rig_zero``; malformed ``# erik-zero`` lines.
    """
    path = os.fspath(animation)
    cal_zero = calibration.rig_zero
    cal = calibration.source or "the calibration"
    label = ""
    rig_digest = None
    if rig is not None:
        label = f"{rig.name!r}" + (f" ({rig_source})" if rig_source and rig_source != rig.name else "")
        try:
            rig_digest = rig_zero_of(rig, calibration)
        except CalibrationError as exc:
            raise CalibrationError(f"{cal}: {exc}; check against the rig the calibration is for") from None
        if cal_zero is not None and rig_digest != cal_zero:
            raise CalibrationError(
                f"{cal}: [robot] {KEY}: the servos were calibrated against zero {cal_zero}, but rig {label} "
                f"(rule {rig.zero_rule!r}) has zero {rig_digest}: a servo would move by the difference; check "
                f'against the rig the calibration was made with, or recalibrate and set {KEY} = "{rig_digest}"'
            )
    recorded = read_robot_csv_zero(path) if is_csv(path) else None
    if recorded is not None and rig is not None:
        check_robot_csv_zero(path, rig)  # joint by joint: which joint shifted, by how many degrees
    if recorded is None:
        if rig is not None:
            return StreamZero(rig_digest, rig.name, rig.zero_rule, "the rig", cal_zero, calibration.source, label)
        return StreamZero(None, calibration_zero=cal_zero, calibration_source=calibration.source)
    mine = zero_of_joints(recorded, calibration.joint_names)
    if rig is not None:  # the same zero (checked above), in the rig's order: CSV columns may be in another
        mine = zero_of_joints(RigZero.of_rig(rig), mine.joints)
    digest = mine.digest
    if cal_zero is not None and cal_zero not in (digest, recorded.digest):
        raise FileFormatError(
            path,
            "erik-zero",
            f"written against zero {digest} (rig {recorded.rig_name!r}, rule {recorded.rule!r}), but {cal} was "
            f"calibrated against zero {cal_zero} ([robot] {KEY}): a servo would move by the difference (check "
            "against the calibrated rig, `erik stream --skeleton`, to see which joint by how much); write the "
            f'file again with the calibrated rig, or recalibrate and set {KEY} = "{digest}"',
        )
    return StreamZero(digest, recorded.rig_name, recorded.rule, "the CSV", cal_zero, calibration.source, label)


def load_rig_to_check(
    skeleton: str | os.PathLike[str] | None = None,
    rig_file: str | os.PathLike[str] | None = None,
    *,
    root: str | None = None,
    tip: str | None = None,
) -> tuple[Rig, str] | None:
    """The rig ``erik stream --skeleton FILE [--rig RIG.toml]`` checks against, and how to name it.

    ``skeleton`` defaults to the rig file's own ``skeleton`` (relative to the rig file's
    folder, as ``erik rig init`` writes it); neither given: None (nothing to check against).

    Raises:
        ErikError: a rig file that names no skeleton and no ``skeleton``; the loader's refusals
            (``erik.io.rig_loader.load_rig``).
    """
    if skeleton is None and rig_file is None:
        return None
    rf = read_rig_file(rig_file) if rig_file is not None else None
    if skeleton is None:
        assert rf is not None
        if rf.skeleton is None:
            raise FileFormatError(rf.path, "skeleton", "the rig file names no skeleton: give it with --skeleton FILE")
        skeleton = os.path.join(os.path.dirname(os.fspath(rf.path)), rf.skeleton)
    loaded = load_rig(skeleton, rig_file=rf, root=root, tip=tip)
    label = os.fspath(skeleton) + (f" with {os.fspath(rig_file)}" if rig_file is not None else "")
    return loaded.rig, label


_ROBOT_TABLE = re.compile(r"^\s*\[\s*robot\s*\]\s*(#.*)?$")
_TABLE = re.compile(r"^\s*\[")
_KEY_LINE = re.compile(rf"^\s*{KEY}\s*=")


def set_rig_zero(path: str | os.PathLike[str], digest: str) -> None:
    """Write ``[robot] rig_zero = "<digest>"`` into a calibration file, keeping every other line.

    Replaces an existing ``rig_zero`` line of the ``[robot]`` table, else adds one after
    ``[robot]`` (a ``[robot]`` table is added at the top when the file has none). The
    result is read back with the calibration's rules before the file is replaced.

    Raises:
        CalibrationError: ``digest`` is not 12 hex digits, or the file is no valid calibration.
        OSError: the file cannot be read or written.
    """
    p = os.fspath(path)
    with open(p, encoding="utf-8") as fh:
        lines = fh.read().splitlines()
    entry = f'{KEY} = "{digest}"'
    start = next((i for i, ln in enumerate(lines) if _ROBOT_TABLE.match(ln)), None)
    if start is None:
        lines[:0] = ["[robot]", entry, ""]
    else:
        end = next((i for i in range(start + 1, len(lines)) if _TABLE.match(lines[i])), len(lines))
        at = next((i for i in range(start + 1, end) if _KEY_LINE.match(lines[i])), None)
        if at is None:
            lines.insert(start + 1, entry)
        else:
            lines[at] = entry
    text = "\n".join(lines) + "\n"
    parse_calibration(text, source=p)  # refuses a bad digest (calibration_checks) or a broken file
    with atomic_open(p, "w", encoding="utf-8") as fh:
        fh.write(text)
