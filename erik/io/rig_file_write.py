"""Rig files written by hand-formatted text (no TOML writer needed): templates and complete files.

The format is described in ``erik.io.rig_file`` and docs/own-rig.md. ``write_rig_template``
writes what ``erik rig init`` gives the user to finish (axes filled where the draft knows
them, each with how it was found; limits ±180° to be set; blanks left as ``""``, which
``RigFile.apply`` refuses); ``write_rig_file`` writes a complete rig (the Blender add-on's
export). Both write atomically (``erik._atomic.atomic_open``). Degrees in the file.
"""

from __future__ import annotations

import math
import os
import pathlib

import numpy as np

from .._atomic import atomic_open
from .._types import FloatArray
from ..rig_draft import RigDraft
from ..rig_model import Rig

#: The rig file format's version (the ``format`` key).
RIG_FILE_FORMAT = 1

#: Limits a template writes where the source gives none [deg] (the user sets them).
TEMPLATE_LIMIT_DEG = 180.0

PathLike = str | os.PathLike[str]

_WORDS = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))

#: How a draft's axis was found (``RigDraft.axis_sources``), as the template's comment says it.
AXIS_HOW = {
    "erik:axes": "from the file's erik:axes",
    "urdf": "from the URDF joint's <axis>",
    "animation": "guessed: the animation turns this joint about this axis only",
    "rig file": "from a rig file",
    "blender": "from Blender's rotation locks",
}


def toml_key(name: str) -> str:
    """A TOML key for ``name``: bare when it is ``[A-Za-z0-9_-]+``, else a quoted basic string."""
    if name and all(c.isascii() and (c.isalnum() or c in "_-") for c in name):
        return name
    return toml_string(name)


def joint_key(name: str) -> str:
    """``joints.<name>`` as the file spells it (quoted when not a bare TOML key), for messages."""
    return f"joints.{toml_key(name)}"


def toml_string(text: str) -> str:
    """``text`` as a TOML basic string (quotes, backslashes and control characters escaped)."""
    out = []
    for c in text:
        if c in '"\\':
            out.append("\\" + c)
        elif ord(c) < 0x20 or ord(c) == 0x7F:
            out.append(f"\\u{ord(c):04x}")
        else:
            out.append(c)
    return '"' + "".join(out) + '"'


def _num(x: float) -> str:
    """A float as TOML reads it back exactly (``repr``; ``-0.0`` kept)."""
    return repr(float(x))


def _vec(v: FloatArray) -> str:
    return "[" + ", ".join(_num(x) for x in v) + "]"


def _degrees_text(rad: float, side: str) -> str:
    """A limit [rad] in degrees, read back by the rig file as the very same radians where a
    decimal does that (the shortest such); else the one nearest inside the limit (``side``
    "min" or "max"), never past it: a URDF's −2.70526034059 rad has no exact decimal in
    degrees, and ``repr`` of its degrees, −154.99999999993065, read back 6e-16 rad past it."""
    deg = math.degrees(rad)
    inside = []
    for d in [deg, *(math.nextafter(deg, t) for t in (-math.inf, math.inf))]:
        for digits in range(1, 18):
            value = float(f"{d:.{digits}g}")
            back = math.radians(value)
            if back == rad:
                return _num(value)
            if (back > rad) if side == "min" else (back < rad):
                inside.append((abs(back - rad), digits, value))
    return _num(min(inside)[2])


def _tidy_vec(v: FloatArray) -> FloatArray:
    """A component below 1e-9 of the largest set to 0: the 7.7e-13 a URDF's composed origins
    leave where the file wrote 0 (a change of ≤ 1e-9 of the vector's length; the limits are
    written exactly, ``_degrees_text``)."""
    u = np.asarray(v, dtype=np.float64)
    big = float(np.abs(u).max()) if u.size else 0.0
    return np.where(np.abs(u) <= 1e-9 * big, 0.0, u)


def axis_text(a: FloatArray) -> str:
    """``"X"``, ``"-Z"`` … for a coordinate axis (unit, within 1e-12), else ``[x, y, z]``."""
    u = np.asarray(a, dtype=np.float64)
    for letter, w in zip("XYZ", _WORDS, strict=True):
        for sign in (1.0, -1.0):
            if np.allclose(u, sign * np.array(w), rtol=0.0, atol=1e-12):
                return toml_string(("-" if sign < 0 else "") + letter)
    return _vec(u)


def skeleton_reference(skeleton_path: PathLike, rig_path: PathLike) -> str:
    """The ``skeleton`` key: the skeleton's path relative to the rig file's folder (absolute if none)."""
    sk = pathlib.Path(skeleton_path)
    if str(skeleton_path) in ("", ".") or not (sk.suffix and (sk.is_absolute() or sk.exists())):
        return sk.as_posix()  # a preset name, or a path that does not resolve here
    try:
        return pathlib.Path(os.path.relpath(sk.resolve(), pathlib.Path(rig_path).resolve().parent)).as_posix()
    except ValueError:  # another drive
        return sk.resolve().as_posix()


def _header(skeleton_path: PathLike, comment: str, rig_path: PathLike) -> list[str]:
    lines = ["# erik rig file (docs/own-rig.md)"]
    lines += [f"# {c}".rstrip() for c in comment.splitlines()] if comment else []
    lines += [
        "# Angles in degrees, lengths in the skeleton's own unit. Each axis is in its joint's own",
        '# rest frame (bone-local): "X", "-Y", "Z" … or [x, y, z].',
        f"format = {RIG_FILE_FORMAT}",
        "# the skeleton file it was made from, relative to this file",
        f"skeleton = {toml_string(skeleton_reference(skeleton_path, rig_path))}",
    ]
    return lines


def _rig_lines(
    name: str,
    root: str | None,
    tip: str | None,
    zero_rule: str,
    end: str,
    end_note: str,
    aim: FloatArray | None,
    sym: bool | None,
) -> list[str]:
    chain = (
        [f"root = {toml_string(root)}", f"tip = {toml_string(tip)}"]
        if root and tip
        else ["# root = …  tip = …  (URDF link names; default: the file's only chain)"]
    )
    lines = [
        f"name = {toml_string(name)}",
        "# the chain, as --root / --tip take it (USD joint names, URDF link names)",
        *chain,
        "# the rest rule angle zero refers to (docs/own-rig.md, 'Angle zero'); a skeleton read",
        "# with another rule is refused, as every joint's zero would shift",
        f"zero_rule = {toml_string(zero_rule)}",
        "# the end-point's segment in the tip's rest frame [rig unit]",
        *([f"# {end_note}"] if end_note else []),
        f"end_segment = {end}",
        "# the end-point's aim in the tip's rest frame (default: along end_segment)",
        ("# aim_axis = " + '"Y"') if aim is None else f"aim_axis = {axis_text(aim)}",
        "# rolled 180° about the aim counts as reached? a lamp head, an eye: true; a gripper, a camera: false",
    ]
    lines.append(
        "# symmetric_endpoint = false  (not declared: off for a foreign rig, docs/own-rig.md)"
        if sym is None
        else f"symmetric_endpoint = {'true' if sym else 'false'}"
    )
    return lines


def _write(path: PathLike, lines: list[str]) -> pathlib.Path:
    p = pathlib.Path(path)
    with atomic_open(p, "w", encoding="utf-8", newline="\n") as fh:
        fh.write("\n".join(lines) + "\n")
    return p


def template_end_segment(draft: RigDraft) -> tuple[FloatArray, str]:
    """The end segment a template writes, shape (3,) [rig unit], and how it was found.

    The draft's when it has one; else (UsdSkel stores no bone length) along the tip's
    rest +Y (Blender's bone axis) as long as the bone before it (1 for a one-joint chain).
    """
    if draft.end_segment is not None:
        return np.asarray(draft.end_segment, dtype=np.float64), "from the skeleton"
    n = draft.n_joints
    length = float(np.linalg.norm(draft.rest_translations[n - 1])) if n > 1 else 0.0
    length = length if length > 1e-12 else 1.0
    note = "guessed (the skeleton stores no bone length): along the tip's +Y, as long as the bone before it"
    return np.array([0.0, length, 0.0]), note


def write_rig_template(
    path: PathLike,
    draft: RigDraft,
    *,
    skeleton_path: PathLike,
    root: str | None = None,
    tip: str | None = None,
) -> pathlib.Path:
    """A commented rig file for ``draft`` to finish by hand (``erik rig init``), atomically.

    Axes the draft knows are filled in, each with a comment saying how it was found
    (``RigDraft.axis_sources``); an unknown axis is written blank (``""``, refused by
    ``RigFile.apply`` with its joint's name); limits the draft knows are kept, the others
    written as ±180° with "set your limits"; the end segment is the draft's or a guess
    (``template_end_segment``). ``root`` / ``tip``: the chain's choice as ``--root`` /
    ``--tip`` took it (URDF link names), default the draft's first and last joint (none
    for a URDF draft).
    Returns the path written.
    """
    end, note = template_end_segment(draft)
    made = f"made by `erik rig init` from {draft.source or pathlib.Path(skeleton_path).name}"
    lines = _header(skeleton_path, made, path)
    lines += ['# A blank axis ("") must be filled in before --rig accepts the file.']
    lines += _rig_lines(
        draft.name,
        root if root is not None else (None if draft.zero_rule == "urdf" else draft.names[0]),
        tip if tip is not None else (None if draft.zero_rule == "urdf" else draft.names[-1]),
        draft.zero_rule,
        _vec(_tidy_vec(end)),
        note,
        draft.aim_axis,
        draft.symmetric_endpoint if draft.symmetric_endpoint is not None else False,
    )
    for k, nm in enumerate(draft.names):
        a = draft.local_axes[k]
        known = bool(np.all(np.isfinite(a)))
        how = AXIS_HOW.get(draft.axis_sources[k], draft.axis_sources[k]) if known else ""
        lines += ["", f"[{'joints.' + toml_key(nm)}]"]
        if known:
            lines += [f"# axis: {how}", f"axis = {axis_text(_tidy_vec(a))}"]
        else:
            lines += [
                "# axis: BLANK: could not be guessed (the animation turns this joint about more than one axis,",
                "# or not at all); give it",
                'axis = ""',
            ]
        for side, v in (("min", draft.lower[k]), ("max", draft.upper[k])):
            if math.isfinite(float(v)):
                lines.append(f"{side}_deg = {_degrees_text(float(v), side)}")
            else:
                lim = -TEMPLATE_LIMIT_DEG if side == "min" else TEMPLATE_LIMIT_DEG
                lines.append(f"{side}_deg = {_num(lim)}  # set your limits")
    return _write(path, lines)


def write_rig_file(
    path: PathLike,
    rig: Rig,
    *,
    skeleton_path: PathLike,
    comment: str = "",
    root: str | None = None,
    tip: str | None = None,
) -> pathlib.Path:
    """A complete rig file of ``rig`` (every axis, limit and declaration), atomically.

    ``RigFile.apply`` of it on the draft of ``skeleton_path`` gives ``rig`` back (limits
    through degrees: to rounding). ``comment`` (any lines) is written at the top.
    ``root`` / ``tip``: the chain as ``--root`` / ``--tip`` take it; default the rig's
    first and last joint, except for a URDF rig (``zero_rule`` "urdf", whose flags take
    link names): then none. Returns the path written.
    """
    urdf = rig.zero_rule == "urdf"
    assert rig.aim_axis is not None
    lines = _header(skeleton_path, comment, path)
    lines += _rig_lines(
        rig.name,
        root if root is not None else (None if urdf else rig.names[0]),
        tip if tip is not None else (None if urdf else rig.names[-1]),
        rig.zero_rule,
        _vec(rig.end_segment),
        "",
        rig.aim_axis,
        rig.symmetric_endpoint,
    )
    for k, nm in enumerate(rig.names):
        lines += [
            "",
            f"[{'joints.' + toml_key(nm)}]",
            f"axis = {axis_text(rig.local_axes[k])}",
            f"min_deg = {_degrees_text(float(rig.lower[k]), 'min')}",
            f"max_deg = {_degrees_text(float(rig.upper[k]), 'max')}",
        ]
    return _write(path, lines)
