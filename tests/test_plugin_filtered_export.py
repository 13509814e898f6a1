"""The filtered error per frame in the add-on's exports of a baked action (issue 14 item 5), headless bpy 5.0.1.

"USD/CSV outputs carry the filtered error per frame": a Bake keeps its per-frame errors on
the action it keys (an ID property saved with the .blend, with a digest of the keyed chain
rotations); Export Baked Action writes Blender's own USD export of the action with
``erik animate``'s per-frame attributes (``erik:filteredError`` …) and a frames CSV with
``erik animate --frames-csv``'s columns; a re-keyed action loses its (stale) filtered data
with a warning; an action erik did not bake gets none. docs/blender.md, "The per-frame errors".

One Blender subprocess (bpy's OpenUSD must not share a process with usd-core's) loads the
add-on from ``plugin/``, builds a 5-bone arm with bpy (bends, rolls, a rotated and moved
object, one free IK axis and IK limits per bone), keys a target that moves faster than the
default filter ("Fast Smooth") follows, bakes, saves and reloads the .blend, exports, and
reports Blender's evaluation of the baked action and of the animator's action. The checks
here read the exported USD with pxr (usd-core) and recompute every frame's filtered error
with the paper's error function written out here (Eq. 19–22, docs/conventions.md §2) on
Blender's own bone positions and orientations, and compose the file's joint rotations with
``independent_maths.qmul``.
"""

from __future__ import annotations

import csv
import json
import math
import pathlib
import sys

import numpy as np
import pytest
from blender_session import CHAIN, FREE, build_arm, deg_between, requires_bpy, run_session
from independent_maths import qmul

REPO = pathlib.Path(__file__).resolve().parents[1]
F = 24  # frames 1..F
MOVING = 10  # frames 1..MOVING move the target fast, then it holds still
PATH_START = [0.6, -0.5, 0.4, 0.3, -0.4]  # [rad] the joint path the targets come from
PATH_END = [0.0, 0.2, -0.1, -0.2, 0.2]  # up to 4.5°/frame = 107°/s at 24 fps: faster than "Fast Smooth"
POSTURE_KEYS = {1: [0.4, 0.0, 0.2, 0.1, 0.0], F: [-0.3, 0.5, -0.2, -0.4, 0.3]}  # the animator's keys
THRESHOLD, W_O, W_P, ALPHA = 0.04, 1.0, 0.2, 1.2  # the panel's defaults (erik.Hyperparameters)
FILTERED = ("erik:filteredError", "erik:filteredOrientationError", "erik:filteredPostureError")

pytestmark = requires_bpy


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    out = tmp_path_factory.mktemp("blender_filtered_export")
    data, data["stdout"] = run_session(__file__, out, NUMBA_DISABLE_JIT="1")
    data["out"] = out
    return data


# ----------------------------------------------------------------------------- my maths


def z_dist(a, b) -> float:
    """Eq. 20: Z(τ, ω) = min(|τ − ω|, |τ + ω|) / √2 of two unit quaternions (w, x, y, z)."""
    a, b = np.asarray(a, float) / np.linalg.norm(a), np.asarray(b, float) / np.linalg.norm(b)
    return float(min(np.linalg.norm(a - b), np.linalg.norm(a + b)) / math.sqrt(2.0))


def posture_error(points_sol, points_post, root_rest_dir, counted) -> float:
    """Eq. 21–22 / Algorithm 6 with unit directions (docs/conventions.md §2) on joint positions (n + 1, 3)."""
    s = t = np.asarray(root_rest_dir, float) / np.linalg.norm(root_rest_dir)
    w, err, norm = 1.0, 0.0, 0.0
    for k in range(len(points_sol) - 1):
        if not counted[k]:
            continue
        u = np.subtract(points_sol[k + 1], points_sol[k])
        v = np.subtract(points_post[k + 1], points_post[k])
        u, v = u / np.linalg.norm(u), v / np.linalg.norm(v)
        err += w * abs((1 - t @ v) / 2 - (1 - s @ u) / 2)
        norm += w
        w *= ALPHA
        s, t = u, v
    return err / norm


#: twisters (the free axis along the bone, Blender's +Y) roll and do not bend: not counted
COUNTED = [FREE[b] != "Y" for b in CHAIN]


def recomputed(frame: dict, root_rest_dir) -> tuple[float, float, float]:
    """(combined, orientation, posture) of the filtered pose Blender shows at one frame."""
    eo = z_dist(frame["target"], frame["claw"])  # armature space; Z is unchanged by the rest offsets
    ep = posture_error(frame["points"], frame["posture_points"], root_rest_dir, COUNTED)
    return W_O * eo + W_P * ep, eo, ep


def _animation(path):
    pytest.importorskip("pxr")
    from pxr import Usd

    stage = Usd.Stage.Open(str(path))
    anims = [p for p in stage.Traverse() if p.GetTypeName() == "SkelAnimation"]
    assert len(anims) == 1, anims
    return Usd, stage, anims[0]


def _samples(prim, name):
    a = prim.GetAttribute(name)
    if not a:
        return None
    return {int(t): a.Get(t) for t in a.GetTimeSamples()}


def _rows(path):
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.reader(fh))


# ----------------------------------------------------------------------------- the baked action's export


def test_the_bake_is_kept_with_the_action_through_a_save_and_reload(session):
    assert session["bake_op"] == ["FINISHED"]
    assert session["record_after_reload"] is True
    assert session["export_baked_op"] == ["FINISHED"]


def test_usd_carries_the_filtered_error_of_every_frame(session):
    _, _, anim = _animation(session["out"] / "baked.usda")
    root_dir = session["root_rest_dir"]
    worst = 0.0
    values = {n: _samples(anim, n) for n in (*FILTERED, "erik:filterDeviationDeg", "erik:error", "erik:target")}
    for n, v in values.items():
        assert v is not None and sorted(v) == list(range(1, F + 1)), n  # time code = scene frame
    for frame in session["frames"]:
        f = frame["frame"]
        mine = recomputed(frame, root_dir)
        for name, m in zip(FILTERED, mine, strict=True):
            worst = max(worst, abs(values[name][f] - m))
            assert values[name][f] == pytest.approx(m, abs=1e-5), (f, name, values[name][f], m)
        # erik:target is the tip bone's target orientation (the armature's space here: no bone above the root)
        t = values["erik:target"][f]
        assert deg_between([t.GetReal(), *t.GetImaginary()], frame["target"]) < 1e-3, f
    print(f"largest |erik:filtered* − my recomputation| over {F} frames: {worst:.2e}")
    # the fast target: the filtered poses lag behind, some of them beyond the threshold
    over = [fr["frame"] for fr in session["frames"] if recomputed(fr, root_dir)[0] > THRESHOLD]
    assert over and len(over) < F, over
    # the deviation per frame, and its mean and max on the prim, as the filter's report has them
    raw, filt = np.array(session["solve"]["raw"]), np.array(session["solve"]["angles"])
    dev = np.degrees(np.abs(filt - raw).max(axis=1))
    assert np.allclose([values["erik:filterDeviationDeg"][f] for f in range(1, F + 1)], dev, atol=1e-9)
    assert anim.GetAttribute("erik:filterDeviationMeanDeg").Get() == pytest.approx(dev.mean(), abs=1e-9)
    assert anim.GetAttribute("erik:filterDeviationMaxDeg").Get() == pytest.approx(dev.max(), abs=1e-9)
    assert anim.GetAttribute("erik:filter").Get() == "Fast Smooth"


def test_the_files_pose_is_the_pose_whose_error_it_states(session):
    # the claw's orientation composed from the file's own joint rotations (root to claw, qmul) equals
    # Blender's evaluation of the baked action, so erik:filteredError describes the animation in the file
    _, stage, anim = _animation(session["out"] / "baked.usda")
    joints = [str(j) for j in anim.GetAttribute("joints").Get()]
    path = [next(i for i, j in enumerate(joints) if j.split("/")[-1] == b.replace(".", "_")) for b in CHAIN]
    rot = anim.GetAttribute("rotations")
    worst = 0.0
    for frame in session["frames"]:
        q = np.array([1.0, 0, 0, 0])
        rots = rot.Get(frame["frame"])
        for i in path:
            r = rots[i]
            q = qmul(q, [r.GetReal(), *r.GetImaginary()])
        worst = max(worst, deg_between(q, frame["claw"]))
        assert deg_between(q, frame["claw"]) < 2e-3, frame["frame"]
    print(f"largest angle between the file's claw and Blender's over {F} frames: {worst:.2e}°")


def test_the_operator_warns_of_the_frames_over_the_threshold(session):
    over = sum(recomputed(fr, session["root_rest_dir"])[0] > THRESHOLD for fr in session["frames"])
    line = f"{over} of {F} filtered frames exceed the error threshold 0.04"
    hits = [ln for ln in session["stdout"].splitlines() if "baked.usda" in ln and "baked_frames.csv" in ln]
    assert hits and line in hits[0] and hits[0].startswith("Warning: "), hits
    over_frames = [fr["frame"] for fr in session["frames"] if recomputed(fr, session["root_rest_dir"])[0] > THRESHOLD]
    assert f"{line} (frames {', '.join(str(f) for f in over_frames[:8])}, … ({over} frames))" in hits[0], hits


def test_frames_csv_has_erik_animates_columns(session):
    from erik.jobs.outputs import FRAMES_CSV_COLUMNS

    rows = _rows(session["out"] / "baked_frames.csv")
    assert tuple(rows[0]) == FRAMES_CSV_COLUMNS
    col = {c: i for i, c in enumerate(rows[0])}
    _, _, anim = _animation(session["out"] / "baked.usda")
    usd = _samples(anim, "erik:filteredError")
    assert len(rows) == F + 1
    for f, row in enumerate(rows[1:], start=1):
        assert float(row[col["time_s"]]) == pytest.approx((f - 1) / 24.0, abs=1e-9)
        fe = float(row[col["filtered_error"]])
        assert fe == pytest.approx(usd[f], rel=1e-8)
        assert row[col["filtered_over_threshold"]] == str(int(fe > THRESHOLD))
        assert row[col["deviation_deg"]] != "" and row[col["error"]] != ""


def test_the_solving_export_carries_them_too(session):
    # Export (solve the range, then Blender's export) before the Bake: the same solve, the same numbers
    _, stage, anim = _animation(session["out"] / "solved.usda")
    _, baked_stage, baked = _animation(session["out"] / "baked.usda")
    for name in (*FILTERED, "erik:filterDeviationDeg", "erik:error", "erik:converged"):
        assert _samples(anim, name) == _samples(baked, name), name


def test_frames_outside_the_bake_get_no_numbers_and_are_named(session):
    _, _, anim = _animation(session["out"] / "partial.usda")
    assert sorted(_samples(anim, "erik:filteredError")) == list(range(1, F + 1))
    assert f"frames {F + 1}–{F + 2} were not baked by erik: no per-frame errors for them" in session["stdout"]


# ----------------------------------------------------------------------------- stale or not erik's


def test_a_rekeyed_action_exports_no_stale_filtered_errors(session):
    assert session["rekeyed_op"] == ["FINISHED"]
    _, _, anim = _animation(session["out"] / "rekeyed.usda")
    for name in (*FILTERED, "erik:filterDeviationDeg", "erik:filterDeviationMeanDeg"):
        assert not anim.GetAttribute(name), name
    assert _samples(anim, "erik:error") is not None  # the solutions' own errors are still the Bake's
    warning = "action 'ArmAction.erik' was re-keyed after its bake: its filtered errors are left out (stale)"
    assert sum(warning in ln for ln in session["stdout"].splitlines()) == 1
    rows = _rows(session["out"] / "rekeyed_frames.csv")
    col = {c: i for i, c in enumerate(rows[0])}
    for row in rows[1:]:
        assert row[col["filtered_error"]] == row[col["deviation_deg"]] == "" and row[col["error"]] != ""
    # keyed back to the Bake's value: the digest matches again and the filtered errors return
    _, stage, restored = _animation(session["out"] / "restored.usda")
    _, baked_stage, baked = _animation(session["out"] / "baked.usda")
    assert _samples(restored, FILTERED[0]) == _samples(baked, FILTERED[0])


def test_an_action_erik_did_not_bake_gets_no_erik_data_and_says_so(session):
    assert session["own_op"] == ["FINISHED"]
    _, _, anim = _animation(session["out"] / "own.usda")
    assert not [a.GetName() for a in anim.GetAttributes() if a.GetName().startswith("erik:")]
    assert "action 'ArmAction' was not baked by erik: no per-frame errors (no filtered columns)" in session["stdout"]


def test_an_unreadable_record_is_said_and_left_out(session):
    assert session["broken_op"] == ["FINISHED"]
    _, _, anim = _animation(session["out"] / "broken.usda")
    assert not anim.GetAttribute("erik:error") and not anim.GetAttribute(FILTERED[0])
    assert (
        "action 'ArmAction.erik.001': its 'erik_bake' property is unreadable (KeyError('error')): no per-frame"
        in (session["stdout"])
    )


def test_a_file_without_a_bound_animation_is_refused(tmp_path):
    # erik.jobs.outputs.add_frame_data_to_usd (what the exports call) on a skeleton with no animation
    pytest.importorskip("pxr")
    import erik
    from erik.errors import ErikError
    from erik.io.usd import write_skeleton
    from erik.jobs.outputs import add_frame_data_to_usd

    path = write_skeleton(tmp_path / "skeleton.usda", erik.preset("C"))
    with pytest.raises(ErikError) as exc:
        add_frame_data_to_usd(path, [1.0], {"erik:error": [0.1]}, {})
    assert str(exc.value) == f"{path}: needs one bound SkelAnimation, found none (export one animated armature)"


def test_an_action_baked_on_another_chain_gets_none(session):
    assert session["other_chain_op"] == ["FINISHED"]
    _, _, anim = _animation(session["out"] / "other_chain.usda")
    assert not anim.GetAttribute("erik:error") and not anim.GetAttribute(FILTERED[0])
    chain = ", ".join(CHAIN)
    assert f"action 'ArmAction.erik' was baked on another chain ({chain}): no per-frame errors" in session["stdout"]


@pytest.mark.parametrize(
    "case, message",
    [
        ("no_action", "the armature has no action: bake one (Assign Baked Action) or name it"),
        ("no_usd_path", "choose a USD output file in the ERIK panel"),
        ("usd_suffix", "x.txt: must end in .usd or .usda or .usdc"),
        ("empty_range", "frame range is empty: start 5 > end 3"),
        (
            "own_frames_csv",
            "action 'ArmAction' was not baked by erik: no per-frame errors (no filtered columns); "
            "there is nothing for a frames CSV",
        ),
        ("nothing", "nothing to export: give a USD file and/or a frames CSV"),
        ("no_such_action", "no action is named 'Nope'"),
        ("csv_suffix", "frames CSV "),
    ],
)
def test_refusals(session, case, message):
    r = session["refusals"][case]
    assert r["op"] == "CANCELLED" and message in r["message"], r
    assert "\n" not in r["message"].strip()
    if case == "csv_suffix":
        assert r["message"].strip().endswith("frames.txt: must end in .csv"), r


# ----------------------------------------------------------------------------- child


def _child(out: str) -> None:  # pragma: no cover - runs inside the Blender subprocess
    out = pathlib.Path(out)
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    sys.path.insert(0, str(REPO / "plugin"))
    import erik_blender

    erik_blender.register()
    from erik_blender import motion

    report: dict = {}
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, F
    scene.render.fps, scene.render.fps_base = 24, 1.0

    # --- the arm (tests/blender_session.py)
    arm, set_angles = build_arm(scene)

    # --- a fast target: the claw's own orientations along a joint path (then held still)
    target = bpy.data.objects.new("Target", None)
    scene.collection.objects.link(target)
    target.rotation_mode = "QUATERNION"
    target.location = (2.0, 1.0, 3.0)
    for f in range(1, F + 1):
        u = min(f - 1, MOVING - 1) / (MOVING - 1)
        set_angles([a + (b - a) * u for a, b in zip(PATH_START, PATH_END, strict=True)])
        bpy.context.view_layer.update()
        target.rotation_quaternion = (arm.matrix_world @ arm.pose.bones["claw"].matrix).to_quaternion()
        target.keyframe_insert("rotation_quaternion", frame=f)
    for f, angles in POSTURE_KEYS.items():
        set_angles(angles)
        for name in CHAIN:
            pb = arm.pose.bones[name]
            pb.keyframe_insert("rotation_quaternion" if pb.rotation_mode == "QUATERNION" else "rotation_euler", frame=f)

    s = scene.erik_ik
    s.armature, s.root_bone, s.tip_bone, s.target = arm, "upper.arm", "claw", target
    s.posture_source = "ACTION"
    assert s.filter_preset == "Fast Smooth"
    sol = motion.solve_range(bpy.context, s, 1, F)  # the call Bake makes (for the arrays the test compares)
    report["solve"] = {"raw": sol.raw_angles_rad.tolist(), "angles": sol.angles_rad.tolist()}

    def op(name, **kw):
        print(f"--- erik.{name} {sorted(kw)}", flush=True)
        try:
            return {"op": "FINISHED" if getattr(bpy.ops.erik, name)(**kw) == {"FINISHED"} else "?", "message": ""}
        except RuntimeError as exc:
            return {"op": "CANCELLED", "message": str(exc).split("Error: ", 1)[-1]}

    # --- Export (solves the range) before the Bake, then the Bake, assigned
    s.usd_path = str(out / "solved.usda")
    assert op("export", usd=True, csv=False)["op"] == "FINISHED"
    s.assign_baked = True
    report["bake_op"] = sorted(bpy.ops.erik.bake())
    assert arm.animation_data.action.name == "ArmAction.erik"

    arm.animation_data.action.use_fake_user = True  # the animator's action, no longer assigned, is kept
    bpy.data.actions["ArmAction"].use_fake_user = True
    # --- save, reload: the Bake's record must come back with the action
    bpy.ops.wm.save_as_mainfile(filepath=str(out / "scene.blend"))
    bpy.ops.wm.open_mainfile(filepath=str(out / "scene.blend"))
    scene = bpy.context.scene
    s = scene.erik_ik
    arm, target = bpy.data.objects["Arm"], bpy.data.objects["Target"]
    baked, own = bpy.data.actions["ArmAction.erik"], bpy.data.actions["ArmAction"]
    report["record_after_reload"] = baked.get("erik_bake") is not None

    # --- Blender's evaluation: the baked (filtered) pose, the animator's posture, the target (armature space)
    inv = arm.matrix_world.inverted()
    rest = arm.data.bones["upper.arm"]
    report["root_rest_dir"] = list(rest.tail_local - rest.head_local)

    def points():
        return [list(arm.pose.bones[b].head) for b in CHAIN] + [list(arm.pose.bones[CHAIN[-1]].tail)]

    frames = []
    for f in range(1, F + 1):
        scene.frame_set(f)
        row = {"frame": f, "claw": list(arm.pose.bones["claw"].matrix.to_quaternion().normalized())}
        row["points"] = points()
        row["target"] = list((inv @ target.matrix_world).to_quaternion().normalized())
        arm.animation_data.action = own
        arm.animation_data.action_slot = own.slots[0]
        scene.frame_set(f)
        row["posture_points"] = points()
        arm.animation_data.action = baked
        arm.animation_data.action_slot = baked.slots[0]
        frames.append(row)
    report["frames"] = frames

    # --- Export Baked Action (the assigned one), USD and frames CSV; then past the baked frames
    s.usd_path = str(out / "baked.usda")
    report["export_baked_op"] = [op("export_baked", frames_csv=str(out / "baked_frames.csv"))["op"]]
    s.use_scene_range, s.frame_start, s.frame_end = False, 1, F + 2
    s.usd_path = str(out / "partial.usda")
    assert op("export_baked")["op"] == "FINISHED"
    s.use_scene_range = True

    # --- re-keyed by hand: one key of one chain bone moved; then keyed back
    fc = next(c for c in baked.layers[0].strips[0].channelbags[0].fcurves if "fore.arm" in c.data_path)
    key = fc.keyframe_points[4]
    old = key.co[1]
    key.co[1] = old + 0.05
    fc.update()
    s.usd_path = str(out / "rekeyed.usda")
    report["rekeyed_op"] = [op("export_baked", frames_csv=str(out / "rekeyed_frames.csv"))["op"]]
    key = fc.keyframe_points[4]  # (fc.update() leaves the old reference stale)
    key.co[1] = old
    fc.update()
    s.usd_path = str(out / "restored.usda")
    assert op("export_baked")["op"] == "FINISHED"

    # --- an action erik did not bake, and the refusals
    s.usd_path = str(out / "own.usda")
    report["own_op"] = [op("export_baked", action="ArmAction")["op"]]
    report["refusals"] = {
        "own_frames_csv": op("export_baked", action="ArmAction", frames_csv=str(out / "own.csv")),
        "nothing": op("export_baked", usd=False),
        "no_such_action": op("export_baked", action="Nope"),
        "csv_suffix": op("export_baked", frames_csv=str(out / "frames.txt")),
    }
    s.tip_bone = "hand"  # another chain than the Bake's
    s.usd_path = str(out / "other_chain.usda")
    report["other_chain_op"] = [op("export_baked")["op"]]
    s.tip_bone = "claw"
    broken = baked.copy()  # a record edited by hand
    del broken["erik_bake"]["error"]
    s.usd_path = str(out / "broken.usda")
    report["broken_op"] = [op("export_baked", action=broken.name)["op"]]
    s.usd_path = ""
    report["refusals"]["no_usd_path"] = op("export_baked")
    s.usd_path = str(out / "x.txt")
    report["refusals"]["usd_suffix"] = op("export_baked")
    s.usd_path = str(out / "x.usda")
    s.use_scene_range, s.frame_start, s.frame_end = False, 5, 3
    report["refusals"]["empty_range"] = op("export_baked")
    s.use_scene_range = True
    arm.animation_data.action = None
    report["refusals"]["no_action"] = op("export_baked")
    (out / "report.json").write_text(json.dumps(report, default=float))


if __name__ == "__main__":  # pragma: no cover
    _child(sys.argv[1])
