"""Stages and Gf values: open, create and export USD stages; quaternions and matrices.

The helpers every USD reader and writer of erik shares (docs/usd.md). Quaternions are
(w, x, y, z) tuples or arrays (``Gf.Quat*(real, imaginary)`` uses the same order).
"""

from __future__ import annotations

import pathlib
import re
from typing import Any

import numpy as np
from pxr import Gf, Tf, Usd, UsdGeom

from ..._atomic import atomic_path
from ..._types import ArrayLike
from ...errors import ErikError, FileFormatError
from ...rotations import Quat
from ..formats import USD_WRITE_SUFFIXES

#: Version of the erik USD conventions written by this package.
FORMAT_VERSION = 1
#: USD files erik writes (``erik.io.formats.USD_WRITE_SUFFIXES``; the CLI checks outputs with it).
USD_SUFFIXES = USD_WRITE_SUFFIXES

PathLike = str | pathlib.Path


def quat_to_gf(q: ArrayLike, cls: Any = None) -> Any:
    """``Gf.Quatd`` (default) or ``cls`` (e.g. ``Gf.Quatf``) of a quaternion (w, x, y, z), shape (4,)."""
    cls = cls or Gf.Quatd
    vec = Gf.Vec3d if cls is Gf.Quatd else Gf.Vec3f
    v = np.asarray(q)
    return cls(float(v[0]), vec(float(v[1]), float(v[2]), float(v[3])))


def quat_from_gf(gq: Any) -> Quat:
    """(w, x, y, z) floats of a ``Gf.Quat*``."""
    im = gq.GetImaginary()
    return (float(gq.GetReal()), float(im[0]), float(im[1]), float(im[2]))


def rest_matrix(q: ArrayLike, t: ArrayLike) -> Any:
    """``Gf.Matrix4d`` of rotation ``q`` (w, x, y, z), shape (4,), then translation ``t``, shape (3,)."""
    m = Gf.Matrix4d(1.0)
    m.SetTransform(Gf.Rotation(quat_to_gf(q)), Gf.Vec3d(*(float(v) for v in np.asarray(t))))
    return m


def tidy_matrix(m: Any) -> Any:
    """A copy of ``Gf.Matrix4d`` ``m`` with rounding dust below 1e-15 and negative zeros cleared."""
    a = np.array(m, dtype=np.float64)
    a[np.abs(a) < 1e-15] = 0.0
    return Gf.Matrix4d(*(float(v) + 0.0 for v in a.reshape(-1)))


def valid_token(name: str, used: set[str]) -> str:
    """``name`` as a valid USD identifier not yet in ``used`` (``_1``, ``_2`` … appended); adds it."""
    tok = Tf.MakeValidIdentifier(name) if not Tf.IsValidIdentifier(name) else name
    base, i = tok, 1
    while tok in used:
        tok, i = f"{base}_{i}", i + 1
    used.add(tok)
    return str(tok)


def check_usd_suffix(path: PathLike) -> pathlib.Path:
    """``path`` as a Path; raises ErikError unless it ends in a USD suffix erik writes."""
    p = pathlib.Path(path)
    if p.suffix.lower() not in USD_SUFFIXES:
        raise ErikError(f"{p}: a USD output must end in {', '.join(USD_SUFFIXES)}, got {p.suffix or 'no suffix'!r}")
    return p


def new_stage(meters_per_unit: float, doc: str) -> Any:
    """An in-memory Y-up stage with ``metersPerUnit`` and the root layer's documentation."""
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, float(meters_per_unit))
    stage.GetRootLayer().documentation = doc
    return stage


def export_stage(stage: Any, path: PathLike) -> pathlib.Path:
    """Write ``stage`` to ``path`` through a temporary file in the same folder."""
    p = check_usd_suffix(path)
    with atomic_path(p) as tmp:
        if not stage.GetRootLayer().Export(str(tmp)):
            raise ErikError(f"{p}: OpenUSD could not write the file")
    return p


def parse_error(text: str) -> tuple[str, str]:
    """``(":line:column" or "", message)`` of an OpenUSD error text: the parser's own words, no internals.

    OpenUSD reports ``Error in '<function>' at line N in file <source> : '<message>'`` per
    error; the first message that carries ``<file>:<line>:<column>:`` is kept (the text
    parser's), else the first message.
    """
    msgs = [" ".join(m.split()) for m in re.findall(r" : '(.*?)'\s*(?=Error in '|$)", text, flags=re.S)]
    msgs = [m for m in msgs if m] or [" ".join(text.split())[:200]]
    for m in msgs:
        hit = re.match(r"^.*?:(\d+):(\d+):\s*(.*)$", m)
        if hit:
            return f":{hit.group(1)}:{hit.group(2)}", _plain_words(hit.group(3))
    return "", _plain_words(msgs[0])


def _plain_words(msg: str) -> str:
    """The parser's message without C++ names (PEGTL's "parse error matching <rule> at 'x'": "unexpected 'x'")."""
    hit = re.match(r"^parse error matching .* at ('.*?'|\S+)(.*)$", msg)
    if hit:
        return f"parse error: unexpected {hit.group(1)}{hit.group(2)}"
    return re.sub(r"pxrInternal_\w+?__pxrReserved__(?:_pegtl)?::|Sdf_TextFileFormatParser::", "", msg)


def open_stage(path: PathLike) -> tuple[pathlib.Path, Any]:
    """``(Path, Usd.Stage)`` of an existing USD file; FileFormatError naming the file otherwise."""
    p = pathlib.Path(path)
    if not p.exists():
        raise FileFormatError(p, "", "no such file")
    if p.is_dir():
        raise FileFormatError(p, "", "is a folder, not a USD file")
    try:
        stage = Usd.Stage.Open(str(p), Usd.Stage.LoadAll)
    except Tf.ErrorException as exc:
        place, msg = parse_error(str(exc))
        raise FileFormatError(f"{p}{place}", "", f"not a readable USD file: {msg}") from None
    if stage is None:
        raise FileFormatError(p, "", "not a readable USD file")
    return p, stage
