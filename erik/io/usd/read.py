"""Readers: erik skeletons, joint animations and posture libraries from USD (docs/usd.md).

Every error is a ``FileFormatError`` naming the file, the prim and attribute (and the
time code and joint) at fault. Angles are radians; quaternions (w, x, y, z).
"""

from __future__ import annotations

import pathlib
from typing import Any

import numpy as np

from ..._types import FloatArray
from ...errors import FileFormatError, SkeletonError
from ...rotations import qnormalize
from ...skeleton import Joint, Skeleton
from .attrs import find_animation as _find_animation
from .attrs import find_skeleton as _find_skeleton
from .attrs import float_array as _array
from .attrs import get_attr as _get
from .rig import AXIS_TOL, JointAnimation, UsdRig, angle_near, joint_angle, model_axes_segments
from .skel import rigid as _rigid
from .stage import PathLike, open_stage, quat_from_gf


def _onto_user_rig(prim: Any) -> bool:
    """A file erik wrote onto a user's skeleton (``erik:chain`` / ``erik:zeroRule``): read as a ``UsdSource``."""
    return bool(prim.HasAttribute("erik:chain") or prim.HasAttribute("erik:zeroRule"))


def _source_animation(path: PathLike, prim_path: str | None) -> JointAnimation:
    from .source import read_usd_source

    src = read_usd_source(path, prim_path=prim_path)
    try:
        rig = src.draft.complete()
    except SkeletonError as exc:
        raise FileFormatError(path, f"prim {src.prim_path}", str(exc)) from None
    return src.read_animation(rig)


def _chain_tokens(p: pathlib.Path, prim: Any) -> tuple[list[str], str]:
    """The Skeleton's ``joints``: one chain, root first, each the child of the previous one."""
    tokens_v, where_j = _get(p, prim, "joints")
    tokens = [str(t) for t in tokens_v]
    if not tokens:
        raise FileFormatError(p, where_j, "is empty (a chain needs at least one joint)")
    for k, tok in enumerate(tokens):
        parent = tok.rsplit("/", 1)[0] if "/" in tok else None
        expect = tokens[k - 1] if k else None
        if parent != expect:
            raise FileFormatError(
                p,
                f"{where_j}[{k}]",
                f"{tok!r}: erik needs one chain, root first, each joint the child of the previous one",
            )
    return tokens, where_j


def read_rig(p: pathlib.Path, stage: Any, prim_path: str | None = None) -> UsdRig:
    """The erik rig of an open stage: its Skeleton prim (``prim_path`` or the only erik one).

    Args:
        p: The file (for messages).
        stage: The open ``Usd.Stage``.
        prim_path: The Skeleton prim (default: the file's only erik skeleton).
    Raises:
        FileFormatError: naming the file, prim and attribute that is missing or wrong.
    """
    skel = _find_skeleton(p, stage, prim_path)
    prim = skel.GetPrim()
    spath = str(prim.GetPath())
    if _onto_user_rig(prim):
        rig = _source_animation(p, spath).rig
        assert rig is not None
        return rig
    tokens, _ = _chain_tokens(p, prim)
    n = len(tokens)
    names_v, _ = _get(p, prim, "jointNames", required=False)
    names = (
        [str(s) for s in names_v] if names_v is not None and len(names_v) else [t.rsplit("/", 1)[-1] for t in tokens]
    )
    if len(names) != n:
        raise FileFormatError(
            p, f"prim {spath}, attribute jointNames", f"has {len(names)} entries, expected {n} (one per joint)"
        )
    rest_v, where_r = _get(p, prim, "restTransforms")
    if len(rest_v) != n:
        raise FileFormatError(p, where_r, f"has {len(rest_v)} entries, expected {n} (one per joint)")
    rest = [_rigid(p, m, f"{where_r}[{k}]") for k, m in enumerate(rest_v)]
    rest_rot = np.array([r for r, _ in rest])
    rest_trans = np.array([t for _, t in rest])
    axes_v, where_a = _get(p, prim, "erik:axes")
    axes = _array(p, axes_v, where_a, n, 3)
    for k, a in enumerate(axes):
        if np.linalg.norm(a) < 1e-9:
            raise FileFormatError(p, f"{where_a}[{k}]", "is a zero vector")
    lo_v, where_lo = _get(p, prim, "erik:lowerLimits")
    hi_v, where_hi = _get(p, prim, "erik:upperLimits")
    lo = _array(p, lo_v, where_lo, n)
    hi = _array(p, hi_v, where_hi, n)
    end_v, where_e = _get(p, prim, "erik:endSegment")
    try:
        end = np.array(tuple(end_v), dtype=np.float64)
    except (TypeError, ValueError):
        raise FileFormatError(p, where_e, "must be 3 numbers") from None
    if end.shape != (3,) or not np.all(np.isfinite(end)):
        raise FileFormatError(p, where_e, "must be 3 finite numbers")
    sk_name_v, _ = _get(p, prim, "erik:skeletonName", required=False)
    sk_name = str(sk_name_v) if sk_name_v else prim.GetParent().GetName() or prim.GetName()
    model_axes, model_segs = model_axes_segments(rest_rot, rest_trans, axes, end)
    joints = []
    for k in range(n):
        try:
            joints.append(Joint(names[k], model_axes[k], model_segs[k], float(lo[k]), float(hi[k])))
        except SkeletonError as exc:
            raise FileFormatError(p, f"prim {spath}, joint {k} ({names[k]!r})", str(exc)) from None
    try:
        skeleton = Skeleton(tuple(joints), name=sk_name)
    except SkeletonError as exc:
        raise FileFormatError(p, f"prim {spath}", str(exc)) from None
    local_axes = axes / np.linalg.norm(axes, axis=1)[:, None]
    return UsdRig(skeleton, spath, tuple(tokens), rest_rot, rest_trans, local_axes, end)


def read_skeleton(path: PathLike, prim_path: str | None = None) -> Skeleton:
    """Read an erik skeleton from a USD file (docs/usd.md).

    Args:
        path: A ``.usda`` / ``.usdc`` / ``.usd`` file.
        prim_path: The Skeleton prim (default: the file's only erik skeleton).
    Raises:
        FileFormatError: naming the file, prim and attribute that is missing or wrong.
    """
    p, stage = open_stage(path)
    return read_rig(p, stage, prim_path).skeleton


def _frame_angles(p: pathlib.Path, rig: UsdRig, rots: Any, order: list[int], where: str) -> FloatArray:
    """θ [rad], shape (n,), of one time sample of ``rotations`` (``order``: entry of each joint)."""
    sk = rig.skeleton
    centre = 0.5 * (sk.lower + sk.upper)
    out = np.empty(sk.n_joints)
    for k in range(sk.n_joints):
        raw = quat_from_gf(rots[order[k]])
        norm = float(np.sqrt(sum(c * c for c in raw)))
        if not np.all(np.isfinite(raw)):
            raise FileFormatError(p, f"{where}, joint {sk.names[k]!r}", "is not finite")
        if abs(norm - 1.0) > 1e-3:
            raise FileFormatError(p, f"{where}, joint {sk.names[k]!r}", f"is not a unit quaternion (|q| = {norm:.6g})")
        # local rotation = R_k · QAA(a_k, θ): strip the rest rotation, read the twist
        theta, off = joint_angle(rig, k, qnormalize(raw))
        if off > AXIS_TOL:
            axis = np.round(rig.local_axes[k], 6).tolist()
            raise FileFormatError(
                p,
                f"{where}, joint {sk.names[k]!r}",
                f"is not a rotation about the joint's erik:axes {axis} (off by {off:.3g})",
            )
        out[k] = angle_near(theta, centre[k])
    return out


def read_joint_animation(path: PathLike, prim_path: str | None = None) -> JointAnimation:
    """Read the joint animation bound to an erik skeleton (a library, a warp output, …).

    Each time sample of the Animation's ``rotations`` becomes one frame; every joint's
    rotation must be a rotation about its ``erik:axes`` entry (after its rest rotation).

    Returns:
        JointAnimation with ``skeleton``, ``times_s`` (F,), ``angles_rad`` (F, n),
        ``joint_names`` and ``names`` (one per frame).
    Raises:
        FileFormatError: naming the file, prim, attribute and time code at fault.
    """
    p, stage = open_stage(path)
    if _onto_user_rig(_find_skeleton(p, stage, prim_path).GetPrim()):
        return _source_animation(p, prim_path)
    rig = read_rig(p, stage, prim_path)
    sk = rig.skeleton
    anim = _find_animation(p, stage, stage.GetPrimAtPath(rig.prim_path))
    aprim = anim.GetPrim()
    joints_v, where_j = _get(p, aprim, "joints")
    ajoints = [str(t) for t in joints_v]
    index = {t: i for i, t in enumerate(ajoints)}
    missing = [t for t in rig.joint_tokens if t not in index]
    if missing:
        raise FileFormatError(p, where_j, f"does not animate joint(s) {missing}")
    order = [index[t] for t in rig.joint_tokens]
    rot_attr = anim.GetRotationsAttr()
    where_rot = f"prim {aprim.GetPath()}, attribute rotations"
    if not rot_attr or not rot_attr.HasAuthoredValue():
        raise FileFormatError(p, where_rot, "missing")
    times = list(rot_attr.GetTimeSamples()) or [None]
    angles = np.empty((len(times), sk.n_joints))
    for f, tc in enumerate(times):
        label = "default value" if tc is None else f"time code {tc:g}"
        rots = rot_attr.Get() if tc is None else rot_attr.Get(tc)
        if rots is None or len(rots) != len(ajoints):
            got = 0 if rots is None else len(rots)
            raise FileFormatError(
                p, f"{where_rot}, {label}", f"has {got} rotations, expected {len(ajoints)} (one per entry of joints)"
            )
        angles[f] = _frame_angles(p, rig, rots, order, f"{where_rot}, {label}")
    names_v, where_n = _get(p, aprim, "erik:sampleNames", required=False)
    if names_v is None:
        names = ["default" if tc is None else f"frame_{tc:g}" for tc in times]
    else:
        names = [str(s) for s in names_v]
        if len(names) != len(times):
            raise FileFormatError(p, where_n, f"has {len(names)} names but rotations has {len(times)} time samples")
    tcps = float(stage.GetTimeCodesPerSecond())
    tcs = np.array([0.0 if tc is None else float(tc) for tc in times])
    return JointAnimation(sk, tuple(sk.names), tcs, tcs / tcps, angles, tuple(names), tcps, rig)


def read_library(path: PathLike, prim_path: str | None = None) -> tuple[Skeleton, list[str], FloatArray]:
    """Read a posture library.

    Returns:
        ``(skeleton, names, postures_rad)`` with ``postures_rad`` shape (P, n) [rad].
    """
    anim = read_joint_animation(path, prim_path)
    if len(set(anim.names)) != len(anim.names):
        dup = sorted({s for s in anim.names if anim.names.count(s) > 1})
        raise FileFormatError(path, "attribute erik:sampleNames", f"posture names repeat: {dup}")
    return anim.skeleton, list(anim.names), np.array(anim.angles_rad)
