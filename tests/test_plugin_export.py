"""The add-on on a rig no erik code made (headless bpy 5.0.1): chain checks on every solve, Export onto the
user's rig, the rig file and the posture library (issue 13 items 1, 3, 7 and bugs 6, 7; issue 14 item 3).

One Blender subprocess (bpy's OpenUSD must not share a process with usd-core's) loads the
add-on from ``plugin/`` and builds an armature by hand: non-axis-aligned rest orientations,
non-zero rolls, bone names Blender's exporter must rename (``upper.arm``), an extra control
bone, a posed base bone above the chain, the object rotated, scaled and parented to a
rotated, scaled empty; keyed poses and pose markers. It reports what it measured as JSON;
the checks here judge it with maths written apart from the add-on (Blender's own matrices,
pxr's reader through erik's rig loader, Blender's importer).
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest
from blender_session import CHAIN, FREE, LIMITS, deg_between, requires_bpy, run_session

REPO = pathlib.Path(__file__).resolve().parents[1]
KEYS = {1: [0.3, -0.4, 0.5, 0.2, -0.3], 4: [-0.5, 0.6, -0.2, 0.5, 0.4]}  # frame: angles [rad]
POSES = {"pose_a": [0.1, 0.2, -0.3, 0.4, -0.5], "pose_b": [-0.2, 0.7, 0.1, -0.6, 0.9]}  # one action per pose


pytestmark = requires_bpy


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    out = tmp_path_factory.mktemp("blender_export")
    data, _ = run_session(__file__, out, NUMBA_DISABLE_JIT="1")
    data["out"] = str(out)
    return data


_deg = deg_between


# ----------------------------------------------------------------------------- chain checks (bug 7)


def test_every_solve_checks_the_chain(session):
    # issue 13 bug 7: a solver cached before a flag changed must not be used after it. Each flag either
    # makes Solve Now refuse (greyed out with the reason, and the call itself fails with it) or rebuilds
    # the rig map, after which the tip Blender shows is where the solver says it is
    f = session["flags"]
    assert f["initial"]["poll"] and f["initial"]["consistent"], f["initial"]
    refusals = {
        "inherit_rotation_off": "does not inherit its parent's rotation",
        "second_free_axis": "2 free IK axes",
        "unparented": "is not below bone 'upper.arm'",
    }
    for step, message in refusals.items():
        r = f[step]
        assert not r["poll"] and message in r["poll_message"], (step, r)
        assert r["op"] == "CANCELLED" and message in r["op_message"], (step, r)
    for step in ("roll_changed", "free_axis_moved", "panel_axis", "ik_limits", "symmetric_on", "bone_length"):
        r = f[step]
        assert r["poll"] and r["op"] == "FINISHED", (step, r)
        assert r["rebuilt"] and r["equals_fresh_build"], (step, r)
        assert r["consistent"], (step, r)  # Blender's tip vs target == the solver's own orientation error
    assert f["free_axis_moved"]["axis"] == [0.0, 0.0, 1.0]
    assert f["panel_axis"]["axis"] == [0.0, 1.0, 0.0]
    assert np.allclose(f["ik_limits"]["limits"], [-0.4, 0.3])
    assert f["symmetric_on"]["solver_symmetric"] is True and f["initial"]["solver_symmetric"] is False
    # issue 14: symmetric end-point off (the default): a target rolled half a turn about the claw's +Y,
    # which no joint can roll back, is not "converged" — the claw is as far off as the solver says
    r = f["rolled_target"]
    assert r["consistent"] and not r["converged"] and r["literal_deg"] > 5.0, r
    # on (a lamp head, an eye): the claw rolled 180° from the target counts as reached (paper §3.9)
    r = f["rolled_target_symmetric"]
    assert r["consistent"] and r["converged"] and r["literal_deg"] > 179.0 and r["solver_symmetric"], r
    # back to the first state: the first rig map again
    assert f["restored"]["equals_initial"] and f["restored"]["consistent"]


def test_symmetric_endpoint_defaults_off_and_reaches_the_rig(session):
    assert session["symmetric_default"] is False
    assert session["rig_file_symmetric"] == ["symmetric_endpoint = false", "symmetric_endpoint = true"]


# ----------------------------------------------------------------------------- export onto the rig (bug 6)


def test_export_reimported_looks_like_the_users_rig(session):
    # Blender's importer on the add-on's Export: every bone of the user's armature, and the tip bone's
    # world orientation per frame as Blender showed the solved pose before the export
    e = session["export"]
    assert e["op"] == "FINISHED"
    assert sorted(e["imported_bones"]) == sorted(["ctrl", "base", "upper_arm", "fore_arm", "wrist", "hand", "claw"])
    assert len(e["before"]) == len(e["after"]) == 4
    worst = max(_deg(a, b) for a, b in zip(e["before"], e["after"], strict=True))
    assert worst <= 0.05, worst
    # the solved pose is not the keyed pose (the export carries the solution, not the user's keys)
    assert max(_deg(a, b) for a, b in zip(e["before"], e["keyed"], strict=True)) > 1.0


def test_export_keeps_the_users_action(session):
    e = session["export"]
    assert e["active_action"] == e["source_action"] and e["actions_after"] == e["actions_before"]


# ----------------------------------------------------------------------------- rig file + posture library


@pytest.mark.parametrize("which, expected", [("markers", {"reach": KEYS[1], "wave": KEYS[4]}), ("actions", POSES)])
def test_posture_library_reads_back_with_the_rig_file(session, which, expected):
    pytest.importorskip("pxr")
    from erik.io.rig_loader import load_rig

    lib = session["library"][which]
    assert lib["op"] == "FINISHED", lib
    loaded = load_rig(lib["path"], rig_file=session["library"]["rig_path"])
    rig = loaded.rig
    assert rig.names == ("upper_arm", "fore_arm", "wrist", "hand", "claw")
    unit = {"X": [1, 0, 0], "Y": [0, 1, 0], "Z": [0, 0, 1]}
    assert np.allclose(rig.local_axes, [unit[FREE[b]] for b in CHAIN])
    assert np.allclose(rig.lower, [LIMITS[b][0] for b in CHAIN], atol=1e-9)
    assert np.allclose(rig.upper, [LIMITS[b][1] for b in CHAIN], atol=1e-9)
    assert rig.symmetric_endpoint is False
    anim = loaded.source.read_animation(rig)
    assert list(anim.names) == list(expected)
    assert np.degrees(np.abs(anim.angles_rad - np.array(list(expected.values())))).max() < 0.01


IMPORT_CHILD = r"""
import json, sys
import bpy
bpy.ops.wm.read_factory_settings(use_empty=True)
assert bpy.ops.wm.usd_import(filepath=sys.argv[1], set_frame_range=True) == {"FINISHED"}
arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
scene = bpy.context.scene
tips = []
for f in range(scene.frame_start, scene.frame_end + 1):
    scene.frame_set(f)
    tips.append(list((arm.matrix_world @ arm.pose.bones[sys.argv[2]].matrix).to_quaternion()))
print("JSON" + json.dumps({"tips": tips, "range": [scene.frame_start, scene.frame_end]}))
"""


def test_erik_warp_reads_the_library_and_blender_imports_the_result(session, tmp_path):
    # the add-on's library + rig file → `erik warp` as it is → Blender's importer: the claw's world
    # orientation is erik's FK of the warped angles (≤ 0.05°) and meets the targets as the solver says
    pxr = pytest.importorskip("pxr")
    import erik
    from erik.io.rig_loader import load_rig
    from erik.rotations import quat_multiply

    lib = session["library"]
    rig = load_rig(lib["markers"]["path"], rig_file=lib["rig_path"]).rig
    rng = np.random.default_rng(7)
    lo, hi = np.array(rig.lower), np.array(rig.upper)
    poses = [rng.uniform(0.8 * lo, 0.8 * hi) for _ in range(3)]  # inside the limits
    tips = [rig.forward(t)[0] for t in poses]  # the tip's orientation in the skeleton's space
    targets = tmp_path / "targets.csv"
    targets.write_text("name,w,x,y,z\n" + "".join(f"t{i},{','.join(map(repr, q))}\n" for i, q in enumerate(tips)))
    out = tmp_path / "warped.usda"
    args = ["warp", lib["markers"]["path"], "--rig", lib["rig_path"], "-t", str(targets), "-o", str(out), "-q"]
    # plain Python (six solves): no kernel compilation in this test
    proc = subprocess.run(
        [sys.executable, "-c", f"from erik.cli.main import main; raise SystemExit(main({args!r}))"],
        env=dict(os.environ, NUMBA_DISABLE_JIT="1"),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    loaded = load_rig(out, rig_file=lib["rig_path"])
    anim = loaded.source.read_animation(loaded.rig)
    assert [n.split("|")[0] for n in anim.names] == ["reach"] * 3 + ["wave"] * 3  # postures by marker name
    stage = pxr.Usd.Stage.Open(str(out))
    aprim = stage.GetPrimAtPath(loaded.source.animation_path)
    tc = list(anim.time_codes)
    reported = [aprim.GetAttribute("erik:orientationError").Get(t) for t in tc]
    wanted = [np.array(list(aprim.GetAttribute("erik:target").Get(t).imaginary)) for t in tc]
    wanted = [np.array([aprim.GetAttribute("erik:target").Get(t).real, *w]) for t, w in zip(tc, wanted, strict=True)]
    child = subprocess.run(
        [sys.executable, "-c", IMPORT_CHILD, str(out), "claw"], capture_output=True, text=True, timeout=300
    )
    assert child.returncode == 0, child.stderr[-2000:]
    seen = json.loads(next(ln[4:] for ln in child.stdout.splitlines() if ln.startswith("JSON")))
    assert len(seen["tips"]) == len(anim) == 6
    w = loaded.rig.frame.rotation
    for f, q_world in enumerate(seen["tips"]):
        omega = erik.forward_kinematics(loaded.rig.skeleton, anim.angles_rad[f]).orientations[-1]
        fk_world = quat_multiply(w, loaded.rig.tip_orientation(omega))  # W · Ω · M_tip
        assert _deg(q_world, fk_world) <= 0.05, (f, _deg(q_world, fk_world))
        # against the target (skeleton space): what the solver reported, Z = √2 sin(φ/4)
        told = math.degrees(4 * math.asin(reported[f] / math.sqrt(2)))
        assert abs(_deg(q_world, quat_multiply(w, wanted[f])) - told) <= 0.05, f
        assert _deg(q_world, quat_multiply(w, wanted[f])) <= 0.5, f  # targets from poses inside the limits


def test_library_and_rig_refusals(session):
    r = session["library"]["refusals"]
    assert not r["no_markers"][0] and "has no pose markers" in r["no_markers"][1]
    assert not r["no_actions"][0] and "no action is ticked 'In Library'" in r["no_actions"][1]
    assert not r["same_name"][0] and "two postures are named 'reach'" in r["same_name"][1]
    assert not r["rig_bad_tip"][0] and "has no bone 'missing'" in r["rig_bad_tip"][1]
    assert r["fresh"] == {"export_rig": False, "export_library": False}


def test_the_panels_library_source_reads_the_exported_library(session):
    assert np.allclose(session["library_posture"], KEYS[4], atol=1e-6)


# ----------------------------------------------------------------------------- child


def _child(out: str) -> None:  # pragma: no cover - runs inside the Blender subprocess
    out = pathlib.Path(out)
    import bpy
    import mathutils

    bpy.ops.wm.read_factory_settings(use_empty=True)
    sys.path.insert(0, str(REPO / "plugin"))
    import erik_blender

    erik_blender.register()
    from erik_blender import engine, rig, rigmap

    report: dict = {}
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 4
    unit = {"X": (1, 0, 0), "Y": (0, 1, 0), "Z": (0, 0, 1)}

    # --- a rig no erik code made: parent empty, object transform, control bone, posed base bone
    stand = bpy.data.objects.new("Stand", None)
    scene.collection.objects.link(stand)
    stand.location, stand.rotation_euler, stand.scale = (1.0, 2.0, 0.5), (0.2, 0.1, -0.4), (1.3, 1.3, 1.3)
    arm_data = bpy.data.armatures.new("Arm")
    arm = bpy.data.objects.new("Arm", arm_data)
    scene.collection.objects.link(arm)
    arm.parent = stand
    arm.location, arm.rotation_euler, arm.scale = (0.3, -0.2, 0.1), (0.3, -0.2, 0.7), (0.8, 0.8, 0.8)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    eb = arm_data.edit_bones
    ctrl = eb.new("ctrl")
    ctrl.head, ctrl.tail, ctrl.use_deform = (1.0, 1.0, 0.0), (1.0, 1.3, 0.2), False
    base = eb.new("base")
    base.head, base.tail = (0, 0, 0), (0, 0.1, 0.5)
    heads = [(0, 0.1, 0.5), (0.05, 0.2, 1.4), (0.4, 0.0, 2.1), (0.9, -0.3, 2.5), (1.1, -0.2, 3.3), (1.5, 0.3, 3.7)]
    rolls = [0.3, 0.4, -0.7, 1.2, 0.3]
    prev = base
    for i, name in enumerate(CHAIN):
        b = eb.new(name)
        b.head, b.tail, b.roll, b.parent, b.use_connect = heads[i], heads[i + 1], rolls[i], prev, True
        prev = b
    bpy.ops.object.mode_set(mode="OBJECT")
    for name in CHAIN:
        pb = arm.pose.bones[name]
        pb.rotation_mode = "XYZ" if name == "wrist" else "QUATERNION"
        for ax in "xyz":
            setattr(pb, f"lock_ik_{ax}", ax.upper() != FREE[name])
        a = FREE[name].lower()
        setattr(pb, f"use_ik_limit_{a}", True)
        setattr(pb, f"ik_min_{a}", LIMITS[name][0])
        setattr(pb, f"ik_max_{a}", LIMITS[name][1])
    arm.pose.bones["base"].rotation_mode = "QUATERNION"
    arm.pose.bones["base"].rotation_quaternion = mathutils.Quaternion((0.3, 0.5, -0.2), 0.6)

    def set_angles(angles):
        for name, ang in zip(CHAIN, angles, strict=True):
            pb = arm.pose.bones[name]
            q = mathutils.Quaternion(unit[FREE[name]], ang)
            if pb.rotation_mode == "QUATERNION":
                pb.rotation_quaternion = q
            else:
                pb.rotation_euler = q.to_euler(pb.rotation_mode)

    def key(frame):
        for name in CHAIN:
            pb = arm.pose.bones[name]
            pb.keyframe_insert(
                "rotation_quaternion" if pb.rotation_mode == "QUATERNION" else "rotation_euler", frame=frame
            )

    for frame, angles in KEYS.items():
        set_angles(angles)
        key(frame)
    source = arm.animation_data.action
    source_slot = arm.animation_data.action_slot
    for name, frame in (("reach", 1), ("wave", 4)):
        source.pose_markers.new(name).frame = frame

    def tip_world(bone="claw", obj=None):
        bpy.context.view_layer.update()
        o = obj or arm
        return list((o.matrix_world @ o.pose.bones[bone].matrix).to_quaternion())

    # a reachable target (a keyed-like pose inside the limits)
    scene.frame_set(2)
    set_angles([0.6, 0.3, -0.4, -0.2, 0.5])
    reach = tip_world()
    target = bpy.data.objects.new("Target", None)
    scene.collection.objects.link(target)
    target.rotation_mode = "QUATERNION"
    target.rotation_quaternion = mathutils.Quaternion(reach)
    s = scene.erik_ik
    report["symmetric_default"] = bool(s.symmetric_endpoint)
    fresh = {
        "export_rig": bool(bpy.ops.erik.export_rig.poll()),
        "export_library": bool(bpy.ops.erik.export_library.poll()),
    }
    s.armature, s.root_bone, s.tip_bone, s.target = arm, "upper.arm", "claw", target
    s.posture_source = "ACTION"

    literal_deg = _deg

    # --- bug 7: every flag that matters, changed after a cached solve
    def solve_step(tag, first=None):
        rec = {"poll": bool(bpy.ops.erik.solve_now.poll()), "poll_message": engine.setup_problem(s)}
        try:
            rec["op"] = sorted(bpy.ops.erik.solve_now())[0]
        except RuntimeError as exc:
            rec["op"], rec["op_message"] = "CANCELLED", str(exc)
        if rec["op"] == "FINISHED":
            su = engine.setup(s)
            prob = engine.frame_problem(s, su, bpy.context.evaluated_depsgraph_get(), float(scene.frame_current))
            res = engine.solve(su, prob)
            engine.apply(su, res.angles)
            tip = tip_world()
            tq = list(target.matrix_world.to_quaternion())
            seen = rec["literal_deg"] = literal_deg(tip, tq)
            if s.symmetric_endpoint:  # §3.9: the tip rolled half a turn about its own +Y counts too
                rolled = list(mathutils.Quaternion(tip) @ mathutils.Quaternion((0.0, 1.0, 0.0), math.pi))
                seen = min(seen, literal_deg(rolled, tq))
            told = math.degrees(4 * math.asin(min(1.0, float(res.orientation_error) / math.sqrt(2))))  # Z = √2 sin(φ/4)
            rec["consistent"] = abs(seen - told) < 0.001  # [deg]; float32 matrices in Blender
            rec["converged"] = bool(res.converged)
            rec["seen_deg"], rec["told_deg"] = seen, told
            fresh_rm = rigmap.build_rig_map(rig.bone_specs(arm, CHAIN), symmetric_endpoint=bool(s.symmetric_endpoint))
            sk, fk = su.rig_map.skeleton, fresh_rm.skeleton
            rec["equals_fresh_build"] = all(
                np.array_equal(getattr(sk, a), getattr(fk, a)) for a in ("axes", "segments", "lower", "upper")
            ) and np.array_equal(su.rig_map.rest_wxyz, fresh_rm.rest_wxyz)
            rec["rebuilt"] = first is not None and su.rig_map is not first
            rec["solver_symmetric"] = bool(su.solver.hyperparameters.symmetric_endpoint)
            rec["rig_map"] = su.rig_map
        return rec

    flags = {}
    first = solve_step("initial")
    flags["initial"] = first
    rm0 = first.pop("rig_map")

    def edit(fn):
        bpy.context.view_layer.objects.active = arm
        bpy.ops.object.mode_set(mode="EDIT")
        fn(arm_data.edit_bones)
        bpy.ops.object.mode_set(mode="OBJECT")

    def step(tag, change, undo, extra=None):
        change()
        rec = solve_step(tag, rm0)
        if extra is not None and rec.get("op") == "FINISHED":
            rec.update(extra(rec["rig_map"]))
        rec.pop("rig_map", None)
        flags[tag] = rec
        undo()

    bones = arm_data.bones
    wrist = arm.pose.bones["wrist"]
    hand = arm.pose.bones["hand"]
    step(
        "inherit_rotation_off",
        lambda: setattr(bones["hand"], "use_inherit_rotation", False),
        lambda: setattr(bones["hand"], "use_inherit_rotation", True),
    )
    step(
        "roll_changed",
        lambda: edit(lambda e: setattr(e["hand"], "roll", 1.7)),
        lambda: edit(lambda e: setattr(e["hand"], "roll", 1.2)),
    )
    step("second_free_axis", lambda: setattr(hand, "lock_ik_z", False), lambda: setattr(hand, "lock_ik_z", True))

    def move_axis():
        hand.lock_ik_x, hand.lock_ik_z = True, False
        hand.use_ik_limit_z, hand.ik_min_z, hand.ik_max_z = True, -1.3, 0.6

    def unmove_axis():
        hand.lock_ik_x, hand.lock_ik_z = False, True

    step("free_axis_moved", move_axis, unmove_axis, lambda rm: {"axis": rm.local_axes[3].tolist()})
    step(
        "panel_axis",
        lambda: setattr(hand.erik_joint, "axis", "Y"),
        lambda: setattr(hand.erik_joint, "axis", "AUTO"),
        lambda rm: {"axis": rm.local_axes[3].tolist()},
    )

    def limits_on():
        wrist.ik_min_z, wrist.ik_max_z = -0.4, 0.3

    def limits_off():
        wrist.ik_min_z, wrist.ik_max_z = LIMITS["wrist"]

    step("ik_limits", limits_on, limits_off, lambda rm: {"limits": [rm.skeleton.lower[2], rm.skeleton.upper[2]]})
    step(
        "symmetric_on", lambda: setattr(s, "symmetric_endpoint", True), lambda: setattr(s, "symmetric_endpoint", False)
    )
    step(
        "bone_length",
        lambda: edit(lambda e: setattr(e["claw"], "length", e["claw"].length * 1.5)),
        lambda: edit(lambda e: setattr(e["claw"], "length", e["claw"].length / 1.5)),
    )

    def unparent():
        edit(lambda e: (setattr(e["hand"], "use_connect", False), setattr(e["hand"], "parent", None)))

    def reparent():
        edit(lambda e: (setattr(e["hand"], "parent", e["wrist"]), setattr(e["hand"], "use_connect", True)))

    s.tip_bone = "claw"
    step("unparented", unparent, reparent)
    last = solve_step("restored", rm0)
    rm_last = last.pop("rig_map")
    last["equals_initial"] = all(
        np.allclose(getattr(rm_last.skeleton, a), getattr(rm0.skeleton, a), atol=1e-6)
        for a in ("axes", "segments", "lower", "upper")
    )
    flags["restored"] = last
    # issue 14: a target rolled half a turn about the claw's +Y, with the symmetric end-point off and on
    # (the claw turned about its X here, so no joint can roll it back about its +Y)
    claw = arm.pose.bones["claw"]
    claw.erik_joint.axis = "X"
    target.rotation_quaternion = mathutils.Quaternion(reach) @ mathutils.Quaternion((0.0, 1.0, 0.0), math.pi)
    for tag, sym in (("rolled_target", False), ("rolled_target_symmetric", True)):
        s.symmetric_endpoint = sym
        rec = solve_step(tag, rm0)
        rec.pop("rig_map", None)
        flags[tag] = rec
    s.symmetric_endpoint = False
    claw.erik_joint.axis = "AUTO"
    target.rotation_quaternion = mathutils.Quaternion(reach)
    report["flags"] = flags

    # --- Export onto the user's rig, then Blender's own importer
    n_actions = sorted(a.name for a in bpy.data.actions)
    s.usd_path, s.csv_path = str(out / "anim.usda"), str(out / "robot.csv")
    ex = {"actions_before": n_actions, "source_action": source.name}
    ex["op"] = sorted(bpy.ops.erik.export())[0]
    ex["actions_after"] = sorted(a.name for a in bpy.data.actions)
    ex["active_action"] = arm.animation_data.action.name
    from erik.io.robot_csv import read_robot_csv

    _, _, solved = read_robot_csv(out / "robot.csv")
    su = engine.setup(s)
    before, keyed = [], []
    for i, f in enumerate(range(1, 5)):
        scene.frame_set(f)
        keyed.append(tip_world())
        engine.apply(su, solved[i])
        before.append(tip_world())
    ex["before"], ex["keyed"] = before, keyed

    # --- rig file and posture libraries (pose markers; one action per pose)
    lib: dict = {"rig_path": str(out / "arm.rig.toml")}
    s.rig_path = lib["rig_path"]
    s.library_export_path = str(out / "postures.usda")
    s.library_export_source, s.library_action = "MARKERS", None
    lib["markers"] = {"op": sorted(bpy.ops.erik.export_library())[0], "path": s.library_export_path}
    sym = [line for line in pathlib.Path(s.rig_path).read_text().splitlines() if line.startswith("symmetric_endpoint")]
    s.symmetric_endpoint = True
    assert bpy.ops.erik.export_rig() == {"FINISHED"}
    sym += [line for line in pathlib.Path(s.rig_path).read_text().splitlines() if line.startswith("symmetric_endpoint")]
    report["rig_file_symmetric"] = sym
    s.symmetric_endpoint = False
    assert bpy.ops.erik.export_rig() == {"FINISHED"}
    for pose, angles in POSES.items():
        act = bpy.data.actions.new(pose)
        slot = act.slots.new(id_type="OBJECT", name=arm.name)
        arm.animation_data.action, arm.animation_data.action_slot = act, slot
        set_angles(angles)
        key(3)
        act.erik_posture = True
    arm.animation_data.action, arm.animation_data.action_slot = source, source_slot
    s.library_export_source = "ACTIONS"
    s.library_export_path = str(out / "poses.usda")
    lib["actions"] = {"op": sorted(bpy.ops.erik.export_library())[0], "path": s.library_export_path}
    s.rig_path = ""

    def poll_msg(op):
        ok = bool(op.poll())
        msg = ""
        if not ok:
            try:
                op()
            except RuntimeError as exc:
                msg = str(exc)
        return ok, msg

    refusals = {}
    for a in bpy.data.actions:
        a.erik_posture = False
    refusals["no_actions"] = poll_msg(bpy.ops.erik.export_library)
    s.library_export_source = "MARKERS"
    s.library_action = bpy.data.actions["pose_a"]
    refusals["no_markers"] = poll_msg(bpy.ops.erik.export_library)
    s.library_action = source
    m = source.pose_markers.new("reach")
    m.frame = 2
    refusals["same_name"] = poll_msg(bpy.ops.erik.export_library)
    source.pose_markers.remove(m)
    s.tip_bone = "missing"
    refusals["rig_bad_tip"] = poll_msg(bpy.ops.erik.export_rig)
    s.tip_bone = "claw"
    refusals["fresh"] = fresh
    lib["refusals"] = refusals
    report["library"] = lib
    # the panel's "USD Library" posture source reads the library the add-on exported (USD joint names)
    s.posture_source, s.library_path, s.library_posture = "LIBRARY", lib["markers"]["path"], "wave"
    su = engine.setup(s)
    prob = engine.frame_problem(s, su, None, 1.0)
    report["library_posture"] = prob.posture_rad.tolist()
    s.posture_source = "ACTION"

    # Blender's importer, in an empty file
    bpy.ops.wm.read_factory_settings(use_empty=True)
    assert bpy.ops.wm.usd_import(filepath=str(out / "anim.usda"), set_frame_range=True) == {"FINISHED"}
    imported = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    ex["imported_bones"] = [b.name for b in imported.data.bones]
    after = []
    for f in range(1, 5):
        bpy.context.scene.frame_set(f)
        after.append(tip_world("claw", imported))
    ex["after"] = after
    report["export"] = ex
    (out / "report.json").write_text(json.dumps(report, default=float))


if __name__ == "__main__":  # pragma: no cover
    _child(sys.argv[1])
