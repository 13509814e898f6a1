"""Robot calibration: how each joint angle maps to a servo command, and its hard limits.

A calibration is a TOML file (documented in docs/robot.md, example in
``assets/robot/erik-c5.calibration.toml``)::

    [robot]
    name = "erik-c5"
    baudrate = 115200             # optional, default 115200
    rig_zero = "3f1c0a9b27de"     # optional: the rig zero calibrated against (calibration_zero)

    [[joint]]
    name = "j0_Y"                 # must match a joint of the animation / skeleton
    channel = 0                   # Maestro channel, Dynamixel ID, or ASCII field order
    min_deg = -90.0               # joint hard limits [deg] (the user border: degrees)
    max_deg = 90.0
    direction = 1                 # +1, or -1 if the servo turns the other way
    zero_offset_deg = 0.0         # servo angle [deg] at which the joint reads 0
    # either a pulse range ...
    pulse_min = 500.0             # device units at -range_deg/2 of servo travel
    pulse_max = 2500.0            # device units at +range_deg/2
    range_deg = 180.0             # servo travel between pulse_min and pulse_max
    # ... or an explicit scale:  units_per_rad = 636.62, center = 1500.0
    device_min = 600.0            # the servo's own hard limits [device units]
    device_max = 2400.0           # (default: pulse_min / pulse_max)
    rest_deg = 0.0                # rest pose, where `stop` moves to (default 0, clamped)
    max_velocity_deg_s = 300.0    # optional caps on the motion filter's limits for this
    max_acceleration_deg_s2 = 3000.0  # joint (the servo's real capability) [deg/s, /s², /s³]

Device units are whatever the protocol sends: microseconds for a Pololu Maestro
(encoded in quarter-microseconds), position ticks for a Dynamixel (0…4095 on X series),
and any integer the sketch understands for the ASCII protocol (microseconds in the
bundled Arduino sketch). The map is::

    device = center + units_per_rad · (direction · angle_rad + zero_offset_rad)

with ``center = (pulse_min + pulse_max) / 2`` and
``units_per_rad = (pulse_max − pulse_min) / radians(range_deg)`` in the pulse-range form.
Every command is clamped first to ``[min_deg, max_deg]`` (the joint) and then to
``[device_min, device_max]`` (the servo) before encoding.

Validation: ``JointCalibration`` and ``Calibration`` check themselves when built, with the
rules of erik.robot.calibration_checks; the TOML reader (erik.robot.calibration_file:
``load_calibration``, ``parse_calibration``) applies the same rules (naming the file and
the file's keys), so a constructor and a file are refused alike.
``Calibration.check_protocol`` adds what one wire protocol needs (a Maestro pulse is
never below 64 µs).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from .._types import ArrayLike, BoolArray, FloatArray
from ..errors import CalibrationError
from ..motion_filter import FilterParams
from .calibration_checks import duplicate_problem, joint_problem, protocol_problem, robot_problem

__all__ = ["Calibration", "JointCalibration"]


@dataclasses.dataclass(frozen=True)
class JointCalibration:
    """One joint's servo map and limits.

    Attributes:
        name: Joint name (as in the animation / skeleton).
        channel: Maestro channel, Dynamixel ID, or ASCII field order (int ≥ 0).
        lower_rad, upper_rad: Joint hard limits [rad].
        direction: +1 or -1.
        zero_offset_rad: Servo angle [rad] at which the joint angle is 0.
        center: Device units at servo angle 0.
        units_per_rad: Device units per radian of servo angle (> 0).
        device_min, device_max: The servo's hard limits [device units].
        rest_rad: Rest pose [rad], inside the joint limits.
        max_velocity: Optional cap on the motion filter's velocity limit [rad/s] (None: no cap).
        max_acceleration: Optional cap [rad/s²].
        max_jerk: Optional cap [rad/s³].

    Raises:
        CalibrationError: on construction, naming the joint and the key (invalid limits,
            a servo range that does not overlap the joint's, … — erik.robot.calibration_checks).
    """

    name: str
    channel: int
    lower_rad: float
    upper_rad: float
    direction: int
    zero_offset_rad: float
    center: float
    units_per_rad: float
    device_min: float
    device_max: float
    rest_rad: float
    max_velocity: float | None = None
    max_acceleration: float | None = None
    max_jerk: float | None = None

    def __post_init__(self) -> None:
        problem = joint_problem({f.name: getattr(self, f.name) for f in dataclasses.fields(self)})
        if problem is not None:
            raise CalibrationError(problem)
        # numpy scalars in, plain Python numbers stored (the rules accept any real number)
        object.__setattr__(self, "channel", int(self.channel))
        object.__setattr__(self, "direction", int(self.direction))
        for f in dataclasses.fields(self)[2:]:
            value = getattr(self, f.name)
            if value is not None and f.name != "direction":
                object.__setattr__(self, f.name, float(value))

    def filter_params(self, base: FilterParams) -> FilterParams:
        """``base`` (FilterParams) with this joint's caps applied (the smaller limit wins)."""
        changes: dict[str, float] = {}
        for name in ("max_velocity", "max_acceleration", "max_jerk"):
            cap = getattr(self, name)
            if cap is not None and cap < getattr(base, name):
                changes[name] = cap
        return base.replace(**changes) if changes else base

    def to_device(self, angle_rad: float) -> float:
        """Device units for a joint angle [rad], no clamping."""
        return self.center + self.units_per_rad * (self.direction * angle_rad + self.zero_offset_rad)

    def to_angle(self, device: float) -> float:
        """Joint angle [rad] for a device value (the inverse of ``to_device``)."""
        return ((device - self.center) / self.units_per_rad - self.zero_offset_rad) * self.direction


class _Limits(NamedTuple):
    """Per-joint limits as read-only arrays, shape (n,) each: joint [rad], rest [rad], servo [device units]."""

    lower_rad: FloatArray
    upper_rad: FloatArray
    rest_rad: FloatArray
    device_min: FloatArray
    device_max: FloatArray


@dataclasses.dataclass(frozen=True)
class Calibration:
    """A robot: its joints in calibration order, and link settings.

    Attributes:
        joints: JointCalibration per joint, in file order.
        name: Robot name.
        baudrate: Serial baud rate.
        dynamixel_address: Control-table address written by Sync Write (116: X-series
            Goal Position).
        dynamixel_bytes: Data length per servo (4 for X-series Goal Position).
        maestro_multi: Use Set Multiple Targets (0x9F) for contiguous channels (Mini
            Maestro 12/18/24); False sends one Set Target (0x84) per channel (Micro Maestro).
        source: File it was loaded from ("" if parsed from text).
        rig_zero: Digest of the rig zero the servos were calibrated against (12 hex digits,
            ``erik.io.robot_csv.RigZero.digest``; erik.robot.calibration_zero), or None.

    Raises:
        CalibrationError: on construction, for no joints, two joints with one name or
            one channel, or a bad robot setting (prefixed with ``source``).
    """

    joints: tuple[JointCalibration, ...]
    name: str = "robot"
    baudrate: int = 115200
    dynamixel_address: int = 116
    dynamixel_bytes: int = 4
    maestro_multi: bool = True
    source: str = ""
    rig_zero: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "joints", tuple(self.joints))
        where = self.source or "calibration"
        bad = [j for j in self.joints if not isinstance(j, JointCalibration)]
        if not self.joints:
            problem: str | None = "no joints"
        elif bad:
            problem = f"joints must be JointCalibration, got {type(bad[0]).__name__}"
        else:
            settings = (self.name, self.baudrate, self.dynamixel_address, self.dynamixel_bytes, self.maestro_multi)
            problem = robot_problem(*settings, self.rig_zero) or duplicate_problem(self.joint_names, self.channels)
        if problem is not None:
            raise CalibrationError(f"{where}: {problem}")
        _ = self._limits  # built now, once

    def check_protocol(self, protocol: str) -> None:
        """Refuse what the wire protocol ``protocol`` cannot carry safely (a Maestro pulse below 64 µs).

        Raises:
            CalibrationError: naming the calibration's source, the joint and the key.
        """
        problem = protocol_problem(protocol, self.joint_names, [j.device_min for j in self.joints])
        if problem is not None:
            raise CalibrationError(f"{self.source or 'calibration'}: {problem}")

    @functools.cached_property
    def _limits(self) -> _Limits:
        def column(name: str) -> FloatArray:
            arr = np.array([getattr(j, name) for j in self.joints], dtype=np.float64)
            arr.flags.writeable = False
            return arr

        return _Limits(*(column(name) for name in _Limits._fields))

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names, calibration order."""
        return tuple(j.name for j in self.joints)

    @property
    def channels(self) -> tuple[int, ...]:
        """Channel or servo ID per joint, calibration order."""
        return tuple(j.channel for j in self.joints)

    @property
    def lower_rad(self) -> FloatArray:
        """Joint lower limits [rad], shape (n,)."""
        return self._limits.lower_rad

    @property
    def upper_rad(self) -> FloatArray:
        """Joint upper limits [rad], shape (n,)."""
        return self._limits.upper_rad

    @property
    def rest_rad(self) -> FloatArray:
        """Rest pose [rad], shape (n,)."""
        return self._limits.rest_rad

    def clamp_angles(self, angles_rad: ArrayLike) -> tuple[FloatArray, BoolArray]:
        """Clamp joint angles [rad], shape (n,), into the joint limits.

        Returns:
            (clamped angles shape (n,), bool mask shape (n,) of values that needed it).
        """
        a = np.asarray(angles_rad, dtype=np.float64)
        clamped = np.clip(a, self._limits.lower_rad, self._limits.upper_rad)
        return clamped, clamped != a

    def to_device(self, angles_rad: ArrayLike) -> tuple[FloatArray, BoolArray]:
        """Device commands for joint angles [rad], shape (n,), clamped to both limits.

        Returns:
            (device values shape (n,) inside [device_min, device_max], bool mask shape
            (n,) of joints whose value needed clamping by either limit).
        """
        a, mask_joint = self.clamp_angles(angles_rad)
        raw = np.array([j.to_device(x) for j, x in zip(self.joints, a, strict=False)], dtype=np.float64)
        dev = np.clip(raw, self._limits.device_min, self._limits.device_max)
        return dev, mask_joint | (dev != raw)

    def filter_params(self, base: FilterParams) -> tuple[FilterParams, ...]:
        """Per-joint FilterParams: ``base`` with each joint's optional caps applied."""
        return tuple(j.filter_params(base) for j in self.joints)

    def reorder(self, joint_names: Sequence[str], angles_rad: ArrayLike) -> FloatArray:
        """Pick this robot's joints, in calibration order, from named angle columns.

        Args:
            joint_names: Names of the columns of ``angles_rad``.
            angles_rad: Angles [rad], shape (..., len(joint_names)).
        Returns:
            Angles [rad], shape (..., n) in calibration order.
        Raises:
            CalibrationError: a calibrated joint is missing from ``joint_names``.
        """
        index = {str(n): i for i, n in enumerate(joint_names)}
        missing = [j.name for j in self.joints if j.name not in index]
        if missing:
            raise CalibrationError(
                f"{self.source or 'calibration'}: joint(s) {', '.join(map(repr, missing))} not in the animation "
                f"(it has: {', '.join(map(str, joint_names))})"
            )
        cols = [index[j.name] for j in self.joints]
        return np.asarray(angles_rad, dtype=np.float64)[..., cols]
