"""Robot calibration files: the TOML reader (the format: erik.robot.calibration, docs/robot.md).

``load_calibration(path)`` / ``parse_calibration(text)`` read the ``[robot]`` table and the
``[[joint]]`` tables, convert the file's degrees to radians, and judge every value with the
rules of erik.robot.calibration_checks in the file's keys (``min_deg``), so a file and a
constructor (``JointCalibration``, ``Calibration``) are refused alike. Unknown keys are
refused too: a typo must not silently drop a limit.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Callable, Mapping
from typing import Any, NoReturn

from ..errors import CalibrationError
from .calibration import Calibration, JointCalibration
from .calibration_checks import FILE_KEYS, joint_problem, robot_problem

__all__ = ["load_calibration", "parse_calibration"]

_JOINT_KEYS = {
    "name",
    "channel",
    "min_deg",
    "max_deg",
    "direction",
    "zero_offset_deg",
    "pulse_min",
    "pulse_max",
    "range_deg",
    "units_per_rad",
    "center",
    "device_min",
    "device_max",
    "rest_deg",
    "max_velocity_deg_s",
    "max_acceleration_deg_s2",
    "max_jerk_deg_s3",
}
_ROBOT_KEYS = {"name", "baudrate", "dynamixel_address", "dynamixel_bytes", "maestro_multi", "rig_zero"}

#: Raises CalibrationError with the file name in front of the message.
_Fail = Callable[[str], NoReturn]


def load_calibration(path: str | os.PathLike[str]) -> Calibration:
    """Load and validate a calibration TOML file.

    Raises:
        CalibrationError: naming the file, the joint and the key that is wrong.
        OSError: the file cannot be read.
    """
    path = os.fspath(path)
    with open(path, "rb") as fh:
        data = fh.read()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise CalibrationError(f"{path}: not UTF-8 text ({exc})") from None
    return parse_calibration(text, source=path)


def parse_calibration(text: str, source: str = "") -> Calibration:
    """Parse calibration TOML text (see the module docstring for the format).

    Raises:
        CalibrationError: naming ``source`` (or "calibration"), the joint and the file's key.
    """
    where = source or "calibration"
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CalibrationError(f"{where}: not valid TOML: {exc}") from None

    def fail(msg: str) -> NoReturn:
        raise CalibrationError(f"{where}: {msg}")

    unknown_top = set(doc) - {"robot", "joint"}
    if unknown_top:
        fail(f"unknown table(s) {', '.join(sorted(unknown_top))}; expected [robot] and [[joint]]")
    robot = doc.get("robot", {})
    if not isinstance(robot, dict):
        fail("[robot] must be a table")
    extra = set(robot) - _ROBOT_KEYS
    if extra:
        fail(f"[robot]: unknown key(s) {', '.join(sorted(extra))}; known: {', '.join(sorted(_ROBOT_KEYS))}")
    settings = (
        robot.get("name", "robot"),
        robot.get("baudrate", 115200),
        robot.get("dynamixel_address", 116),
        robot.get("dynamixel_bytes", 4),
        robot.get("maestro_multi", True),
    )
    rig_zero = robot.get("rig_zero")
    problem = robot_problem(*settings, rig_zero)  # the rule Calibration applies, checked before the joints
    if problem is not None:
        fail(problem)

    joints_raw = doc.get("joint")
    if not isinstance(joints_raw, list) or not joints_raw:
        fail("no [[joint]] entries")
    joints = tuple(_joint(entry, i, fail) for i, entry in enumerate(joints_raw))
    # duplicate names and channels: Calibration's own check, with this file's name in front
    return Calibration(joints, *settings, source=source, rig_zero=rig_zero)


def _num(entry: Mapping[str, Any], key: str, fail: _Fail, label: str, default: float | None = None) -> float:
    if key not in entry:
        if default is None:
            fail(f"{label}: missing key {key!r}")
        return float(default)
    v = entry[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        fail(f"{label}: key {key!r} must be a finite number, got {v!r}")
    return float(v)


def _joint(entry: object, i: int, fail: _Fail) -> JointCalibration:
    """One ``[[joint]]`` table: keys read and converted here, judged by ``joint_problem`` (FILE_KEYS)."""
    if not isinstance(entry, dict):
        fail(f"joint #{i + 1}: must be a table")
    name = entry.get("name")
    if not isinstance(name, str) or not name.strip():
        fail(f"joint #{i + 1}: key 'name' must be a non-empty string, got {name!r}")
    label = f"joint {name!r}"
    extra = set(entry) - _JOINT_KEYS
    if extra:
        fail(f"{label}: unknown key(s) {', '.join(sorted(extra))}; known: {', '.join(sorted(_JOINT_KEYS))}")
    if "channel" not in entry:
        fail(f"{label}: missing key 'channel'")
    lo_deg = _num(entry, "min_deg", fail, label)
    hi_deg = _num(entry, "max_deg", fail, label)
    zero = math.radians(_num(entry, "zero_offset_deg", fail, label, 0.0))

    has_pulse = any(k in entry for k in ("pulse_min", "pulse_max", "range_deg"))
    has_scale = any(k in entry for k in ("units_per_rad", "center"))
    if has_pulse and has_scale:
        fail(f"{label}: give either pulse_min/pulse_max/range_deg or units_per_rad/center, not both")
    if has_pulse:
        p0 = _num(entry, "pulse_min", fail, label)
        p1 = _num(entry, "pulse_max", fail, label)
        rng = _num(entry, "range_deg", fail, label)
        if not p0 < p1:
            fail(f"{label}: key 'pulse_max' ({p1}) must be greater than 'pulse_min' ({p0})")
        if not 0.0 < rng <= 3600.0:
            fail(f"{label}: key 'range_deg' must be in (0, 3600], got {rng}")
        center = 0.5 * (p0 + p1)
        upr = (p1 - p0) / math.radians(rng)
        dmin_default: float | None = p0
        dmax_default: float | None = p1
    elif has_scale:
        upr = _num(entry, "units_per_rad", fail, label)
        center = _num(entry, "center", fail, label)
        dmin_default = dmax_default = None
    else:
        fail(f"{label}: missing the servo map: pulse_min/pulse_max/range_deg or units_per_rad/center")
    # default rest: 0, or the nearer limit if 0 is outside
    rest_deg = _num(entry, "rest_deg", fail, label, min(max(0.0, lo_deg), hi_deg))
    caps = {
        attr: math.radians(_num(entry, key, fail, label)) if key in entry else None
        for attr, key in (
            ("max_velocity", "max_velocity_deg_s"),
            ("max_acceleration", "max_acceleration_deg_s2"),
            ("max_jerk", "max_jerk_deg_s3"),
        )
    }
    values: dict[str, Any] = {
        "name": name.strip(),
        "channel": entry["channel"],
        "lower_rad": math.radians(lo_deg),
        "upper_rad": math.radians(hi_deg),
        "direction": entry.get("direction", 1),
        "zero_offset_rad": zero,
        "center": center,
        "units_per_rad": upr,
        "device_min": _num(entry, "device_min", fail, label, dmin_default),
        "device_max": _num(entry, "device_max", fail, label, dmax_default),
        "rest_rad": math.radians(rest_deg),
        **caps,
    }
    problem = joint_problem(values, FILE_KEYS)  # the rule JointCalibration applies, in the file's keys
    if problem is not None:
        fail(problem)
    return JointCalibration(**values)
