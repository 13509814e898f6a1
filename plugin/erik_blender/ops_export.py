"""Operators: Export Rig File, Export Posture Library (docs/blender.md, "Export onto your rig").

Each ``poll()`` checks what it needs (a mappable chain; for the library, postures
picked), so its button greys out with the reason as its tooltip.
"""

from __future__ import annotations

from typing import Any

import bpy

from erik.errors import ErikError

from . import engine, export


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


CLASSES = (ERIK_OT_export_rig, ERIK_OT_export_library)


def register() -> None:
    for cls in CLASSES:
        bpy.utils.register_class(cls)


def unregister() -> None:
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
