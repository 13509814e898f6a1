"""A foreign Skeleton's frame in the world, its rest pose by the zero rule, and its animation samples.

docs/usd.md, "Frames" and "Angle zero". The skeleton's space sits in the stage's world by
the Skeleton prim's local-to-world transform (its own xformOps and every Xformable
ancestor, the SkelRoot included; Blender writes the armature object's transform there),
taken at the first time sample: ``RigFrame(W, c, s, upAxis, metersPerUnit)`` with
``p_world = s · W p + c``. No up-axis conversion is made: a Z-up file's world is Z-up.
Quaternions are (w, x, y, z); USD matrices act on row vectors (``p' = p · M``), so the
column-vector rotation is the transpose of the upper 3 × 3.
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Sequence
from typing import Any

import numpy as np
from pxr import Usd, UsdGeom

from ..._types import FloatArray
from ...errors import FileFormatError
from ...rig_model import RigFrame
from ...rotations import qnormalize, quat_distance, quat_from_matrix
from .attrs import get_attr
from .skel import RIGID_TOL, rigid
from .stage import quat_from_gf

#: Relative tolerance on a uniform scale of the skeleton's world transform (float32: Blender writes 1.4999999).
SCALE_TOL = 1e-5


def skeleton_frame(p: pathlib.Path, stage: Any, prim: Any) -> tuple[RigFrame, str]:
    """The skeleton's ``RigFrame`` and a note ("" or a line saying its transform is animated).

    Raises:
        FileFormatError: a non-uniform scale, a mirror or a degenerate world transform.
    """
    up = "Z" if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z else "Y"
    mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    m = UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.EarliestTime())
    a = np.array([[m[i][j] for j in range(4)] for i in range(4)], dtype=np.float64)
    where = f"prim {prim.GetPath()}, its world transform (xformOps of the prim and its ancestors)"
    if not np.all(np.isfinite(a)):
        raise FileFormatError(p, where, "is not finite")
    sv = np.linalg.svd(a[:3, :3], compute_uv=False)
    s = float(np.mean(sv))
    if s < 1e-12 or float(np.max(np.abs(sv - s))) > SCALE_TOL * s:
        raise FileFormatError(
            p,
            where,
            f"has a non-uniform scale {np.round(sv, 6).tolist()}; erik needs a uniform scale — apply the scale "
            "to the armature in the DCC",
        )
    r = a[:3, :3] / s
    if np.linalg.det(r) < 0:
        raise FileFormatError(p, where, "mirrors (negative scale); erik needs a proper rotation — apply the scale")
    if float(np.max(np.abs(a[:, 3] - np.array([0.0, 0.0, 0.0, 1.0])))) > RIGID_TOL:
        raise FileFormatError(p, where, "has a projective part")
    frame = RigFrame(quat_from_matrix(r.T), a[3, :3], s, up, mpu)
    varying = []
    walk = prim
    while walk and walk.GetPath() != walk.GetPath().absoluteRootPath:
        if walk.IsA(UsdGeom.Xformable) and UsdGeom.Xformable(walk).TransformMightBeTimeVarying():
            varying.append(str(walk.GetPath()))
        walk = walk.GetParent()
    note = (
        f"{p}: the skeleton's world transform is animated ({', '.join(varying)}); its first time sample is the frame"
        if varying
        else ""
    )
    return frame, note


def _row(m: Any) -> FloatArray:
    return np.array([[m[i][j] for j in range(4)] for i in range(4)], dtype=np.float64)


def local_rests(
    p: pathlib.Path, prim: Any, parents: Sequence[int], chain: Sequence[int], rule: str, names: Sequence[str]
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, tuple[int, float] | None]:
    """Every joint's rest by the zero rule, the chain root's in the skeleton's space, and a disagreement.

    Args:
        parents: Parent index of each of the J joints (−1 a root).
        chain: The chain's joint indices, root first.
        rule: "rest" (``restTransforms``) or "bind" (``bindTransforms`` made parent-relative:
            ``L_k = B_k · B_parent⁻¹`` in USD's row-vector order).
    Returns:
        ``(rot (J, 4), trans (J, 3), root_rot (4,), root_trans (3,), parent_rot (4,), disagree)``:
        each joint's rest in its parent joint's frame; the chain root's rest in the skeleton's
        space (its parent joints at rest); the rotation of the root's parent joint in the
        skeleton's space (identity when none); and ``(joint, degrees)`` of the largest
        difference between the two rest poses over the chain and its ancestors (None when
        they agree within 1e-4° or only one is authored).
    """
    n_all = len(parents)
    raw: list[Any] = []
    mats: dict[str, list[FloatArray]] = {}
    for attr in ("restTransforms", "bindTransforms"):
        v, where = get_attr(p, prim, attr, required=(attr == "restTransforms") == (rule == "rest"))
        if v is None:
            continue
        if len(v) != n_all:
            raise FileFormatError(p, where, f"has {len(v)} entries, expected {n_all} (one per joint)")
        if attr == "bindTransforms":
            for k, m in enumerate(v):  # each skeleton-space bind matrix is rigid, float32 tolerance
                rigid(p, m, f"{where}[{k}]")
            locals_ = []
            for k, m in enumerate(v):
                b = _row(m)
                locals_.append(b if parents[k] < 0 else b @ np.linalg.inv(_row(v[parents[k]])))
            mats[attr] = locals_
        else:
            mats[attr] = [_row(m) for m in v]
            raw = list(v)
    key = "restTransforms" if rule == "rest" else "bindTransforms"
    where = f"prim {prim.GetPath()}, attribute {key}"
    src = raw if rule == "rest" else mats[key]
    rt = [rigid(p, m, f"{where}[{k}]") for k, m in enumerate(src)]
    rot = np.array([q for q, _ in rt])
    trans = np.array([t for _, t in rt])
    up = [chain[0]]
    while parents[up[-1]] >= 0:
        up.append(parents[up[-1]])
    if len(up) == 1:
        root_rot, root_trans, parent_rot = rot[chain[0]], trans[chain[0]], np.array([1.0, 0.0, 0.0, 0.0])
    else:
        comp = np.eye(4)
        for k in up[1:]:  # row vectors: the parent's transform after the child's
            comp = comp @ mats[key][k]
        pr, _ = rigid(p, comp, f"{where}, joint {names[up[1]]!r} composed to the skeleton's space")
        rr, tt = rigid(p, mats[key][chain[0]] @ comp, f"{where}[{chain[0]}] composed to the skeleton's space")
        root_rot, root_trans, parent_rot = rr, tt, pr
    disagree = None
    if len(mats) == 2:
        other = "bindTransforms" if rule == "rest" else "restTransforms"
        worst, at = 0.0, -1
        for k in [*up[1:], *chain]:
            z = float(quat_distance(rot[k], quat_from_matrix(mats[other][k][:3, :3].T)))
            deg = math.degrees(4.0 * math.asin(min(1.0, z * math.sqrt(2.0) / 2.0)))
            dt = float(np.linalg.norm(mats[other][k][3, :3] - trans[k]))
            if (deg > 1e-4 or dt > 1e-5 * max(1.0, float(np.linalg.norm(trans[k])))) and (at < 0 or deg > worst):
                worst, at = deg, k
        if at >= 0:
            disagree = (at, worst)
    return rot, trans, np.array(root_rot), np.array(root_trans), np.array(parent_rot), disagree


def anim_samples(
    p: pathlib.Path, anim: Any, tokens: Sequence[str], chain: Sequence[int], cnames: Sequence[str]
) -> tuple[list[Any], FloatArray]:
    """``(time codes (None = default value), unit local rotations (F, n, 4))`` of the chain joints.

    Raises:
        FileFormatError: a chain joint the animation does not animate, a sample with the
            wrong count, a non-finite or non-unit (beyond 1e-3) quaternion.
    """
    aprim = anim.GetPrim()
    joints_v, where_j = get_attr(p, aprim, "joints")
    ajoints = [str(t) for t in joints_v]
    index = {t: i for i, t in enumerate(ajoints)}
    missing = [tokens[k] for k in chain if tokens[k] not in index]
    if missing:
        raise FileFormatError(p, where_j, f"does not animate joint(s) {missing}")
    order = [index[tokens[k]] for k in chain]
    rot_attr = anim.GetRotationsAttr()
    where_rot = f"prim {aprim.GetPath()}, attribute rotations"
    if not rot_attr or not rot_attr.HasAuthoredValue():
        raise FileFormatError(p, where_rot, "missing")
    times: list[Any] = list(rot_attr.GetTimeSamples()) or [None]
    out = np.empty((len(times), len(chain), 4))
    for f, tc in enumerate(times):
        label = "default value" if tc is None else f"time code {tc:g}"
        rots = rot_attr.Get() if tc is None else rot_attr.Get(tc)
        if rots is None or len(rots) != len(ajoints):
            got = 0 if rots is None else len(rots)
            raise FileFormatError(
                p, f"{where_rot}, {label}", f"has {got} rotations, expected {len(ajoints)} (one per entry of joints)"
            )
        for i, j in enumerate(order):
            raw = quat_from_gf(rots[j])
            where = f"{where_rot}, {label}, joint {cnames[i]!r}"
            if not np.all(np.isfinite(raw)):
                raise FileFormatError(p, where, "is not finite")
            norm = float(np.sqrt(sum(c * c for c in raw)))
            if abs(norm - 1.0) > 1e-3:
                raise FileFormatError(p, where, f"is not a unit quaternion (|q| = {norm:.6g})")
            out[f, i] = qnormalize(raw)
    return times, out
