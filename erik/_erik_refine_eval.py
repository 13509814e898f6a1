"""FK and the combined error for the posture refinement, flat (beyond the paper).

The refinement (``erik._erik_refine``) evaluates the combined error (Eq. 19) hundreds of
times per solve, so these kernels do the same arithmetic as ``erik.kinematics.fk_from_kernel``
and ``erik._erik_base.solution_error`` (same operations in the same order, so the same
bits) but index the bundles' arrays element by element: no array slices, no array
arguments handed down a chain of calls (each costs reference counting in compiled code;
measured ≈ 4 × the arithmetic on a 5-joint chain). ``predict`` scores a one-joint step
without any FK. Data layout: ``erik._erik_base``.
"""

from __future__ import annotations

import math

from ._erik_base import G_AXIS, G_SEG, Chain, Scratch, aim_of, geo_vec
from ._jit import njit
from ._types import FloatArray
from .error_function import orientation_error_kernel
from .hyperparameters import KernelParams
from .rotations import Quat, qaa, qfrom_array, qmul, qrot


@njit
def fk_flat(chain: Chain, th: FloatArray, Q: FloatArray, Om: FloatArray, pos: FloatArray, start: int) -> None:
    """ApplyFK(Θ, start) (§7.1, Eq. 18): joints ``start``… from joint ``start``'s basis
    Q (n, 4) and position ρ (n + 1, 3); ``start`` 0 is the whole chain from Q_0 = I, ρ_0 = 0."""
    n = th.shape[0]
    geo = chain.geo
    if start == 0:
        q = (1.0, 0.0, 0.0, 0.0)
        p0 = p1 = p2 = 0.0
        pos[0, 0] = 0.0
        pos[0, 1] = 0.0
        pos[0, 2] = 0.0
    else:
        q = (Q[start, 0], Q[start, 1], Q[start, 2], Q[start, 3])
        p0, p1, p2 = pos[start, 0], pos[start, 1], pos[start, 2]
    for k in range(start, n):
        Q[k, 0], Q[k, 1], Q[k, 2], Q[k, 3] = q
        q = qmul(q, qaa((geo[k, G_AXIS, 0], geo[k, G_AXIS, 1], geo[k, G_AXIS, 2]), th[k]))
        Om[k, 0], Om[k, 1], Om[k, 2], Om[k, 3] = q
        sg = qrot(q, (geo[k, G_SEG, 0], geo[k, G_SEG, 1], geo[k, G_SEG, 2]))
        p0, p1, p2 = p0 + sg[0], p1 + sg[1], p2 + sg[2]
        pos[k + 1, 0] = p0
        pos[k + 1, 1] = p1
        pos[k + 1, 2] = p2


@njit
def _posture(chain: Chain, alpha: float, s: Scratch, k: int, rot: Quat) -> float:
    """Algorithm 6 as ``erik.error_function.posture_error_kernel`` (same sums) of Θ's
    positions ``s.pos`` against Ψ's ``s.opos``, with the segment vectors from joint k down
    turned by ``rot`` (k = n: none turned)."""
    n = s.th.shape[0]
    pos, opos, jf = s.pos, s.opos, chain.jf
    s0, s1, s2 = chain.root[0], chain.root[1], chain.root[2]
    t0, t1, t2 = s0, s1, s2
    err = 0.0
    norm = 0.0
    w = 1.0
    for j in range(n):
        if jf[j, 1] == 0:
            continue
        u0, u1, u2 = pos[j + 1, 0] - pos[j, 0], pos[j + 1, 1] - pos[j, 1], pos[j + 1, 2] - pos[j, 2]
        if j >= k:
            u0, u1, u2 = qrot(rot, (u0, u1, u2))
        v0, v1, v2 = opos[j + 1, 0] - opos[j, 0], opos[j + 1, 1] - opos[j, 1], opos[j + 1, 2] - opos[j, 2]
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


@njit
def error_flat(chain: Chain, prm: KernelParams, tau: Quat, s: Scratch) -> float:
    """The combined error (Eq. 19, Algorithm 4) of Θ's frames in the scratch: the same
    value as ``solution_error(...)[0]``."""
    n = s.th.shape[0]
    eo = orientation_error_kernel(qfrom_array(s.Om, n - 1), tau, aim_of(chain), prm.symmetric)
    ep = _posture(chain, prm.alpha, s, n, (1.0, 0.0, 0.0, 0.0))
    return prm.w_orientation * eo + prm.w_posture * ep


@njit
def predict(chain: Chain, prm: KernelParams, tau: Quat, s: Scratch, k: int, a: float) -> float:
    """Combined error of Θ with joint k at angle a [rad], without FK: turning joint k by
    h = a − θ_k turns everything below it by R = QAA(a_k, h) about its world axis a_k
    through ρ_k, so Ω_EE' = R·Ω_EE and every segment vector from k down is R·u (exact up
    to rounding, ≈ 1e-16). Frames of Θ current; nothing changes."""
    n = s.th.shape[0]
    rot = qaa(qrot(qfrom_array(s.Q, k), geo_vec(chain.geo, k, G_AXIS)), a - s.th[k])
    eo = orientation_error_kernel(qmul(rot, qfrom_array(s.Om, n - 1)), tau, aim_of(chain), prm.symmetric)
    return prm.w_orientation * eo + prm.w_posture * _posture(chain, prm.alpha, s, k, rot)
