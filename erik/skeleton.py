"""The kinematic model: 1-DoF revolute joints in one chain, root to end-point.

docs/conventions.md §1: joint k has a rotation axis ``RA_k`` (unit, in the joint's basis frame
``Q_k`` = the parent's world orientation), a segment ``σ_k`` (from joint k's origin to
joint k+1's origin, in joint k's frame after its own rotation) and limits
``[min_k, max_k]`` [rad].
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from ._types import ArrayLike, BoolArray, FloatArray
from .errors import SkeletonError, TargetError

#: |axis · segment| above this counts as "parallel" (IsTwister).
PARALLEL_TOL = 1e-6


def _frozen_vector(value: ArrayLike, what: str, joint: str) -> FloatArray:
    refuse_non_real(value, f"joint {joint!r}: {what}", SkeletonError)
    try:
        arr = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise SkeletonError(f"joint {joint!r}: {what} must be 3 numbers, got {value!r}") from exc
    if arr.shape != (3,):
        raise SkeletonError(f"joint {joint!r}: {what} must have 3 components, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise SkeletonError(f"joint {joint!r}: {what} is not finite: {arr.tolist()}")
    arr.flags.writeable = False
    return arr


def _real_limit(value: object, what: str, joint: str) -> float:
    """A joint limit [rad] as a float: a real number (numpy scalars too), never a bool,
    complex number or text."""
    refuse_non_real(value, f"joint {joint!r}: {what}", SkeletonError)
    if np.ndim(value) != 0:  # type: ignore[arg-type]
        raise SkeletonError(f"joint {joint!r}: {what} must be one number [rad], got {value!r}")
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise SkeletonError(f"joint {joint!r}: {what} must be a number [rad], got {value!r}") from exc


@dataclass(frozen=True, eq=False)
class Joint:
    """One revolute joint.

    Args:
        name: Unique name within the skeleton.
        axis: Rotation axis, shape (3,), in the joint's basis frame; normalised on
            construction (must be finite and non-zero).
        segment: Vector from this joint to the next one (or to the Superpoint for the
            end-point), shape (3,), in this joint's rotated frame [length unit of the
            rig]. May be zero-length (robot wrists). A joint whose axis is parallel to
            its segment (``|axis · segment| > 1 − PARALLEL_TOL`` for unit vectors: within
            ≈ 0.08°) is a twister, and the posture term does not count its bend;
            otherwise a bender (docs/conventions.md §1–2).
        min_angle: Lower limit [rad].
        max_angle: Upper limit [rad], ``min_angle <= max_angle``.
    """

    name: str
    axis: FloatArray
    segment: FloatArray
    min_angle: float = -math.pi
    max_angle: float = math.pi

    if TYPE_CHECKING:
        # the constructor takes any 3-sequence; the fields hold read-only float64 arrays
        def __init__(
            self, name: str, axis: ArrayLike, segment: ArrayLike, min_angle: float = ..., max_angle: float = ...
        ) -> None: ...

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise SkeletonError(f"joint name must be a non-empty string, got {self.name!r}")
        axis = _frozen_vector(self.axis, "rotation axis", self.name)
        n = float(np.linalg.norm(axis))
        if n < 1e-9:
            raise SkeletonError(f"joint {self.name!r}: rotation axis is zero")
        axis = axis / n
        axis.flags.writeable = False
        seg = _frozen_vector(self.segment, "segment", self.name)
        lo = _real_limit(self.min_angle, "min angle", self.name)
        hi = _real_limit(self.max_angle, "max angle", self.name)
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise SkeletonError(f"joint {self.name!r}: limits must be finite, got [{lo}, {hi}]")
        if lo > hi:
            raise SkeletonError(f"joint {self.name!r}: min angle {lo} > max angle {hi}")
        if hi - lo > 2 * math.pi + 1e-9:
            raise SkeletonError(
                f"joint {self.name!r}: range [{lo!r}, {hi!r}] [rad] is {hi - lo - 2 * math.pi:.3g} rad more than a "
                f"full turn (2π); a joint spans at most one: for a full turn give [lo, lo + 2π], "
                f"e.g. [-math.pi, math.pi] (every orientation of the joint is in it)"
            )
        object.__setattr__(self, "axis", axis)
        object.__setattr__(self, "segment", seg)
        object.__setattr__(self, "min_angle", lo)
        object.__setattr__(self, "max_angle", hi)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Joint):
            return NotImplemented
        return (
            self.name == other.name
            and np.array_equal(self.axis, other.axis)
            and np.array_equal(self.segment, other.segment)
            and self.min_angle == other.min_angle
            and self.max_angle == other.max_angle
        )

    def __hash__(self) -> int:
        return hash((self.name, self.axis.tobytes(), self.segment.tobytes(), self.min_angle, self.max_angle))

    def isclose(self, other: Joint, atol: float = 1e-9) -> bool:
        """Equal up to ``atol`` in axis, segment and limits (for file round trips)."""
        return (
            self.name == other.name
            and np.allclose(self.axis, other.axis, atol=atol)
            and np.allclose(self.segment, other.segment, atol=atol)
            and abs(self.min_angle - other.min_angle) <= atol
            and abs(self.max_angle - other.max_angle) <= atol
        )


@dataclass(frozen=True, eq=False)
class Skeleton:
    """A chain of joints, root (index 0) to end-point (index n-1).

    The array views (``axes``, ``segments``, ``lower``, ``upper``, ``is_twister``) are
    read-only float64 copies, ready for the kernels.

    ``aim`` is the end-point's pointing axis in the end joint's frame (the solver's model),
    shape (3,), normalised; None (the presets, erik's files) means the direction of the
    last segment (docs/conventions.md §1). A rig whose aim is not along its end segment
    (a URDF tool's +Z, docs/own-rig.md) declares it, so the symmetric end-point's half turn
    (§3.9) and look-at turn about the declared axis.
    """

    joints: tuple[Joint, ...]
    name: str = "skeleton"
    aim: FloatArray | None = None
    axes: FloatArray = field(init=False, repr=False)
    segments: FloatArray = field(init=False, repr=False)
    lower: FloatArray = field(init=False, repr=False)
    upper: FloatArray = field(init=False, repr=False)
    is_twister: BoolArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if isinstance(self.joints, Joint) or not isinstance(self.joints, Iterable) or isinstance(self.joints, str):
            raise SkeletonError(
                f"skeleton {self.name!r}: joints must be a sequence of erik.Joint, got {type(self.joints).__name__}"
            )
        joints = tuple(self.joints)
        if not joints:
            raise SkeletonError(f"skeleton {self.name!r}: the chain is empty (needs at least one joint)")
        for i, j in enumerate(joints):
            if not isinstance(j, Joint):
                raise SkeletonError(f"skeleton {self.name!r}: item {i} is not a Joint: {j!r}")
        names = [j.name for j in joints]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise SkeletonError(f"skeleton {self.name!r}: duplicate joint names {dup}")
        object.__setattr__(self, "joints", joints)
        if self.aim is not None:
            aim = _frozen_vector(self.aim, "aim axis", joints[-1].name)
            la = float(np.linalg.norm(aim))
            if la < 1e-9:
                raise SkeletonError(f"skeleton {self.name!r}: aim axis is zero")
            aim = aim / la
            aim.flags.writeable = False
            object.__setattr__(self, "aim", aim)

        def ro(a: ArrayLike) -> FloatArray:
            a = np.ascontiguousarray(a, dtype=np.float64)
            a.flags.writeable = False
            return a

        object.__setattr__(self, "axes", ro([j.axis for j in joints]))
        object.__setattr__(self, "segments", ro([j.segment for j in joints]))
        object.__setattr__(self, "lower", ro([j.min_angle for j in joints]))
        object.__setattr__(self, "upper", ro([j.max_angle for j in joints]))
        seg_dirs = effective_segment_directions(self.segments)
        tw = np.array(
            [abs(float(np.dot(a, s))) > 1.0 - PARALLEL_TOL for a, s in zip(self.axes, seg_dirs, strict=False)]
        )
        tw.flags.writeable = False
        object.__setattr__(self, "is_twister", tw)

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    @cached_property
    def segment_directions(self) -> FloatArray:
        """``effective_segment_directions(segments)``, shape (n, 3), computed once (read-only)."""
        d = effective_segment_directions(self.segments)
        d.flags.writeable = False
        return d

    @property
    def names(self) -> list[str]:
        return [j.name for j in self.joints]

    def __len__(self) -> int:
        return len(self.joints)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Skeleton):
            return NotImplemented
        same_aim = (self.aim is None and other.aim is None) or (
            self.aim is not None and other.aim is not None and np.array_equal(self.aim, other.aim)
        )
        return self.name == other.name and self.joints == other.joints and same_aim

    def __hash__(self) -> int:
        return hash((self.name, self.joints, None if self.aim is None else self.aim.tobytes()))

    def isclose(self, other: Skeleton, atol: float = 1e-9) -> bool:
        """Same length and every joint equal up to ``atol`` (``Joint.isclose``)."""
        return len(self) == len(other) and all(
            a.isclose(b, atol) for a, b in zip(self.joints, other.joints, strict=False)
        )

    def clamp(self, angles_rad: ArrayLike) -> FloatArray:
        """Angles clipped into every joint's limits, shape (..., n_joints)."""
        return np.clip(np.asarray(angles_rad, dtype=np.float64), self.lower, self.upper)

    def check_angles(self, angles_rad: ArrayLike, what: str = "posture") -> FloatArray:
        """Validate a (n_joints,) or (..., n_joints) angle array: real, finite, right length."""
        refuse_non_real(angles_rad, what, TargetError)
        try:
            a = np.asarray(angles_rad, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise TargetError(f"{what}: not an array of numbers: {angles_rad!r}") from exc
        if a.ndim == 0 or a.shape[-1] != self.n_joints:
            raise TargetError(
                f"{what}: expected {self.n_joints} joint angles (skeleton {self.name!r}), got shape {a.shape}"
            )
        if not np.all(np.isfinite(a)):
            raise TargetError(f"{what}: contains NaN or infinite angles")
        return a

    def with_name(self, name: str) -> Skeleton:
        """The same joints under another name."""
        return Skeleton(self.joints, name=name, aim=self.aim)


#: Values that numpy would turn into numbers but are not real numbers: a complex loses its
#: imaginary part with only a warning, True becomes 1 rad, "1.5" is parsed, None is NaN.
_NOT_REAL = (complex, bool, np.complexfloating, np.bool_, str, bytes, np.str_, np.bytes_, type(None))


def _kind_name(v: object) -> str:
    if isinstance(v, (complex, np.complexfloating)):
        return "complex values"
    if isinstance(v, (bool, np.bool_)):
        return "boolean values"
    if v is None:
        return "None"
    return "text"


def refuse_non_real(value: object, what: str, error: type[Exception]) -> None:
    """Raise ``error`` for anything but real numbers: complex, boolean, text or None
    values (numpy would drop the imaginary part with only a warning, take True as 1 rad
    and parse "1.5"), and masked arrays with masked values (numpy drops the mask)."""
    if isinstance(value, np.ma.MaskedArray):
        if np.any(np.asarray(value.mask)):
            raise error(f"{what}: masked values (numpy would drop the mask and use what lies under it)")
        value = value.data
    kind = getattr(getattr(value, "dtype", None), "kind", None)
    if kind in ("c", "b", "U", "S"):
        name = {"c": "complex values", "b": "boolean values"}.get(kind, "text")
        raise error(f"{what}: expected real numbers, got {name}")
    flat: Iterable[object]
    if kind == "O" or (kind is None and isinstance(value, (list, tuple))):
        try:
            flat = np.asarray(value, dtype=object).ravel()
        except ValueError:  # ragged: numpy's own conversion reports it
            return
    elif kind is None:
        flat = (value,)
    else:
        return
    for v in flat:
        if isinstance(v, _NOT_REAL):
            raise error(f"{what}: expected real numbers, got {_kind_name(v)}")
        if isinstance(v, np.ndarray) and v.dtype.kind in ("c", "b", "U", "S", "O"):
            refuse_non_real(v, what, error)


def effective_segment_directions(segments: FloatArray) -> FloatArray:
    """Unit direction of each joint's segment, shape (n, 3).

    A zero-length segment takes the direction of the next non-zero segment down the
    chain (expressed at the zero pose, where joint frames coincide); +Y if none.
    """
    n = len(segments)
    out = np.zeros((n, 3))
    nxt = np.array([0.0, 1.0, 0.0])
    for k in range(n - 1, -1, -1):
        L = float(np.linalg.norm(segments[k]))
        if L > 1e-12:
            nxt = segments[k] / L
        out[k] = nxt
    return out


def parent_directions(segments: FloatArray) -> FloatArray:
    """Unit parent direction P of each joint (docs/conventions.md §7), shape (n, 3).

    The direction of the nearest non-zero segment above the joint (at the zero pose);
    +Y for the root and whenever every segment above is zero-length.
    """
    n = len(segments)
    out = np.zeros((n, 3))
    prev = np.array([0.0, 1.0, 0.0])
    for k in range(n):
        out[k] = prev
        L = float(np.linalg.norm(segments[k]))
        if L > 1e-12:
            prev = segments[k] / L
    return out
