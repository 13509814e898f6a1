"""Results written onto the user's own skeleton: a copy of the input file with new joint rotations.

docs/usd.md, "Writing back onto your rig". The input stage is flattened into the output, so
its upAxis, metersPerUnit, prim paths, Xform ancestors (the armature object's transform),
meshes and bindings, ``restTransforms`` and ``bindTransforms`` are kept as they were. The
bound SkelAnimation (created next to the Skeleton when there is none) gets one
``rotations`` sample per frame for every joint of the Skeleton: the chain's
``R_k · QAA(a_k, θ_k)`` (the root's made relative to its parent joint), the chain
root's parent joints at their rest (the rest the rig was read with), every other joint
its input rotation of the first time sample (or its rest). The ``erik:`` attributes
(``erik:chain``, axes, limits, end segment, zero rule) go on the Skeleton so the output
reads back as the same rig. Quaternions (w, x, y, z), angles radians.
"""

from __future__ import annotations

import pathlib
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from pxr import Gf, Sdf, Usd, UsdSkel, Vt

from ..._types import FloatArray
from ...errors import ErikError
from ...rig_model import Rig
from ...rotations import quat_conjugate, quat_multiply, quat_normalize
from .extras import write_extras
from .source import UsdSource
from .stage import FORMAT_VERSION, PathLike, export_stage, open_stage, quat_from_gf, quat_to_gf


def _first(attr: Any) -> Any:
    """The attribute's value at its first time sample (or its default), None when unauthored."""
    if not attr or not attr.HasAuthoredValue():
        return None
    times = attr.GetTimeSamples()
    return attr.Get(times[0]) if times else attr.Get()


def _custom(prim: Any, name: str, typ: Any, value: Any, doc: str) -> None:
    a = prim.CreateAttribute(name, typ, custom=True)
    a.Set(value)
    a.SetDocumentation(doc)


def _erik_attrs(prim: Any, rig: Rig, source: UsdSource, zero_rule: str) -> None:
    T = Sdf.ValueTypeNames
    _custom(prim, "erik:version", T.Int, FORMAT_VERSION, "Version of the erik USD conventions (docs/usd.md).")
    _custom(prim, "erik:skeletonName", T.String, rig.name, "Name of the erik skeleton.")
    _custom(prim, "erik:chain", T.TokenArray, Vt.TokenArray(list(source.chain_tokens)), "erik's chain, root first.")
    _custom(
        prim,
        "erik:zeroRule",
        T.Token,
        zero_rule,
        "Which transforms define angle zero: 'bind' (bindTransforms) or 'rest' (docs/usd.md).",
    )
    _custom(
        prim,
        "erik:axes",
        T.Double3Array,
        Vt.Vec3dArray([Gf.Vec3d(*map(float, a)) for a in rig.local_axes]),
        "Rotation axis of each joint of erik:chain (unit), in the joint's own rest frame.",
    )
    _custom(prim, "erik:lowerLimits", T.DoubleArray, Vt.DoubleArray(list(map(float, rig.lower))), "Lower limits [rad].")
    _custom(prim, "erik:upperLimits", T.DoubleArray, Vt.DoubleArray(list(map(float, rig.upper))), "Upper limits [rad].")
    _custom(
        prim,
        "erik:endSegment",
        T.Double3,
        Gf.Vec3d(*map(float, rig.end_segment)),
        "Segment of the end-point, in the tip joint's rest frame.",
    )
    assert rig.aim_axis is not None
    _custom(prim, "erik:aimAxis", T.Double3, Gf.Vec3d(*map(float, rig.aim_axis)), "End-point aim, tip's rest frame.")
    if rig.symmetric_endpoint is not None:
        _custom(
            prim,
            "erik:symmetricEndpoint",
            T.Bool,
            bool(rig.symmetric_endpoint),
            "The end-point is symmetric about its aim axis (docs/usd.md).",
        )


def write_onto_source(
    path: PathLike,
    source: UsdSource,
    rig: Rig,
    angles_rad: FloatArray,
    time_codes: FloatArray,
    names: Sequence[str],
    tcps: float,
    *,
    frame_data: Mapping[str, Any] | None = None,
    stage_data: Mapping[str, Any] | None = None,
    doc: str | None = None,
) -> pathlib.Path:
    """Write joint angles of ``rig`` (read from ``source``) onto a copy of ``source``'s file.

    Args:
        path: Output ``.usda`` / ``.usdc`` / ``.usd`` (written atomically).
        source: The user's file as read (``read_usd_source``).
        rig: The completed rig of ``source.draft`` (same joints and rest rotations).
        angles_rad: θ [rad], shape (F, n).
        time_codes: Shape (F,), increasing.
        names: One name per frame (``erik:sampleNames``).
        tcps: timeCodesPerSecond (and framesPerSecond).
    Raises:
        ErikError: the rig is not ``source``'s chain (names or rest rotations differ).
    """
    if tuple(rig.names) != source.draft.names:
        raise ErikError(
            f"{source.path}: the rig's joints {list(rig.names)} are not the file's chain {list(source.draft.names)}"
        )
    d = np.abs(np.sum(np.asarray(rig.rest_rotations) * source.draft.rest_rotations, axis=1))
    if np.any(d < 1.0 - 1e-9):
        k = int(np.argmin(d))
        raise ErikError(
            f"{source.path}: joint {rig.names[k]!r}: the rig's rest rotation is not the file's "
            f"(zero rule {rig.zero_rule!r}, file read with {source.draft.zero_rule!r}); "
            "read the file with the rig's rule"
        )
    _, in_stage = open_stage(source.path)
    stage = Usd.Stage.Open(in_stage.Flatten())
    skel_prim = stage.GetPrimAtPath(source.prim_path)
    if source.animation_path:
        anim = UsdSkel.Animation(stage.GetPrimAtPath(source.animation_path))
    else:
        base = skel_prim.GetPath().AppendChild("erikAnimation")
        anim = UsdSkel.Animation.Define(stage, base)
        UsdSkel.BindingAPI.Apply(skel_prim).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    tokens = list(source.joint_tokens_all)
    J = len(tokens)
    in_joints = [str(t) for t in (_first(anim.GetJointsAttr()) or [])]
    at = {t: i for i, t in enumerate(in_joints)}
    in_rot, in_tr, in_sc = (
        _first(a) for a in (anim.GetRotationsAttr(), anim.GetTranslationsAttr(), anim.GetScalesAttr())
    )
    up = set()
    k = source.parents[source.chain[0]]
    while k >= 0:
        up.add(k)
        k = source.parents[k]
    keep = np.array(source.rest_rot_all, dtype=np.float64)
    trans = np.array(source.rest_trans_all, dtype=np.float64)
    scales = np.ones((J, 3))
    for j, tok in enumerate(tokens):
        i = at.get(tok)
        if i is None:
            continue
        if in_rot is not None and i < len(in_rot) and j not in up:
            keep[j] = quat_from_gf(in_rot[i])
        if in_tr is not None and i < len(in_tr) and j not in up and j not in source.chain:
            trans[j] = tuple(in_tr[i])
        if in_sc is not None and i < len(in_sc):
            scales[j] = tuple(in_sc[i])
    local = np.asarray(rig.local_rotations(angles_rad))  # (F, n, 4)
    # the root's rotation in the skeleton's space → relative to its parent joint (at rest)
    local[:, 0] = quat_multiply(quat_conjugate(source.root_parent_rot), local[:, 0])
    local = quat_normalize(local)
    for attr in (anim.GetRotationsAttr(), anim.GetTranslationsAttr(), anim.GetScalesAttr()):
        if attr:
            attr.Clear()
    anim.CreateJointsAttr().Set(Vt.TokenArray(tokens))
    anim.CreateTranslationsAttr().Set(Vt.Vec3fArray([Gf.Vec3f(*map(float, t)) for t in trans]))
    anim.CreateScalesAttr().Set(Vt.Vec3hArray([Gf.Vec3h(*map(float, s)) for s in scales]))
    rot_attr = anim.CreateRotationsAttr()
    for f, tc in enumerate(time_codes):
        frame = keep.copy()
        frame[list(source.chain)] = local[f]
        rot_attr.Set(Vt.QuatfArray([quat_to_gf(q, Gf.Quatf) for q in frame]), Usd.TimeCode(float(tc)))
    aprim = anim.GetPrim()
    a = aprim.CreateAttribute("erik:sampleNames", Sdf.ValueTypeNames.StringArray, custom=True)
    a.Set(Vt.StringArray([str(s) for s in names]))
    a.SetDocumentation("One name per time sample of `rotations`, in time order.")
    write_extras(aprim, time_codes, frame_data, stage_data)
    zero = rig.zero_rule if rig.zero_rule in ("rest", "bind") else source.draft.zero_rule
    _erik_attrs(skel_prim, rig, source, zero)
    stage.SetTimeCodesPerSecond(float(tcps))
    stage.SetFramesPerSecond(float(tcps))
    if len(time_codes):
        stage.SetStartTimeCode(float(time_codes[0]))
        stage.SetEndTimeCode(float(time_codes[-1]))
    if doc:
        stage.GetRootLayer().documentation = doc
    return export_stage(stage, path)
