"""Rig files: the axes, limits, end segment and declarations a skeleton file does not store (docs/own-rig.md).

UsdSkel stores no rotation axes, limits or bone length and URDF no end-point aim; a
rig file (TOML, read with the standard library's ``tomllib``) declares them by joint
name and completes the ``erik.rig_draft.RigDraft`` a reader returns::

    # erik rig file (docs/own-rig.md)
    format = 1
    skeleton = "arm.usda"          # the file it was made from
    name = "arm"                   # optional: the skeleton's name
    root = "Shoulder"              # the chain: first joint ...
    tip = "Claw"                   # ... and last (USD joint names, URDF joint names)
    zero_rule = "rest"             # the rest rule angle zero refers to (ZERO_RULES)
    end_segment = [0.0, 0.3, 0.0]  # the end-point's segment in the tip's rest frame [rig unit]
    aim_axis = "Y"                 # optional: the end-point's aim, tip-local (default: along end_segment)
    symmetric_endpoint = false     # optional: a lamp head, an eye: true; a gripper, a camera: false

    [joints.Shoulder]
    axis = "Z"                     # in the joint's own rest frame: "X", "-Y", … or [x, y, z]
    min_deg = -90.0
    max_deg = 90.0

``read_rig_file`` reads and checks a file; ``RigFile.apply`` completes a draft into an
``erik.rig_model.Rig`` and refuses a joint of the chain missing from the file, a joint
the chain does not have, a blank axis and a zero rule other than the draft's (angle zero
would shift, docs/own-rig.md "Angle zero"). ``write_rig_template`` and ``write_rig_file``
(``erik.io.rig_file_write``) write them. Every error is a ``FileFormatError`` naming the
file, the key and the fix in one line. Angles in the file are degrees; radians inside.
"""

from __future__ import annotations

import math
import os
import pathlib
import tomllib
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._types import FloatArray
from ..errors import FileFormatError, SkeletonError
from ..rig_draft import RigDraft
from ..rig_model import ZERO_RULES, Rig
from .rig_file_write import RIG_FILE_FORMAT, joint_key, toml_key, toml_string, write_rig_file, write_rig_template

PathLike = str | os.PathLike[str]

_TOP_KEYS = (
    "format",
    "skeleton",
    "name",
    "root",
    "tip",
    "zero_rule",
    "end_segment",
    "aim_axis",
    "symmetric_endpoint",
    "joints",
)
_JOINT_KEYS = ("axis", "min_deg", "max_deg")
_AXIS_WORDS = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
_AXIS_HELP = 'give "X", "-Y", "Z" … or [x, y, z] in the joint\'s own rest frame (bone-local)'


def parse_axis(path: PathLike, where: str, value: Any) -> FloatArray | None:
    """An axis of the file: "X"/"+X"/"-X" (Y, Z alike) or 3 numbers → shape (3,); ``""`` → None (blank)."""
    if isinstance(value, str):
        word = value.strip().upper()
        if word == "":
            return None
        sign = -1.0 if word.startswith("-") else 1.0
        word = word.lstrip("+-")
        if word in _AXIS_WORDS and len(value.strip()) <= 2:
            return sign * np.array(_AXIS_WORDS[word])
        raise FileFormatError(path, where, f"unknown axis {value!r}; {_AXIS_HELP}")
    if (
        isinstance(value, list)
        and len(value) == 3
        and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value)
    ):
        a = np.array(value, dtype=np.float64)
        if not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-9:
            raise FileFormatError(path, where, f"must be a finite, non-zero vector, got {value!r}")
        return a
    raise FileFormatError(path, where, f"must be a string or a list of 3 numbers, got {value!r}; {_AXIS_HELP}")


def _number(path: PathLike, where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise FileFormatError(path, where, f"must be a finite number, got {value!r}")
    return float(value)


def _text(path: PathLike, where: str, value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise FileFormatError(path, where, f"must be a non-empty string, got {value!r}")
    return value


@dataclass(frozen=True)
class RigJoint:
    """One ``[joints.<name>]`` table.

    Attributes:
        axis: The rotation axis in the joint's rest frame, shape (3,), or None (blank).
        lower, upper: Limits [rad] (the file's ``min_deg`` / ``max_deg``), or None (the draft's).
    """

    axis: FloatArray | None
    lower: float | None
    upper: float | None


@dataclass(frozen=True, eq=False)
class RigFile:
    """A rig file as read (``read_rig_file``); ``apply`` completes a ``RigDraft`` with it.

    Attributes:
        path: The file.
        zero_rule: The rest rule the file was made with (``ZERO_RULES``).
        joints: One ``RigJoint`` per joint name, in the file's order.
        skeleton: The skeleton file it was made from (relative to the rig file's folder,
            as ``write_rig_template`` writes it), or None.
        name: The skeleton's name, or None (the draft's).
        root, tip: The chain's choice as ``--root`` / ``--tip`` take it (USD joint names, URDF
            link names), or None; ``erik.io.rig_loader.load_rig`` passes them to the reader
            when the command line gives none.
        end_segment: ``e`` in the tip's rest frame, shape (3,) [rig unit], or None (the draft's).
        aim_axis: The aim in the tip's rest frame, shape (3,), or None (the draft's, else along ``e``).
        symmetric_endpoint: The declaration, or None (not declared: the draft's).
    """

    path: pathlib.Path
    zero_rule: str
    joints: dict[str, RigJoint] = field(default_factory=dict)
    skeleton: str | None = None
    name: str | None = None
    root: str | None = None
    tip: str | None = None
    end_segment: FloatArray | None = None
    aim_axis: FloatArray | None = None
    symmetric_endpoint: bool | None = None

    def apply(self, draft: RigDraft) -> Rig:
        """The complete ``Rig`` of ``draft`` with this file's axes, limits and declarations.

        The draft gives the names, rest transforms and frame; the file gives every axis
        (a blank one is refused), the limits (else the draft's), the end segment, aim and
        symmetry (else the draft's). Raises ``FileFormatError`` (one line: the file, the
        key, the fix) for a zero rule other than the draft's, a joint of the chain missing
        from the file, a joint the chain does not have, a blank axis, or a limit or end segment neither gives.
        """
        p = self.path
        src = draft.source or "the skeleton"
        if self.zero_rule != draft.zero_rule:
            raise FileFormatError(
                p,
                "zero_rule",
                f"made with rest rule {self.zero_rule!r}, the skeleton now reads as {draft.zero_rule!r}: "
                "the zero of every joint would shift (robot CSVs and calibrations made with this file refer to "
                "the old zero); make a new rig file with `erik rig init` and recalibrate, or read the skeleton "
                f"as it was ({src})",
            )
        chain = ", ".join(draft.names)
        for nm in self.joints:
            if nm not in draft.names:
                raise FileFormatError(
                    p,
                    joint_key(nm),
                    f"the chain has no joint {nm!r} (it has {chain}); remove the table or fix the name",
                )
        n = draft.n_joints
        axes = np.empty((n, 3))
        lower = np.empty(n)
        upper = np.empty(n)
        for k, nm in enumerate(draft.names):
            j = self.joints.get(nm)
            if j is None:
                raise FileFormatError(
                    p,
                    joint_key(nm),
                    f"missing: joint {nm!r} of the chain has no table; add one with its axis and limits "
                    "(`erik rig init` writes one per joint)",
                )
            if j.axis is None:
                raise FileFormatError(
                    p, f"{joint_key(nm)}.axis", f"blank: joint {nm!r} has no rotation axis; {_AXIS_HELP}"
                )
            axes[k] = j.axis
            for side, value, dv, out in (
                ("min", j.lower, draft.lower[k], lower),
                ("max", j.upper, draft.upper[k], upper),
            ):
                v = dv if value is None else value
                if not math.isfinite(float(v)):
                    raise FileFormatError(p, f"{joint_key(nm)}.{side}_deg", f"missing: give joint {nm!r}'s limit [deg]")
                out[k] = v
        end = self.end_segment if self.end_segment is not None else draft.end_segment
        if end is None:
            raise FileFormatError(
                p,
                "end_segment",
                "missing: the skeleton stores no end segment; give the end-point's segment in the tip's rest frame "
                "[rig unit], e.g. end_segment = [0.0, 0.1, 0.0]",
            )
        aim = self.aim_axis if self.aim_axis is not None else draft.aim_axis
        sym = self.symmetric_endpoint if self.symmetric_endpoint is not None else draft.symmetric_endpoint
        try:
            return Rig(
                draft.names,
                draft.rest_rotations,
                draft.rest_translations,
                axes,
                lower,
                upper,
                np.asarray(end, dtype=np.float64),
                aim_axis=aim,
                symmetric_endpoint=sym,
                zero_rule=draft.zero_rule,
                name=self.name or draft.name,
                frame=draft.frame,
            )
        except SkeletonError as exc:
            raise FileFormatError(p, "", str(exc)) from None


def _joints(p: pathlib.Path, value: Any) -> dict[str, RigJoint]:
    if not isinstance(value, dict) or not value:
        raise FileFormatError(p, "joints", "expected one [joints.<name>] table per joint of the chain")
    out: dict[str, RigJoint] = {}
    for nm, table in value.items():
        where = joint_key(nm)
        if not isinstance(table, dict):
            raise FileFormatError(p, where, f"expected a table (axis, min_deg, max_deg), got {table!r}")
        unknown = sorted(set(table) - set(_JOINT_KEYS))
        if unknown:
            raise FileFormatError(p, where, f"unknown key(s) {unknown}; known: {', '.join(_JOINT_KEYS)}")
        if "axis" not in table:
            raise FileFormatError(p, f"{where}.axis", f"missing: {_AXIS_HELP}")
        axis = parse_axis(p, f"{where}.axis", table["axis"])
        lim = [
            None if table.get(k) is None else math.radians(_number(p, f"{where}.{k}", table[k]))
            for k in ("min_deg", "max_deg")
        ]
        if lim[0] is not None and lim[1] is not None and lim[0] > lim[1]:
            raise FileFormatError(p, where, f"min_deg {table['min_deg']} > max_deg {table['max_deg']}; swap them")
        if lim[0] is not None and lim[1] is not None and lim[1] - lim[0] > 2.0 * math.pi + 1e-9:
            raise FileFormatError(
                p,
                where,
                f"min_deg {table['min_deg']} .. max_deg {table['max_deg']} spans "
                f"{math.degrees(lim[1] - lim[0]):g}°, more than one turn; a revolute joint's range is at most 360°",
            )
        out[str(nm)] = RigJoint(axis, lim[0], lim[1])
    return out


def rig_file_from_mapping(p: pathlib.Path, data: dict[str, Any]) -> RigFile:
    """A ``RigFile`` of the parsed TOML ``data`` (``p`` names the file in errors)."""
    unknown = sorted(set(data) - set(_TOP_KEYS))
    if unknown:
        raise FileFormatError(p, "top level", f"unknown key(s) {unknown}; known: {', '.join(_TOP_KEYS)}")
    fmt = data.get("format", RIG_FILE_FORMAT)
    if fmt != RIG_FILE_FORMAT or isinstance(fmt, bool):
        raise FileFormatError(p, "format", f"is {fmt!r}; this erik reads rig files of format {RIG_FILE_FORMAT}")
    if "zero_rule" not in data:
        raise FileFormatError(
            p,
            "zero_rule",
            f"missing: say which rest rule angle zero refers to ({', '.join(ZERO_RULES)}; `erik rig init` writes it)",
        )
    zero = data["zero_rule"]
    if zero not in ZERO_RULES:
        raise FileFormatError(p, "zero_rule", f"is {zero!r}; one of {', '.join(ZERO_RULES)}")
    opt = {k: None if data.get(k) is None else _text(p, k, data[k]) for k in ("skeleton", "name", "root", "tip")}
    end = None
    if "end_segment" in data:
        v = data["end_segment"]
        if not (
            isinstance(v, list)
            and len(v) == 3
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
        ) or not all(math.isfinite(x) for x in v):
            raise FileFormatError(p, "end_segment", f"must be 3 finite numbers [rig unit], got {v!r}")
        end = np.array(v, dtype=np.float64)
    aim = parse_axis(p, "aim_axis", data["aim_axis"]) if "aim_axis" in data else None
    sym = data.get("symmetric_endpoint")
    if sym is not None and not isinstance(sym, bool):
        raise FileFormatError(p, "symmetric_endpoint", f"must be true or false, got {sym!r}")
    return RigFile(
        p,
        zero,
        _joints(p, data.get("joints")),
        skeleton=opt["skeleton"],
        name=opt["name"],
        root=opt["root"],
        tip=opt["tip"],
        end_segment=end,
        aim_axis=aim,
        symmetric_endpoint=sym,
    )


def read_rig_file(path: PathLike) -> RigFile:
    """Read and check a rig file (format above).

    Raises:
        FileFormatError: invalid TOML (with its line and column) or a bad key (named, with the fix).
        OSError: a missing or unreadable file.
    """
    p = pathlib.Path(path)
    if not p.exists():
        raise FileFormatError(p, "", "rig file not found (make one with `erik rig init SKELETON -o RIG.toml`)")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise FileFormatError(p, "", f"invalid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise FileFormatError(p, "", f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    return rig_file_from_mapping(p, data)


__all__ = [
    "RIG_FILE_FORMAT",
    "RigFile",
    "RigJoint",
    "parse_axis",
    "read_rig_file",
    "rig_file_from_mapping",
    "toml_key",
    "toml_string",
    "write_rig_file",
    "write_rig_template",
]
