"""The ERIK error function (paper §3.6, Eq. 19–22, Algorithms 4–6; docs/conventions.md §2).

Exposed on its own so that any solver's output can be scored the same way::

    >>> import erik, numpy as np
    >>> sk = erik.preset("C")
    >>> e = erik.score(sk, np.zeros(5), target_wxyz=[1, 0, 0, 0], posture_angles=np.zeros(5))
    >>> float(e.combined)
    0.0
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._jit import njit
from ._types import ArrayLike, BoolArray, FloatArray, IntArray
from .errors import SolverError
from .hyperparameters import Hyperparameters
from .inputs import check_target
from .kinematics import forward_kinematics
from .rotations import (
    Quat,
    Vec3,
    qaa,
    qdist,
    qmul,
    qrot,
    quat_distance,
    quat_from_axis_angle,
    quat_multiply,
    quat_rotate,
)
from .skeleton import Skeleton


@njit(inline="always")
def orientation_error_kernel(end_q: Quat, target: Quat, aim: Vec3, symmetric: bool) -> float:
    """Algorithm 5: Z(τ, Ω_EE), and with SymmetricEndpoint also Z(τ, QAA(Ω_EE·aim, π)·Ω_EE).

    ``end_q`` and ``target`` are unit quaternions (w, x, y, z); ``aim`` is the end-point's
    pointing axis in its own frame (+Y for the presets). Returns the error in [0, 1].
    """
    e = qdist(target, end_q)
    if symmetric:
        xi = qmul(qaa(qrot(end_q, aim), math.pi), end_q)
        e2 = qdist(target, xi)
        if e2 < e:
            e = e2
    return e


@njit(inline="always")
def posture_error_kernel(
    counted: IntArray, root_dir: FloatArray, alpha: float, pos_sol: FloatArray, pos_post: FloatArray
) -> float:
    """Algorithm 6 with unit directions, divided by Λ_PostureNorm (Eq. 22).

    For the i-th counted joint (``counted_joints``: not a twister, non-zero segment, or a
    twister's segment right after a zero-length bender) the bend between the
    previous counted segment and this one, ``d = 1 − (1 + ŝ·û)/2``, is compared between
    solution and posture with weight α^i. The "previous" direction starts as the root's
    rest segment direction ``root_dir`` (3,). ``counted`` (n,) int64 marks the counted
    joints; ``pos_sol`` and ``pos_post`` (n + 1, 3) are the joint positions of solution
    and posture. Returns the error in [0, 1].
    """
    n = counted.shape[0]
    s0 = root_dir[0]
    s1 = root_dir[1]
    s2 = root_dir[2]
    t0 = s0
    t1 = s1
    t2 = s2
    err = 0.0
    norm = 0.0
    w = 1.0
    for k in range(n):
        if counted[k] == 0:
            continue
        u0 = pos_sol[k + 1, 0] - pos_sol[k, 0]
        u1 = pos_sol[k + 1, 1] - pos_sol[k, 1]
        u2 = pos_sol[k + 1, 2] - pos_sol[k, 2]
        v0 = pos_post[k + 1, 0] - pos_post[k, 0]
        v1 = pos_post[k + 1, 1] - pos_post[k, 1]
        v2 = pos_post[k + 1, 2] - pos_post[k, 2]
        nu = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        nv = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        if nu < 1e-12 or nv < 1e-12:
            continue
        u0 /= nu
        u1 /= nu
        u2 /= nu
        v0 /= nv
        v1 /= nv
        v2 /= nv
        d_su = 1.0 - (1.0 + (s0 * u0 + s1 * u1 + s2 * u2)) * 0.5
        d_tv = 1.0 - (1.0 + (t0 * v0 + t1 * v1 + t2 * v2)) * 0.5
        err += w * abs(d_tv - d_su)
        norm += w
        w *= alpha
        s0, s1, s2 = u0, u1, u2
        t0, t1, t2 = v0, v1, v2
    if norm <= 0.0:
        return 0.0
    return err / norm


class ErrorTerms(NamedTuple):
    """Scores of one solution (all in [0, 1]).

    Attributes:
        combined: ``w_o · orientation + w_p · posture`` (Eq. 19).
        orientation: ε_orientation (Eq. 20), unweighted.
        posture: ε_posture (Eq. 21), unweighted.
    """

    combined: float
    orientation: float
    posture: float


def counted_joints(skeleton: Skeleton) -> IntArray:
    """int64 mask (n,): 1 where a joint's segment enters the posture error (Eq. 21–22).

    A joint counts when its segment is non-zero and it is not a twister (Algorithm 6), and
    also a twister whose non-zero segment comes right after a bender with a zero-length
    segment (only zero-length segments between them): that bender's bend shows in no
    segment but this one — a robot wrist written as a zero-length bender and then a
    twister carrying the offset, as every joint pair of a KUKA iiwa's URDF. Without it such
    a chain's posture term counts nothing. On a chain without zero-length segments (every
    preset) the mask is Algorithm 6's (docs/conventions.md §2).
    """
    seg_len = np.linalg.norm(skeleton.segments, axis=1)
    twister = skeleton.is_twister
    out: IntArray = ((~twister) & (seg_len > 1e-12)).astype(np.int64)
    carried = False  # a zero-length bender above, only zero-length segments since
    for k in range(skeleton.n_joints):
        if seg_len[k] > 1e-12:
            if twister[k] and carried:
                out[k] = 1
            carried = False
        elif not twister[k]:
            carried = True
    return out


def aim_axis(skeleton: Skeleton) -> FloatArray:
    """The end-point's pointing axis in its own frame, shape (3,) (+Y for the presets).

    ``skeleton.aim`` when declared (a rig's aim, docs/own-rig.md), else the direction of
    the last non-zero segment (docs/conventions.md §1).
    """
    if skeleton.aim is not None:
        declared: FloatArray = np.array(skeleton.aim, dtype=np.float64)
        return declared
    out: FloatArray = skeleton.segment_directions[-1].copy()
    return out


def root_direction(skeleton: Skeleton) -> FloatArray:
    """Unit rest direction of the root's segment, shape (3,) (Algorithm 6, line 3)."""
    out: FloatArray = skeleton.segment_directions[0].copy()
    return out


def score(
    skeleton: Skeleton,
    angles: ArrayLike,
    target_wxyz: ArrayLike,
    posture_angles: ArrayLike,
    orientation_weight: float | None = None,
    posture_weight: float | None = None,
    error_aggravation: float | None = None,
    symmetric_endpoint: bool | None = None,
    *,
    hyperparameters: Hyperparameters | None = None,
) -> ErrorTerms:
    """Score a solution with the paper's error function (Algorithms 4–6).

    The weights, α and the SymmetricEndpoint switch come from ``hyperparameters`` (the
    solver's defaults, ``erik.Hyperparameters()``, when None); each keyword given
    overrides its field.

    Args:
        skeleton: The chain.
        angles: Solution joint angles [rad], shape (n_joints,).
        target_wxyz: Target orientation of the end-point, (w, x, y, z), unit.
        posture_angles: Target posture [rad], shape (n_joints,) (may violate limits).
        orientation_weight, posture_weight: w_o, w_p of Eq. 19; None: from the hyperparameters.
        error_aggravation: α of Eq. 21–22; None: from the hyperparameters.
        symmetric_endpoint: apply the SymmetricEndpoint extension (Eq. 20); None: from
            the hyperparameters.
        hyperparameters: Where the values not given come from.
    Returns:
        ErrorTerms(combined, orientation, posture); ``posture`` is unweighted.
    """
    hp = Hyperparameters() if hyperparameters is None else hyperparameters
    if not isinstance(hp, Hyperparameters):
        raise SolverError(f"hyperparameters must be erik.Hyperparameters, got {type(hp).__name__}")
    w_o = hp.orientation_weight if orientation_weight is None else orientation_weight
    w_p = hp.posture_weight if posture_weight is None else posture_weight
    alpha = hp.error_aggravation if error_aggravation is None else error_aggravation
    sym = hp.symmetric_endpoint if symmetric_endpoint is None else symmetric_endpoint
    tq = check_target(target_wxyz)
    sol = forward_kinematics(skeleton, angles)
    post = forward_kinematics(skeleton, posture_angles)
    end_q = sol.orientations[-1]
    aim = aim_axis(skeleton)
    eo = orientation_error_kernel(
        (float(end_q[0]), float(end_q[1]), float(end_q[2]), float(end_q[3])),
        (float(tq[0]), float(tq[1]), float(tq[2]), float(tq[3])),
        (aim[0], aim[1], aim[2]),
        bool(sym),
    )
    ep = posture_error_kernel(
        counted_joints(skeleton), root_direction(skeleton), float(alpha), sol.positions, post.positions
    )
    return ErrorTerms(w_o * eo + w_p * ep, float(eo), float(ep))


def literal_orientation(
    skeleton: Skeleton, angles_rad: ArrayLike, targets_wxyz: ArrayLike, symmetric: bool
) -> tuple[FloatArray, BoolArray]:
    """The literal orientation error and whether the §3.9 half turn is the closer end-point.

    For any solver's answers (the classic solvers report these like ERIK does):
    ``Z(τ, Ω_EE)`` against the target as given (Algorithm 5 without SymmetricEndpoint),
    and, with ``symmetric``, whether ``QAA(Ω_EE·aim, π)·Ω_EE`` is nearer the target.

    Args:
        skeleton: The chain (``RA_k``, the aim of ``aim_axis``).
        angles_rad: Solutions [rad], shape (..., n).
        targets_wxyz: Unit targets (w, x, y, z), shape (..., 4) (broadcast against the angles).
        symmetric: The solver's SymmetricEndpoint switch.
    Returns:
        ``(literal (...,), half_turn_used (...,) bool)``.
    """
    th = np.asarray(angles_rad, dtype=np.float64)
    om = np.zeros(th.shape[:-1] + (4,))
    om[..., 0] = 1.0
    for k in range(skeleton.n_joints):  # Ω = Π_k QAA(RA_k, θ_k) (docs/conventions.md §1)
        om = quat_multiply(om, quat_from_axis_angle(skeleton.axes[k], th[..., k], unit_axis=True))
    tau = np.asarray(targets_wxyz, dtype=np.float64)
    tau = tau / np.linalg.norm(tau, axis=-1, keepdims=True)
    literal = quat_distance(tau, om)
    if not symmetric:
        return literal, np.zeros(literal.shape, dtype=bool)
    v = quat_rotate(om, aim_axis(skeleton))  # the aim in the world: QAA(v, π) = (0, v)
    half = np.concatenate([np.zeros(v.shape[:-1] + (1,)), v], axis=-1)
    used: BoolArray = quat_distance(tau, quat_multiply(half, om)) < literal
    return literal, used
