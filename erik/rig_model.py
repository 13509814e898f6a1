"""A user's rig: rest frames, bone-local axes and limits, and the map to the solver's chain.

docs/conventions.md §7 and docs/own-rig.md. A rig joint k has a rest rotation ``R_k`` and
a rest translation ``t_k`` in its parent's frame (the root's: in the skeleton's space),
and rotates by θ_k about ``a_k`` in its own rest frame; its local transform is
``R_k · QAA(a_k, θ_k)`` placed at ``t_k``. With ``M_k = R_0 · … · R_k`` the cumulative
rest rotation, the solver's chain (``Skeleton``) has

- ``RA_k = M_k a_k`` and ``σ_k = M_k t_{k+1}`` (``σ_{n-1} = M_{n-1} e``, ``e`` the end
  segment in the tip's rest frame), and
- a tip whose orientation in the skeleton's space is ``Ω · M_{n-1}``, where ``Ω`` is the
  solver's end-point orientation: a target for the tip (in the skeleton's space) ``τ_tip``
  is the solver target ``τ = τ_tip · M_{n-1}⁻¹`` (``solver_target``).

Angle zero of a joint is its rest rotation ``R_k``; ``zero_rule`` records which of the
source's transforms was taken as rest (docs/own-rig.md, "Angle zero"). The rig's frame
(``RigFrame``) maps the skeleton's space to the world (the scene's up axis and units, the
skeleton's own transform); targets are in the skeleton's space unless said otherwise.

Quaternions are (w, x, y, z), angles radians, lengths in the rig's own unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from ._types import ArrayLike, FloatArray
from .errors import SkeletonError
from .rotations import (
    Quat,
    qfrom_array,
    qmul,
    qrot,
    quat_conjugate,
    quat_from_axis_angle,
    quat_multiply,
    quat_normalize,
    quat_rotate,
    twist_angle,
    vfrom_array,
)
from .skeleton import Joint, Skeleton, effective_segment_directions

#: The zero rules a rig may be made with (docs/own-rig.md, "Angle zero"):
#: "rest" — the source's rest transforms (USD ``restTransforms``), "bind" — the bind pose
#: (USD ``bindTransforms``, made relative to the parent), "urdf" — the URDF joint origins,
#: "canonical" — erik's own form (identity rest rotations).
ZERO_RULES = ("rest", "bind", "urdf", "canonical")

_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def up_axis_turn(from_up: str, to_up: str) -> Quat | None:
    """The rotation that takes a ``from_up`` world onto a ``to_up`` one ("Y" / "Z"), or None when equal.

    ±90° about X: Y up → Z up takes +Y to +Z (and +Z to −Y); the reverse turn undoes it.
    Used for USD target tracks and yaw/pitch/roll targets of the other up axis (docs/own-rig.md "Frames").
    """
    if {from_up, to_up} - {"Y", "Z"}:
        raise SkeletonError(f"up axes must be 'Y' or 'Z', got {from_up!r} and {to_up!r}")
    if from_up == to_up:
        return None
    half = math.pi / 4 if from_up == "Y" else -math.pi / 4
    return (math.cos(half), math.sin(half), 0.0, 0.0)


def _ro(value: ArrayLike, shape: tuple[int, ...], what: str) -> FloatArray:
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise SkeletonError(f"rig: {what} must be numbers, got {value!r}") from exc
    if a.shape != shape:
        raise SkeletonError(f"rig: {what} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise SkeletonError(f"rig: {what} is not finite")
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class RigFrame:
    """Where the skeleton's space sits in the world (the scene a target may be given in).

    ``p_world = s · (W p_skel) + c`` for a point and ``q_world = W · q_skel`` for an
    orientation (``W`` a rotation, ``s`` a uniform scale; non-uniform scale is refused
    by the readers).

    Attributes:
        rotation: ``W``, unit quaternion (w, x, y, z), shape (4,): the skeleton's space in
            the world (its own transform and, for a Z-up scene read as such, nothing more).
        translation: ``c``, shape (3,) [world unit].
        scale: ``s`` > 0.
        up_axis: The source's up axis, "Y" or "Z" (kept by writers).
        meters_per_unit: The source's unit (kept by writers).
    """

    rotation: FloatArray = field(default_factory=lambda: _IDENTITY.copy())
    translation: FloatArray = field(default_factory=lambda: np.zeros(3))
    scale: float = 1.0
    up_axis: str = "Y"
    meters_per_unit: float = 1.0

    def __post_init__(self) -> None:
        q = _ro(self.rotation, (4,), "frame rotation")
        nq = float(np.linalg.norm(q))
        if abs(nq - 1.0) > 1e-5:
            raise SkeletonError(f"rig: frame rotation is not a unit quaternion (|q| = {nq:.6g})")
        q = np.array(quat_normalize(q))
        q.flags.writeable = False
        object.__setattr__(self, "rotation", q)
        object.__setattr__(self, "translation", _ro(self.translation, (3,), "frame translation"))
        if not (math.isfinite(float(self.scale)) and float(self.scale) > 0):
            raise SkeletonError(f"rig: frame scale must be > 0, got {self.scale!r}")
        object.__setattr__(self, "scale", float(self.scale))
        if self.up_axis not in ("Y", "Z"):
            raise SkeletonError(f"rig: up axis must be 'Y' or 'Z', got {self.up_axis!r}")
        if not (math.isfinite(float(self.meters_per_unit)) and float(self.meters_per_unit) > 0):
            raise SkeletonError(f"rig: metersPerUnit must be > 0, got {self.meters_per_unit!r}")
        object.__setattr__(self, "meters_per_unit", float(self.meters_per_unit))

    def world_to_skeleton(self, q_world: ArrayLike) -> FloatArray:
        """Orientations in the skeleton's space, ``W⁻¹ · q_world``, shape (..., 4)."""
        return quat_normalize(quat_multiply(quat_conjugate(self.rotation), q_world))

    def skeleton_to_world(self, q_skel: ArrayLike) -> FloatArray:
        """Orientations in the world, ``W · q_skel``, shape (..., 4)."""
        return quat_normalize(quat_multiply(self.rotation, q_skel))

    def point_to_skeleton(self, p_world: ArrayLike) -> FloatArray:
        """Points in the skeleton's space, ``W⁻¹ (p − c) / s``, shape (..., 3)."""
        p = (np.asarray(p_world, dtype=np.float64) - self.translation) / self.scale
        return quat_rotate(quat_conjugate(self.rotation), p)

    def point_to_world(self, p_skel: ArrayLike) -> FloatArray:
        """Points in the world, ``s · W p + c``, shape (..., 3)."""
        return self.scale * quat_rotate(self.rotation, p_skel) + self.translation


@dataclass(frozen=True, eq=False)
class Rig:
    """A serial chain as its source describes it (USD, URDF, a Blender armature, a rig file).

    Attributes:
        names: Joint names, root to tip, length n (USD joint names, URDF joint names, bones).
        rest_rotations: ``R_k``, unit quaternions (w, x, y, z), shape (n, 4), each in its
            parent's rest frame (the root's in the skeleton's space).
        rest_translations: ``t_k``, shape (n, 3) [rig unit], in the parent's rest frame.
        local_axes: ``a_k``, each joint's rotation axis in its own rest frame, shape (n, 3);
            normalised on construction.
        lower: Lower limits [rad], shape (n,).
        upper: Upper limits [rad], shape (n,).
        end_segment: ``e``, the end-point's segment in the tip's rest frame, shape (3,)
            [rig unit] (UsdSkel stores no bone length and URDF no tool: declared in the
            rig file, docs/own-rig.md).
        aim_axis: The end-point's aim in the tip's rest frame, unit, shape (3,) (look-at
            and the symmetric end-point's axis); default: ``e``'s direction, +Y if ``e = 0``.
        symmetric_endpoint: The rig's declaration (docs/own-rig.md): True (a lamp head, an
            eye), False (a gripper, a camera), or None (not declared).
        zero_rule: Which of the source's transforms define angle zero (``ZERO_RULES``).
        name: The skeleton's name.
        frame: The skeleton's space in the world (``RigFrame``).
    """

    names: tuple[str, ...]
    rest_rotations: FloatArray
    rest_translations: FloatArray
    local_axes: FloatArray
    lower: FloatArray
    upper: FloatArray
    end_segment: FloatArray
    aim_axis: FloatArray | None = None
    symmetric_endpoint: bool | None = None
    zero_rule: str = "rest"
    name: str = "rig"
    frame: RigFrame = field(default_factory=RigFrame)

    def __post_init__(self) -> None:
        names = tuple(self.names)
        n = len(names)
        if n == 0:
            raise SkeletonError(f"rig {self.name!r}: the chain is empty (needs at least one joint)")
        object.__setattr__(self, "names", names)
        rot = np.array(_ro(self.rest_rotations, (n, 4), "rest rotations"))
        norms = np.linalg.norm(rot, axis=1)
        bad = np.abs(norms - 1.0) > 1e-5
        if bad.any():
            k = int(np.argmax(bad))
            raise SkeletonError(
                f"rig {self.name!r}: joint {names[k]!r}: rest rotation is not a unit quaternion (|q| = {norms[k]:.6g})"
            )
        rot = quat_normalize(rot)
        rot.flags.writeable = False
        object.__setattr__(self, "rest_rotations", rot)
        object.__setattr__(self, "rest_translations", _ro(self.rest_translations, (n, 3), "rest translations"))
        axes = np.array(_ro(self.local_axes, (n, 3), "local axes"))
        an = np.linalg.norm(axes, axis=1)
        if (an < 1e-9).any():
            k = int(np.argmax(an < 1e-9))
            raise SkeletonError(f"rig {self.name!r}: joint {names[k]!r}: rotation axis is zero")
        axes = axes / an[:, None]
        axes.flags.writeable = False
        object.__setattr__(self, "local_axes", axes)
        object.__setattr__(self, "lower", _ro(self.lower, (n,), "lower limits"))
        object.__setattr__(self, "upper", _ro(self.upper, (n,), "upper limits"))
        end = _ro(self.end_segment, (3,), "end segment")
        object.__setattr__(self, "end_segment", end)
        if self.aim_axis is None:
            le = float(np.linalg.norm(end))
            aim = end / le if le > 1e-12 else np.array([0.0, 1.0, 0.0])
        else:
            aim = np.array(_ro(self.aim_axis, (3,), "aim axis"))
            la = float(np.linalg.norm(aim))
            if la < 1e-9:
                raise SkeletonError(f"rig {self.name!r}: aim axis is zero")
            aim = aim / la
        aim = np.array(aim)
        aim.flags.writeable = False
        object.__setattr__(self, "aim_axis", aim)
        if self.symmetric_endpoint is not None and not isinstance(self.symmetric_endpoint, (bool, np.bool_)):
            raise SkeletonError(f"rig {self.name!r}: symmetric_endpoint must be True, False or None")
        if self.zero_rule not in ZERO_RULES:
            raise SkeletonError(f"rig {self.name!r}: zero rule must be one of {ZERO_RULES}, got {self.zero_rule!r}")
        if not isinstance(self.frame, RigFrame):
            raise SkeletonError(f"rig {self.name!r}: frame must be a RigFrame")
        self.skeleton  # noqa: B018 — validate the limits and the chain now, with the joint's name

    @property
    def n_joints(self) -> int:
        return len(self.names)

    @cached_property
    def cumulative_rest(self) -> FloatArray:
        """``M_k = R_0 · … · R_k``, shape (n, 4) (docs/conventions.md §7)."""
        cum = np.empty((self.n_joints, 4))
        m: Quat = (1.0, 0.0, 0.0, 0.0)
        for k in range(self.n_joints):
            m = qmul(m, qfrom_array(self.rest_rotations, k))
            cum[k] = m
        cum.flags.writeable = False
        return cum

    @cached_property
    def skeleton(self) -> Skeleton:
        """The solver's chain: ``RA_k = M_k a_k``, ``σ_k = M_k t_{k+1}`` (docs/conventions.md §7)."""
        axes, segs = model_axes_segments(self.rest_rotations, self.rest_translations, self.local_axes, self.end_segment)
        joints = []
        for k, nm in enumerate(self.names):
            try:
                joints.append(Joint(nm, axes[k], segs[k], float(self.lower[k]), float(self.upper[k])))
            except SkeletonError as exc:
                raise SkeletonError(f"rig {self.name!r}: {exc}") from None
        # the declared aim in the solver's frame, M_{n-1}·aim; None where it is the end segment's
        # own direction (the solver's default, docs/conventions.md §1), so such rigs solve bit for bit as before
        assert self.aim_axis is not None
        aim = quat_rotate(self.cumulative_rest[-1], self.aim_axis)
        default = effective_segment_directions(segs)[-1]
        declared = None if float(np.abs(aim - default).max()) < 1e-12 else aim
        return Skeleton(tuple(joints), name=self.name, aim=declared)

    def solver_target(self, tip_orientation: ArrayLike) -> FloatArray:
        """The solver's target ``τ = τ_tip · M_{n-1}⁻¹`` of tip orientations in the skeleton's space, (..., 4)."""
        return quat_normalize(quat_multiply(tip_orientation, quat_conjugate(self.cumulative_rest[-1])))

    def tip_orientation(self, solver_orientation: ArrayLike) -> FloatArray:
        """The tip's orientation in the skeleton's space ``Ω · M_{n-1}`` of solver end-point orientations, (..., 4)."""
        return quat_normalize(quat_multiply(solver_orientation, self.cumulative_rest[-1]))

    def local_rotations(self, angles_rad: ArrayLike) -> FloatArray:
        """Each joint's local rotation ``R_k · QAA(a_k, θ_k)``, shape (..., n, 4), of angles (..., n) [rad]."""
        aa = quat_from_axis_angle(self.local_axes, np.asarray(angles_rad, dtype=np.float64), unit_axis=True)
        return quat_multiply(self.rest_rotations, aa)

    def angles_from_local(self, local_rotations: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Joint angles of local rotations ``q_k`` (the inverse of ``local_rotations``).

        Args:
            local_rotations: Unit quaternions, shape (..., n, 4).
        Returns:
            ``(θ, off)``: the twist about ``a_k`` of ``R_k⁻¹ q_k`` [rad] in [−π, π], brought to
            the turn nearest the middle of the joint's limits, shape (..., n); and the
            quaternion distance between ``R_k⁻¹ q_k`` and ``QAA(a_k, θ_k)`` (0 for a
            rotation about the axis), shape (..., n).
        """
        q = np.asarray(local_rotations, dtype=np.float64)
        if q.shape[-2:] != (self.n_joints, 4):
            raise SkeletonError(f"rig {self.name!r}: expected local rotations of shape (..., {self.n_joints}, 4)")
        stripped = quat_normalize(quat_multiply(quat_conjugate(self.rest_rotations), q))
        flat = stripped.reshape(-1, self.n_joints, 4)
        theta = np.empty(flat.shape[:2])
        for f in range(flat.shape[0]):
            for k in range(self.n_joints):
                theta[f, k] = twist_angle(qfrom_array(flat[f], k), vfrom_array(self.local_axes, k))
        theta = theta.reshape(q.shape[:-1])
        back = quat_from_axis_angle(self.local_axes, theta, unit_axis=True)
        off = np.minimum(np.linalg.norm(stripped - back, axis=-1), np.linalg.norm(stripped + back, axis=-1))
        centre = 0.5 * (self.lower + self.upper)
        theta = theta + 2.0 * math.pi * np.round((centre - theta) / (2.0 * math.pi))
        return theta, off

    def forward(self, angles_rad: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """The tip's pose in the skeleton's space, composed from the rest transforms (not the solver's FK).

        Args:
            angles_rad: θ [rad], shape (n,).
        Returns:
            ``(orientation (4,), end-point position (3,))``: the tip's orientation
            ``Π_k R_k QAA(a_k, θ_k)`` and the end of its end segment [rig unit].
        """
        th = np.asarray(angles_rad, dtype=np.float64).reshape(self.n_joints)
        local = self.local_rotations(th)
        q: Quat = (1.0, 0.0, 0.0, 0.0)
        p = np.zeros(3)
        for k in range(self.n_joints):
            p = p + np.array(qrot(q, vfrom_array(self.rest_translations, k)))
            q = qmul(q, qfrom_array(local, k))
        e = self.end_segment
        p = p + np.array(qrot(q, (float(e[0]), float(e[1]), float(e[2]))))
        return np.array(q), p

    def with_limits(self, lower: ArrayLike, upper: ArrayLike) -> Rig:
        """The same rig with other limits [rad], shapes (n,)."""
        return replace(self, lower=np.asarray(lower, dtype=np.float64), upper=np.asarray(upper, dtype=np.float64))

    @staticmethod
    def canonical(skeleton: Skeleton, symmetric_endpoint: bool | None = None) -> Rig:
        """erik's own form of ``skeleton``: identity rest rotations, ``a_k = RA_k``, ``t_{k+1} = σ_k``."""
        n = skeleton.n_joints
        trans = np.zeros((n, 3))
        trans[1:] = skeleton.segments[:-1]
        return Rig(
            tuple(skeleton.names),
            np.tile(_IDENTITY, (n, 1)),
            trans,
            np.array(skeleton.axes),
            np.array(skeleton.lower),
            np.array(skeleton.upper),
            np.array(skeleton.segments[-1]),
            symmetric_endpoint=symmetric_endpoint,
            zero_rule="canonical",
            name=skeleton.name,
        )


def model_axes_segments(
    rest_rot: FloatArray, rest_trans: FloatArray, axes: FloatArray, end_local: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The solver's axes RA_k and segments σ_k of a rig (docs/conventions.md §7).

    Args:
        rest_rot: R_k, unit quaternions (w, x, y, z), shape (n, 4).
        rest_trans: t_k, shape (n, 3) [length unit].
        axes: a_k in each joint's own rest frame (any non-zero length), shape (n, 3).
        end_local: The end-point's segment in the end joint's rest frame, shape (3,).
    Returns:
        ``(RA, σ)``, shapes (n, 3) and (n, 3): ``RA_k = M_k a_k / |a_k|``,
        ``σ_k = M_k t_{k+1}`` (``σ_{n-1} = M_{n-1} end_local``), with rounding dust
        below 1e-15 set to zero.
    """
    n = len(rest_rot)
    # docs/conventions.md §7: M_k = R_0 · … · R_k; RA_k = M_k a_k; σ_k = M_k t_{k+1}.
    cum = np.empty((n, 4))
    m: Quat = (1.0, 0.0, 0.0, 0.0)
    for k in range(n):
        m = qmul(m, qfrom_array(rest_rot, k))
        cum[k] = m
    out_axes = np.empty((n, 3))
    out_segs = np.empty((n, 3))
    for k in range(n):
        mk = qfrom_array(cum, k)
        seg_local = rest_trans[k + 1] if k + 1 < n else end_local
        a = axes[k] / np.linalg.norm(axes[k])
        axis = np.array(qrot(mk, (a[0], a[1], a[2])))
        seg = np.array(qrot(mk, (seg_local[0], seg_local[1], seg_local[2])))
        seg[np.abs(seg) < 1e-15] = 0.0
        axis[np.abs(axis) < 1e-15] = 0.0
        out_axes[k] = axis
        out_segs[k] = seg
    return out_axes, out_segs
