"""Operators: Solve Now, Bake, Export, Robot Connect / Disconnect.

Each operator's ``poll()`` checks what it needs (a mappable chain and a target, a
non-empty frame range, a robot port and calibration, an open robot link), so its button
greys out with the reason as its tooltip instead of failing when pressed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import bpy
import numpy as np

from erik._types import ArrayLike, FloatArray
from erik.errors import ErikError

from . import actions, engine, export, motion, rig, robot_link
from .state import STATE


def _settings(context: bpy.types.Context) -> Any:
    return getattr(context.scene, "erik_ik", None)


def _able(cls: type[bpy.types.Operator], problem: str) -> bool:
    """poll() result: False with ``problem`` as the reason shown by Blender, True if none."""
    if problem:
        cls.poll_message_set(problem)
        return False
    return True


def _range_problem(context: bpy.types.Context, s: Any) -> str:
    start, end = _frame_range(context, s)
    return f"frame range is empty: start {start} > end {end}" if end < start else ""


def _frame_range(context: bpy.types.Context, s: Any) -> tuple[int, int]:
    if s.use_scene_range:
        return context.scene.frame_start, context.scene.frame_end
    return s.frame_start, s.frame_end


def _progress(context: bpy.types.Context) -> Callable[[int, int], None]:
    wm = context.window_manager

    def report(i: int, total: int) -> None:
        if i == 1:
            wm.progress_begin(0, total)
        wm.progress_update(i)
        if i == total:
            wm.progress_end()

    return report


class ERIK_OT_solve_now(bpy.types.Operator):
    """Solve the current frame once and write the pose (also when Live is off)"""

    bl_idname = "erik.solve_now"
    bl_label = "Solve Now"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        s = _settings(context)
        return s is not None and _able(cls, engine.setup_problem(s))

    def execute(self, context: bpy.types.Context) -> set[str]:
        s = context.scene.erik_ik
        try:
            su = engine.setup(s)
            problem = engine.frame_problem(s, su, context.evaluated_depsgraph_get(), float(context.scene.frame_current))
            res = engine.solve(su, problem, STATE.previous)
        except (ErikError, ValueError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        engine.apply(su, res.angles)
        STATE.previous = np.array(res.angles)
        STATE.last_converged = motion.honest_converged(su, res, problem.target_wxyz, problem.posture_rad)
        STATE.message = motion.status_line(STATE.last_converged, None, res)
        self.report({"INFO"}, STATE.message)
        return {"FINISHED"}


def baked_action(
    arm: bpy.types.Object, names: Sequence[str], frames: ArrayLike, basis_per_frame: FloatArray, name: str
) -> tuple[bpy.types.Action, bpy.types.ActionSlot | None]:
    """A new action with one key per frame on every rotation channel of every bone.

    Args:
        basis_per_frame: Pose rotations, shape (F, n, 4), (w, x, y, z).
    """
    action, slot = actions.new_action(arm, name)
    actions.write_rotation_keys(action, slot, arm, names, frames, basis_per_frame)
    return action, slot


class ERIK_OT_bake(bpy.types.Operator):
    """Solve the frame range and key it into a new action"""

    bl_idname = "erik.bake"
    bl_label = "Bake"
    bl_description = (
        "Solve the frame range (erik.sequence.solve_sequence: warm-started, motion filter applied) and key it "
        "into a new action; reports the filter's deviation. Your action is untouched"
    )
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        s = _settings(context)
        return s is not None and _able(cls, engine.setup_problem(s) or _range_problem(context, s))

    def execute(self, context: bpy.types.Context) -> set[str]:
        s = context.scene.erik_ik
        start, end = _frame_range(context, s)
        try:
            sol = motion.solve_range(context, s, start, end, _progress(context))
        except (ErikError, ValueError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        arm = s.armature
        basis = np.array([sol.rig_map.basis_from_angles(a) for a in sol.angles_rad])
        src = arm.animation_data.action.name if arm.animation_data and arm.animation_data.action else arm.name
        action, slot = baked_action(arm, sol.names, sol.frames, basis, f"{src}.erik")
        actions.store_bake(action, slot, motion.bake_record(sol))  # for a later export (docs/blender.md)
        if s.assign_baked:
            if s.live:
                s.live = False
            ad = arm.animation_data or arm.animation_data_create()
            ad.action = action
            if slot is not None:
                ad.action_slot = slot
        summary = motion.bake_summary(sol, action.name, float(s.threshold))
        STATE.bake = summary
        self.report({"WARNING" if summary.not_converged or summary.frames_over else "INFO"}, summary.message)
        STATE.message = f"baked into {action.name!r}"
        return {"FINISHED"}


class ERIK_OT_export(bpy.types.Operator):
    """Solve the frame range and write it onto your rig (Blender's USD export) and/or as a robot CSV"""

    bl_idname = "erik.export"
    bl_label = "Export"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        s = _settings(context)
        return s is not None and _able(cls, engine.setup_problem(s) or _range_problem(context, s))

    usd: bpy.props.BoolProperty(name="USD", default=True)  # type: ignore[valid-type]
    csv: bpy.props.BoolProperty(name="Robot CSV", default=True)  # type: ignore[valid-type]

    def execute(self, context: bpy.types.Context) -> set[str]:
        s = context.scene.erik_ik
        if not (self.usd or self.csv):
            self.report({"ERROR"}, "nothing to export: choose USD and/or Robot CSV")
            return {"CANCELLED"}
        start, end = _frame_range(context, s)
        written = []
        try:
            if self.usd and not s.usd_path:
                raise ErikError("choose a USD output file in the ERIK panel")
            if self.csv and not s.csv_path:
                raise ErikError("choose a robot CSV output file in the ERIK panel")
            sol = motion.solve_range(context, s, start, end, _progress(context))
            if self.usd:
                written.append(str(export.write_solved_usd(context, sol, s.armature, s.usd_path)))
            if self.csv:
                from erik.io.robot_csv import write_robot_csv

                path = bpy.path.abspath(s.csv_path)
                write_robot_csv(path, sol.times_s, sol.angles_rad, sol.names, degrees=s.csv_degrees)
                written.append(path)
        except (ErikError, ValueError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        ftext, _mean, _max, over = motion.filter_text(sol, float(s.threshold))
        self.report({"WARNING" if over else "INFO"}, "wrote " + ", ".join(written) + "; " + ftext)
        return {"FINISHED"}


class ERIK_OT_robot_connect(bpy.types.Operator):
    """Open the serial port and stream Live solutions to the robot from a background thread"""

    bl_idname = "erik.robot_connect"
    bl_label = "Connect"

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        s = _settings(context)
        if s is None:
            return False
        try:
            rig.chain_bone_names(s.armature, s.root_bone, s.tip_bone)
        except (ErikError, ValueError) as exc:
            return _able(cls, str(exc))
        return _able(cls, robot_link.connect_problem(s))

    def execute(self, context: bpy.types.Context) -> set[str]:
        s = context.scene.erik_ik
        try:
            names = rig.chain_bone_names(s.armature, s.root_bone, s.tip_bone)
            robot_link.connect(s, names)
        except (ErikError, ValueError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"robot connected on {s.robot_port}")
        return {"FINISHED"}


class ERIK_OT_robot_disconnect(bpy.types.Operator):
    """Stop streaming and close the serial port"""

    bl_idname = "erik.robot_disconnect"
    bl_label = "Disconnect"

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        return _able(cls, "" if robot_link.connected() else "the robot is not connected")

    def execute(self, context: bpy.types.Context) -> set[str]:
        robot_link.disconnect()
        self.report({"INFO"}, "robot disconnected")
        return {"FINISHED"}


CLASSES = (ERIK_OT_solve_now, ERIK_OT_bake, ERIK_OT_export, ERIK_OT_robot_connect, ERIK_OT_robot_disconnect)


def register() -> None:
    for cls in CLASSES:
        bpy.utils.register_class(cls)


def unregister() -> None:
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
