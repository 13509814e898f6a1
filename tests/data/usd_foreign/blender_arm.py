"""Build a 5-bone arm in headless Blender and export it with Blender's own USD exporter.

Run as ``python blender_arm.py OUT.usda OUT.json`` with bpy installed (Blender 5.0 as a
Python module). No erik code is involved: the armature has non-axis-aligned rest
orientations, non-zero rolls, one extra control bone, and its object is rotated, scaled
and parented to an empty; the scene is Blender's (Z-up). Three poses are keyed at frames
1, 2, 3, each bone rotating about one bone-local axis (``AXES``) by ``ANGLES_DEG``.
``OUT.json`` records, per frame, each arm bone's world matrix as Blender evaluates it.
"""

import json
import math
import sys

import bpy
from mathutils import Euler, Quaternion, Vector

ARM = ["upper", "fore", "wrist", "hand", "claw"]
# head of each bone, then the tail of the last (armature space); not axis aligned
POINTS = [(0.0, 0.0, 0.0), (0.3, 0.1, 1.0), (0.9, 0.5, 1.6), (1.3, 0.4, 2.3), (1.5, 0.9, 2.6), (1.6, 1.2, 3.1)]
ROLLS_DEG = [0.0, 25.0, -40.0, 70.0, 15.0]
AXES = ["X", "Z", "X", "Y", "Z"]  # bone-local rotation axis of each arm bone
ANGLES_DEG = [  # three keyed poses
    [10.0, 40.0, 30.0, -20.0, 0.0],
    [-25.0, 15.0, -35.0, 50.0, 12.0],
    [5.0, -30.0, 60.0, 10.0, -45.0],
]


def main(out_usd: str, out_json: str) -> None:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    parent = bpy.data.objects.new("Carrier", None)
    scene.collection.objects.link(parent)
    parent.location = (0.5, -1.0, 0.25)
    parent.rotation_euler = Euler((0.0, 0.0, math.radians(30.0)))
    data = bpy.data.armatures.new("ArmData")
    obj = bpy.data.objects.new("Arm", data)
    scene.collection.objects.link(obj)
    obj.parent = parent
    obj.location = (1.0, 2.0, 0.5)
    obj.rotation_euler = Euler((math.radians(20.0), math.radians(-15.0), math.radians(50.0)))
    obj.scale = (1.5, 1.5, 1.5)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    bpy.ops.object.mode_set(mode="EDIT")
    prev = None
    for k, nm in enumerate(ARM):
        eb = data.edit_bones.new(nm)
        eb.head = Vector(POINTS[k])
        eb.tail = Vector(POINTS[k + 1])
        eb.roll = math.radians(ROLLS_DEG[k])
        if prev is not None:
            eb.parent = prev
            eb.use_connect = True
        prev = eb
    ctl = data.edit_bones.new("control")
    ctl.head = Vector((-1.0, 0.0, 0.0))
    ctl.tail = Vector((-1.0, 0.0, 0.5))
    bpy.ops.object.mode_set(mode="POSE")
    for f, pose in enumerate(ANGLES_DEG):
        for nm, ax, deg in zip(ARM, AXES, pose, strict=True):
            pb = obj.pose.bones[nm]
            pb.rotation_mode = "QUATERNION"
            v = Vector((1.0 if ax == "X" else 0.0, 1.0 if ax == "Y" else 0.0, 1.0 if ax == "Z" else 0.0))
            pb.rotation_quaternion = Quaternion(v, math.radians(deg))
            pb.keyframe_insert("rotation_quaternion", frame=f + 1)
        pc = obj.pose.bones["control"]
        pc.rotation_mode = "QUATERNION"
        pc.rotation_quaternion = Quaternion(Vector((0.3, 0.5, 0.8)).normalized(), 0.4 * (f + 1))
        pc.keyframe_insert("rotation_quaternion", frame=f + 1)
    bpy.ops.object.mode_set(mode="OBJECT")
    scene.frame_start, scene.frame_end = 1, len(ANGLES_DEG)
    frames = []
    for f in range(1, len(ANGLES_DEG) + 1):
        scene.frame_set(f)
        frames.append([[list(r) for r in (obj.matrix_world @ obj.pose.bones[nm].matrix)] for nm in ARM])
    scene.frame_set(1)
    res = bpy.ops.wm.usd_export(filepath=out_usd, export_animation=True, selected_objects_only=False)
    assert res == {"FINISHED"}, res
    rest = [[list(r) for r in (obj.matrix_world @ data.bones[nm].matrix_local)] for nm in ARM]
    with open(out_json, "w") as fh:
        json.dump(
            {
                "arm": ARM,
                "axes": AXES,
                "angles_deg": ANGLES_DEG,
                "world": frames,
                "rest_world": rest,
                "object_world": [list(r) for r in obj.matrix_world],
            },
            fh,
        )


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
