"""The rules every robot calibration obeys — one set, for TOML files and constructors alike.

``JointCalibration`` and ``Calibration`` (erik.robot.calibration) call these from their
``__post_init__``, and the TOML reader calls the same functions before it builds them, so
a file and a constructor are refused for the same reasons. A problem comes back as one
readable line naming the joint and the key; ``KeyStyle`` decides how keys and values are
shown: the file's names in degrees (``min_deg``) or the dataclass's in radians
(``lower_rad``). The functions work on plain values, so this module imports nothing of
erik.robot (no import cycle with erik.robot.calibration).

What is refused, and why (docs/robot.md, "Calibration file"):

- joint limits that are not ``min < max``, a rest pose outside them, a direction other
  than ±1, a non-positive scale or speed cap, a non-finite number;
- servo limits that are reversed or empty (``device_min >= device_max``), or negative;
- a servo range that does not overlap what the joint's range maps to: every command
  would be pinned at one servo limit;
- two joints with one name, or one channel (two Set Target commands for one Maestro
  channel, one Dynamixel ID twice in a Sync Write);
- a ``rig_zero`` that is not the 12 hex digits of a rig's zero (erik.robot.calibration_zero);
- for the Maestro, a pulse below ``MAESTRO_MIN_PULSE_US``: a target of 0 tells the
  Maestro to stop sending pulses (the servo goes limp), and 64 µs is the shortest pulse
  it generates (Pololu Maestro user's guide, channel settings and §9).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping, Sequence
from typing import Any, TypeGuard

__all__ = [
    "ATTRIBUTE_KEYS",
    "FILE_KEYS",
    "MAESTRO_MIN_PULSE_US",
    "MAX_CHANNEL",
    "KeyStyle",
    "duplicate_problem",
    "joint_problem",
    "protocol_problem",
    "robot_problem",
]

#: The shortest servo pulse a Pololu Maestro generates [µs]; a target of 0 means "no pulses".
MAESTRO_MIN_PULSE_US = 64.0
#: Highest channel / servo ID (Dynamixel Protocol 2.0 IDs are 0…252; 253+ are reserved).
MAX_CHANNEL = 252

_FLOATS = (
    "lower_rad",
    "upper_rad",
    "zero_offset_rad",
    "center",
    "units_per_rad",
    "device_min",
    "device_max",
    "rest_rad",
)
_CAPS = ("max_velocity", "max_acceleration", "max_jerk")


@dataclasses.dataclass(frozen=True)
class KeyStyle:
    """How problems name a joint's keys and show their values.

    Attributes:
        names: Attribute name → key shown (absent: the attribute's own name).
        scales: Attribute name → factor applied to a value before it is shown (absent: 1).
    """

    names: Mapping[str, str] = dataclasses.field(default_factory=dict)
    scales: Mapping[str, float] = dataclasses.field(default_factory=dict)

    def key(self, attr: str) -> str:
        """The key that holds attribute ``attr``."""
        return self.names.get(attr, attr)

    def show(self, attr: str, value: float) -> str:
        """``value`` of attribute ``attr`` as the user wrote it (10 significant digits)."""
        return f"{value * self.scales.get(attr, 1.0):.10g}"


_DEG = 180.0 / math.pi
#: The dataclass's own names and units (radians).
ATTRIBUTE_KEYS = KeyStyle()
#: The TOML file's names and units (degrees; docs/robot.md).
FILE_KEYS = KeyStyle(
    names={
        "lower_rad": "min_deg",
        "upper_rad": "max_deg",
        "rest_rad": "rest_deg",
        "zero_offset_rad": "zero_offset_deg",
        "max_velocity": "max_velocity_deg_s",
        "max_acceleration": "max_acceleration_deg_s2",
        "max_jerk": "max_jerk_deg_s3",
    },
    scales={
        a: _DEG
        for a in (
            "lower_rad",
            "upper_rad",
            "rest_rad",
            "zero_offset_rad",
            "max_velocity",
            "max_acceleration",
            "max_jerk",
        )
    },
)


def _is_int(v: object) -> TypeGuard[int]:
    return isinstance(v, numbers.Integral) and not isinstance(v, bool)


def _is_finite(v: object) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(float(v))


def _servo_span(v: Mapping[str, Any]) -> tuple[float, float]:
    """Device units [device units] at the joint's two limits, ascending."""
    a, b = (
        v["center"] + v["units_per_rad"] * (v["direction"] * v[k] + v["zero_offset_rad"])
        for k in ("lower_rad", "upper_rad")
    )
    return min(a, b), max(a, b)


def joint_problem(v: Mapping[str, Any], style: KeyStyle = ATTRIBUTE_KEYS) -> str | None:
    """What is wrong with one joint, or None.

    Args:
        v: The JointCalibration's fields by attribute name (radians, device units).
        style: How keys and values are shown (``FILE_KEYS`` for a TOML file).
    Returns:
        One line, ``joint 'name': key 'k' …``, or None if the joint is valid.
    """
    name = v.get("name")
    if not isinstance(name, str) or not name.strip():
        return f"joint: key 'name' must be a non-empty string, got {name!r}"
    label = f"joint {name!r}"
    key, show = style.key, style.show
    channel = v.get("channel")
    if not _is_int(channel):
        return f"{label}: key 'channel' must be an integer, got {channel!r}"
    if not 0 <= int(channel) <= MAX_CHANNEL:
        return f"{label}: key 'channel' = {channel} out of range [0, {MAX_CHANNEL}]"
    for attr in _FLOATS + _CAPS:
        x = v.get(attr)
        if not (x is None and attr in _CAPS) and not _is_finite(x):
            return f"{label}: key {key(attr)!r} must be a finite number, got {x!r}"
    lo, hi = float(v["lower_rad"]), float(v["upper_rad"])
    if not lo < hi:
        return (
            f"{label}: key {key('upper_rad')!r} ({show('upper_rad', hi)}) must be greater than "
            f"{key('lower_rad')!r} ({show('lower_rad', lo)})"
        )
    direction = v.get("direction")
    if not _is_int(direction) or direction not in (1, -1):
        return f"{label}: key 'direction' must be 1 or -1, got {direction!r}"
    if not v["units_per_rad"] > 0.0:
        return f"{label}: key 'units_per_rad' must be > 0 (use direction = -1 to reverse), got {v['units_per_rad']}"
    dmin, dmax = float(v["device_min"]), float(v["device_max"])
    if not dmin < dmax:
        return f"{label}: key 'device_max' ({dmax:.10g}) must be greater than 'device_min' ({dmin:.10g})"
    if dmin < 0.0:
        return f"{label}: key 'device_min' must be >= 0 (servo commands are non-negative), got {dmin:.10g}"
    rest = float(v["rest_rad"])
    if not lo <= rest <= hi:
        return (
            f"{label}: key {key('rest_rad')!r} ({show('rest_rad', rest)}) is outside "
            f"[{key('lower_rad')}, {key('upper_rad')}] = [{show('lower_rad', lo)}, {show('upper_rad', hi)}]"
        )
    for attr in _CAPS:
        cap = v.get(attr)
        if cap is not None and not cap > 0.0:
            return f"{label}: key {key(attr)!r} must be > 0, got {show(attr, cap)}"
    s0, s1 = _servo_span(v)
    if not (s0 < dmax and dmin < s1):  # an overlap of one point still pins every other command
        return (
            f"{label}: keys 'device_min', 'device_max': the servo range [{dmin:.10g}, {dmax:.10g}] does not overlap "
            f"the joint range [{key('lower_rad')}, {key('upper_rad')}] = [{show('lower_rad', lo)}, "
            f"{show('upper_rad', hi)}], which maps to [{s0:.6g}, {s1:.6g}] device units: every command "
            "would be pinned at a servo limit"
        )
    return None


def robot_problem(
    name: object,
    baudrate: object,
    dynamixel_address: object,
    dynamixel_bytes: object,
    maestro_multi: object,
    rig_zero: object = None,
) -> str | None:
    """What is wrong with the robot-wide settings (the ``[robot]`` table), or None.

    ``rig_zero`` (optional): the digest of the rig zero the servos were calibrated against,
    12 hex digits as ``erik.io.robot_csv.RigZero.digest`` (docs/robot.md, "Angle zero").
    """
    if rig_zero is not None and not (
        isinstance(rig_zero, str) and len(rig_zero) == 12 and all(c in "0123456789abcdef" for c in rig_zero)
    ):
        return (
            f"[robot] rig_zero must be the 12 lower-case hex digits of a rig zero (`erik stream --dry-run` prints "
            f"the line to paste), got {rig_zero!r}"
        )
    if not isinstance(name, str) or not name:
        return "[robot] name must be a non-empty string"
    for key, v, lo, hi in (("baudrate", baudrate, 1, None), ("dynamixel_address", dynamixel_address, 0, 0xFFFF)):
        if not _is_int(v):
            return f"[robot]: key {key!r} must be an integer, got {v!r}"
        if int(v) < lo or (hi is not None and int(v) > hi):
            return f"[robot]: key {key!r} = {v} out of range [{lo}, {hi if hi is not None else '∞'}]"
    if not _is_int(dynamixel_bytes) or dynamixel_bytes not in (1, 2, 4):
        return f"[robot] dynamixel_bytes must be 1, 2 or 4, got {dynamixel_bytes!r}"
    if not isinstance(maestro_multi, bool):
        return f"[robot] maestro_multi must be true or false, got {maestro_multi!r}"
    return None


def duplicate_problem(names: Sequence[str], channels: Sequence[int]) -> str | None:
    """Two joints with one name or one channel (per joint, calibration order), or None."""
    seen_names: dict[str, int] = {}
    seen_channels: dict[int, str] = {}
    for i, (name, channel) in enumerate(zip(names, channels, strict=True)):
        if name in seen_names:
            return f"joint {name!r}: duplicate name (also joint #{seen_names[name] + 1})"
        if channel in seen_channels:
            return (
                f"joint {name!r}: key 'channel': {channel} already used by joint {seen_channels[channel]!r} "
                "(one servo would get two commands per frame)"
            )
        seen_names[name] = i
        seen_channels[channel] = name
    return None


def protocol_problem(protocol: str, names: Sequence[str], device_min: Sequence[float]) -> str | None:
    """What the named wire protocol cannot carry safely, or None (per joint, calibration order).

    Args:
        protocol: "ascii", "maestro" or "dynamixel" (only the Maestro has a rule here;
            the encoders check the wire format's own range).
        names: Joint names.
        device_min: Each joint's lowest servo command [device units; µs for the Maestro].
    """
    if protocol == "maestro":
        for name, dmin in zip(names, device_min, strict=True):
            if dmin < MAESTRO_MIN_PULSE_US:
                return (
                    f"joint {name!r}: key 'device_min' = {dmin:.10g} µs is below the Maestro's shortest pulse "
                    f"({MAESTRO_MIN_PULSE_US:g} µs); a target of 0 stops the pulses and the servo goes limp"
                )
    return None
