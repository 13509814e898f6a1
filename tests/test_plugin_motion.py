"""Live, Bake and the filter report in headless Blender (bpy 5.0.1) on a user-made arm (issue 14).

Done-when item: "Live on a user-made arm with a non-symmetric end never reports converged
while rolled 180°; scrubbing forward with Live equals Bake frame by frame; Bake reports
the filter's deviation."

One Blender subprocess loads the add-on from ``plugin/`` and builds, with bpy only, a
5-bone arm no erik code made (bends, rolls, a rotated and moved object, one free IK axis
and IK limits per bone, mixed quaternion / Euler bones) whose tip bone ("claw") twists
about its own +Y within −40°…57°: it cannot roll half a turn, so its end is not
symmetric. The target object is keyed once per frame: first the claw's own orientation
along a joint path (Blender's evaluation of the arm), then the same orientations rolled
180° about the claw's +Y — targets whose closest pose is the claw rolled 180°. The child
scrubs Live forward frame by frame, bakes, and reports what Blender shows; the checks
here judge it with maths written apart from the add-on (the angle between two Blender
rotations, the deviation recomputed from the solved and filtered arrays, Blender's own
evaluation of the baked action).
"""

from __future__ import annotations

import json
import math
import pathlib
import re
import sys

import numpy as np
import pytest
from blender_session import CHAIN, build_arm, deg_between, requires_bpy, run_session

REPO = pathlib.Path(__file__).resolve().parents[1]
F = 24  # frames 1..F
ROLLED_FROM = 13  # frames ROLLED_FROM..F: the target is the claw's orientation rolled 180° about its +Y
PATH_START = [0.5, 0.2, -0.3, -0.2, 0.4]  # [rad] the joint path the targets come from
PATH_END = [0.3, 0.35, -0.15, -0.35, 0.3]  # ≤ 0.5°/frame per joint: a slow target the filter can follow
POSTURE_KEYS = {1: [0.4, 0.1, -0.2, -0.1, 0.3], F: [0.2, 0.3, -0.1, -0.3, 0.2]}  # the animator's keys
BACK_TO = 18  # the second scrub starts here after a jump backwards
SETTING_AT = 6  # a setting changes at this frame while Live is on
THRESHOLD = 0.04  # the panel's default (erik.Hyperparameters().threshold)


pytestmark = requires_bpy


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    out = tmp_path_factory.mktemp("blender_motion")
    data, data["stdout"] = run_session(__file__, out, NUMBA_DISABLE_JIT="1")
    return data


_deg = deg_between


def _rotate(q, v):
    """v (3,) rotated by the unit quaternion q (w, x, y, z): the matrix written out."""
    w, x, y, z = np.asarray(q, float) / np.linalg.norm(q)
    m = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    return m @ np.asarray(v, float)


#: Z ≤ threshold ⟺ the tip within 4 asin(threshold / √2) of the target (Z = √2 sin(φ/4), conventions §2)
MAX_CONVERGED_DEG = math.degrees(4 * math.asin(THRESHOLD / math.sqrt(2))) + 0.01  # + float32 matrices


# ----------------------------------------------------------------------------- converged, honestly


def _rolled(frame) -> bool:
    """The tip shown is rolled ≈ 180° from the target: aims agree (+Y within 30°), the whole
    rotation is more than 150° off (my maths on Blender's world matrices)."""
    aim = math.degrees(
        math.acos(np.clip(np.dot(_rotate(frame["tip"], (0, 1, 0)), _rotate(frame["target"], (0, 1, 0))), -1, 1))
    )
    return aim < 30.0 and _deg(frame["tip"], frame["target"]) > 150.0


def test_the_track_has_targets_only_a_half_turn_reaches(session):
    # the rolled frames are really the claw's orientations turned 180° about its +Y (Blender's numbers)
    for f in session["live"]:
        if f["frame"] >= ROLLED_FROM:
            assert abs(_deg(f["target"], session["unrolled"][str(f["frame"])]) - 180.0) < 0.01, f["frame"]
    # declared symmetric (a lamp head), the same track: frames "converged" with the claw rolled 180°
    # from its target — the case the declaration exists for, and which the default must never show
    sym = session["live_symmetric"]
    assert sum(1 for f in sym if f["converged"] and _rolled(f)) >= 3, [(f["frame"], f["message"]) for f in sym]


@pytest.mark.parametrize("run", ["live", "live_raw"])
def test_live_never_reports_converged_while_rolled_180(session, run):
    # with the default filter (the pose shown is filtered) and without (the pose shown is the solution)
    live = session[run]
    assert session["symmetric_default"] is False
    assert len(live) == F
    for f in live:
        seen = _deg(f["tip"], f["target"])
        if f["converged"]:
            assert seen <= MAX_CONVERGED_DEG, f  # converged: the claw shown is at the literal target
            assert "(converged)" in f["message"], f
        else:
            assert "(not converged)" in f["message"], f
        assert not (f["converged"] and _rolled(f)), f
    # the rolled targets are never met; the reachable ones are (most of them, the filter lagging at first)
    assert not any(f["converged"] for f in live if f["frame"] >= ROLLED_FROM)
    assert sum(f["converged"] for f in live if f["frame"] < ROLLED_FROM) >= 6


def test_bake_counts_the_rolled_frames_as_not_converged(session):
    b = session["bake"]
    assert re.search(r"; (\d+) frames did not converge", b["message"])
    n = int(re.search(r"; (\d+) frames did not converge", b["message"]).group(1))
    assert n >= F - ROLLED_FROM + 1  # every rolled frame at least


def test_solve_now_is_honest_too(session):
    s = session["solve_now"]
    assert s["op"] == ["FINISHED"]
    assert "(not converged)" in s["message"] and _deg(s["tip"], s["target"]) > 10.0


# ----------------------------------------------------------------------------- Live = Bake


def test_scrubbing_forward_with_live_equals_bake(session):
    live, bake = session["live"], session["bake"]
    assert [f["frame"] for f in live] == bake["frames"] == list(range(1, F + 1))
    solved = np.array([f["solved"] for f in live])
    shown = np.array([f["shown"] for f in live])
    assert np.array_equal(solved, np.array(bake["raw"])), np.abs(solved - np.array(bake["raw"])).max()
    assert np.array_equal(shown, np.array(bake["angles"])), np.abs(shown - np.array(bake["angles"])).max()
    # the bone rotations Blender holds: Live's written pose vs the baked action evaluated by Blender
    worst = max(_deg(a, b) for f in range(F) for a, b in zip(live[f]["bones"], bake["action_bones"][f], strict=True))
    assert worst < 1e-3, worst  # [deg]: float32 channels (Euler bones go through an Euler conversion)
    assert session["live_vs_bake_max_rad"] == 0.0


def test_a_jump_backwards_starts_a_new_take_like_a_bake_from_there(session):
    j = session["jump"]
    assert j["frames"] == list(range(BACK_TO, F + 1))
    assert np.array_equal(np.array(j["live_shown"]), np.array(j["bake_angles"]))
    assert np.array_equal(np.array(j["live_solved"]), np.array(j["bake_raw"]))


def test_a_changed_setting_starts_a_new_take(session):
    j = session["setting"]
    assert np.array_equal(np.array(j["live_shown"]), np.array(j["bake_angles"]))


def test_the_robot_gets_the_solutions_not_a_second_filter(session):
    # what Live handed the robot link per frame is the solver's solution (the bridge filters it)
    live = session["live"]
    sent = np.array(session["robot_submitted"])
    assert sent.shape == (F, len(CHAIN))
    assert np.array_equal(sent, np.array([f["solved"] for f in live]))
    assert not np.array_equal(sent, np.array([f["shown"] for f in live]))  # the filter did move the shown pose


# ----------------------------------------------------------------------------- the filter's report


def test_bake_reports_the_filters_deviation(session):
    b = session["bake"]
    raw, filt = np.array(b["raw"]), np.array(b["angles"])
    dev = np.degrees(np.abs(filt - raw).max(axis=1))  # per frame, the largest joint difference [deg]
    msg = b["message"]
    m = re.search(
        r"motion filter 'Fast Smooth': filtered poses deviate from the solutions by ([\d.]+)° mean, ([\d.]+)° max; "
        r"(\d+) of (\d+) filtered frames exceed the error threshold 0\.04",
        msg,
    )
    assert m, msg
    assert float(m.group(1)) == pytest.approx(dev.mean(), abs=0.006)
    assert float(m.group(2)) == pytest.approx(dev.max(), abs=0.006)
    assert b["deviation_mean_deg"] == pytest.approx(dev.mean(), abs=1e-9)
    assert b["deviation_max_deg"] == pytest.approx(dev.max(), abs=1e-9)
    assert int(m.group(4)) == F and int(m.group(3)) == len(b["frames_over"]) > 0
    listed = re.search(r"\(frames ([\d, …()a-z]+)\)$", msg)
    assert listed and listed.group(1).startswith(", ".join(str(f) for f in b["frames_over"][:3])), msg
    # the operator's own report (Blender prints reports of a background session) carries the same line
    assert msg in session["stdout"]
    # the panel shows it (the Bake sub-panel draws the stored summary)
    labels = " | ".join(session["panel_labels"])
    assert (
        "filter Fast Smooth: filtered poses" in labels
        and f"{len(b['frames_over'])} filtered frames over 0.04" in labels
    )


def test_export_reports_the_filters_deviation_too(session):
    assert session["export_op"] == ["FINISHED"]
    b = session["bake"]
    line = re.search(r"wrote \S+track\.csv; (motion filter 'Fast Smooth': [^\n]+)", session["stdout"])
    assert line, session["stdout"][-2000:]
    assert b["message"].endswith(line.group(1))  # the same range, the same filter: the same figures


def test_the_frames_listed_over_the_threshold_are_the_far_ones(session):
    # judged on Blender's evaluation of the baked action: a frame whose claw is farther from the target
    # than the threshold allows (w_o · Z alone exceeds it) must be listed; a listed frame is not converged
    b = session["bake"]
    over = set(b["frames_over"])
    for f, (tip, target) in enumerate(zip(b["action_tips"], b["targets"], strict=True), start=1):
        if _deg(tip, target) > MAX_CONVERGED_DEG + 0.05:
            assert f in over, (f, _deg(tip, target))
    assert over >= set(range(ROLLED_FROM, F + 1))


def test_no_filter_keys_the_solutions_and_says_so(session):
    n = session["bake_unfiltered"]
    assert n["message"].endswith("; no motion filter (the solutions are keyed)"), n["message"]
    assert np.array_equal(np.array(n["angles"]), np.array(n["raw"]))
    assert np.array_equal(np.array(n["raw"]), np.array(session["bake"]["raw"]))  # the filter never steers the solve


# ----------------------------------------------------------------------------- child


def _child(out: str) -> None:  # pragma: no cover - runs inside the Blender subprocess
    out = pathlib.Path(out)
    import bpy
    import mathutils

    bpy.ops.wm.read_factory_settings(use_empty=True)
    sys.path.insert(0, str(REPO / "plugin"))
    import erik_blender

    erik_blender.register()
    from erik_blender import live, motion, robot_link, ui
    from erik_blender.state import STATE

    report: dict = {}
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, F
    scene.render.fps, scene.render.fps_base = 24, 1.0

    # --- the arm (tests/blender_session.py)
    arm, set_angles = build_arm(scene)

    def tip_world():
        bpy.context.view_layer.update()
        return list((arm.matrix_world @ arm.pose.bones["claw"].matrix).to_quaternion().normalized())

    def bone_rotations():
        out = []
        for name in CHAIN:
            pb = arm.pose.bones[name]
            q = pb.rotation_quaternion if pb.rotation_mode == "QUATERNION" else pb.rotation_euler.to_quaternion()
            out.append(list(q))
        return out

    # --- the target track: the claw's own orientations along a joint path, then those rolled 180° about
    # the claw's +Y (world: q · (Y, π)), keyed once per frame on an empty
    target = bpy.data.objects.new("Target", None)
    scene.collection.objects.link(target)
    target.rotation_mode = "QUATERNION"
    target.location = (2.0, 1.0, 3.0)
    unrolled = {}
    for f in range(1, F + 1):
        u = (f - 1) / (F - 1)
        set_angles([a + (b - a) * u for a, b in zip(PATH_START, PATH_END, strict=True)])
        q = mathutils.Quaternion(tip_world())
        unrolled[f] = list(q)
        if f >= ROLLED_FROM:
            q = q @ mathutils.Quaternion((0.0, 1.0, 0.0), math.pi)
        target.rotation_quaternion = q
        target.keyframe_insert("rotation_quaternion", frame=f)
    report["unrolled"] = unrolled
    # --- the animator's keyed posture (two keys)
    for f, angles in POSTURE_KEYS.items():
        set_angles(angles)
        for name in CHAIN:
            pb = arm.pose.bones[name]
            pb.keyframe_insert("rotation_quaternion" if pb.rotation_mode == "QUATERNION" else "rotation_euler", frame=f)

    s = scene.erik_ik
    report["symmetric_default"] = bool(s.symmetric_endpoint)
    s.armature, s.root_bone, s.tip_bone, s.target = arm, "upper.arm", "claw", target
    s.posture_source = "ACTION"
    assert s.filter_preset == "Fast Smooth"

    submitted: list = []
    real_submit = robot_link.submit

    def spy(names, angles):
        submitted.append([float(a) for a in angles])
        real_submit(names, angles)

    robot_link.submit = spy
    live.robot_link.submit = spy

    def scrub(first, last):
        rows = []
        scene.frame_set(first)
        if not s.live:
            s.live = True  # solves the current frame at once
        else:
            live.update(scene, bpy.context.evaluated_depsgraph_get(), force=True)
        for f in range(first, last + 1):
            if f > first:
                scene.frame_set(f)
            fr = STATE.last_frame_result
            rows.append(
                {
                    "frame": f,
                    "solved": [float(v) for v in fr.angles],
                    "shown": [float(v) for v in fr.output],
                    "converged": bool(STATE.last_converged),
                    "message": STATE.message,
                    "tip": tip_world(),
                    "target": list(target.matrix_world.to_quaternion().normalized()),
                    "bones": bone_rotations(),
                }
            )
        return rows

    # --- Live, scrubbed forward frame by frame from the first frame (symmetric end-point off)
    report["live"] = scrub(1, F)
    report["robot_submitted"] = submitted[-F:]

    # --- a jump backwards: a new take from there
    jump = scrub(BACK_TO, F)
    s.live = False
    sol = motion.solve_range(bpy.context, s, BACK_TO, F)
    report["jump"] = {
        "frames": [r["frame"] for r in jump],
        "live_shown": [r["shown"] for r in jump],
        "live_solved": [r["solved"] for r in jump],
        "bake_angles": sol.angles_rad.tolist(),
        "bake_raw": sol.raw_angles_rad.tolist(),
    }

    # --- a setting changed while Live is on: a new take from that frame (here: a new threshold)
    s.live = True
    scrub(1, SETTING_AT)
    s.threshold = 0.05
    changed = scrub(SETTING_AT, F)
    s.live = False
    sol = motion.solve_range(bpy.context, s, SETTING_AT, F)
    report["setting"] = {
        "live_shown": [r["shown"] for r in changed],
        "bake_angles": sol.angles_rad.tolist(),
    }
    s.threshold = THRESHOLD

    # --- Export (robot CSV only): its report carries the filter's line too
    s.csv_path = str(out / "track.csv")
    report["export_op"] = sorted(bpy.ops.erik.export(usd=False, csv=True))

    # --- Solve Now on a rolled frame
    scene.frame_set(F)
    op = sorted(bpy.ops.erik.solve_now())
    report["solve_now"] = {
        "op": op,
        "message": STATE.message,
        "tip": tip_world(),
        "target": list(target.matrix_world.to_quaternion().normalized()),
    }

    # --- Bake (the operator), then Blender's evaluation of the baked action
    source = arm.animation_data.action
    before = set(bpy.data.actions)
    assert bpy.ops.erik.bake() == {"FINISHED"}
    baked = next(a for a in bpy.data.actions if a not in before)
    summary = STATE.bake
    sol = motion.solve_range(bpy.context, s, 1, F)  # the same call Bake made (for its arrays)
    report["live_vs_bake_max_rad"] = float(
        max(
            np.abs(np.array([r["shown"] for r in report["live"]]) - sol.angles_rad).max(),
            np.abs(np.array([r["solved"] for r in report["live"]]) - sol.raw_angles_rad).max(),
        )
    )
    # the panel's Bake sub-panel draws the stored report
    labels: list = []

    class _Layout:
        def label(self, text="", **kw):
            labels.append(text)
            return self

        def __getattr__(self, name):
            return lambda *a, **k: self

    ui.ERIK_PT_bake.draw(type("P", (), {"layout": _Layout()})(), bpy.context)
    report["panel_labels"] = labels
    ad = arm.animation_data
    ad.action = baked
    ad.action_slot = baked.slots[0]
    action_bones, action_tips, targets = [], [], []
    for f in range(1, F + 1):
        scene.frame_set(f)
        action_bones.append(bone_rotations())
        action_tips.append(tip_world())
        targets.append(list(target.matrix_world.to_quaternion().normalized()))
    ad.action = source
    report["bake"] = {
        "message": summary.message,
        "frames": sol.frames.tolist(),
        "angles": sol.angles_rad.tolist(),
        "raw": sol.raw_angles_rad.tolist(),
        "deviation_mean_deg": summary.deviation_mean_deg,
        "deviation_max_deg": summary.deviation_max_deg,
        "frames_over": list(summary.frames_over),
        "action_bones": action_bones,
        "action_tips": action_tips,
        "targets": targets,
    }

    # --- Bake without a filter
    s.filter_preset = "NONE"
    assert bpy.ops.erik.bake() == {"FINISHED"}
    sol = motion.solve_range(bpy.context, s, 1, F)
    report["bake_unfiltered"] = {
        "message": STATE.bake.message,
        "angles": sol.angles_rad.tolist(),
        "raw": sol.raw_angles_rad.tolist(),
    }

    # --- Live without the filter (the pose shown is the solution): off, then declared symmetric (a lamp
    # head), where the half-turn counts as reached
    s.filter_preset = "NONE"
    report["live_raw"] = scrub(1, F)
    s.live = False
    s.symmetric_endpoint = True
    report["live_symmetric"] = scrub(1, F)
    s.live = False
    s.symmetric_endpoint = False
    s.filter_preset = "Fast Smooth"
    (out / "report.json").write_text(json.dumps(report, default=float))


if __name__ == "__main__":  # pragma: no cover
    _child(sys.argv[1])
