"""USD rigs and joint animations, and the rest-offset maths of docs/conventions.md §7.

A UsdSkel joint k has a rest rotation ``R_k`` and translation ``t_k`` in its parent's
frame and rotates about ``a_k`` in its own rest frame: its local transform is
``R_k · QAA(a_k, θ_k)`` placed at ``t_k``. The solver's model (docs/conventions.md §7) has
``RA_k = M_k a_k`` and ``σ_k = M_k t_{k+1}`` with ``M_k = R_0 · … · R_k`` the cumulative
rest rotation. Quaternions are (w, x, y, z); angles are radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..._types import ArrayLike, FloatArray
from ...rig_model import Rig, model_axes_segments
from ...rotations import (
    Quat,
    qaa,
    qconj,
    qdist,
    qfrom_array,
    qmul,
    quat_from_axis_angle,
    quat_multiply,
    twist_angle,
    vfrom_array,
)
from ...skeleton import Skeleton
from .stage import valid_token

__all__ = [
    "AXIS_TOL",
    "JointAnimation",
    "UsdRig",
    "angle_near",
    "joint_angle",
    "local_rotations",
    "model_axes_segments",
]

#: Rotation read from a file must be about the joint's axis within this quaternion
#: distance (float32 storage of UsdSkel rotations, ~1e-7, leaves ample margin).
AXIS_TOL = 1e-4


@dataclass(frozen=True, eq=False)
class UsdRig:
    """A skeleton as stored in USD: the solver's model plus what is needed to write back.

    ``read_joint_animation`` returns it as ``JointAnimation.rig``; passing it to
    ``write_joint_animation(..., rig=...)`` (as ``erik warp`` / ``erik animate`` do)
    writes results onto the same joints, rest transforms and local axes as the input.

    Attributes:
        skeleton: The solver's model (docs/conventions.md §7 applied).
        prim_path: Path of the Skeleton prim it was read from.
        joint_tokens: UsdSkel joint paths, length n.
        rest_rot: R_k, each joint's rest rotation in its parent's frame, shape (n, 4).
        rest_trans: t_k, each joint's rest translation in its parent's frame, shape (n, 3).
        local_axes: a_k, rotation axes in each joint's own rest frame (unit), shape (n, 3).
        end_local: The end-point's segment in the end joint's rest frame, shape (3,).
        rig: The ``erik.rig_model.Rig`` it was made from (``from_rig``), or None.
        source: The ``UsdSource`` of a foreign file (Blender, Maya, Houdini) it was read
            from: ``write_joint_animation(..., rig=this)`` then writes onto that file's
            skeleton (``write_joint_animation(..., source=...)``).
    """

    skeleton: Skeleton
    prim_path: str
    joint_tokens: tuple[str, ...]
    rest_rot: FloatArray
    rest_trans: FloatArray
    local_axes: FloatArray
    end_local: FloatArray
    rig: Rig | None = None
    source: Any = None

    @staticmethod
    def from_rig(
        rig: Rig, prim_path: str = "", joint_tokens: tuple[str, ...] | None = None, source: Any = None
    ) -> UsdRig:
        """The ``UsdRig`` of an ``erik.rig_model.Rig``: every field derived from it.

        Args:
            rig: The rig.
            prim_path: Its Skeleton prim ("" when not from a file).
            joint_tokens: Its joints' UsdSkel paths (default: a chain of valid identifiers of its names).
            source: The ``UsdSource`` it was read from, if any.
        """
        if joint_tokens is None:
            used: set[str] = set()
            toks: list[str] = []
            path = ""
            for nm in rig.names:
                path = f"{path}/{valid_token(nm, used)}" if path else valid_token(nm, used)
                toks.append(path)
            joint_tokens = tuple(toks)
        return UsdRig(
            rig.skeleton,
            prim_path,
            tuple(joint_tokens),
            np.array(rig.rest_rotations),
            np.array(rig.rest_translations),
            np.array(rig.local_axes),
            np.array(rig.end_segment),
            rig,
            source,
        )

    @staticmethod
    def canonical(skeleton: Skeleton) -> UsdRig:
        """erik's own form of ``skeleton``: identity rest rotations, ``a_k = RA_k``."""
        used: set[str] = set()
        tokens: list[str] = []
        path = ""
        for j in skeleton.joints:
            path = f"{path}/{valid_token(j.name, used)}" if path else valid_token(j.name, used)
            tokens.append(path)
        n = skeleton.n_joints
        trans = np.zeros((n, 3))
        trans[1:] = skeleton.segments[:-1]
        rot = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        return UsdRig(skeleton, "", tuple(tokens), rot, trans, np.array(skeleton.axes), np.array(skeleton.segments[-1]))


@dataclass(frozen=True, eq=False)
class JointAnimation:
    """A joint animation read from USD (a posture library is one too).

    Attributes:
        skeleton: The chain, in the solver's model (rest offsets folded in).
        joint_names: Joint names, root to end-point, length n.
        time_codes: USD time codes of the samples, shape (F,).
        times_s: The same in seconds (time code / timeCodesPerSecond), shape (F,).
        angles_rad: Joint angles [rad], shape (F, n).
        names: One name per sample (``erik:sampleNames``, or generated), length F.
        time_codes_per_second: The stage's timeCodesPerSecond.
        rig: The USD rig it was read from (``UsdRig``), to write results back onto it.
    """

    skeleton: Skeleton
    joint_names: tuple[str, ...]
    time_codes: FloatArray
    times_s: FloatArray
    angles_rad: FloatArray
    names: tuple[str, ...]
    time_codes_per_second: float = 24.0
    rig: UsdRig | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        for f in ("time_codes", "times_s", "angles_rad"):
            a = np.array(getattr(self, f), dtype=np.float64)
            a.flags.writeable = False
            object.__setattr__(self, f, a)
        object.__setattr__(self, "joint_names", tuple(self.joint_names))
        object.__setattr__(self, "names", tuple(self.names))

    def __len__(self) -> int:
        return len(self.time_codes)


def local_rotations(rig: UsdRig, angles_rad: ArrayLike) -> FloatArray:
    """UsdSkel local joint rotations R_k · QAA(a_k, θ_k), shape (F, n, 4) (w, x, y, z).

    Args:
        rig: The rig (``local_axes`` are unit).
        angles_rad: θ [rad], shape (F, n).
    """
    aa = quat_from_axis_angle(rig.local_axes, np.asarray(angles_rad, dtype=np.float64), unit_axis=True)
    return quat_multiply(rig.rest_rot, aa)


def joint_angle(rig: UsdRig, k: int, q: Quat) -> tuple[float, float]:
    """θ_k of joint k's local rotation ``q`` = R_k · QAA(a_k, θ_k), and how far ``q`` is from one.

    Returns:
        ``(θ [rad] in [−π, π], off)``: the twist about a_k after stripping the rest
        rotation, and the quaternion distance Z (docs/conventions.md §2) between the
        stripped rotation and QAA(a_k, θ) (0 for a pure rotation about a_k).
    """
    ql = qmul(qconj(qfrom_array(rig.rest_rot, k)), q)
    a = vfrom_array(rig.local_axes, k)
    theta = twist_angle(ql, a)
    return theta, qdist(ql, qaa(a, theta))


def angle_near(theta: float, centre: float) -> float:
    """θ + 2πk closest to ``centre`` [rad] (a rotation read back only knows θ mod 2π)."""
    return theta + 2.0 * math.pi * round((centre - theta) / (2.0 * math.pi))
