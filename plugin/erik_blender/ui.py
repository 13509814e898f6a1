"""The ERIK panel: 3D viewport ▸ sidebar (N) ▸ ERIK tab."""

from __future__ import annotations

import bpy

from erik.errors import ErikError

from . import engine, rig, robot_link
from .state import STATE


class _Base:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "ERIK"


class ERIK_PT_main(_Base, bpy.types.Panel):
    bl_label = "ERIK Expressive IK"

    def draw(self, context: bpy.types.Context) -> None:
        s = context.scene.erik_ik
        col = self.layout.column()
        col.prop(s, "armature")
        if s.armature is not None and s.armature.type == "ARMATURE":
            col.prop_search(s, "root_bone", s.armature.data, "bones")
            col.prop_search(s, "tip_bone", s.armature.data, "bones")
        col.prop(s, "target")
        col.prop(s, "target_mode")
        col.prop(s, "symmetric_endpoint")
        col.separator()
        col.prop(s, "posture_source")
        if s.posture_source == "LIBRARY":
            col.prop(s, "library_path")
            col.prop(s, "library_posture")
            if s.library_path:
                try:
                    names = engine.library_postures(s.library_path)[1]
                    shown = ", ".join(names[:6]) + (f" … ({len(names)})" if len(names) > 6 else "")
                    col.label(text=f"postures: {shown}")
                except (ErikError, ValueError, OSError, ImportError) as exc:
                    col.label(text=str(exc), icon="ERROR")
        col.separator()
        # Live, Bake and Export run the same sequence with this filter (docs/blender.md)
        col.prop(s, "filter_preset")
        row = col.row(align=True)
        row.prop(s, "live", toggle=True, icon="PLAY" if not s.live else "PAUSE")
        row.operator("erik.solve_now", icon="CON_KINEMATIC")
        if STATE.message:
            col.label(text=STATE.message, icon="INFO")
        if s.live and STATE.solves:
            col.label(text=f"{STATE.rate.per_second():.0f} solves/s, last {STATE.rate.last_ms:.2f} ms")


class ERIK_PT_solver(_Base, bpy.types.Panel):
    bl_label = "Solver"
    bl_parent_id = "ERIK_PT_main"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context: bpy.types.Context) -> None:
        s = context.scene.erik_ik
        col = self.layout.column()
        for name in (
            "solver",
            "threshold",
            "orientation_weight",
            "posture_weight",
            "error_aggravation",
            "max_iterations",
            "avoid_edges",
            "nonconv_tricks",
        ):
            col.prop(s, name)


class ERIK_PT_joints(_Base, bpy.types.Panel):
    bl_label = "Joints"
    bl_parent_id = "ERIK_PT_main"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context: bpy.types.Context) -> None:
        s = context.scene.erik_ik
        col = self.layout.column()
        try:
            names = rig.chain_bone_names(s.armature, s.root_bone, s.tip_bone)
        except ValueError as exc:
            col.label(text=str(exc), icon="ERROR")
            return
        for name in names:
            pb = s.armature.pose.bones[name]
            box = col.box()
            row = box.row()
            row.label(text=name, icon="BONE_DATA")
            row.prop(pb.erik_joint, "axis", text="")
            row = box.row(align=True)
            row.prop(pb.erik_joint, "use_limits")
            sub = row.row(align=True)
            sub.enabled = pb.erik_joint.use_limits
            sub.prop(pb.erik_joint, "min_angle")
            sub.prop(pb.erik_joint, "max_angle")


class ERIK_PT_bake(_Base, bpy.types.Panel):
    bl_label = "Bake & Export"
    bl_parent_id = "ERIK_PT_main"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context: bpy.types.Context) -> None:
        s = context.scene.erik_ik
        col = self.layout.column()
        col.prop(s, "use_scene_range")
        if not s.use_scene_range:
            row = col.row(align=True)
            row.prop(s, "frame_start")
            row.prop(s, "frame_end")
        col.prop(s, "assign_baked")
        col.operator("erik.bake", icon="KEYINGSET")
        b = STATE.bake
        if b is not None:  # the last Bake's report (motion.bake_summary)
            col.label(text=f"last bake: {b.frames} frames into {b.action!r}", icon="INFO")
            if b.filter:
                dev = f"{b.deviation_mean_deg:.2f}° mean, {b.deviation_max_deg:.2f}° max"
                col.label(text=f"filter {b.filter}: filtered poses {dev} off the solutions")
                over = ", ".join(str(f) for f in b.frames_over[:8]) + (" …" if len(b.frames_over) > 8 else "")
                col.label(
                    text=f"{len(b.frames_over)} filtered frames over {b.threshold:g}" + (f": {over}" if over else ""),
                    icon="ERROR" if b.frames_over else "CHECKMARK",
                )
            if b.not_converged:
                col.label(text=f"{b.not_converged} frames did not converge", icon="ERROR")
        col.separator()
        col.prop(s, "usd_path")
        col.prop(s, "csv_path")
        col.prop(s, "csv_degrees")
        col.operator("erik.export", icon="EXPORT")
        col.separator()
        col.prop(s, "frames_csv_path")
        col.operator("erik.export_baked", icon="EXPORT").frames_csv = s.frames_csv_path


class ERIK_PT_library(_Base, bpy.types.Panel):
    bl_label = "Rig File & Posture Library"
    bl_parent_id = "ERIK_PT_main"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context: bpy.types.Context) -> None:
        s = context.scene.erik_ik
        col = self.layout.column()
        col.prop(s, "rig_path")
        col.operator("erik.export_rig", icon="FILE_TEXT")
        col.separator()
        col.prop(s, "library_export_source")
        if s.library_export_source == "MARKERS":
            col.prop(s, "library_action")
        else:
            box = col.box()
            for action in bpy.data.actions:
                box.prop(action, "erik_posture", text=action.name)
        col.prop(s, "library_export_path")
        col.operator("erik.export_library", icon="EXPORT")


class ERIK_PT_robot(_Base, bpy.types.Panel):
    bl_label = "Robot"
    bl_parent_id = "ERIK_PT_main"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context: bpy.types.Context) -> None:
        s = context.scene.erik_ik
        col = self.layout.column()
        col.prop(s, "robot_port")
        col.prop(s, "robot_protocol")
        col.prop(s, "robot_calibration")
        col.prop(s, "robot_rate_hz")
        if robot_link.connected():
            col.operator("erik.robot_disconnect", icon="UNLINKED")
        else:
            col.operator("erik.robot_connect", icon="LINKED")
        msg = robot_link.status()
        if msg:
            col.label(text=msg, icon="ERROR" if robot_link.failed() else "INFO")


CLASSES = (ERIK_PT_main, ERIK_PT_solver, ERIK_PT_joints, ERIK_PT_bake, ERIK_PT_library, ERIK_PT_robot)


def register() -> None:
    for cls in CLASSES:
        bpy.utils.register_class(cls)


def unregister() -> None:
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
