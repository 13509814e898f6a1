"""Live solving: on a frame change or a target move, step the sequence and write the pose.

Two handlers (``frame_change_post``, ``depsgraph_update_post``) call ``update``. Live is
an ``erik.sequence.Stepper`` (issue 14 item 2, docs/motion.md) with the panel's solver
and motion filter — the same loop Bake runs over a range (``motion.solve_range`` →
``erik.sequence.solve_sequence``), so scrubbing forward frame by frame shows Bake's
poses. Jumping backwards, changing a setting or the chain, or toggling Live starts a new
take (a cold solve, the filter at rest). The posture is always evaluated from the
action's F-Curves at the frame (never from the pose bones, which hold our own output),
and a solve runs only when the frame or the solver's input (τ, Ψ) changed, so the
depsgraph update that our own write causes does not trigger another solve.

The memory between updates (stepper, last input, message) is ``state.STATE``
(``live.STATE`` is the same object).
"""

from __future__ import annotations

import time
from typing import Any

import bpy
import numpy as np

from erik.errors import ErikError
from erik.result import Result
from erik.sequence import FilterSpec, Stepper

from . import engine, motion, rig, robot_link
from .state import STATE, new_take

__all__ = ["STATE", "new_take", "on_live_toggled", "register", "restore_keyed_pose", "unregister", "update"]


def _settings(scene: bpy.types.Scene) -> Any:
    return getattr(scene, "erik_ik", None)


def _tag_redraw() -> None:
    wm = getattr(bpy.context, "window_manager", None)
    for window in getattr(wm, "windows", []) or []:
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                area.tag_redraw()


def _stepper(su: engine.Setup, spec: FilterSpec | None, frame: int, key: tuple[Any, ...]) -> Stepper:
    """Live's stepper for this update, reset where a new take starts (docs/blender.md).

    A new stepper (cold, filter at rest) when there is none or the solver or filter
    changed; ``reset()`` (cold) when the frame went backwards — so scrubbing forward from
    any frame gives a Bake starting there; on the same frame with a new input (the target
    dragged) ``reset(previous)``: warm from the shown solution, the filter restarting at
    the new solution. A later frame steps on (the warm start and the filter carry over).
    """
    st = STATE.stepper
    if st is None or st.solver is not su.solver or st.filter != spec:
        STATE.stepper = st = Stepper(su.solver, spec)
    elif STATE.last_frame is not None and frame < STATE.last_frame:
        st.reset()
    elif frame == STATE.last_frame and key != STATE.last_input:
        st.reset(st.previous)
    return st


def update(scene: bpy.types.Scene, depsgraph: bpy.types.Depsgraph | None = None, force: bool = False) -> Result | None:
    """Step Live's stepper on the current frame if Live is on and the input changed.

    Returns the frame's ``erik.Result`` (the solution; ``STATE.last_frame_result`` holds
    the whole ``FrameResult``, the filtered pose shown included), or None. ``force``
    writes the shown pose again when nothing changed (a frame change re-evaluates the
    action onto the pose bones).
    """
    s = _settings(scene)
    if s is None or not s.live or STATE.suspended or STATE.busy:
        return None
    STATE.busy = True
    try:
        su = engine.setup(s)
        spec = motion.filter_spec(s, scene)
        frame = int(scene.frame_current)
        problem = engine.frame_problem(s, su, depsgraph, float(frame))
        key = (tuple(np.round(problem.target_wxyz, 12)), tuple(np.round(problem.posture_rad, 12)))
        st = STATE.stepper
        same = (
            st is not None
            and st.solver is su.solver
            and st.filter == spec
            and frame == STATE.last_frame
            and key == STATE.last_input
            and STATE.last_frame_result is not None
        )
        if same:
            if force:
                engine.apply(su, STATE.last_frame_result.output)
            return None
        stepper = _stepper(su, spec, frame, key)
        t0 = time.perf_counter()
        fr = stepper.step(problem.target_wxyz, problem.posture_rad)
        STATE.rate.add(time.perf_counter() - t0)
        engine.apply(su, fr.output)
        result = fr.result
        STATE.last_input = key
        STATE.last_frame = frame
        STATE.last_frame_result = fr
        STATE.previous = np.array(result.angles)
        STATE.last_result = result
        STATE.solves += 1
        honest = motion.honest_converged(su, result, problem.target_wxyz, problem.posture_rad)
        STATE.last_converged = motion.shown_converged(honest, fr)  # of the pose shown (filtered or not)
        note = "" if problem.has_action or s.posture_source != "ACTION" else " (no action: rest pose used as posture)"
        STATE.message = motion.status_line(honest, fr, result, note)
        # the robot gets the solution: the bridge runs its own output filter (docs/robot.md), never a second one
        robot_link.submit(su.names, result.angles)
        return result
    except (ErikError, ValueError, OSError) as exc:
        STATE.message = f"ERIK: {exc}"
        new_take()
        return None
    finally:
        STATE.busy = False
        _tag_redraw()


def restore_keyed_pose(scene: bpy.types.Scene) -> None:
    """Write the animator's keyed pose back to the pose bones (Live turned off)."""
    s = _settings(scene)
    try:
        su = engine.setup(s)
    except (ErikError, ValueError):
        return
    basis, has_action = rig.keyed_basis(su.arm, su.names, float(scene.frame_current))
    if has_action:
        rig.write_basis(su.arm, su.names, basis)


def on_live_toggled(settings: Any, context: bpy.types.Context) -> None:
    """Update callback of the Live property: each toggle starts a new take."""
    new_take()
    STATE.previous = None
    scene = context.scene
    if settings.live:
        update(scene, context.evaluated_depsgraph_get(), force=True)
    else:
        robot_link.pause()
        restore_keyed_pose(scene)
        STATE.message = "Live off"


@bpy.app.handlers.persistent
def _on_frame_change(scene: bpy.types.Scene, depsgraph: bpy.types.Depsgraph | None = None) -> None:
    # a frame change re-evaluates the action onto the pose bones: always write again
    update(scene, depsgraph, force=True)


@bpy.app.handlers.persistent
def _on_depsgraph_update(scene: bpy.types.Scene, depsgraph: bpy.types.Depsgraph | None = None) -> None:
    s = _settings(scene)
    if s is None or not s.live or STATE.suspended:
        return
    update(scene, depsgraph)


@bpy.app.handlers.persistent
def _on_load_post(*_args: object) -> None:
    STATE.reset()
    robot_link.disconnect()


HANDLERS = (
    (bpy.app.handlers.frame_change_post, _on_frame_change),
    (bpy.app.handlers.depsgraph_update_post, _on_depsgraph_update),
    (bpy.app.handlers.load_post, _on_load_post),
)


def register() -> None:
    STATE.reset()
    for lst, fn in HANDLERS:
        if fn not in lst:
            lst.append(fn)


def unregister() -> None:
    for lst, fn in HANDLERS:
        while fn in lst:
            lst.remove(fn)
    STATE.reset()
