"""Import a USD file with Blender's own importer and report the armature as JSON (headless bpy).

Run as ``python blender_import.py FILE.usda``; prints one line ``JSON{...}``: the bone
names, the scene's frame range, the armature object's world matrix and, per frame, each
pose bone's ``rotation_quaternion`` (w, x, y, z, relative to its rest) and world matrix.
"""

import json
import sys

import bpy

bpy.ops.wm.read_factory_settings(use_empty=True)
assert bpy.ops.wm.usd_import(filepath=sys.argv[1], set_frame_range=True) == {"FINISHED"}
arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
scene = bpy.context.scene
out = {
    "bones": [b.name for b in arm.data.bones],
    "range": [scene.frame_start, scene.frame_end],
    "frames": [],
    "object_world": [list(r) for r in arm.matrix_world],
    "objects": [o.name for o in bpy.data.objects],
}
for f in range(scene.frame_start, scene.frame_end + 1):
    scene.frame_set(f)
    out["frames"].append(
        {
            pb.name: {"q": list(pb.rotation_quaternion), "world": [list(r) for r in (arm.matrix_world @ pb.matrix)]}
            for pb in arm.pose.bones
        }
    )
print("JSON" + json.dumps(out))
