"""Export onto the user's own rig: Blender's USD exporter, the rig file, posture libraries.

docs/blender.md, "Export onto your rig". The USD files are written by Blender's own
exporter (``bpy.ops.wm.usd_export``) from the user's armature with the solved (or
picked) poses as a temporary action, so they are exactly a Blender export: the user's
bones, rest and bind transforms, object transform, up axis and units, read by
``erik.io.usd.read_usd_source`` and by Blender's importer alike. The rig file
(``erik.io.rig_file.write_rig_file``) names the joints as that exporter does, so
``erik warp LIBRARY.usda --rig RIG.toml`` reads a posture library as it is.

Angles [rad], quaternions (w, x, y, z).
"""

from __future__ import annotations

import dataclasses
import os
import pathlib
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import bpy
import numpy as np

from erik._types import FloatArray
from erik.errors import ErikError

from . import actions, engine, motion, rig, rigmap, state


def _abspath(path: str, what: str) -> pathlib.Path:
    if not path:
        raise ErikError(f"choose the {what} file in the ERIK panel")
    return pathlib.Path(os.path.abspath(bpy.path.abspath(path)))


@contextmanager
def _scene_range(scene: bpy.types.Scene, start: int, end: int) -> Iterator[None]:
    old = (scene.frame_start, scene.frame_end, scene.frame_current)
    scene.frame_start, scene.frame_end = int(start), int(end)
    try:
        yield
    finally:
        scene.frame_start, scene.frame_end = old[0], old[1]
        scene.frame_set(old[2])


@contextmanager
def _only_selected(context: bpy.types.Context, objects: Sequence[bpy.types.Object]) -> Iterator[None]:
    layer = context.view_layer
    before = [o for o in layer.objects if o.select_get()]
    active = layer.objects.active
    for o in layer.objects:
        o.select_set(o in objects)
    layer.objects.active = objects[0]
    try:
        yield
    finally:
        for o in layer.objects:
            o.select_set(o in before)
        layer.objects.active = active


def blender_usd_export(
    context: bpy.types.Context,
    path: pathlib.Path,
    arm: bpy.types.Object,
    start: int,
    end: int,
    *,
    animation: bool = True,
) -> pathlib.Path:
    """Blender's own USD export of ``arm`` (and the objects parented to it), frames ``start`` … ``end``.

    Blender's defaults otherwise (its up axis, units, prim layout); Live does not solve
    while the exporter steps through the frames.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    objects = [arm, *[o for o in arm.children_recursive if o.name in context.view_layer.objects]]
    with state.live_suspended(), _scene_range(context.scene, start, end), _only_selected(context, objects):
        res = bpy.ops.wm.usd_export(
            filepath=str(path),
            selected_objects_only=True,
            export_animation=animation,
            export_armatures=True,
            only_deform_bones=False,
        )
    if res != {"FINISHED"} or not path.exists():
        raise ErikError(f"{path}: Blender's USD exporter did not write the file ({', '.join(sorted(res))})")
    return path


def write_solved_usd(
    context: bpy.types.Context, sol: motion.RangeSolution, arm: bpy.types.Object, path: str
) -> pathlib.Path:
    """Write a solved frame range onto the user's rig: Blender's export of the armature with the solution.

    The armature's action is copied, the chain bones' rotation curves replaced by the
    solved poses (one key per frame), exported, and the copy removed; the user's action
    stays assigned and untouched.
    """
    out = _abspath(path, "USD output")
    basis = np.array([sol.rig_map.basis_from_angles(a) for a in sol.angles_rad])
    action, slot = actions.solved_copy(arm, sol.names, sol.frames, basis, f"{arm.name}.erik_export")
    try:
        with actions.assigned(arm, action, slot):
            blender_usd_export(context, out, arm, int(sol.frames[0]), int(sol.frames[-1]))
    finally:
        bpy.data.actions.remove(action)
    add_erik_frame_data(out, motion.bake_record(sol))
    return out


# --- the per-frame errors of a baked action ---------------------------------------------


def add_erik_frame_data(out: pathlib.Path, rec: actions.BakeRecord) -> None:
    """Add ``erik animate``'s per-frame ``erik:`` attributes of ``rec`` to Blender's export ``out``.

    On the bound SkelAnimation, time code = scene frame (Blender's own): ``erik:target``,
    ``erik:error`` … and, with the filter report, ``erik:filteredError``,
    ``erik:filteredOrientationError``, ``erik:filteredPostureError``,
    ``erik:filterDeviationDeg`` [deg] (``erik.jobs.outputs.animation_frame_data``).
    """
    from erik.jobs.outputs import add_frame_data_to_usd, animation_frame_data, filter_stage_data

    if not len(rec):
        return
    stage = {"erik:filter": rec.filter or "none", **filter_stage_data(rec.report)}
    frame_data = animation_frame_data(rec, rec.tip_targets_wxyz)
    add_frame_data_to_usd(out, np.asarray(rec.frames, dtype=np.float64), frame_data, stage)


@dataclass(frozen=True)
class ActionExport:
    """What ``export_action`` wrote.

    Attributes:
        written: The files, in order (USD, frames CSV).
        record: The per-frame data written (the baked frames of the range), or None.
        notes: One line each: what was left out and why (not baked by erik, re-keyed, frames
            outside the Bake).
    """

    written: tuple[pathlib.Path, ...]
    record: actions.BakeRecord | None
    notes: tuple[str, ...]


def export_action(
    context: bpy.types.Context,
    settings: Any,
    action: bpy.types.Action,
    start: int,
    end: int,
    usd_path: str = "",
    frames_csv: str = "",
) -> ActionExport:
    """Export ``action`` as keyed (no solve) over frames ``start`` … ``end``, with its Bake's per-frame errors.

    The USD file is Blender's own export of the armature with ``action`` assigned, plus
    ``add_erik_frame_data`` on the frames the Bake covered; the frames CSV is
    ``erik.jobs.outputs.write_frames_csv`` (``erik animate --frames-csv``'s columns), one row
    per baked frame, ``time_s`` from ``start``. ``actions.read_bake`` decides what is left
    out: an action erik did not bake gets no ``erik:`` data (and no frames CSV: refused), a
    re-keyed one no filtered data.

    Raises:
        ErikError: nothing to write, an empty range, or a frames CSV of an action erik did not bake.
    """
    if not (usd_path or frames_csv):
        raise ErikError("nothing to export: give a USD file and/or a frames CSV")
    if end < start:
        raise ErikError(f"frame range is empty: start {start} > end {end}")
    from erik.io.formats import CSV_SUFFIXES, USD_WRITE_SUFFIXES
    from erik.jobs.outputs import check_output

    for path, suffixes, what in ((usd_path, USD_WRITE_SUFFIXES, "USD file"), (frames_csv, CSV_SUFFIXES, "frames CSV")):
        if path:
            check_output(_abspath(path, what), suffixes, what)
    arm, names, _ = chain_rig_map(settings)
    rec, note = actions.read_bake(action, arm, names)
    notes = [note] if note else []
    if rec is not None:
        keep = (rec.frames >= start) & (rec.frames <= end)
        missing = sorted(set(range(start, end + 1)) - set(rec.frames[keep].tolist()))
        if missing:
            notes.append(f"frames {_spans(missing)} were not baked by erik: no per-frame errors for them")
        fps = motion.scene_fps(context.scene)
        rec = rec.subset(keep)
        rec = dataclasses.replace(rec, times_s=(rec.frames - start) / fps) if len(rec) else None
    if frames_csv and rec is None:
        raise ErikError(f"{notes[0] if notes else 'no baked frames'}; there is nothing for a frames CSV")
    written: list[pathlib.Path] = []
    if usd_path:
        out = _abspath(usd_path, "USD output")
        with actions.assigned(arm, action, actions.slot_for(action, arm)):
            blender_usd_export(context, out, arm, start, end)
        if rec is not None:
            add_erik_frame_data(out, rec)
        written.append(out)
    if frames_csv and rec is not None:  # (refused above without a record)
        written.append(write_record_frames_csv(rec, frames_csv))
    return ActionExport(tuple(written), rec, tuple(notes))


def write_record_frames_csv(rec: actions.BakeRecord, path: str) -> pathlib.Path:
    """``erik animate --frames-csv``'s file of a Bake's record (``erik.jobs.outputs.write_frames_csv``):
    one row per frame of ``rec``; the filtered columns empty when it has no filter report."""
    from erik._atomic import atomic_path
    from erik.jobs.outputs import write_frames_csv

    out = _abspath(path, "frames CSV")
    with atomic_path(out) as tmp:
        write_frames_csv(tmp, rec)
    return out


def _spans(frames: Sequence[int]) -> str:
    """``"1–3, 7"`` of sorted frame numbers."""
    out: list[str] = []
    first = prev = frames[0]
    for f in [*frames[1:], None]:
        if f is not None and f == prev + 1:
            prev = f
            continue
        out.append(str(first) if first == prev else f"{first}–{prev}")
        if f is not None:
            first = prev = f
    return ", ".join(out)


# --- the rig file and posture libraries ------------------------------------------------


def chain_rig_map(settings: Any) -> tuple[bpy.types.Object, list[str], rigmap.RigMap]:
    """``(armature, bone names, rig map)`` of the panel's chain (no target needed)."""
    arm = settings.armature
    names = rig.chain_bone_names(arm, settings.root_bone, settings.tip_bone)
    return arm, names, engine.build_rig_map(arm, rig.bone_specs(arm, names), bool(settings.symmetric_endpoint))


def export_rig(rm: rigmap.RigMap) -> Any:
    """The chain's ``erik.rig_model.Rig`` with the joint names of a Blender USD export."""
    return dataclasses.replace(rm.rig, names=rigmap.chain_joint_names(rm.bone_names))


def write_rig(settings: Any, path: str, skeleton_path: str) -> pathlib.Path:
    """Write the chain's rig file (``erik.io.rig_file.write_rig_file``) for a Blender export at ``skeleton_path``.

    Axes are the bones' chosen axes (bone-local), limits the panel's or the bones' IK
    limits [deg in the file], the end segment the tip bone (its length along +Y), the
    aim +Y, the symmetric end-point the panel's switch, zero rule "bind" (the rest pose).
    """
    from erik.io.rig_file import write_rig_file

    arm, names, rm = chain_rig_map(settings)
    out = _abspath(path, "rig file")
    skel = _abspath(skeleton_path, "USD skeleton") if skeleton_path else pathlib.Path("skeleton.usda")
    try:
        rel = os.path.relpath(skel, out.parent)
    except ValueError:  # another drive (Windows)
        rel = str(skel)
    return write_rig_file(
        out,
        export_rig(rm),
        skeleton_path=rel,
        comment=f"Blender armature {arm.name!r}, chain {names[0]} … {names[-1]} (erik_ik add-on)",
    )


@dataclass(frozen=True)
class Pick:
    """One posture of a library export: its name and where it is keyed."""

    name: str
    action: bpy.types.Action
    frame: float


def library_picks(settings: Any, arm: bpy.types.Object) -> list[Pick]:
    """The postures the panel picks: the pose markers of an action, or the ticked actions.

    Pose markers (Action editor ▸ Marker): one posture per marker, at its frame, named
    after it. Actions (a pose library of one action per pose): one posture per action
    ticked "In Library", at its first frame, named after the action.

    Raises:
        ErikError: nothing picked, or two postures with the same name.
    """
    if settings.library_export_source == "MARKERS":
        ad = arm.animation_data
        action = settings.library_action or (ad.action if ad else None)
        if action is None:
            raise ErikError("choose the action whose pose markers are the postures (ERIK ▸ Posture Library)")
        picks = [Pick(m.name, action, float(m.frame)) for m in sorted(action.pose_markers, key=lambda m: m.frame)]
        if not picks:
            raise ErikError(
                f"action {action.name!r} has no pose markers: add one per posture (Action editor ▸ Marker ▸ Add "
                "Marker) or pick actions instead"
            )
    else:
        chosen = sorted((a for a in bpy.data.actions if getattr(a, "erik_posture", False)), key=lambda a: a.name)
        picks = [Pick(a.name, a, float(a.frame_range[0])) for a in chosen]
        if not picks:
            raise ErikError("no action is ticked 'In Library' (ERIK ▸ Posture Library): tick one per posture")
    seen: set[str] = set()
    for p in picks:
        if p.name in seen:
            raise ErikError(f"two postures are named {p.name!r}: rename one (postures are found by name)")
        seen.add(p.name)
    return picks


def library_angles(arm: bpy.types.Object, names: Sequence[str], rm: rigmap.RigMap, picks: Sequence[Pick]) -> FloatArray:
    """Joint angles (P, n) [rad] of the picked postures (each bone's keyed rotation about its axis)."""
    out = np.empty((len(picks), len(names)))
    for i, p in enumerate(picks):
        basis, _ = rig.keyed_basis(arm, names, p.frame, p.action, actions.slot_for(p.action, arm))
        out[i] = rm.angles_from_basis(basis)
    return out


def write_posture_library(
    context: bpy.types.Context, settings: Any, path: str
) -> tuple[pathlib.Path, list[str], FloatArray]:
    """Write the picked postures onto the user's rig as a USD posture library, one time code per posture.

    Blender's own export of the armature (its joints, rest and bind transforms, object
    transform, up axis, units) is read back (``erik.io.usd.read_usd_source``) and the
    postures are written onto it (``erik.io.usd.write_joint_animation(..., source=)``):
    time code ``i + 1`` holds posture ``i`` (the chain bones turned about their one axis),
    ``erik:sampleNames`` names them (``erik warp --posture NAME``).

    Returns:
        ``(path, names, angles (P, n) [rad])``.
    """
    import tempfile

    from erik.io import usd

    arm, names, rm = chain_rig_map(settings)
    picks = library_picks(settings, arm)
    angles = library_angles(arm, names, rm, picks)
    out = _abspath(path, "posture library")
    rig_out = export_rig(rm)
    with tempfile.TemporaryDirectory(prefix="erik_library_") as tmp:
        base = blender_usd_export(context, pathlib.Path(tmp) / "armature.usda", arm, 1, 1, animation=False)
        src = usd.read_usd_source(base, root=rig_out.names[0], tip=rig_out.names[-1])
        # the file's own rest transforms (float32) with the chain's axes, limits and declarations
        onto = dataclasses.replace(
            rig_out,
            rest_rotations=src.draft.rest_rotations,
            rest_translations=src.draft.rest_translations,
            frame=src.draft.frame,
        )
        fps = context.scene.render.fps / context.scene.render.fps_base
        usd.write_joint_animation(
            out,
            onto,
            angles,
            names=[p.name for p in picks],
            time_codes=np.arange(1.0, len(picks) + 1.0),
            time_codes_per_second=fps,
            doc=f"ERIK posture library of Blender armature {arm.name!r} ({len(picks)} postures)",
            source=src,
        )
    return out, [p.name for p in picks], angles
