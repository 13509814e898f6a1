"""Finding a file's Skeleton and Animation prims and reading their attributes (docs/usd.md).

Shared by the readers of erik's own files (``read``) and of files from Blender, Maya and
Houdini (``source``). Every error is a ``FileFormatError`` naming the file, the prim and
the attribute.
"""

from __future__ import annotations

import pathlib
from typing import Any

import numpy as np
from pxr import UsdSkel

from ..._types import FloatArray
from ...errors import FileFormatError


def find_skeleton(p: pathlib.Path, stage: Any, prim_path: str | None = None) -> Any:
    """The ``UsdSkel.Skeleton`` at ``prim_path``, else the file's only erik skeleton, else its first."""
    if prim_path is not None:
        prim = stage.GetPrimAtPath(str(prim_path))
        if not prim or not prim.IsA(UsdSkel.Skeleton):
            raise FileFormatError(p, f"prim {prim_path}", "is not a UsdSkel.Skeleton")
        return UsdSkel.Skeleton(prim)
    found = [UsdSkel.Skeleton(pr) for pr in stage.Traverse() if pr.IsA(UsdSkel.Skeleton)]
    if not found:
        raise FileFormatError(p, "", "no UsdSkel.Skeleton prim in the file")
    with_erik = [s for s in found if s.GetPrim().HasAttribute("erik:axes")]
    if len(with_erik) > 1:
        where = ", ".join(str(s.GetPath()) for s in with_erik)
        raise FileFormatError(p, "", f"several erik skeletons ({where}); choose one")
    if not with_erik and len(found) > 1:
        where = ", ".join(str(s.GetPath()) for s in found[:6])
        raise FileFormatError(p, "", f"several skeletons ({where}); choose one with prim_path")
    return (with_erik or found)[0]


def find_animation(p: pathlib.Path, stage: Any, skel_prim: Any, required: bool = True) -> Any:
    """The ``UsdSkel.Animation`` bound to ``skel_prim`` (``skel:animationSource``), or None when not ``required``."""
    binding = UsdSkel.BindingAPI(skel_prim)
    rel = binding.GetAnimationSourceRel()
    targets = rel.GetTargets() if rel else []
    where = f"prim {skel_prim.GetPath()}, relationship skel:animationSource"
    if not targets:
        if not required:
            return None
        raise FileFormatError(
            p,
            where,
            "missing: the skeleton has no bound UsdSkel.Animation (no poses to read); from Blender, export with "
            "Animation ticked (bpy.ops.wm.usd_export(export_animation=True))",
        )
    prim = stage.GetPrimAtPath(targets[0])
    if not prim or not prim.IsA(UsdSkel.Animation):
        raise FileFormatError(p, where, f"target {targets[0]} is not a UsdSkel.Animation")
    return UsdSkel.Animation(prim)


def get_attr(p: pathlib.Path, prim: Any, name: str, required: bool = True) -> tuple[Any, str]:
    """``(value or None, where)`` of attribute ``name``; missing and ``required`` → FileFormatError."""
    attr = prim.GetAttribute(name)
    where = f"prim {prim.GetPath()}, attribute {name}"
    if not attr or not attr.HasAuthoredValue():
        if required:
            raise FileFormatError(p, where, "missing (see docs/usd.md for the erik attributes)")
        return None, where
    return attr.Get(), where


def float_array(p: pathlib.Path, value: Any, where: str, n: int, width: int | None = None) -> FloatArray:
    """A USD array attribute as floats, shape (n,) or (n, width), every entry finite."""
    try:
        a = np.array([tuple(v) for v in value] if width else list(value), dtype=np.float64)
    except (TypeError, ValueError):
        raise FileFormatError(p, where, "not an array of numbers") from None
    if len(a) != n:
        raise FileFormatError(p, where, f"has {len(a)} entries, expected {n} (one per joint)")
    if width and (a.ndim != 2 or a.shape[1] != width):
        raise FileFormatError(p, where, f"entries must have {width} components")
    bad = ~np.isfinite(a.reshape(n, -1)).all(axis=1)
    if bad.any():
        raise FileFormatError(p, f"{where}[{int(np.argmax(bad))}]", "is not finite")
    return a


def vec3(p: pathlib.Path, value: Any, where: str) -> FloatArray:
    """A ``double3`` attribute as shape (3,) finite floats."""
    try:
        v = np.array(tuple(value), dtype=np.float64)
    except (TypeError, ValueError):
        raise FileFormatError(p, where, "must be 3 numbers") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise FileFormatError(p, where, "must be 3 finite numbers")
    return v
