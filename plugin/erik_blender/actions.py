"""Actions the add-on writes: a Bake's new action, the solved copy an Export hands to Blender's exporter.

Blender 4.4+ keeps an action's F-Curves in the channelbag of a slot (5.0 removed
``Action.fcurves``); 4.2–4.3 keep the flat list. Rotations are keyed in each bone's own
rotation mode, quaternions (w, x, y, z) kept in one hemisphere from frame to frame and
Euler angles continuous, with linear interpolation.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import bpy
import numpy as np

from erik._types import ArrayLike, FloatArray

from . import rig

#: The rotation channels of a pose bone, whatever its rotation mode.
ROTATION_PATHS = ("rotation_quaternion", "rotation_euler", "rotation_axis_angle")


def _slotted(action: bpy.types.Action) -> bool:
    return hasattr(action, "slots") and hasattr(action.slots, "new")


def channelbag_fcurves(action: bpy.types.Action, slot: Any) -> Any:
    """The F-Curve collection of ``action`` for ``slot`` (created when missing; the flat list before 4.4)."""
    if slot is None:
        return action.fcurves
    from bpy_extras import anim_utils

    ensure = getattr(anim_utils, "action_ensure_channelbag_for_slot", None)
    if ensure is not None:
        return ensure(action, slot).fcurves
    layer = action.layers.new("Layer") if not action.layers else action.layers[0]  # 4.4 / 4.5
    strip = layer.strips.new(type="KEYFRAME") if not layer.strips else layer.strips[0]
    return strip.channelbags.new(slot).fcurves


def new_action(arm: bpy.types.Object, name: str) -> tuple[bpy.types.Action, Any]:
    """A new action (fake user) with one object slot for ``arm``: ``(action, slot or None)``."""
    action = bpy.data.actions.new(name)
    action.use_fake_user = True
    slot = action.slots.new(id_type="OBJECT", name=arm.name) if _slotted(action) else None
    return action, slot


def slot_for(action: bpy.types.Action, arm: bpy.types.Object) -> Any:
    """The slot of ``action`` that animates ``arm``: the assigned one, one named after it, else the first."""
    if not _slotted(action):
        return None
    ad = arm.animation_data
    if ad is not None and ad.action == action and getattr(ad, "action_slot", None) is not None:
        return ad.action_slot
    for s in action.slots:
        if s.name_display == arm.name:
            return s
    return action.slots[0] if len(action.slots) else action.slots.new(id_type="OBJECT", name=arm.name)


def write_rotation_keys(
    action: bpy.types.Action,
    slot: Any,
    arm: bpy.types.Object,
    names: Sequence[str],
    frames: ArrayLike,
    basis_per_frame: FloatArray,
) -> None:
    """Key every rotation channel of each bone of ``names`` at ``frames``.

    Args:
        basis_per_frame: Pose rotations, shape (F, n, 4), (w, x, y, z).
    """
    fcurves = channelbag_fcurves(action, slot)
    frames = np.asarray(frames, dtype=np.float64)
    for k, bname in enumerate(names):
        pb = arm.pose.bones[bname]
        path, count = rig.rotation_channels(pb)
        values = np.zeros((len(frames), count))
        compat = None
        for f in range(len(frames)):
            values[f] = rig.channel_values(pb, basis_per_frame[f, k], compat)
            if pb.rotation_mode not in ("QUATERNION", "AXIS_ANGLE"):
                compat = values[f]
        if pb.rotation_mode == "QUATERNION":
            # keep consecutive quaternions in one hemisphere so the curves do not flip
            for f in range(1, len(frames)):
                if np.dot(values[f], values[f - 1]) < 0:
                    values[f] = -values[f]
        data_path = f'pose.bones["{bpy.utils.escape_identifier(bname)}"].{path}'
        for i in range(count):
            fc = (
                fcurves.new(data_path, index=i, group_name=bname)
                if slot is not None
                else fcurves.new(data_path, index=i, action_group=bname)
            )
            fc.keyframe_points.add(len(frames))
            co = np.empty(2 * len(frames))
            co[0::2] = frames
            co[1::2] = values[:, i]
            fc.keyframe_points.foreach_set("co", co)
            fc.keyframe_points.foreach_set("interpolation", [2] * len(frames))  # LINEAR
            fc.update()


def solved_copy(
    arm: bpy.types.Object, names: Sequence[str], frames: ArrayLike, basis_per_frame: FloatArray, name: str
) -> tuple[bpy.types.Action, Any]:
    """A copy of the armature's action whose chain bones are keyed with the solved rotations.

    Every other curve (bones outside the chain, locations, scales, custom properties)
    stays the user's; the chain bones' rotation curves (every rotation mode) are
    replaced by one key per frame. Without an action the copy is a new action.

    Args:
        basis_per_frame: Pose rotations, shape (F, n, 4), (w, x, y, z).
    Returns:
        ``(action, slot or None)``, not assigned to the armature.
    """
    ad = arm.animation_data
    source = ad.action if ad is not None else None
    if source is None:
        action, slot = new_action(arm, name)
    else:
        action = source.copy()
        action.name = name
        action.use_fake_user = False
        slot = None
        if _slotted(action):
            src_slot = getattr(ad, "action_slot", None)
            want = src_slot.identifier if src_slot is not None else None
            slot = next((s for s in action.slots if s.identifier == want), None) or slot_for(action, arm)
        fcurves = channelbag_fcurves(action, slot)
        chain = {f'pose.bones["{bpy.utils.escape_identifier(b)}"].{p}' for b in names for p in ROTATION_PATHS}
        for fc in [fc for fc in fcurves if fc.data_path in chain]:
            fcurves.remove(fc)
    write_rotation_keys(action, slot, arm, names, frames, basis_per_frame)
    return action, slot


@contextmanager
def assigned(arm: bpy.types.Object, action: bpy.types.Action, slot: Any) -> Iterator[None]:
    """Make ``action`` (and ``slot``) the armature's active action inside the block, then restore.

    The pose bones of the chain get their keyed values back afterwards (a frame set
    re-evaluates the restored action).
    """
    ad = arm.animation_data or arm.animation_data_create()
    old_action = ad.action
    old_slot = getattr(ad, "action_slot", None) if old_action is not None else None
    ad.action = action
    if slot is not None:
        ad.action_slot = slot
    try:
        yield
    finally:
        ad.action = old_action
        if old_slot is not None:
            ad.action_slot = old_slot
