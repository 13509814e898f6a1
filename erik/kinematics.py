"""Forward kinematics (docs/conventions.md §1; SetOriFromParent / SetPosFromParent, §7.1)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._jit import njit
from ._types import ArrayLike, FloatArray
from .errors import TargetError
from .rotations import qaa, qfrom_array, qmul, qrot, qstore, vfrom_array
from .skeleton import Skeleton


@njit
def fk_kernel(
    axes: FloatArray, segs: FloatArray, angles: FloatArray, bases: FloatArray, orients: FloatArray, pos: FloatArray
) -> None:
    """Fill ``bases`` Q_k, ``orients`` Ω_k (n, 4) and ``pos`` ρ_k (n + 1, 3) in place.

    From ``axes`` RA_k and ``segs`` σ_k (n, 3) and ``angles`` θ_k (n,) [rad]:
    ``Q_0 = I``, ``Ω_k = Q_k · QAA(RA_k, θ_k)``, ``Q_{k+1} = Ω_k``,
    ``ρ_0 = 0``, ``ρ_{k+1} = ρ_k + Ω_k σ_k``; row n of ``pos`` is the Superpoint.
    """
    qstore(bases, 0, (1.0, 0.0, 0.0, 0.0))
    pos[0, 0] = 0.0
    pos[0, 1] = 0.0
    pos[0, 2] = 0.0
    fk_from_kernel(axes, segs, angles, bases, orients, pos, 0)


@njit
def fk_from_kernel(
    axes: FloatArray,
    segs: FloatArray,
    angles: FloatArray,
    bases: FloatArray,
    orients: FloatArray,
    pos: FloatArray,
    start: int,
) -> None:
    """ApplyFK(Θ, k): recompute joints ``start``…n-1 from joint ``start``'s basis/position.

    Arrays and shapes as in ``fk_kernel``; quaternions (w, x, y, z).
    """
    n = axes.shape[0]
    q = qfrom_array(bases, start)
    p = (pos[start, 0], pos[start, 1], pos[start, 2])
    for k in range(start, n):
        qstore(bases, k, q)
        q = qmul(q, qaa(vfrom_array(axes, k), angles[k]))
        qstore(orients, k, q)
        s = qrot(q, vfrom_array(segs, k))
        p = (p[0] + s[0], p[1] + s[1], p[2] + s[2])
        pos[k + 1, 0] = p[0]
        pos[k + 1, 1] = p[1]
        pos[k + 1, 2] = p[2]


class Pose(NamedTuple):
    """Result of forward kinematics.

    Attributes:
        positions: World positions ρ_k, shape (n_joints + 1, 3); the last row is the
            Superpoint (tip of the end-point's segment).
        orientations: World orientations Ω_k of each joint's segment after its own
            rotation, shape (n_joints, 4), (w, x, y, z). Row n-1 is the end-point's.
        bases: World bases Q_k (= Ω_{k-1}, identity for the root), shape (n_joints, 4).
    """

    positions: FloatArray
    orientations: FloatArray
    bases: FloatArray


def forward_kinematics(skeleton: Skeleton, angles: ArrayLike) -> Pose:
    """Positions and orientations of every joint.

    Args:
        skeleton: The chain.
        angles: Joint angles [rad], shape (n_joints,). Limits are not applied (a
            posture may lie outside them).
    Returns:
        Pose with positions shape (n_joints + 1, 3) (last row: the Superpoint),
        world orientations shape (n_joints, 4) and bases shape (n_joints, 4), (w, x, y, z).
    """
    a = np.ascontiguousarray(skeleton.check_angles(angles, "angles"), dtype=np.float64)
    if a.ndim != 1:
        raise TargetError(f"angles must have shape ({skeleton.n_joints},), got {a.shape}")
    n = skeleton.n_joints
    bases = np.empty((n, 4))
    orients = np.empty((n, 4))
    pos = np.empty((n + 1, 3))
    fk_kernel(skeleton.axes, skeleton.segments, a, bases, orients, pos)
    return Pose(pos, orients, bases)
