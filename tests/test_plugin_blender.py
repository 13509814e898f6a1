"""The Blender add-on in real headless Blender (bpy 5.0.1): build, install, Live, Bake, Export, robot, unregister.

One fresh Blender session (a subprocess running this file as a script) builds the
extension zip, installs and enables it like a user would (Install from Disk), builds a
6-bone armature (a posed base bone outside the chain, then a 5-bone chain with bends,
rolls, one free IK axis per bone and IK limits), and reports what it measured as JSON;
the tests below check those measurements. The child hides the repository's editable
install, so ``erik`` really comes from the wheel inside the zip.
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
from blender_session import requires_bpy, run_session

REPO = pathlib.Path(__file__).resolve().parents[1]


# ----------------------------------------------------------------------------- parent


pytestmark = requires_bpy


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    out = tmp_path_factory.mktemp("blender")
    # the default zip bundles no numba: the child hides numba like a Blender without it, so
    # the core runs as plain Python there (and the session skips minutes of compilation)
    return run_session(__file__, out, NUMBA_NUM_THREADS="1")[0]


def test_zip_has_valid_manifest_and_installs(session):
    assert session["validate_rc"] == 0, session["validate_out"]
    assert session["wheels"] == sorted(session["wheels_in_zip"])
    assert any(w.startswith("erik-") for w in session["wheels"])
    assert session["enabled"]
    # the core imported inside Blender is the bundled wheel, not the repository
    assert "/extensions/" in session["erik_file"] and str(REPO) not in session["erik_file"]


def test_rig_mapping_matches_blender_forward_kinematics(session):
    # tip orientation predicted by the rig map vs Blender's own pose evaluation
    assert session["fk_mismatch"] < 1e-5


def test_live_solve_reaches_target_within_threshold(session):
    for step in ("live_frame", "live_moved"):
        r = session[step]
        assert r["solved"], r
        assert r["tip_error"] <= r["threshold"], r
        assert abs(r["tip_error"] - r["solver_orientation_error"]) < 1e-4, r


def test_live_keeps_limits_and_single_axis(session):
    for step in ("live_frame", "live_moved"):
        r = session[step]
        for name, (angle, lo, hi, off_axis) in r["joints"].items():
            assert lo - 1e-6 <= angle <= hi + 1e-6, (step, name, angle, lo, hi)
            assert off_axis < 1e-6, (step, name, off_axis)


def test_live_reads_posture_from_action_not_pose(session):
    r = session["posture_check"]
    # the posture the engine uses equals the keyed angles, although the pose bones now
    # hold the warped solution (which differs from the keys)
    assert np.allclose(r["engine_posture"], r["keyed"], atol=1e-9)
    assert np.max(np.abs(np.subtract(r["pose_now"], r["keyed"]))) > 1e-3


def test_source_action_untouched(session):
    assert session["source_action_unchanged"]
    assert session["active_action_after_bake"] == session["source_action_name"]


def test_defaults_erik_solver_and_filter(session):
    assert session["filter_default"] == "Fast Smooth"
    assert session["solver_default"] == ["erik", "erik"]


def test_bake_one_key_per_frame_per_bone(session):
    b = session["bake"]
    assert b["new_actions"] == 1
    frames = list(range(b["frame_start"], b["frame_end"] + 1))
    assert sorted(b["bones"]) == sorted(session["chain"])
    for name, curves in b["keys"].items():
        assert curves, name
        for key_frames in curves:
            assert key_frames == frames, name
    for name, (vals, lo, hi) in b["angles"].items():
        assert all(lo - 1e-6 <= v <= hi + 1e-6 for v in vals), name


def test_export_usd_and_csv(session):
    # issue 13 bug 6: Export writes Blender's own export of the user's armature (every bone, its up
    # axis), no longer erik's internal form; the chain's angles in it equal the CSV's (float32 file)
    e = session["export"]
    assert e["usd_frames"] == e["n_frames"], e["usd_times"]
    assert e["usd_joints"] == ["base", *session["chain"], "side"]
    assert e["up_axis"] == "Z" and e["doc"].startswith("Blender")
    assert e["csv_header"] == ["time_s", *session["chain"]]
    assert e["csv_rows"] == e["n_frames"]
    d = np.subtract(e["usd_angles"], e["csv_angles"])
    assert np.abs((d + math.pi) % (2 * math.pi) - math.pi).max() < 2e-6, d  # q and −q: angles mod 2π


def test_core_runs_as_plain_python_without_numba(session):
    assert session["jit"] is False


def test_library_posture_source_and_operator_errors(session):
    lib = session["library"]
    assert lib["solve_now"] == ["FINISHED"]
    assert np.allclose(lib["posture"], lib["expected"], atol=1e-6)
    assert "'nope' is not in" in lib["unknown_name"] and "wave" in lib["unknown_name"]
    assert lib["no_target_op"] == ["CANCELLED"] and "choose a target object" in lib["no_target_msg"]
    assert lib["aim_op"] == ["FINISHED"]


def test_panels_draw_every_setting(session):
    drawn = session["panels"]
    for name, props in drawn.items():
        assert isinstance(props, list), (name, props)
    everything = {p for props in drawn.values() for p in props}
    for needed in (
        "armature",
        "root_bone",
        "tip_bone",
        "target",
        "posture_source",
        "solver",
        "threshold",
        "live",
        "filter_preset",
        "usd_path",
        "csv_path",
        "robot_port",
        "robot_protocol",
        "robot_calibration",
        "robot_rate_hz",
        "axis",
        "use_limits",
        "library_path",
        "library_posture",
    ):
        assert needed in everything, needed
    assert "postures: wave, bow" in session["panel_labels"]
    # issue 14: the symmetric end-point switch is in the main panel (not a closed sub-panel)
    assert "symmetric_endpoint" in drawn["ERIK_PT_main"]
    assert "symmetric_endpoint" not in drawn["ERIK_PT_solver"]
    # the motion filter runs on Live too (one sequence for Live and Bake): in the main panel as well
    assert "filter_preset" in drawn["ERIK_PT_main"]
    for needed in ("rig_path", "library_export_source", "library_export_path"):
        assert needed in drawn["ERIK_PT_library"], needed


def test_panel_axis_and_limits_override_the_bone(session):
    o = session["panel_override"]
    assert o["axis"] == "Z"
    assert np.allclose(o["limits"], [-0.25, 0.5], atol=1e-6)


def test_chain_errors_are_readable(session):
    msgs = session["errors"]
    assert "branches" in msgs["branching"]
    assert "free IK axes" in msgs["two_free_axes"]
    assert "not below" in msgs["not_below"]


def test_robot_streams_one_frame_per_tick_while_live(session):
    r = session["robot"]
    assert r["connect"] == ["FINISHED"]
    assert r["streaming_while_live"] and r["submitted"] >= 4
    # every output tick sent exactly one frame, and the device received each of them
    assert r["sent"] == r["counted_ticks"] == r["received_at_stop"] > 0
    assert r["bad_frames"] == 0


def test_robot_stops_with_live_off_and_on_lost_port(session):
    r = session["robot"]
    assert not r["streaming_after_live_off"]
    assert r["received_later"] == r["received_at_stop"]
    assert r["resumed"]
    assert not r["after_unplug_streaming"]
    assert "lost the robot port" in r["after_unplug_message"] or "robot stopped" in r["after_unplug_message"]
    assert r["timer_while_connected"]


def test_operators_grey_out_when_they_cannot_run(session):
    p = session["polls"]

    def state(step):
        return {op: ok for op, (ok, _msg) in p[step].items()}

    # nothing chosen: every button greys out; calling one anyway says what to choose
    assert not any(state("fresh").values())
    for op in ("solve_now", "bake", "export", "robot_connect"):
        assert "choose an armature object" in p["fresh"][op][1], (op, p["fresh"][op])
    assert "the robot is not connected" in p["fresh"]["robot_disconnect"][1]
    for op in ("solve_now", "bake", "export"):
        assert "has no bone 'missing'" in p["bad_tip"][op][1], (op, p["bad_tip"][op])
        assert not p["no_target"][op][0] and "choose a target object" in p["no_target"][op][1]
        assert p["ready"][op] == [True, ""], (op, p["ready"][op])
    assert state("empty_range") == {**state("ready"), "bake": False, "export": False}
    assert "frame range is empty: start 5 > end 3" in p["empty_range"]["bake"][1]
    # the robot buttons need a port and a calibration, then an open link
    assert "serial port" in p["ready"]["robot_connect"][1]
    r = session["robot"]
    assert r["polls_before"]["robot_connect"] == [True, ""] and not r["polls_before"]["robot_disconnect"][0]
    assert r["polls_connected"]["robot_disconnect"] == [True, ""]


def test_unregister_leaves_nothing(session):
    u = session["unregister"]
    assert u["handlers"] == []
    assert not u["timer"]
    assert not u["scene_prop"] and not u["bone_prop"]
    assert u["operators"] == []


# ----------------------------------------------------------------------------- child

OPERATORS = ("solve_now", "bake", "export", "robot_connect", "robot_disconnect")


def _child(out: str) -> None:  # pragma: no cover - runs inside the Blender subprocess
    out = pathlib.Path(out)
    # hide the editable install of the repository: erik must come from the zip's wheel
    sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in getattr(f, "__name__", type(f).__module__)]
    sys.path[:] = [p for p in sys.path if pathlib.Path(p or ".").resolve() != REPO]
    report: dict = {}

    class _NoNumba:
        """Import blocker: numba and llvmlite are absent, as in Blender without the --numba zip."""

        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in ("numba", "llvmlite"):
                raise ImportError(f"{name} is not available (blocked by the test)")
            return None

    sys.meta_path.insert(0, _NoNumba())

    sys.path.insert(0, str(REPO / "plugin"))
    import build as ext_build

    sys.path.pop(0)
    zip_path = ext_build.build(out / "dist", log=lambda *_: None)

    import zipfile

    import bpy
    import mathutils

    ext_cli = pathlib.Path(bpy.utils.system_resource("SCRIPTS")) / "addons_core" / "bl_pkg" / "cli" / "blender_ext.py"
    v = subprocess.run([sys.executable, str(ext_cli), "validate", str(zip_path)], capture_output=True, text=True)
    report["validate_rc"] = v.returncode
    report["validate_out"] = v.stdout + v.stderr
    with zipfile.ZipFile(zip_path) as zf:
        import tomllib

        manifest = tomllib.loads(zf.read("blender_manifest.toml").decode())
        report["wheels"] = sorted(w.split("/")[-1] for w in manifest["wheels"])
        report["wheels_in_zip"] = [n.split("/")[-1] for n in zf.namelist() if n.startswith("wheels/")]

    bpy.ops.wm.read_factory_settings(use_empty=True)
    res = bpy.ops.extensions.package_install_files(filepath=str(zip_path), repo="user_default", enable_on_install=True)
    module = "bl_ext.user_default.erik_ik"
    report["enabled"] = res == {"FINISHED"} and module in bpy.context.preferences.addons
    import erik
    from erik import rotations
    from erik.error_function import orientation_error_kernel

    report["erik_file"] = erik.__file__
    report["jit"] = bool(erik._jit.JIT_ENABLED) or erik._jit._numba is not None
    engine = sys.modules[module + ".engine"]
    live = sys.modules[module + ".live"]
    rig = sys.modules[module + ".rig"]
    robot_link = sys.modules[module + ".robot_link"]

    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 10

    # --- armature: base bone (posed, outside the chain) + 5-bone chain with bends and rolls
    arm_data = bpy.data.armatures.new("Rig")
    arm = bpy.data.objects.new("Rig", arm_data)
    scene.collection.objects.link(arm)
    arm.location = (0.5, -1.0, 0.25)
    arm.rotation_euler = (0.3, -0.2, 0.7)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    eb = arm_data.edit_bones
    base = eb.new("base")
    base.head, base.tail, base.roll = (0, 0, 0), (0, 0, 0.5), 0.0
    heads = [(0, 0, 0.5), (0.05, 0.1, 1.4), (0.4, 0.0, 2.1), (0.9, -0.3, 2.5), (1.1, -0.2, 3.3), (1.5, 0.3, 3.7)]
    rolls = [0.0, 0.4, -0.7, 1.2, 0.3]
    chain = [f"b{i}" for i in range(5)]
    prev = base
    for i, name in enumerate(chain):
        b = eb.new(name)
        b.head, b.tail, b.roll = heads[i], heads[i + 1], rolls[i]
        b.parent = prev
        b.use_connect = True
        prev = b
    # a side branch (for the branching error message)
    side = eb.new("side")
    side.head, side.tail, side.parent = heads[2], (0.2, 0.6, 2.3), eb["b1"]
    bpy.ops.object.mode_set(mode="OBJECT")
    report["chain"] = chain

    free_axis = {"b0": "Y", "b1": "X", "b2": "Z", "b3": "X", "b4": "Y"}
    limits = {"b0": (-1.2, 1.2), "b1": (-0.9, 1.1), "b2": (-1.0, 0.8), "b3": (-1.3, 0.6), "b4": (-0.7, 1.0)}
    for name in chain:
        pb = arm.pose.bones[name]
        pb.rotation_mode = "XYZ" if name == "b2" else "QUATERNION"
        for ax in "xyz":
            setattr(pb, f"lock_ik_{ax}", ax.upper() != free_axis[name])
        a = free_axis[name].lower()
        setattr(pb, f"use_ik_limit_{a}", True)
        setattr(pb, f"ik_min_{a}", limits[name][0])
        setattr(pb, f"ik_max_{a}", limits[name][1])
    arm.pose.bones["base"].rotation_mode = "QUATERNION"
    arm.pose.bones["base"].rotation_quaternion = mathutils.Quaternion((0.3, 0.5, -0.2), 0.6)

    unit = {"X": (1, 0, 0), "Y": (0, 1, 0), "Z": (0, 0, 1)}

    def set_angles(angles):
        for name, ang in zip(chain, angles, strict=False):
            pb = arm.pose.bones[name]
            q = mathutils.Quaternion(unit[free_axis[name]], ang)
            if pb.rotation_mode == "QUATERNION":
                pb.rotation_quaternion = q
            else:
                pb.rotation_euler = q.to_euler(pb.rotation_mode)

    def tip_world_q():
        bpy.context.view_layer.update()
        m = arm.matrix_world @ arm.pose.bones[chain[-1]].matrix
        return np.array(tuple(m.to_quaternion()))

    def operator_polls():
        """{operator: (poll(), the error calling it raises or "")} in the current state."""
        found = {}
        for op in OPERATORS:
            fn = getattr(bpy.ops.erik, op)
            ok = bool(fn.poll())
            msg = ""
            if not ok:
                try:
                    fn()
                except RuntimeError as exc:
                    msg = str(exc)
            found[op] = (ok, msg)
        return found

    def orient_err(a, b):
        return orientation_error_kernel(tuple(a), tuple(b), (0.0, 1.0, 0.0), False)

    # keyed animation: frame 1 and 10 (b3 keyed outside its limits at frame 10)
    key1 = [0.3, -0.4, 0.5, 0.2, -0.3]
    key10 = [-0.5, 0.6, -0.2, 0.9, 0.4]
    for frame, angles in ((1, key1), (10, key10)):
        set_angles(angles)
        for name in chain:
            pb = arm.pose.bones[name]
            pb.keyframe_insert(
                "rotation_quaternion" if pb.rotation_mode == "QUATERNION" else "rotation_euler", frame=frame
            )
    source = arm.animation_data.action
    report["source_action_name"] = source.name

    def snapshot(action):
        _, curves = rig._channel_fcurves(arm)
        return {f"{p}[{i}]": [tuple(k.co) for k in fc.keyframe_points] for (p, i), fc in sorted(curves.items())}

    before = snapshot(source)

    # --- rig mapping vs Blender's own forward kinematics (random in-limit angles)
    rng = np.random.default_rng(0)
    arm_q = np.array(tuple(arm.matrix_world.to_quaternion()))
    names = rig.chain_bone_names(arm, "b0", "b4")
    rm = sys.modules[module + ".rigmap"].build_rig_map(rig.bone_specs(arm, names))
    mismatch = 0.0
    scene.frame_set(1)
    base_q = rig.base_rotation(arm, "b0")
    reach = []
    for _ in range(4):
        ang = [rng.uniform(*limits[n]) * 0.8 for n in chain]
        set_angles(ang)
        blender_q = tip_world_q()
        predicted = rm.tip_world(np.array(ang), arm_q, base_q)
        mismatch = max(mismatch, orient_err(predicted, blender_q))
        reach.append(blender_q)
    report["fk_mismatch"] = float(mismatch)

    # --- target and settings
    target = bpy.data.objects.new("Target", None)
    scene.collection.objects.link(target)
    target.rotation_mode = "QUATERNION"
    target.location = (2.0, 1.0, 3.0)
    target.rotation_quaternion = mathutils.Quaternion(tuple(reach[0]))
    s = scene.erik_ik
    polls = {"fresh": operator_polls()}
    s.armature = arm
    s.root_bone, s.tip_bone = "b0", "missing"
    polls["bad_tip"] = operator_polls()
    s.tip_bone = "b4"
    polls["no_target"] = operator_polls()
    s.target = target
    polls["ready"] = operator_polls()
    s.use_scene_range, s.frame_start, s.frame_end = False, 5, 3
    polls["empty_range"] = operator_polls()
    s.use_scene_range, s.frame_start, s.frame_end = True, 1, 250
    s.posture_source = "ACTION"
    report["polls"] = polls

    def live_check(tag):
        bpy.context.view_layer.update()
        tq = np.array(tuple(target.matrix_world.to_quaternion()))
        tip = tip_world_q()
        r = live.STATE.last_result
        fr = live.STATE.last_frame_result
        joints = {}
        for name in chain:
            pb = arm.pose.bones[name]
            q = np.array(
                tuple(pb.rotation_quaternion if pb.rotation_mode == "QUATERNION" else pb.rotation_euler.to_quaternion())
            )
            ang = rotations.twist_angle(tuple(q), unit[free_axis[name]])
            twist = np.array(tuple(mathutils.Quaternion(unit[free_axis[name]], ang)))
            off = min(np.linalg.norm(q - twist), np.linalg.norm(q + twist))
            joints[name] = (float(ang), *limits[name], float(off))
        report[tag] = {
            "solved": r is not None,
            "message": live.STATE.message,
            "tip_error": float(orient_err(tip, tq)),
            # issue 14: Live shows the stepper's output (the motion filter's, as Bake keys it): the
            # orientation error of the pose shown, the filtered one when filtered
            "solver_orientation_error": float(
                fr.orientation_error if fr.filtered is None else fr.filtered_orientation_error
            )
            if r is not None
            else math.nan,
            "threshold": float(s.threshold),
            "joints": joints,
        }

    scene.frame_set(5)
    s.live = True  # solves at once
    live.STATE.last_result = None
    scene.frame_set(6)  # frame change handler
    live_check("live_frame")
    if os.environ.get("ERIK_PLUGIN_DEBUG"):
        su = engine.setup(s)
        prob = engine.frame_problem(s, su, bpy.context.evaluated_depsgraph_get(), 6.0)
        sk = su.rig_map.skeleton
        np.savez(
            out / "debug.npz",
            axes=sk.axes,
            segs=sk.segments,
            lower=sk.lower,
            upper=sk.upper,
            tau=prob.target_wxyz,
            posture=prob.posture_rad,
        )
    live.STATE.last_result = None
    target.rotation_quaternion = mathutils.Quaternion(tuple(reach[1]))
    bpy.context.view_layer.update()  # depsgraph handler sees the target move
    live_check("live_moved")

    scene.frame_set(1)
    su = engine.setup(s)
    prob = engine.frame_problem(s, su, bpy.context.evaluated_depsgraph_get(), 1.0)
    pose_now = []
    for name in chain:
        pb = arm.pose.bones[name]
        q = np.array(
            tuple(pb.rotation_quaternion if pb.rotation_mode == "QUATERNION" else pb.rotation_euler.to_quaternion())
        )
        pose_now.append(rotations.twist_angle(tuple(q), unit[free_axis[name]]))
    report["posture_check"] = {"engine_posture": prob.posture_rad.tolist(), "keyed": key1, "pose_now": pose_now}

    # --- posture from a USD library, Solve Now, readable operator errors, Aim mode
    from erik.io import usd as usd_io

    lib_postures = np.array([key10, [0.1, 0.2, -0.3, 0.4, -0.5]])
    usd_io.write_library(out / "lib.usda", su.rig_map.skeleton, ["wave", "bow"], lib_postures)
    s.live = False
    s.posture_source, s.library_path, s.library_posture = "LIBRARY", str(out / "lib.usda"), "bow"
    lib = {"solve_now": sorted(bpy.ops.erik.solve_now())}
    prob = engine.frame_problem(s, su, bpy.context.evaluated_depsgraph_get(), 1.0)
    lib["posture"], lib["expected"] = prob.posture_rad.tolist(), lib_postures[1].tolist()
    s.library_posture = "nope"
    try:
        engine.frame_problem(s, su, None, 1.0)
    except erik.ErikError as exc:
        lib["unknown_name"] = str(exc)
    s.posture_source = "ACTION"
    s.target = None
    try:
        lib["no_target_op"] = sorted(bpy.ops.erik.solve_now())
    except RuntimeError as exc:  # an operator returning CANCELLED with an ERROR report raises here
        lib["no_target_op"] = ["CANCELLED"]
        lib["no_target_msg"] = str(exc)
    s.target = target
    s.target_mode = "AIM"
    lib["aim_op"] = sorted(bpy.ops.erik.solve_now())
    s.target_mode = "ORIENTATION"
    report["library"] = lib

    class _Layout:  # records what a panel draws (headless Blender has no UI to draw into)
        def __init__(self):
            self.props = []
            self.labels = []

        def label(self, text="", **kw):
            self.labels.append(text)
            return self

        def __getattr__(self, name):
            return lambda *a, **k: self

        def prop(self, data, name, **kw):
            self.props.append(name)
            assert hasattr(data, name), name
            return self

        prop_search = lambda self, data, name, *a, **k: self.prop(data, name)  # noqa: E731

    drawn, labels = {}, []
    s.posture_source, s.library_path = "LIBRARY", str(out / "lib.usda")
    ui = sys.modules[module + ".ui"]
    for cls in ui.CLASSES:
        layout = _Layout()
        try:
            cls.draw(type("P", (), {"layout": layout})(), bpy.context)
            drawn[cls.__name__] = layout.props
            labels += layout.labels
        except Exception as exc:  # noqa: BLE001 - reported to the parent
            drawn[cls.__name__] = f"{type(exc).__name__}: {exc}"
    s.posture_source = "ACTION"
    report["panels"] = drawn
    report["panel_labels"] = labels

    # --- bake
    n_actions = len(bpy.data.actions)
    report["filter_default"] = s.filter_preset
    report["solver_default"] = (s.solver, engine.setup(s).solver.name)
    assert bpy.ops.erik.bake() == {"FINISHED"}
    baked = [a for a in bpy.data.actions if a != source]
    bake = {
        "new_actions": len(bpy.data.actions) - n_actions,
        "frame_start": 1,
        "frame_end": 10,
        "keys": {},
        "angles": {},
    }
    if baked:
        act = baked[-1]
        from bpy_extras import anim_utils

        bag = anim_utils.action_get_channelbag_for_slot(act, act.slots[0])
        by_bone: dict = {}
        for fc in bag.fcurves:
            bone = fc.data_path.split('"')[1]
            by_bone.setdefault(bone, []).append([int(round(k.co[0])) for k in fc.keyframe_points])
        bake["keys"] = by_bone
        bake["bones"] = sorted(by_bone)
        for name in chain:
            pb = arm.pose.bones[name]
            path = f'pose.bones["{name}"].' + (
                "rotation_quaternion" if pb.rotation_mode == "QUATERNION" else "rotation_euler"
            )
            vals = []
            for f in range(1, 11):
                if pb.rotation_mode == "QUATERNION":
                    q = [bag.fcurves.find(path, index=i).evaluate(f) for i in range(4)]
                else:
                    q = tuple(
                        mathutils.Euler(
                            [bag.fcurves.find(path, index=i).evaluate(f) for i in range(3)], "XYZ"
                        ).to_quaternion()
                    )
                q = np.array(q) / np.linalg.norm(q)
                vals.append(rotations.twist_angle(tuple(q), unit[free_axis[name]]))
            bake["angles"][name] = (vals, *limits[name])
    report["bake"] = bake
    report["active_action_after_bake"] = arm.animation_data.action.name
    report["source_action_unchanged"] = snapshot(source) == before

    # --- export
    s.usd_path = str(out / "anim.usda")
    s.csv_path = str(out / "robot.csv")
    assert bpy.ops.erik.export() == {"FINISHED"}
    from pxr import Gf, Usd, UsdGeom, UsdSkel

    from erik.io import robot_csv

    # the USD is Blender's own export of the user's armature (issue 13, bug 6): every bone, Z up,
    # the object transform; the chain's angles read back with pxr's own matrix maths
    stage = Usd.Stage.Open(str(out / "anim.usda"))
    skel = next(UsdSkel.Skeleton(p) for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton))
    anim = next(UsdSkel.Animation(p) for p in stage.Traverse() if p.IsA(UsdSkel.Animation))
    tokens = [str(t) for t in skel.GetJointsAttr().Get()]
    binds = skel.GetBindTransformsAttr().Get()
    leaf = [t.rsplit("/", 1)[-1] for t in tokens]
    # Blender writes time samples sparsely (a frame equal to the one before is left out): read every frame
    times = np.arange(stage.GetStartTimeCode(), stage.GetEndTimeCode() + 1)
    usd_angles = []
    for tc in times:
        rots = anim.GetRotationsAttr().Get(float(tc))
        row = []
        for name in chain:
            k = leaf.index(name)
            parent = leaf.index(tokens[k].rsplit("/", 2)[-2])
            rel = (Gf.Matrix4d(binds[k]) * Gf.Matrix4d(binds[parent]).GetInverse()).ExtractRotationQuat()
            q = rel.GetInverse() * Gf.Quatd(rots[k])  # the bone's pose rotation L_k
            v = np.array(q.GetImaginary())
            row.append(2.0 * math.atan2(float(v @ np.array(unit[free_axis[name]])), q.GetReal()))
        usd_angles.append(row)
    names_csv, times_csv, angles_csv = robot_csv.read_robot_csv(out / "robot.csv")
    header = (out / "robot.csv").read_text().splitlines()[0].split(",")
    report["export"] = {
        "n_frames": 10,
        "usd_frames": len(times),
        "usd_times": times.tolist(),
        "usd_joints": leaf,
        "up_axis": str(UsdGeom.GetStageUpAxis(stage)),
        "doc": str(stage.GetRootLayer().documentation),
        "usd_angles": usd_angles,
        "csv_header": header,
        "csv_rows": int(len(times_csv)),
        "csv_angles": np.asarray(angles_csv).tolist(),
    }

    # --- readable errors for chains that cannot be mapped
    errors = {}
    for key, fn in (
        ("branching", lambda: rig.chain_bone_names(arm, "b0", "")),
        ("not_below", lambda: rig.chain_bone_names(arm, "b3", "b1")),
    ):
        try:
            fn()
        except ValueError as exc:
            errors[key] = str(exc)
    pb = arm.pose.bones["b2"]
    pb.lock_ik_x = False
    try:
        rig.bone_specs(arm, chain)
    except ValueError as exc:
        errors["two_free_axes"] = str(exc)
    # the panel's per-bone choice overrides the IK locks and limits
    pb.erik_joint.axis = "Z"
    pb.erik_joint.use_limits = True
    pb.erik_joint.min_angle, pb.erik_joint.max_angle = -0.25, 0.5
    spec = rig.bone_specs(arm, chain)[2]
    report["panel_override"] = {"axis": spec.axis_name(), "limits": list(spec.limits_rad)}
    pb.erik_joint.axis = "AUTO"
    pb.erik_joint.use_limits = False
    pb.lock_ik_x = True
    report["errors"] = errors

    # --- robot streaming against a fake serial device (a pty) while Live is on
    import time

    from erik.robot.fake import FakeDevice

    cal_path = out / "rig.calibration.toml"
    cal_path.write_text(
        '[robot]\nname = "test-rig"\n'
        + "".join(
            f'\n[[joint]]\nname = "{n}"\nchannel = {i}\nmin_deg = {math.degrees(limits[n][0]):.3f}\n'
            f"max_deg = {math.degrees(limits[n][1]):.3f}\npulse_min = 500.0\npulse_max = 2500.0\nrange_deg = 180.0\n"
            for i, n in enumerate(chain)
        )
    )
    robot = {}
    with FakeDevice("ascii") as device:
        s.robot_port = device.path
        s.robot_protocol = "ascii"
        s.robot_calibration = str(cal_path)
        s.robot_rate_hz = 50.0
        robot["polls_before"] = operator_polls()
        s.live = True
        robot["connect"] = sorted(bpy.ops.erik.robot_connect())
        robot["polls_connected"] = operator_polls()
        for f in (2, 3, 4, 5):
            scene.frame_set(f)
            time.sleep(0.1)
        device.wait_for(20, timeout_s=5.0)
        bridge = robot_link.LINK.bridge
        robot["streaming_while_live"] = robot_link.streaming()
        robot["submitted"] = bridge.stats.submitted
        s.live = False  # stops streaming
        robot_link.LINK.stopper.join(timeout=5.0)
        stats = bridge.stats
        device.wait_for(stats.frames_sent, timeout_s=2.0)  # frames still in the pty
        robot["sent"] = stats.frames_sent
        robot["counted_ticks"] = robot_link.LINK.frames
        robot["received_at_stop"] = len(device.snapshot())
        robot["ticks_skipped"] = stats.ticks_skipped
        robot["streaming_after_live_off"] = robot_link.streaming()
        time.sleep(0.3)
        robot["received_later"] = len(device.snapshot())
        robot["bad_frames"] = device.bad_frames
        # Live on again resumes; then the port disappears
        s.live = True
        device.wait_for(robot["received_later"] + 5, timeout_s=5.0)
        robot["resumed"] = len(device.snapshot()) > robot["received_later"]
        device.unplug()
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and robot_link.streaming():
            time.sleep(0.05)
            robot_link.poll()  # what the panel's timer does every 0.25 s
        robot["after_unplug_streaming"] = robot_link.streaming()
        robot["after_unplug_message"] = robot_link.status()
        robot["timer_while_connected"] = bool(bpy.app.timers.is_registered(robot_link._poll))
    report["robot"] = robot

    # --- unregister
    bpy.ops.preferences.addon_disable(module=module)
    handler_lists = [getattr(bpy.app.handlers, n) for n in dir(bpy.app.handlers) if not n.startswith("_")]
    left = [
        f"{getattr(fn, '__module__', '')}.{getattr(fn, '__name__', '')}"
        for lst in handler_lists
        if isinstance(lst, list)
        for fn in lst
        if getattr(fn, "__module__", "").startswith(module)
    ]
    report["unregister"] = {
        "handlers": left,
        "timer": bool(bpy.app.timers.is_registered(robot_link._poll)),
        "scene_prop": hasattr(bpy.types.Scene, "erik_ik"),
        "bone_prop": hasattr(bpy.types.PoseBone, "erik_joint"),
        "operators": [
            n for n in ("ERIK_OT_bake", "ERIK_OT_export", "ERIK_OT_solve_now", "ERIK_PT_main") if hasattr(bpy.types, n)
        ],
    }
    (out / "report.json").write_text(json.dumps(report, default=float))


if __name__ == "__main__":  # pragma: no cover
    _child(sys.argv[1])
