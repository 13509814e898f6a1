"""Actions the add-on writes: a Bake's new action (and its record), the solved copy an Export exports.

A Bake leaves its per-frame errors on the action it keys (``store_bake``, an ID property
saved with the .blend) with a digest of the keyed chain rotations; ``read_bake`` gives them
back for an export, or says why not (not baked by erik, or re-keyed since: stale).
docs/blender.md, "The per-frame errors".

Blender 4.4+ keeps an action's F-Curves in the channelbag of a slot (5.0 removed
``Action.fcurves``); 4.2–4.3 keep the flat list. Rotations are keyed in each bone's own
rotation mode, quaternions (w, x, y, z) kept in one hemisphere from frame to frame and
Euler angles continuous, with linear interpolation.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import bpy
import numpy as np

from erik._types import ArrayLike, BoolArray, FloatArray, IntArray
from erik.sequence_report import FilterReport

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


# --- what a Bake leaves on its action --------------------------------------------------

#: The ID property of an action that holds its Bake's record (``store_bake``).
BAKE_KEY = "erik_bake"
_ARRAYS = ("frames", "times_s", "tip_targets_wxyz", "error", "orientation_error", "posture_error", "converged")
_REPORT = ("deviation_deg", "error", "orientation_error", "posture_error", "over_threshold")


@dataclass(frozen=True)
class BakeRecord:
    """A Bake's per-frame data, as ``erik animate`` has it (``erik.jobs.outputs.animation_frame_data``,
    ``write_frames_csv`` read it as they read an ``AnimateRun``).

    Attributes:
        bones: The chain's bone names, root to tip.
        frames: Scene frame numbers, shape (F,), int; times_s: seconds from the Bake's first frame, (F,) [s].
        tip_targets_wxyz: The tip bone's target orientation per frame, (F, 4) (w, x, y, z), in the space of
            the chain root's parent (``Rig.tip_orientation`` of the solver's τ; docs/blender.md, "Rig mapping").
        error, orientation_error, posture_error: The solutions' errors (Eq. 19–21), shape (F,).
        converged: Honestly converged solutions (``motion.honest_converged``), shape (F,), bool.
        literal_orientation_error, half_turn_used: shape (F,), or None when the solver does not report them.
        filter: The motion filter preset's name, "" without a filter.
        report: The filter report (filtered poses' errors, deviation [deg]) or None: no filter,
            or left out because the action was re-keyed since the Bake.
        digest: ``chain_digest`` of the action right after the Bake.
    """

    bones: tuple[str, ...]
    frames: IntArray
    times_s: FloatArray
    tip_targets_wxyz: FloatArray
    error: FloatArray
    orientation_error: FloatArray
    posture_error: FloatArray
    converged: BoolArray
    literal_orientation_error: FloatArray | None
    half_turn_used: BoolArray | None
    filter: str
    report: FilterReport | None
    digest: str = ""
    look_at: None = None  # orientation targets only (``write_frames_csv`` reads ``sequence.look_at``)

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def sequence(self) -> BakeRecord:
        """``self``: ``erik.jobs.outputs`` reads ``run.sequence.report`` and ``run.sequence.look_at``."""
        return self

    def subset(self, keep: BoolArray) -> BakeRecord:
        """The frames where ``keep`` (F,) is True (the report's arrays too)."""

        def cut(a: Any) -> Any:
            return None if a is None else np.asarray(a)[keep]

        rep = self.report
        if rep is not None:
            dev = np.asarray(rep.deviation_deg)[keep]
            parts = {k: cut(getattr(rep, k)) for k in _REPORT}
            m = (float(dev.mean()), float(dev.max())) if dev.size else (0.0, 0.0)
            rep = dataclasses.replace(rep, **parts, deviation_mean_deg=m[0], deviation_max_deg=m[1])
        fields = {k: cut(getattr(self, k)) for k in (*_ARRAYS, "literal_orientation_error", "half_turn_used")}
        return dataclasses.replace(self, **fields, report=rep)


def chain_digest(action: bpy.types.Action, slot: Any, names: Sequence[str]) -> str:
    """SHA-256 of the keyframes (frame, value; float32 as Blender stores them) of the chain bones'
    rotation curves in ``action`` for ``slot``: any re-keying of the chain changes it."""
    chain = {f'pose.bones["{bpy.utils.escape_identifier(b)}"].{p}' for b in names for p in ROTATION_PATHS}
    h = hashlib.sha256()
    curves = sorted((fc for fc in channelbag_fcurves(action, slot) if fc.data_path in chain), key=_curve_key)
    for fc in curves:
        co = np.zeros(2 * len(fc.keyframe_points), dtype=np.float32)
        fc.keyframe_points.foreach_get("co", co)
        h.update(f"{fc.data_path}[{fc.array_index}]:{len(co)}".encode())
        h.update(co.tobytes())
    return h.hexdigest()


def _curve_key(fc: Any) -> tuple[str, int]:
    return str(fc.data_path), int(fc.array_index)


def store_bake(action: bpy.types.Action, slot: Any, record: BakeRecord) -> BakeRecord:
    """Keep ``record`` on ``action`` (ID property ``BAKE_KEY``, saved with the .blend) with the digest
    of the action's chain keys as they are now; returns the record with that digest."""
    rec = dataclasses.replace(record, digest=chain_digest(action, slot, record.bones))
    data: dict[str, Any] = {k: np.asarray(getattr(rec, k), dtype=float).reshape(-1).tolist() for k in _ARRAYS}
    data.update(bones=list(rec.bones), filter=rec.filter, digest=rec.digest)
    if rec.literal_orientation_error is not None and rec.half_turn_used is not None:
        data["literal_orientation_error"] = np.asarray(rec.literal_orientation_error, dtype=float).tolist()
        data["half_turn_used"] = np.asarray(rec.half_turn_used, dtype=float).tolist()
    if rec.report is not None:
        data["report"] = {k: np.asarray(getattr(rec.report, k), dtype=float).tolist() for k in _REPORT}
        data["report"]["threshold"] = float(rec.report.threshold)
    action[BAKE_KEY] = data
    return rec


def _record(data: dict[str, Any]) -> BakeRecord:
    a = {k: np.asarray(data[k], dtype=float) for k in _ARRAYS}
    rep = None
    if "report" in data:
        r = {k: np.asarray(v, dtype=float) for k, v in data["report"].items() if k in _REPORT}
        dev = r["deviation_deg"]
        rep = FilterReport(
            dev,
            float(dev.mean()) if dev.size else 0.0,
            float(dev.max()) if dev.size else 0.0,
            r["error"],
            r["orientation_error"],
            r["posture_error"],
            r["over_threshold"] > 0.5,
            float(data["report"]["threshold"]),
            (),
        )
    lit = data.get("literal_orientation_error")
    half = data.get("half_turn_used")
    return BakeRecord(
        tuple(str(b) for b in data["bones"]),
        a["frames"].astype(np.int64),
        a["times_s"],
        a["tip_targets_wxyz"].reshape(-1, 4),
        a["error"],
        a["orientation_error"],
        a["posture_error"],
        a["converged"] > 0.5,
        None if lit is None else np.asarray(lit, dtype=float),
        None if half is None else np.asarray(half, dtype=float) > 0.5,
        str(data["filter"]),
        rep,
        str(data["digest"]),
    )


def read_bake(action: bpy.types.Action, arm: bpy.types.Object, names: Sequence[str]) -> tuple[BakeRecord | None, str]:
    """``(record, note)``: the Bake's record of ``action`` for the chain ``names``, and one line
    saying what is left out ("" when nothing is).

    No record (not baked by erik, or baked on another chain): ``(None, note)``. The chain's keys
    changed since the Bake (``chain_digest``): the record without its filter report — the
    filtered errors would describe poses the action no longer holds.
    """
    raw = action.get(BAKE_KEY)
    if raw is None:
        return None, f"action {action.name!r} was not baked by erik: no per-frame errors (no filtered columns)"
    try:
        rec = _record(raw.to_dict() if hasattr(raw, "to_dict") else dict(raw))
    except (KeyError, TypeError, ValueError) as exc:  # edited by hand, or by another version
        return None, f"action {action.name!r}: its {BAKE_KEY!r} property is unreadable ({exc!r}): no per-frame errors"
    if list(rec.bones) != list(names):
        return None, f"action {action.name!r} was baked on another chain ({', '.join(rec.bones)}): no per-frame errors"
    if chain_digest(action, slot_for(action, arm), names) != rec.digest:
        note = f"action {action.name!r} was re-keyed after its bake: its filtered errors are left out (stale)"
        return dataclasses.replace(rec, report=None), note
    return rec, ""
