"""Operators: Export Rig File, Export Posture Library, Export Baked Action (docs/blender.md).

Each ``poll()`` checks what it needs (a mappable chain; for the library, postures
picked), so its button greys out with the reason as its tooltip.
"""

from __future__ import annotations

from typing import Any

import bpy

from erik.errors import ErikError

from . import engine, export, motion


def _settings(context: bpy.types.Context) -> Any:
    return getattr(context.scene, "erik_ik", None)


def _able(cls: type[bpy.types.Operator], problem: str) -> bool:
    if problem:
        cls.poll_message_set(problem)
        return False
    return True


def library_problem(settings: Any) -> str:
    """Why no posture library can be exported now, or ""."""
    problem = engine.chain_problem(settings)
    if problem:
        return problem
    try:
        export.library_picks(settings, settings.armature)
    except (ErikError, ValueError) as exc:
        return str(exc)
    return ""


class ERIK_OT_export_rig(bpy.types.Operator):
    """Write the chain's rig file (axes, limits, end segment, symmetric end-point) for erik warp --rig"""

    bl_idname = "erik.export_rig"
    bl_label = "Export Rig File"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        s = _settings(context)
        return s is not None and _able(cls, engine.chain_problem(s))

    def execute(self, context: bpy.types.Context) -> set[str]:
        s = context.scene.erik_ik
        try:
            path = export.write_rig(s, s.rig_path, s.library_export_path)
        except (ErikError, ValueError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"wrote {path}")
        return {"FINISHED"}


class ERIK_OT_export_library(bpy.types.Operator):
    """Write the picked poses (pose markers or actions) as a USD posture library, and the rig file with it"""

    bl_idname = "erik.export_library"
    bl_label = "Export Posture Library"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        s = _settings(context)
        return s is not None and _able(cls, library_problem(s))

    def execute(self, context: bpy.types.Context) -> set[str]:
        s = context.scene.erik_ik
        try:
            path, names, _ = export.write_posture_library(context, s, s.library_export_path)
            written = [str(path)]
            if s.rig_path:
                written.append(str(export.write_rig(s, s.rig_path, s.library_export_path)))
        except (ErikError, ValueError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"wrote {len(names)} postures: " + ", ".join(written))
        engine.forget_library(str(path))
        return {"FINISHED"}


def chosen_action(settings: Any, name: str) -> tuple[bpy.types.Action | None, str]:
    """``(action, problem)``: the action named ``name``, else the armature's assigned one."""
    if name:
        action = bpy.data.actions.get(name)
        return action, "" if action is not None else f"no action is named {name!r}"
    ad = settings.armature.animation_data
    action = ad.action if ad is not None else None
    return action, "" if action is not None else "the armature has no action: bake one (Assign Baked Action) or name it"


class ERIK_OT_export_baked(bpy.types.Operator):
    """Export an action as keyed (no solve) with its Bake's per-frame errors: Blender's USD export and a frames CSV"""

    bl_idname = "erik.export_baked"
    bl_label = "Export Baked Action"
    bl_options = {"REGISTER"}

    action: bpy.props.StringProperty(  # type: ignore[valid-type]
        name="Action", description="The action to export (empty: the armature's assigned action)", default=""
    )
    usd: bpy.props.BoolProperty(name="USD", description="Write the panel's USD File", default=True)  # type: ignore[valid-type]
    frames_csv: bpy.props.StringProperty(  # type: ignore[valid-type]
        name="Frames CSV", description="erik animate --frames-csv's columns, one row per baked frame", default=""
    )

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        s = _settings(context)
        return s is not None and _able(cls, engine.chain_problem(s))

    def execute(self, context: bpy.types.Context) -> set[str]:
        s = context.scene.erik_ik
        start, end = (
            (context.scene.frame_start, context.scene.frame_end) if s.use_scene_range else (s.frame_start, s.frame_end)
        )
        try:
            action, problem = chosen_action(s, self.action)
            if action is None:
                raise ErikError(problem)
            if self.usd and not s.usd_path:
                raise ErikError("choose a USD output file in the ERIK panel")
            csv = bpy.path.abspath(self.frames_csv) if self.frames_csv else ""
            done = export.export_action(context, s, action, start, end, s.usd_path if self.usd else "", csv)
        except (ErikError, ValueError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        text = "wrote " + ", ".join(str(p) for p in done.written)
        over = 0
        rec = done.record
        rep = None if rec is None else rec.report
        if rec is not None and rep is not None:
            frames = [int(f) for f in rec.frames[rep.over_threshold]]
            over = len(frames)
            text += (
                f"; filtered poses deviate from the solutions by {rep.deviation_mean_deg:.2f}° mean, "
                f"{rep.deviation_max_deg:.2f}° max; {over} of {len(rep.error)} filtered frames exceed the error "
                f"threshold {rep.threshold:g}" + (f" (frames {motion.frame_list(frames)})" if frames else "")
            )
        text += "".join(f"; {n}" for n in done.notes)
        self.report({"WARNING" if over or done.notes else "INFO"}, text)
        return {"FINISHED"}


CLASSES = (ERIK_OT_export_rig, ERIK_OT_export_library, ERIK_OT_export_baked)


def register() -> None:
    for cls in CLASSES:
        bpy.utils.register_class(cls)


def unregister() -> None:
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
