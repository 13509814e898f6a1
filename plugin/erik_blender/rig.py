"""Blender side of the rig mapping: read pose bones and actions, write pose rotations.

The numbers go through ``rigmap`` (no bpy there). Angles [rad], quaternions (w, x, y, z)
(``mathutils.Quaternion`` uses the same order).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import bpy
import mathutils
import numpy as np

from erik import rotations
from erik._types import FloatArray
from erik.errors import SkeletonError

from . import rigmap

_ROT_PATHS = {"QUATERNION": ("rotation_quaternion", 4), "AXIS_ANGLE": ("rotation_axis_angle", 4)}


def chain_bone_names(arm_obj: bpy.types.Object | None, root: str, tip: str) -> list[str]:
    """Bone names from ``root`` down to ``tip``.

    With an empty ``tip`` the chain follows single children from ``root`` until a leaf.

    Raises:
        SkeletonError: missing armature or bone, tip not below root, a branching chain
            with no tip chosen.
    """
    if arm_obj is None or arm_obj.type != "ARMATURE":
        raise SkeletonError("choose an armature object in the ERIK panel")
    bones = arm_obj.data.bones
    if not root:
        raise SkeletonError(f"armature {arm_obj.name!r}: choose the chain's root bone")
    if root not in bones:
        raise SkeletonError(f"armature {arm_obj.name!r} has no bone {root!r}")
    if tip:
        if tip not in bones:
            raise SkeletonError(f"armature {arm_obj.name!r} has no bone {tip!r}")
        names = []
        b = bones[tip]
        while b is not None:
            names.append(b.name)
            if b.name == root:
                return names[::-1]
            b = b.parent
        raise SkeletonError(f"bone {tip!r} is not below bone {root!r} in armature {arm_obj.name!r}")
    names = [root]
    b = bones[root]
    while b.children:
        if len(b.children) > 1:
            kids = ", ".join(sorted(c.name for c in b.children))
            raise SkeletonError(f"bone {b.name!r} branches into {kids}: choose the tip bone of the chain")
        b = b.children[0]
        names.append(b.name)
    return names


def _limits(pb: bpy.types.PoseBone, axis: str) -> tuple[float, float] | None:
    s = pb.erik_joint
    if s.use_limits:
        if s.min_angle > s.max_angle:
            raise SkeletonError(
                f"bone {pb.name!r}: ERIK min angle {math.degrees(s.min_angle):.1f}° "
                f"> max {math.degrees(s.max_angle):.1f}°"
            )
        return (float(s.min_angle), float(s.max_angle))
    a = axis.lower()
    if getattr(pb, f"use_ik_limit_{a}"):
        return (float(getattr(pb, f"ik_min_{a}")), float(getattr(pb, f"ik_max_{a}")))
    return None


def bone_specs(arm_obj: bpy.types.Object, names: Sequence[str]) -> list[rigmap.BoneSpec]:
    """``BoneSpec`` per bone: rest matrices, IK locks/limits or the panel's overrides."""
    specs = []
    for name in names:
        pb = arm_obj.pose.bones[name]
        bone = pb.bone
        free = tuple(a for a in rigmap.AXIS_NAMES if not getattr(pb, f"lock_ik_{a.lower()}"))
        chosen = "" if pb.erik_joint.axis == "AUTO" else pb.erik_joint.axis
        spec = rigmap.BoneSpec(
            name=name,
            rest_matrix=np.array(bone.matrix_local),
            tail=np.array(bone.tail_local),
            free_axes=free,
            chosen_axis=chosen,
            limits_rad=None,
            inherits_rotation=bool(bone.use_inherit_rotation),
            parent=bone.parent.name if bone.parent is not None else "",
        )
        specs.append(dataclasses.replace(spec, limits_rad=_limits(pb, spec.axis_name())))
    return specs


def spec_signature(specs: Sequence[rigmap.BoneSpec]) -> tuple[Any, ...]:
    """Hashable summary of the chain: every field of every ``BoneSpec``, exactly.

    ``rigmap.build_rig_map`` reads nothing but these fields, so a rig map (and its solver)
    cached under this key is the one a fresh build would give (issue 13's bug 7: a key
    that left out ``inherits_rotation`` let a cache hit skip the chain check). Arrays are
    keyed by their bytes, never rounded.
    """
    out = []
    for s in specs:
        row = []
        for f in dataclasses.fields(s):
            v = getattr(s, f.name)
            row.append(np.ascontiguousarray(v, dtype=np.float64).tobytes() if isinstance(v, np.ndarray) else v)
        out.append(tuple(row))
    return tuple(out)


def object_rotation(obj: bpy.types.Object) -> FloatArray:
    """World rotation of an object (scale removed), (w, x, y, z)."""
    return rigmap.quat_from_matrix(np.array(obj.matrix_world))


def base_rotation(arm_eval: bpy.types.Object, root: str) -> FloatArray:
    """Pose-over-rest rotation ``B`` of the bone above the chain's root (identity if none)."""
    parent = arm_eval.pose.bones[root].parent
    if parent is None:
        return np.array([1.0, 0.0, 0.0, 0.0])
    pose_q = rigmap.quat_from_matrix(np.array(parent.matrix))
    rest_q = rigmap.quat_from_matrix(np.array(parent.bone.matrix_local))
    return rotations.quat_multiply(pose_q, rotations.quat_conjugate(rest_q))


def _channel_fcurves(
    arm_obj: bpy.types.Object, action: bpy.types.Action | None = None, slot: Any = None
) -> tuple[bpy.types.Action | None, dict[tuple[str, int], bpy.types.FCurve]]:
    """{(data_path, index): FCurve} of the armature's active action and slot (or of ``action``/``slot``).

    Blender 5.0 removed ``Action.fcurves`` (slotted / layered actions since 4.4): the
    curves live in the channelbag of the assigned slot. 4.2–4.3 keep the flat list.
    """
    ad = arm_obj.animation_data
    if action is None:
        action = ad.action if ad else None
        slot = getattr(ad, "action_slot", None) if ad else None
    if action is None:
        return None, {}
    fcurves = None
    if slot is not None:
        from bpy_extras import anim_utils

        get_bag = getattr(anim_utils, "action_get_channelbag_for_slot", None)
        bag = get_bag(action, slot) if get_bag else None
        fcurves = bag.fcurves if bag is not None else []
    elif hasattr(action, "fcurves"):
        fcurves = action.fcurves
    return action, {(fc.data_path, fc.array_index): fc for fc in (fcurves or [])}


def keyed_basis(
    arm_obj: bpy.types.Object,
    names: Sequence[str],
    frame: float,
    action: bpy.types.Action | None = None,
    slot: Any = None,
) -> tuple[FloatArray, bool]:
    """The animator's keyed pose rotation of each bone at ``frame``, shape (n, 4).

    Evaluated from the action's F-Curves (the active action, or ``action`` / ``slot``),
    never from the pose bones (those hold the add-on's own output while Live is on). A
    channel without an F-Curve takes its rest value (identity rotation).

    Returns:
        (basis (n, 4) (w, x, y, z), has_action: bool)
    """
    action, curves = _channel_fcurves(arm_obj, action, slot)
    out = np.zeros((len(names), 4))
    for k, name in enumerate(names):
        pb = arm_obj.pose.bones[name]
        prefix = f'pose.bones["{bpy.utils.escape_identifier(name)}"].'
        mode = pb.rotation_mode

        def value(path: str, i: int, default: float, prefix: str = prefix) -> float:
            fc = curves.get((prefix + path, i))
            return float(fc.evaluate(frame)) if fc is not None else default

        if mode == "QUATERNION":
            q = mathutils.Quaternion([value("rotation_quaternion", i, d) for i, d in enumerate((1.0, 0.0, 0.0, 0.0))])
            if q.magnitude < 1e-12:
                q = mathutils.Quaternion()
            q.normalize()
        elif mode == "AXIS_ANGLE":
            v = [value("rotation_axis_angle", i, d) for i, d in enumerate((0.0, 0.0, 1.0, 0.0))]
            axis = mathutils.Vector(v[1:])
            q = mathutils.Quaternion(axis.normalized() if axis.length > 1e-12 else (0, 0, 1), v[0])
        else:
            q = mathutils.Euler([value("rotation_euler", i, 0.0) for i in range(3)], mode).to_quaternion()
        out[k] = tuple(q)
    return out, action is not None


def write_basis(arm_obj: bpy.types.Object, names: Sequence[str], basis: FloatArray) -> None:
    """Set each bone's pose rotation (n, 4) (w, x, y, z) in the bone's own rotation mode."""
    for name, q in zip(names, basis, strict=False):
        pb = arm_obj.pose.bones[name]
        quat = mathutils.Quaternion(tuple(float(v) for v in q))
        mode = pb.rotation_mode
        if mode == "QUATERNION":
            pb.rotation_quaternion = quat
        elif mode == "AXIS_ANGLE":
            axis, angle = quat.to_axis_angle()
            pb.rotation_axis_angle = (angle, *axis)
        else:
            pb.rotation_euler = quat.to_euler(mode, pb.rotation_euler)


def rotation_channels(pb: bpy.types.PoseBone) -> tuple[str, int]:
    """(data_path suffix, count) of the bone's rotation channels for its rotation mode."""
    return _ROT_PATHS.get(pb.rotation_mode, ("rotation_euler", 3))


def channel_values(
    pb: bpy.types.PoseBone, q: Sequence[float] | FloatArray, compat: Sequence[float] | FloatArray | None = None
) -> list[float]:
    """The rotation channel values that represent quaternion q (4,) in the bone's mode.

    ``compat``: the previous frame's Euler values (3,), so Euler curves stay continuous.
    """
    quat = mathutils.Quaternion(tuple(float(v) for v in q))
    mode = pb.rotation_mode
    if mode == "QUATERNION":
        return list(quat)
    if mode == "AXIS_ANGLE":
        axis, angle = quat.to_axis_angle()
        return [angle, *axis]
    if compat is not None:
        return list(quat.to_euler(mode, mathutils.Euler(tuple(compat), mode)))
    return list(quat.to_euler(mode))
