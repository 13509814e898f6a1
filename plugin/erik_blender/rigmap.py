"""Map a chain of Blender pose bones onto erik's rig model (docs/conventions.md §7).

This module holds the numbers only (no ``bpy``), so it is testable without Blender:
the Blender layer (``rig.py``) reads the bones into ``BoneSpec`` values and calls
``build_rig_map``, which describes the chain as an ``erik.rig_model.Rig`` — the one rig
model the USD and URDF readers use too — and keeps the add-on's conversions on it.

Blender's pose evaluation for a chain whose bones inherit rotation is, in armature
space (rotation part only)::

    W_0 = B · Rest_0 · L_0,    W_k = W_{k-1} · (Rest_{k-1}⁻¹ · Rest_k) · L_k

where ``Rest_k`` is the bone's rest orientation in armature space (``bone.matrix_local``),
``L_k`` its pose rotation (``pose_bone.matrix_basis``) and ``B`` the pose-over-rest
rotation of the bone above the chain (identity when the root has no parent or the
parent is at rest). That is the rig model of docs/conventions.md §7 with the armature's
space as the skeleton's space and

- rest rotations ``R_0 = Rest_0``, ``R_k = Rest_{k-1}⁻¹ · Rest_k`` (so ``M_k = Rest_k``),
- rest translations ``t_0 = head_0``, ``t_k = Rest_{k-1}⁻¹ (head_k − head_{k-1})``,
- ``a_k`` the bone's one free axis in its own frame (``L_k = QAA(a_k, θ_k)``),
- end segment ``e = Rest_{n-1}⁻¹ (tail − head_{n-1})`` (the tip bone's length along its
  +Y) and aim +Y (Blender bones point along their +Y).

Hence ``W_k = B · Ω_k · M_k`` and a world target ``τ_world`` for the tip bone becomes
the solver's ``τ = Rig.solver_target((O · B)⁻¹ · τ_world)`` with ``O`` the armature
object's rotation.

Quaternions are (w, x, y, z), their arithmetic is ``erik.rotations``; angles [rad].
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

import erik
from erik import rotations
from erik._types import ArrayLike, FloatArray
from erik.errors import ParameterError, SkeletonError
from erik.rig_model import Rig, RigFrame

AXIS_NAMES = ("X", "Y", "Z")
_UNIT = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
_IDENTITY = (1.0, 0.0, 0.0, 0.0)


def quat_from_matrix(m: ArrayLike) -> FloatArray:
    """Unit quaternion (w ≥ 0), shape (4,), of a rotation matrix (3×3, or a 4×4's upper-left 3×3).

    ``erik.rotations.quat_from_matrix`` (scale removed column by column: Blender bones and
    objects may be scaled), with its error raised as the add-on's ``SkeletonError``.

    Raises:
        SkeletonError: a zero-length column (zero scale) or not a 3×3 / 4×4 matrix.
    """
    try:
        return rotations.quat_from_matrix(m)
    except ParameterError as exc:
        raise SkeletonError(str(exc)) from None


# --- the mapping ------------------------------------------------------------------


@dataclass(frozen=True)
class BoneSpec:
    """What the Blender layer reads from one pose bone.

    Attributes:
        name: Bone name.
        rest_matrix: ``bone.matrix_local``, shape (4, 4), armature space (rest pose).
        tail: Rest tail position, shape (3,), armature space.
        free_axes: Local axes ("X", "Y", "Z") not locked for IK (``lock_ik_*``).
        chosen_axis: The axis the panel chose ("X"/"Y"/"Z") or "" (use ``free_axes``).
        limits_rad: ``(min, max)`` [rad] from the panel or the bone's IK limits on the
            chosen axis, or None for [-π, π].
        inherits_rotation: ``bone.use_inherit_rotation``.
        parent: The parent bone's name ("" for none), or None (not checked).
    """

    name: str
    rest_matrix: FloatArray
    tail: FloatArray
    free_axes: tuple[str, ...] = AXIS_NAMES
    chosen_axis: str = ""
    limits_rad: tuple[float, float] | None = None
    inherits_rotation: bool = True
    parent: str | None = None

    def axis_name(self) -> str:
        """The one rotation axis of this bone, or SkeletonError saying what to change."""
        if self.chosen_axis:
            if self.chosen_axis not in AXIS_NAMES:
                raise SkeletonError(f"bone {self.name!r}: unknown axis {self.chosen_axis!r} (use X, Y or Z)")
            return self.chosen_axis
        free = [a for a in AXIS_NAMES if a in self.free_axes]
        if len(free) == 1:
            return free[0]
        if not free:
            raise SkeletonError(
                f"bone {self.name!r}: every IK axis is locked; unlock one axis (Bone ▸ Inverse Kinematics) "
                "or choose an axis in the ERIK panel"
            )
        raise SkeletonError(
            f"bone {self.name!r}: {len(free)} free IK axes ({', '.join(free)}); ERIK joints have one: lock the "
            "others (Bone ▸ Inverse Kinematics ▸ Lock) or choose an axis in the ERIK panel"
        )


@dataclass(frozen=True, eq=False)
class RigMap:
    """A bone chain as an ``erik.rig_model.Rig`` plus what converts between Blender and the solver.

    Attributes:
        rig: The chain in erik's rig model, in the armature's space (docs/conventions.md §7).
    """

    rig: Rig

    @property
    def skeleton(self) -> erik.Skeleton:
        """The solver's chain (``Rig.skeleton``: ``RA_k = M_k a_k``, ``σ_k = M_k t_{k+1}``)."""
        return self.rig.skeleton

    @property
    def bone_names(self) -> tuple[str, ...]:
        """Chain bones, root to tip."""
        return self.rig.names

    @property
    def local_axes(self) -> FloatArray:
        """Each bone's rotation axis in its own frame ``a_k``, shape (n, 3)."""
        return self.rig.local_axes

    @property
    def rest_wxyz(self) -> FloatArray:
        """``M_k`` = each bone's rest orientation in armature space, shape (n, 4)."""
        return self.rig.cumulative_rest

    @property
    def n_joints(self) -> int:
        return self.rig.n_joints

    def solver_target(
        self, target_world_wxyz: ArrayLike, armature_world_wxyz: ArrayLike, base_wxyz: ArrayLike = _IDENTITY
    ) -> FloatArray:
        """τ for the solver: ``Rig.solver_target((O · B)⁻¹ · τ_world)`` (docs/conventions.md §7), shape (4,).

        Args:
            target_world_wxyz: Wanted world orientation of the tip bone, (4,).
            armature_world_wxyz: Armature object's world rotation ``O``, (4,).
            base_wxyz: Pose-over-rest rotation ``B`` of the bone above the chain, (4,).
        """
        left = rotations.quat_multiply(armature_world_wxyz, base_wxyz)
        tip_armature = rotations.quat_multiply(rotations.quat_conjugate(left), target_world_wxyz)
        return self.rig.solver_target(tip_armature)

    def tip_world(
        self, angles_rad: ArrayLike, armature_world_wxyz: ArrayLike, base_wxyz: ArrayLike = _IDENTITY
    ) -> FloatArray:
        """World orientation (4,) of the tip bone for joint angles (n,) [rad]: ``O · B · Π_k R_k QAA(a_k, θ_k)``.

        Composed from the rig's rest transforms (``Rig.forward``), as Blender poses the bones.
        """
        tip, _ = self.rig.forward(angles_rad)
        left = rotations.quat_multiply(armature_world_wxyz, base_wxyz)
        return rotations.quat_normalize(rotations.quat_multiply(left, tip))

    def angles_from_basis(self, basis_wxyz: ArrayLike) -> FloatArray:
        """Joint angles (n,) [rad] from each bone's pose rotation ``L_k`` (n, 4), (w, x, y, z).

        Each angle is the twist of the bone's rotation about its axis ``a_k`` (the part a
        1-DoF joint can represent; exact for a rotation about ``a_k``), in [−π, π]
        (``Rig.angles_from_local`` of ``R_k · L_k``, taken to the turn nearest 0: a keyed
        posture is the animator's, it may lie outside the limits).
        """
        b = np.asarray(basis_wxyz, dtype=np.float64)
        if b.shape != (self.n_joints, 4):
            raise SkeletonError(f"expected {self.n_joints} bone rotations of shape (4,), got shape {b.shape}")
        theta, _ = self.rig.angles_from_local(rotations.quat_multiply(self.rig.rest_rotations, b))
        return np.asarray(theta - 2.0 * math.pi * np.round(theta / (2.0 * math.pi)))

    def basis_from_angles(self, angles_rad: ArrayLike) -> FloatArray:
        """Each bone's pose rotation ``L_k = QAA(a_k, θ_k)`` for angles (n,) [rad], shape (n, 4)."""
        return rotations.quat_from_axis_angle(self.local_axes, np.asarray(angles_rad, dtype=np.float64))


def _rel(rest_q: FloatArray, v: FloatArray) -> FloatArray:
    """``v`` (3,) expressed in the frame of rest rotation ``rest_q`` (4,): ``rest_q⁻¹ v``."""
    return np.asarray(rotations.quat_rotate(rotations.quat_conjugate(rest_q), v))


def build_rig_map(
    specs: Sequence[BoneSpec],
    name: str = "rig",
    symmetric_endpoint: bool | None = None,
    frame: RigFrame | None = None,
) -> RigMap:
    """The rig of a bone chain (root first) in erik's model, docs/conventions.md §7.

    Args:
        specs: ``BoneSpec`` per bone, root to tip; each bone the parent of the next.
        name: Skeleton name.
        symmetric_endpoint: The panel's declaration for the end-point (``Rig.symmetric_endpoint``).
        frame: The armature's space in the world (``Rig.frame``); default identity.
    Raises:
        SkeletonError: empty chain, a bone with no single free axis, a bone that does
            not inherit its parent's rotation or is not the child of the bone before it,
            a zero-length tip bone, invalid limits.
    """
    specs = list(specs)
    if not specs:
        raise SkeletonError("the bone chain is empty: choose a root and a tip bone")
    n = len(specs)
    rest_q = np.empty((n, 4))
    heads = np.empty((n, 3))
    axes = np.empty((n, 3))
    lower = np.empty(n)
    upper = np.empty(n)
    for k, spec in enumerate(specs):
        if k > 0 and spec.parent is not None and spec.parent != specs[k - 1].name:
            raise SkeletonError(
                f"bone {spec.name!r} is not a child of {specs[k - 1].name!r} (its parent is "
                f"{spec.parent or 'none'}); ERIK needs one chain: re-parent it (Bone ▸ Relations ▸ Parent)"
            )
        if k > 0 and not spec.inherits_rotation:
            raise SkeletonError(
                f"bone {spec.name!r} does not inherit its parent's rotation (Bone ▸ Relations ▸ Inherit "
                "Rotation); ERIK needs a chain where each bone follows its parent"
            )
        rest = np.asarray(spec.rest_matrix, dtype=np.float64)
        if rest.shape != (4, 4) or not np.all(np.isfinite(rest)):
            raise SkeletonError(f"bone {spec.name!r}: rest matrix must be a finite 4×4 matrix")
        rest_q[k] = quat_from_matrix(rest)
        heads[k] = rest[:3, 3]
        axes[k] = _UNIT[spec.axis_name()]
        lo, hi = spec.limits_rad if spec.limits_rad is not None else (-math.pi, math.pi)
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
            raise SkeletonError(f"bone {spec.name!r}: invalid limits [{math.degrees(lo):g}°, {math.degrees(hi):g}°]")
        lower[k], upper[k] = lo, hi
    tail = np.asarray(specs[-1].tail, dtype=np.float64)
    if np.linalg.norm(tail - heads[-1]) < 1e-9:
        raise SkeletonError(f"tip bone {specs[-1].name!r} has zero length")
    # docs/conventions.md §7: R_0 = Rest_0, R_k = Rest_{k-1}⁻¹ Rest_k; t_0 = head_0,
    # t_k = Rest_{k-1}⁻¹ (head_k − head_{k-1}); e = Rest_{n-1}⁻¹ (tail − head_{n-1}).
    rel = np.empty((n, 4))
    trans = np.empty((n, 3))
    rel[0], trans[0] = rest_q[0], heads[0]
    for k in range(1, n):
        rel[k] = rotations.quat_multiply(rotations.quat_conjugate(rest_q[k - 1]), rest_q[k])
        trans[k] = _rel(rest_q[k - 1], heads[k] - heads[k - 1])
    end = _rel(rest_q[-1], tail - heads[-1])
    # a Blender bone lies along its own +Y: the other components are float32 dust of matrix_local
    end[np.abs(end) < 1e-6 * float(np.linalg.norm(end))] = 0.0
    rig = Rig(
        tuple(s.name for s in specs),
        rotations.quat_normalize(rel),
        trans,
        axes,
        lower,
        upper,
        end,
        aim_axis=np.array([0.0, 1.0, 0.0]),  # Blender bones point along their +Y
        symmetric_endpoint=symmetric_endpoint,
        zero_rule="bind",  # angle zero = the armature's rest pose (a USD export's bindTransforms)
        name=name,
        frame=frame if frame is not None else RigFrame(),
    )
    return RigMap(rig)


def usd_joint_name(name: str) -> str:
    """A bone's joint name as Blender's USD exporter writes it (a valid USD identifier).

    Characters other than ASCII letters, digits and ``_`` become ``_``, and a leading
    digit gets a ``_`` in front (``"Bone.001"`` → ``"Bone_001"``).
    """
    out = re.sub(r"[^A-Za-z0-9_]", "_", name)
    return "_" + out if not out or out[0].isdigit() else out


def chain_joint_names(names: Sequence[str]) -> tuple[str, ...]:
    """The chain's joint names in a Blender export; refuses two bones that would share one."""
    out = tuple(usd_joint_name(n) for n in names)
    seen: dict[str, str] = {}
    for bone, joint in zip(names, out, strict=True):
        if joint in seen:
            raise SkeletonError(
                f"bones {seen[joint]!r} and {bone!r} both export as USD joint {joint!r}; rename one "
                "(letters, digits and _ only)"
            )
        seen[joint] = bone
    return out
