"""Panel settings: one PropertyGroup on the scene, one per pose bone.

Angles are stored in radians (``subtype="ANGLE"``: Blender shows them in the user's
unit, degrees by default, labelled with °). The solver settings' defaults are those of
``erik.Hyperparameters``, the motion filter presets those of ``erik.motion_filter``.
"""

# mypy: disable-error-code="valid-type"
# (Blender reads the properties from class annotations that are bpy.props calls, which are
# not types to mypy; every other check runs here.)
from __future__ import annotations

import math

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

from erik import motion_filter, registry
from erik.hyperparameters import Hyperparameters

from . import live, robot_link

_ENUM_CACHE: dict[str, list[tuple[str, str, str]]] = {}  # Blender needs Python to keep dynamic enum strings alive
_HP = Hyperparameters()  # the core's defaults, shown as the panel's defaults


def _solver_items(self: bpy.types.PropertyGroup, context: bpy.types.Context | None) -> list[tuple[str, str, str]]:
    items = _ENUM_CACHE.get("solvers")
    if items is None:
        found = registry.available()
        # ERIK first: a dynamic enum's default is its first item
        names = sorted(found, key=lambda n: (n != "erik", n))
        items = [(n, "ERIK" if n == "erik" else n, found[n]) for n in names]
        _ENUM_CACHE["solvers"] = items
    return items


def _filter_items(self: bpy.types.PropertyGroup, context: bpy.types.Context | None) -> list[tuple[str, str, str]]:
    items = _ENUM_CACHE.get("filters")
    if items is None:
        items = [("NONE", "None", "Key the raw solver output")]
        items += [(n, n, f"Nutty Motion Filter preset {n!r} (Eq. 23)") for n in motion_filter.preset_names()]
        _ENUM_CACHE["filters"] = items
    return items


def _protocol_items(self: bpy.types.PropertyGroup, context: bpy.types.Context | None) -> list[tuple[str, str, str]]:
    items = _ENUM_CACHE.get("protocols")
    if items is None:
        items = [(p, p, f"Serial protocol {p!r} of erik.robot") for p in robot_link.protocols()]
        items = items or [("default", "default", "The bridge's default protocol")]
        _ENUM_CACHE["protocols"] = items
    return items


def _is_armature(self: bpy.types.PropertyGroup, obj: bpy.types.Object) -> bool:
    return obj.type == "ARMATURE"


def _live_update(self: bpy.types.PropertyGroup, context: bpy.types.Context) -> None:
    live.on_live_toggled(self, context)


def _settings_changed(self: bpy.types.PropertyGroup, context: bpy.types.Context) -> None:
    live.new_take()  # a changed setting or chain starts a new take (docs/blender.md)
    # the per-bone settings (ERIK_PG_joint) share this callback: Live is a scene setting
    if context.scene.erik_ik.live:
        live.update(context.scene, context.evaluated_depsgraph_get(), force=True)


class ERIK_PG_joint(bpy.types.PropertyGroup):
    """Per pose bone: the one rotation axis and limits ERIK uses (overrides the IK settings)."""

    axis: EnumProperty(
        name="Axis",
        description="The bone's one rotation axis for ERIK (Auto: the only IK axis not locked)",
        items=[
            ("AUTO", "Auto", "The bone's only free IK axis (Bone ▸ Inverse Kinematics ▸ Lock)"),
            ("X", "X", "Local X"),
            ("Y", "Y", "Local Y (twist)"),
            ("Z", "Z", "Local Z"),
        ],
        default="AUTO",
        update=_settings_changed,
    )
    use_limits: BoolProperty(
        name="Own Limits",
        description="Use these limits instead of the bone's IK limits",
        default=False,
        update=_settings_changed,
    )
    min_angle: FloatProperty(
        name="Min", subtype="ANGLE", default=-math.pi / 2, min=-math.pi, max=math.pi, update=_settings_changed
    )
    max_angle: FloatProperty(
        name="Max", subtype="ANGLE", default=math.pi / 2, min=-math.pi, max=math.pi, update=_settings_changed
    )


class ERIK_PG_settings(bpy.types.PropertyGroup):
    """Scene-level ERIK settings (3D viewport ▸ sidebar ▸ ERIK)."""

    armature: PointerProperty(name="Armature", type=bpy.types.Object, poll=_is_armature, update=_settings_changed)
    root_bone: StringProperty(name="Root Bone", description="First bone of the chain", update=_settings_changed)
    tip_bone: StringProperty(
        name="Tip Bone",
        description="Last bone of the chain (its orientation follows the target); empty: follow single children",
        update=_settings_changed,
    )
    target: PointerProperty(name="Target", type=bpy.types.Object, update=_settings_changed)
    target_mode: EnumProperty(
        name="Target Mode",
        items=[
            (
                "ORIENTATION",
                "Orientation",
                "The tip bone takes the target object's world orientation (its +Y = target +Y)",
            ),
            ("AIM", "Aim", "The tip bone's +Y points from the chain's root toward the target's origin"),
        ],
        default="ORIENTATION",
        update=_settings_changed,
    )
    posture_source: EnumProperty(
        name="Posture",
        items=[
            ("ACTION", "Keyed Pose", "The armature's action evaluated at the current frame (your own keys)"),
            ("LIBRARY", "USD Library", "A named posture from a USD posture library"),
            ("REST", "Rest Pose", "The rest pose (all joint angles zero)"),
        ],
        default="ACTION",
        update=_settings_changed,
    )
    library_path: StringProperty(name="Library", subtype="FILE_PATH", update=_settings_changed)
    library_posture: StringProperty(name="Posture Name", update=_settings_changed)
    solver: EnumProperty(name="Solver", items=_solver_items, update=_settings_changed)
    threshold: FloatProperty(
        name="Threshold",
        description="Acceptance threshold of the combined error (paper: 0.04)",
        default=_HP.threshold,
        min=0.0,
        max=1.0,
        precision=4,
        update=_settings_changed,
    )
    orientation_weight: FloatProperty(
        name="Orientation Weight", default=_HP.orientation_weight, min=0.0, update=_settings_changed
    )
    posture_weight: FloatProperty(name="Posture Weight", default=_HP.posture_weight, min=0.0, update=_settings_changed)
    error_aggravation: FloatProperty(
        name="Error Aggravation",
        description="α of Eq. 21–22",
        default=_HP.error_aggravation,
        min=0.01,
        update=_settings_changed,
    )
    max_iterations: IntProperty(
        name="Max Iterations", default=_HP.max_iterations, min=1, max=1000, update=_settings_changed
    )
    symmetric_endpoint: BoolProperty(
        name="Symmetric End-point",
        description=(
            "The tip may also end half a turn about its +Y from the target (paper §3.9): right for a lamp head "
            "or an eye, wrong for a gripper or a camera. Off by default for your own rig; written into the "
            "rig file"
        ),
        default=False,  # a user's own rig declares no symmetry (issue 14; docs/blender.md)
        update=_settings_changed,
    )
    avoid_edges: BoolProperty(name="Avoid Joint Edges", default=_HP.avoid_edges, update=_settings_changed)
    nonconv_tricks: BoolProperty(
        name="Non-convergence Tricks",
        default=_HP.nonconv_offset_trick and _HP.nonconv_ccd_trick,  # one switch for both tricks of §3.9
        update=_settings_changed,
    )
    live: BoolProperty(
        name="Live",
        description="Warp the keyed pose toward the target on every frame change and target move",
        default=False,
        update=_live_update,
    )
    use_scene_range: BoolProperty(name="Scene Range", default=True)
    frame_start: IntProperty(name="Start", default=1)
    frame_end: IntProperty(name="End", default=250)
    filter_preset: EnumProperty(
        name="Motion Filter",
        description=(
            "Nutty Motion Filter preset (Eq. 23) run at the scene's frame rate on Live, Bake and Export alike "
            "(the robot link keeps the bridge's own filter)"
        ),
        items=_filter_items,
        default=1 + motion_filter.preset_names().index(motion_filter.DEFAULT_PRESET),  # after "NONE"
        update=_settings_changed,
    )
    assign_baked: BoolProperty(
        name="Assign Baked Action",
        description="Make the baked action the armature's active action (turns Live off)",
        default=False,
    )
    usd_path: StringProperty(name="USD File", subtype="FILE_PATH", default="//erik_animation.usda")
    csv_path: StringProperty(name="Robot CSV", subtype="FILE_PATH", default="//erik_robot.csv")
    frames_csv_path: StringProperty(
        name="Frames CSV",
        description="Export Baked Action: one row per baked frame, erik animate --frames-csv's columns (empty: none)",
        subtype="FILE_PATH",
        default="//erik_frames.csv",
    )
    rig_path: StringProperty(
        name="Rig File",
        description="The rig file (TOML) for erik warp --rig: axes, limits, end segment, symmetric end-point",
        subtype="FILE_PATH",
        default="//erik_rig.toml",
    )
    library_export_path: StringProperty(
        name="Library File",
        description="USD posture library to write (Blender's USD export, one frame per posture)",
        subtype="FILE_PATH",
        default="//erik_postures.usda",
    )
    library_export_source: EnumProperty(
        name="Postures",
        items=[
            ("MARKERS", "Pose Markers", "One posture per pose marker of the action, named after the marker"),
            ("ACTIONS", "Actions", "One posture per action ticked 'In Library' (its first frame), named after it"),
        ],
        default="MARKERS",
    )
    library_action: PointerProperty(
        name="Action",
        description="The action whose pose markers are the postures (empty: the armature's active action)",
        type=bpy.types.Action,
    )
    csv_degrees: BoolProperty(name="CSV in Degrees", description="Write _deg columns instead of radians", default=False)
    robot_port: StringProperty(name="Port", description="Serial port (/dev/ttyUSB0, COM3, or a pyserial URL)")
    robot_protocol: EnumProperty(name="Protocol", items=_protocol_items)
    robot_calibration: StringProperty(name="Calibration", subtype="FILE_PATH")
    robot_rate_hz: FloatProperty(
        name="Rate",
        description="Output ticks per second [Hz]",
        default=motion_filter.DEFAULT_RATE_HZ,
        min=1.0,
        max=1000.0,
    )


CLASSES = (ERIK_PG_joint, ERIK_PG_settings)


def register() -> None:
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.erik_ik = PointerProperty(type=ERIK_PG_settings)
    bpy.types.PoseBone.erik_joint = PointerProperty(type=ERIK_PG_joint)
    bpy.types.Action.erik_posture = BoolProperty(
        name="In Library",
        description="Export this action's first frame as a posture of the ERIK posture library",
        default=False,
    )


def unregister() -> None:
    for owner, name in (
        (bpy.types.Scene, "erik_ik"),
        (bpy.types.PoseBone, "erik_joint"),
        (bpy.types.Action, "erik_posture"),
    ):
        if hasattr(owner, name):
            delattr(owner, name)
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
    _ENUM_CACHE.clear()
