"""Robot preview: stream Live solutions through ``erik.robot``'s serial Bridge.

The Bridge owns a background thread that sends one frame per output tick (motion
filter, joint and servo limits applied there, docs/robot.md); Blender's main thread
only hands it the newest solution (``submit`` never blocks). A timer polls the
bridge's health: a lost port shows a message in the panel and stops streaming; every
stop runs on a helper thread, so Blender never waits for the robot.

What the bridge gets is what Live *solves* — the ``erik.sequence.Stepper``'s solution of
the frame, not the pose the panel's motion filter shows — because the bridge runs its own
output filter at the robot's rate (issue 14 item 2): one filter before the servos, never
two stacked (docs/blender.md, "Robot preview").

Angles [rad]; joints are matched to the calibration by bone name.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import bpy

from erik._types import FloatArray
from erik.errors import CalibrationError, ErikError, HardwareError

if TYPE_CHECKING:  # erik.robot loads only when a robot is used (it needs pyserial)
    from erik.robot import Bridge, Calibration

_POLL_S = 0.25
_NO_PORT = "choose the robot's serial port in the ERIK panel"
_NO_CALIBRATION = "choose the robot's calibration file in the ERIK panel (docs/robot.md)"

#: (port, protocol, calibration path, rate [Hz], chain bone names)
_Config = tuple[str, str, str, float, tuple[str, ...]]


class _Link:
    def __init__(self) -> None:
        self.bridge: Bridge | None = None
        self.config: _Config | None = None
        self.calibration: Calibration | None = None
        self.message = ""
        self.failed = False
        self.frames = 0  # frames the current bridge sent (counted on its thread)
        self.stopper: threading.Thread | None = None


LINK = _Link()


def protocols() -> list[str]:
    """Protocol names ``erik.robot`` offers (empty if it is unavailable)."""
    try:
        from erik.robot import PROTOCOL_NAMES
    except ImportError:
        return []
    return list(PROTOCOL_NAMES)


def connected() -> bool:
    return LINK.config is not None


def streaming() -> bool:
    return LINK.bridge is not None


def failed() -> bool:
    return LINK.failed


def status() -> str:
    return LINK.message


def _count_frame(*_args: object) -> None:
    LINK.frames += 1


def _stop_async(bridge: Bridge | None, rest: bool) -> None:
    """Stop a bridge on a helper thread (``stop(rest=True)`` waits for the rest pose)."""
    if bridge is None:
        return

    def run() -> None:
        try:
            bridge.stop(rest=rest)
        except (ErikError, OSError, ValueError, RuntimeError):
            pass

    t = threading.Thread(target=run, name="erik-blender-robot-stop", daemon=True)
    t.start()
    LINK.stopper = t


def _start_bridge(config: _Config, calibration: Calibration) -> Bridge:
    from erik import robot

    port, protocol, _calib, rate, _names = config
    LINK.frames = 0
    bridge = robot.Bridge(calibration, protocol, port, rate_hz=rate, on_frame=_count_frame)
    bridge.start()
    return bridge


def connect_problem(settings: Any) -> str:
    """What the panel lacks for ``connect`` (port, calibration file), or "" (for ``poll()``)."""
    if not settings.robot_port:
        return _NO_PORT
    if not settings.robot_calibration:
        return _NO_CALIBRATION
    return ""


def connect(settings: Any, joint_names: Sequence[str]) -> None:
    """Load the calibration and open the port (raises ErikError/OSError with a readable message)."""
    from erik import robot

    disconnect()
    if not settings.robot_port:
        raise HardwareError(_NO_PORT)
    if not settings.robot_calibration:
        raise CalibrationError(_NO_CALIBRATION)
    calib = bpy.path.abspath(settings.robot_calibration)
    if not os.path.exists(calib):
        raise CalibrationError(f"calibration file not found: {calib}")
    cal = robot.load_calibration(calib)
    missing = [n for n in cal.joint_names if n not in joint_names]
    if missing:
        raise CalibrationError(
            f"{calib}: calibrated joint(s) {', '.join(missing)} are not bones of the chain ({', '.join(joint_names)})"
        )
    LINK.config = config = (
        settings.robot_port,
        settings.robot_protocol,
        calib,
        float(settings.robot_rate_hz),
        tuple(joint_names),
    )
    LINK.calibration = cal
    LINK.failed = False
    try:
        LINK.bridge = _start_bridge(config, cal)
    except BaseException:
        LINK.config = LINK.calibration = None
        raise
    LINK.message = f"streaming to {settings.robot_port} at {settings.robot_rate_hz:g} Hz"
    if not bpy.app.timers.is_registered(_poll):
        bpy.app.timers.register(_poll, first_interval=_POLL_S, persistent=True)


def submit(names: Sequence[str], angles_rad: Sequence[float] | FloatArray) -> None:
    """Hand the newest Live solution (n,) [rad] — unfiltered: the bridge filters — to the bridge
    (no-op when not connected)."""
    config, cal = LINK.config, LINK.calibration  # set and cleared together by connect / disconnect
    if config is None or cal is None or LINK.failed:
        return
    if tuple(names) != config[4]:
        LINK.message = "robot: the chain changed since Connect; press Connect again"
        return
    try:
        if LINK.bridge is None:  # Live was off: streaming resumes
            LINK.bridge = _start_bridge(config, cal)
            LINK.message = f"streaming to {config[0]} at {config[3]:g} Hz"
        by_name = {n: float(a) for n, a in zip(names, angles_rad, strict=False)}
        LINK.bridge.submit({n: by_name[n] for n in cal.joint_names})
    except (ErikError, OSError, ValueError) as exc:
        _fail(f"robot stopped: {exc}")


def pause() -> None:
    """Stop streaming (Live off); the robot holds its last pose, the connection settings stay."""
    bridge, LINK.bridge = LINK.bridge, None
    _stop_async(bridge, rest=False)
    if LINK.config is not None and not LINK.failed:
        LINK.message = "connected, not streaming (Live is off)"


def disconnect() -> None:
    """Stop streaming (the robot eases to its rest pose) and forget the port."""
    bridge, LINK.bridge = LINK.bridge, None
    _stop_async(bridge, rest=True)
    LINK.config = LINK.calibration = None
    LINK.failed = False
    LINK.message = ""
    if bpy.app.timers.is_registered(_poll):
        bpy.app.timers.unregister(_poll)


def _fail(message: str) -> None:
    LINK.failed = True
    LINK.message = message
    bridge, LINK.bridge = LINK.bridge, None
    _stop_async(bridge, rest=False)


def poll() -> None:
    """Check the bridge: a lost port or a dead output thread stops streaming with a message."""
    bridge, config = LINK.bridge, LINK.config  # a bridge runs only while connected (config set)
    if bridge is None or config is None:
        return
    err = bridge.error
    stats = bridge.stats
    if err is not None:
        _fail(f"robot stopped: {err}")
    elif stats.write_errors or not stats.connected:
        _fail(f"lost the robot port {config[0]}: streaming stopped (check the cable, then press Connect)")
    else:
        return
    try:
        for window in bpy.context.window_manager.windows:
            for area in window.screen.areas:
                area.tag_redraw()
    except AttributeError:
        pass


def _poll() -> float | None:
    if LINK.config is None:
        return None
    poll()
    return _POLL_S


def shutdown() -> None:
    disconnect()
