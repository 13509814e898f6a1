"""Writers: erik skeletons, joint animations and posture libraries as USD (docs/usd.md).

A skeleton is a ``UsdSkel.Skeleton`` under a ``UsdSkel.Root`` with the ``erik:``
attributes; an animation or library is a ``UsdSkel.Animation`` bound to it, one time
sample of ``rotations`` per frame or posture. Files are written atomically.
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from pxr import Gf, Sdf, Tf, Usd, UsdSkel, Vt

from ..._types import ArrayLike, FloatArray
from ...errors import ErikError, SkeletonError
from ...rig_model import Rig
from ...skeleton import Skeleton
from .extras import write_extras
from .rig import UsdRig, local_rotations
from .source import UsdSource
from .stage import (
    FORMAT_VERSION,
    PathLike,
    check_usd_suffix,
    export_stage,
    new_stage,
    quat_to_gf,
    rest_matrix,
    tidy_matrix,
)
from .write_source import write_onto_source


def _root_name(skeleton: Skeleton) -> str:
    return str(Tf.MakeValidIdentifier(skeleton.name)) if skeleton.name else "Skeleton"


def define_skeleton(stage: Any, skeleton: Skeleton, rig: UsdRig | None = None) -> tuple[Any, Any, UsdRig]:
    """SkelRoot + Skeleton: ``rig``'s joints and rest transforms (default: canonical form).

    Returns:
        ``(UsdSkel.Root, UsdSkel.Skeleton, rig)``.
    """
    if rig is None:
        rig = UsdRig.canonical(skeleton)
    elif not rig.skeleton.isclose(skeleton):
        raise ErikError(f"the rig read from USD ({rig.skeleton.name!r}) does not match skeleton {skeleton.name!r}")
    root = UsdSkel.Root.Define(stage, Sdf.Path("/" + _root_name(skeleton)))
    stage.SetDefaultPrim(root.GetPrim())
    skel = UsdSkel.Skeleton.Define(stage, root.GetPath().AppendChild("Skeleton"))
    tokens = list(rig.joint_tokens)
    rest = [rest_matrix(q, t) for q, t in zip(rig.rest_rot, rig.rest_trans, strict=False)]
    bind, world = [], Gf.Matrix4d(1.0)
    for m in rest:
        world = m * world  # row vectors: the joint's own transform first, then its parent's
        bind.append(tidy_matrix(world))
    skel.CreateJointsAttr(Vt.TokenArray(tokens))
    skel.CreateJointNamesAttr(Vt.TokenArray(skeleton.names))
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray(rest))
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray(bind))
    prim = skel.GetPrim()

    def attr(name: str, typ: Any, value: Any, doc: str) -> None:
        a = prim.CreateAttribute(name, typ, custom=True)
        a.Set(value)
        a.SetDocumentation(doc)

    attr("erik:version", Sdf.ValueTypeNames.Int, FORMAT_VERSION, "Version of the erik USD conventions (docs/usd.md).")
    attr("erik:skeletonName", Sdf.ValueTypeNames.String, skeleton.name, "Name of the erik skeleton.")
    attr(
        "erik:axes",
        Sdf.ValueTypeNames.Double3Array,
        Vt.Vec3dArray([Gf.Vec3d(*map(float, a)) for a in rig.local_axes]),
        "Rotation axis of each joint (unit), in the joint's own rest frame; order of `joints`.",
    )
    attr(
        "erik:lowerLimits",
        Sdf.ValueTypeNames.DoubleArray,
        Vt.DoubleArray(list(map(float, skeleton.lower))),
        "Lower joint limits [rad].",
    )
    attr(
        "erik:upperLimits",
        Sdf.ValueTypeNames.DoubleArray,
        Vt.DoubleArray(list(map(float, skeleton.upper))),
        "Upper joint limits [rad].",
    )
    attr(
        "erik:endSegment",
        Sdf.ValueTypeNames.Double3,
        Gf.Vec3d(*map(float, rig.end_local)),
        "Segment of the end-point (to the Superpoint), in the end joint's rest frame.",
    )
    if rig.rig is not None and rig.rig.symmetric_endpoint is not None:
        attr(
            "erik:symmetricEndpoint",
            Sdf.ValueTypeNames.Bool,
            bool(rig.rig.symmetric_endpoint),
            "The end-point is symmetric about its aim axis (docs/usd.md).",
        )
    return root, skel, rig


def define_animation(
    stage: Any,
    skel: Any,
    rig: UsdRig,
    time_codes: FloatArray,
    angles_rad: FloatArray,
    names: Sequence[str],
    tcps: float,
) -> Any:
    """A ``UsdSkel.Animation`` next to ``skel``, bound to it: one ``rotations`` sample per time code.

    Args:
        time_codes: Shape (F,), increasing.
        angles_rad: Joint angles [rad], shape (F, n).
        names: One name per frame (``erik:sampleNames``).
        tcps: timeCodesPerSecond (and framesPerSecond) of the stage.
    """
    anim = UsdSkel.Animation.Define(stage, skel.GetPrim().GetParent().GetPath().AppendChild("Animation"))
    anim.CreateJointsAttr(Vt.TokenArray(list(rig.joint_tokens)))
    anim.CreateTranslationsAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, t)) for t in rig.rest_trans]))
    anim.CreateScalesAttr(Vt.Vec3hArray([Gf.Vec3h(1.0, 1.0, 1.0)] * len(rig.joint_tokens)))
    rot_attr = anim.CreateRotationsAttr()
    rots = local_rotations(rig, angles_rad)
    for tc, frame in zip(time_codes, rots, strict=False):
        rot_attr.Set(Vt.QuatfArray([quat_to_gf(q, Gf.Quatf) for q in frame]), Usd.TimeCode(float(tc)))
    a = anim.GetPrim().CreateAttribute("erik:sampleNames", Sdf.ValueTypeNames.StringArray, custom=True)
    a.Set(Vt.StringArray([str(s) for s in names]))
    a.SetDocumentation("One name per time sample of `rotations`, in time order.")
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    stage.SetTimeCodesPerSecond(float(tcps))
    stage.SetFramesPerSecond(float(tcps))
    if len(time_codes):
        stage.SetStartTimeCode(float(time_codes[0]))
        stage.SetEndTimeCode(float(time_codes[-1]))
    return anim


def _check_frames(
    skeleton: Skeleton, angles_rad: ArrayLike, names: Sequence[Any], what: str
) -> tuple[FloatArray, list[str]]:
    a = np.asarray(skeleton.check_angles(angles_rad, what), dtype=np.float64)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2:
        raise ErikError(f"{what}: expected shape (F, {skeleton.n_joints}), got {a.shape}")
    out = [str(s) for s in names]
    if len(out) != len(a):
        raise ErikError(f"{what}: {len(a)} samples but {len(out)} names")
    return a, out


def write_skeleton(path: PathLike, skeleton: Skeleton, *, meters_per_unit: float = 1.0) -> pathlib.Path:
    """Write ``skeleton`` as a UsdSkel.Root + Skeleton with the ``erik:`` attributes.

    Args:
        path: Output ``.usda`` / ``.usdc`` / ``.usd`` (written atomically).
        skeleton: The chain.
        meters_per_unit: Stage ``metersPerUnit`` (the skeleton's length unit).
    """
    if not isinstance(skeleton, Skeleton):
        raise ErikError(f"write_skeleton needs an erik.Skeleton, got {type(skeleton).__name__}")
    stage = new_stage(meters_per_unit, f"erik skeleton {skeleton.name!r} (docs/usd.md)")
    define_skeleton(stage, skeleton)
    return export_stage(stage, path)


def _resolve(
    skeleton: Any, angles_rad: Any, rig: UsdRig | Rig | None, source: UsdSource | None
) -> tuple[Skeleton, Any, UsdRig | None, Rig | None, UsdSource | None]:
    """``(skeleton, angles, UsdRig, Rig, source)`` of ``write_joint_animation``'s arguments."""
    if not isinstance(skeleton, (Skeleton, Rig)) and isinstance(angles_rad, (Skeleton, Rig)):
        skeleton, angles_rad = angles_rad, skeleton  # the agreed order (path, angles, rig) is accepted too
    model: Rig | None = skeleton if isinstance(skeleton, Rig) else None
    usd_rig: UsdRig | None = None
    if isinstance(rig, Rig):
        model = rig
    elif isinstance(rig, UsdRig):
        usd_rig = rig
        model = model or rig.rig
        source = source or rig.source
    elif rig is not None:
        raise ErikError(f"write_joint_animation: rig must be a UsdRig or an erik Rig, got {type(rig).__name__}")
    if source is not None and model is None:
        try:
            model = source.draft.complete()
        except SkeletonError as exc:
            raise ErikError(f"write_joint_animation: {exc}") from None
    if isinstance(skeleton, Rig):
        sk = skeleton.skeleton
    elif isinstance(skeleton, Skeleton):
        sk = skeleton
    else:
        raise ErikError(f"write_joint_animation needs an erik.Skeleton or Rig, got {type(skeleton).__name__}")
    if model is not None and not model.skeleton.isclose(sk):
        raise ErikError(f"the rig ({model.name!r}) does not match skeleton {sk.name!r}")
    if source is None and usd_rig is None and model is not None:
        usd_rig = UsdRig.from_rig(model)
    return sk, angles_rad, usd_rig, model, source


def write_joint_animation(
    path: PathLike,
    skeleton: Skeleton | Rig,
    angles_rad: ArrayLike,
    *,
    names: Sequence[Any] | None = None,
    time_codes: ArrayLike | None = None,
    time_codes_per_second: float = 24.0,
    frame_data: Mapping[str, Any] | None = None,
    stage_data: Mapping[str, Any] | None = None,
    meters_per_unit: float = 1.0,
    doc: str | None = None,
    rig: UsdRig | Rig | None = None,
    source: UsdSource | None = None,
) -> pathlib.Path:
    """Write a skeleton and a UsdSkel.Animation of joint angles.

    Args:
        skeleton: The chain: an ``erik.Skeleton`` or an ``erik.rig_model.Rig`` (the
            order ``(path, angles_rad, rig)`` is accepted too).
        angles_rad: Joint angles [rad], shape (F, n).
        names: One name per frame (default ``frame_0001`` …).
        time_codes: Time code of each frame, shape (F,), increasing (default 1 … F).
        time_codes_per_second: Stage timeCodesPerSecond (and framesPerSecond).
        frame_data: ``{"erik:attrName": values (F,)}``: extra per-frame values written
            as time-sampled custom attributes on the Animation prim (float, int, bool
            or str values; an array of shape (F, 4) is written as quatd (w, x, y, z)).
        stage_data: ``{"erik:attrName": value}`` constant custom attributes on the
            Animation prim (str, float, int, or lists of str / float).
        meters_per_unit: Stage ``metersPerUnit`` (erik's own form only; ``source`` keeps its own).
        rig: Write onto this rig (``JointAnimation.rig``: the joints, rest transforms
            and local axes of a file that was read, or an ``erik.rig_model.Rig``) instead
            of erik's canonical form. A ``UsdRig`` read from a foreign file carries its
            source and is written as with ``source``.
        source: The user's file as read (``read_usd_source``): the output is that file
            with the new rotations (docs/usd.md, "Writing back onto your rig"): same
            upAxis, metersPerUnit, prim paths, every joint, rest and bind transforms and
            the skeleton's transform. Without it the output is erik's own form.
    """
    sk, angles_rad, usd_rig, model, source = _resolve(skeleton, angles_rad, rig, source)
    a = np.asarray(sk.check_angles(angles_rad, "angles"), dtype=np.float64)
    if a.ndim == 1:
        a = a[None, :]
    F = len(a)
    a, frame_names = _check_frames(
        sk, a, [f"frame_{i + 1:04d}" for i in range(F)] if names is None else names, "angles"
    )
    tc = (
        np.arange(1, F + 1, dtype=np.float64)
        if time_codes is None
        else np.asarray(time_codes, dtype=np.float64).reshape(-1)
    )
    if tc.shape != (F,) or not np.all(np.isfinite(tc)) or np.any(np.diff(tc) <= 0):
        raise ErikError(f"time_codes must be {F} finite, strictly increasing values")
    tcps = float(time_codes_per_second)
    if not (math.isfinite(tcps) and tcps > 0):
        raise ErikError(f"time_codes_per_second must be > 0, got {time_codes_per_second!r}")
    if source is not None:
        assert model is not None
        return write_onto_source(
            path, source, model, a, tc, frame_names, tcps, frame_data=frame_data, stage_data=stage_data, doc=doc
        )
    check_usd_suffix(path)
    stage = new_stage(meters_per_unit, doc or f"erik joint animation of {sk.name!r} (docs/usd.md)")
    _, skel, usd_rig = define_skeleton(stage, sk, usd_rig)
    anim = define_animation(stage, skel, usd_rig, tc, a, frame_names, tcps)
    write_extras(anim.GetPrim(), tc, frame_data, stage_data)
    return export_stage(stage, path)


def write_library(
    path: PathLike,
    skeleton: Skeleton,
    names: Sequence[Any],
    postures_rad: ArrayLike,
    *,
    time_codes_per_second: float = 24.0,
    meters_per_unit: float = 1.0,
) -> pathlib.Path:
    """Write a posture library: one posture per time code (1, 2, …), named.

    Args:
        names: Posture names, length P (unique).
        postures_rad: Postures [rad], shape (P, n); may lie outside the limits.
    """
    labels = [str(s) for s in names]
    dup = sorted({s for s in labels if labels.count(s) > 1})
    if dup:
        raise ErikError(f"posture names must be unique, repeated: {dup}")
    return write_joint_animation(
        path,
        skeleton,
        postures_rad,
        names=labels,
        time_codes_per_second=time_codes_per_second,
        stage_data={"erik:kind": "postureLibrary"},
        meters_per_unit=meters_per_unit,
        doc=f"erik posture library for {skeleton.name!r}: {len(labels)} postures, one per time code (docs/usd.md)",
    )
