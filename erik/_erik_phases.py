"""ForwardPhase and BackwardPhase of ERIK with their helpers (Algorithms 8–18).

SafeTwist (Algorithm 12) on the solution and on the warped posture,
PropagateRollUp (Algorithm 10), LocalSwing with the LALUT (Algorithm 13), FinishForward
(Algorithm 14), BackwardChildRoll (Algorithm 16) and FinishBackward (Algorithm 18).
Data layout and the bundles (``Chain``, ``Lut``, ``Scratch``, ``Frames``): ``erik._erik_base``.
"""

from __future__ import annotations

import math

from ._erik_base import (
    G_AXIS,
    G_PDIR,
    G_POA,
    G_SDIR,
    TINY,
    Chain,
    Frames,
    Lut,
    Scratch,
    bw_twist,
    end_twist,
    fk_from,
    geo_vec,
)
from ._jit import njit
from ._types import FloatArray, IntArray
from .hyperparameters import KernelParams
from .joint_model import lalut_query, latitude, nearest_turn, safe_angle
from .rotations import (
    Quat,
    Vec3,
    qaa,
    qconj,
    qfrom_array,
    qfrom_two_vectors,
    qmul,
    qnormalize,
    qrot,
    qstore,
    twist_angle,
    vcross,
    vdot,
    vec_angle,
    vnorm,
    vproj_plane,
    vscale,
    wrap_pi,
)


@njit
def safe_twist(lim: FloatArray, k: int, theta: float) -> float:
    """SafeTwist (Algorithm 12, lines 1–2): the twist wrapped into (−π, π], then clamped.

    Lines 3–6 (the half-turn alternative β = (θ − θ′) mod π, with the pitches above
    flipped) act on the warped posture: see ``safe_twist_posture``.
    """
    return safe_angle(lim[k, 0], lim[k, 1], theta, True)


@njit
def local_swing(geo: FloatArray, lim: FloatArray, lut: Lut, k: int, t_local: Vec3) -> tuple[float, float]:
    """LocalSwing (Algorithm 13): SafeAngle(LALUT(TargetLatitude(k, t))) for both hemispheres,
    ``t_local`` the target segment direction in joint k's basis; ``geo``, ``lim`` as in
    ``Chain``.

    Returns the angle of the latitude's own hemisphere and the one of the other
    hemisphere (BackwardPhase, lines 14–16, chooses between them). Per joint in both
    phases: it takes ``Chain``'s two arrays it reads, not the bundle, whose other arrays'
    reference counting it would pay per call.
    """
    pdir = geo_vec(geo, k, G_PDIR)
    lam = latitude(t_local, pdir, geo_vec(geo, k, G_POA))
    goal = vdot(t_local, pdir)
    a0 = safe_angle(lim[k, 0], lim[k, 1], _refine(geo, k, lalut_query(lut.lat, lut.ang, lut.len, k, lam), goal), False)
    a1 = safe_angle(lim[k, 0], lim[k, 1], _refine(geo, k, lalut_query(lut.lat, lut.ang, lut.len, k, -lam), goal), False)
    return a0, a1


@njit
def _refine(geo: FloatArray, k: int, a: float, goal: float) -> float:
    """Two Newton steps on S(a)·P = goal from the LALUT's interpolated angle.

    The table is linear between samples; this removes its interpolation error (up to
    one table step) so that, e.g., a posture that already meets its target is kept
    exactly. A step that would not reduce the residual is not taken.
    """
    ax = geo_vec(geo, k, G_AXIS)
    sd = geo_vec(geo, k, G_SDIR)
    pdir = geo_vec(geo, k, G_PDIR)
    for _ in range(2):
        s = qrot(qaa(ax, a), sd)
        f = vdot(s, pdir) - goal
        df = vdot(vcross(ax, s), pdir)
        if abs(df) < 1e-6 or abs(f) < 1e-15:
            break
        a2 = a - f / df
        if abs(a2 - a) > 0.05:
            break
        f2 = vdot(qrot(qaa(ax, a2), sd), pdir) - goal
        if abs(f2) >= abs(f):
            break
        a = a2
    return a


@njit
def best_swing(geo: FloatArray, lim: FloatArray, lut: Lut, k: int, basis: Quat, d_world: Vec3) -> float:
    """The swing angle [rad] of joint k (basis Q_k) whose segment direction comes closest
    to world direction d; ``geo``, ``lim`` as in ``Chain`` (per joint: the arrays, not the
    bundle, as ``local_swing``)."""
    ax = geo_vec(geo, k, G_AXIS)
    sd = geo_vec(geo, k, G_SDIR)
    t_local = qrot(qconj(basis), d_world)
    a0, a1 = local_swing(geo, lim, lut, k, t_local)
    # exact refinement: the angle that best aligns the segment with t in the plane ⊥ RA
    sp = vproj_plane(sd, ax)
    tp = vproj_plane(t_local, ax)
    a2 = a0
    if vnorm(sp) > TINY and vnorm(tp) > TINY:
        a2 = safe_angle(lim[k, 0], lim[k, 1], vec_angle(sp, tp, ax), False)
    best = a0
    bd = -2.0
    for c in range(3):
        a = a0
        if c == 1:
            a = a1
        elif c == 2:
            a = a2
        dd = vdot(qrot(qaa(ax, a), sd), t_local)
        if dd > bd + 1e-12:
            bd = dd
            best = a
    return best


@njit
def finish_forward(t: Quat, ax: Vec3, a: float) -> Quat:
    """FinishForward (Algorithm 14, line 5) with PropagateRollDown (Algorithm 9).

    The basis that makes Ω_k = τ_k exactly once the joint takes angle ``a``:
    ``τ_k · QAA(RA_k, a)⁻¹``. It becomes the parent's target, so whatever rotation the
    joint could not produce (its residual roll and swing) is handed down the chain.
    """
    return qnormalize(qmul(t, qconj(qaa(ax, a))))


@njit
def finish_backward(geo: FloatArray, f: Frames, k: int) -> None:
    """FinishBackward (Algorithm 18): the frames ``f`` of k and below from k's (new) angle."""
    fk_from(geo, f, k)


@njit
def forward_phase(chain: Chain, lut: Lut, prm: KernelParams, s: Scratch, tau: Quat, first: bool) -> None:
    """ForwardPhase (Algorithm 8) over the whole chain, end-point → root, towards aux_τ ``tau``.

    For joint k with target orientation τ_k (aux_τ for the end-point, the child's
    forward basis otherwise; Algorithm 3 line 8):

    * its candidate basis is the posture's basis on the first iteration, later the
      solution's basis turned (TBasis, line 5) so that the parent segment points where
      the posture's does;
    * a twister takes the twist of QDiff(basis, τ_k) about its axis (the yaw + roll of
      lines 35, 41; see the comment below) through SafeTwist; at the end-point with
      SymmetricEndpoint a roll beyond a quarter turn flips the target instead (lines
      36–39); any other joint takes LocalSwing of τ_k's segment direction (line 43), in
      whichever hemisphere points closer;
    * FinishForward (Algorithm 14): the basis becomes τ_k · L(θ_k)⁻¹, so the part of τ_k
      the joint cannot produce is handed down to the parent (PropagateRollDown).

    Reads Θ's bases ``s.Q`` and Ψ's ``s.pQ``, ``s.ppos``; writes the angles ``s.th``, the
    per-joint targets ``s.fT`` (n, 4) and forward bases ``s.fQ`` (n, 4).
    """
    geo, lim, jf = chain.geo, chain.lim, chain.jf
    sym = prm.symmetric
    th, Q, pQ, ppos, fT, fQ = s.th, s.Q, s.pQ, s.ppos, s.fT, s.fQ
    n = th.shape[0]
    t = tau
    for kk in range(n):
        k = n - 1 - kk
        qstore(fT, k, t)
        ax = geo_vec(geo, k, G_AXIS)
        if first:
            basis = qfrom_array(pQ, k)
        else:
            basis = qfrom_array(Q, k)
            if k > 0:
                # Algorithm 8, line 5: turn the basis so the parent segment matches Ψ's
                cur = qrot(basis, geo_vec(geo, k, G_PDIR))
                want = (ppos[k, 0] - ppos[k - 1, 0], ppos[k, 1] - ppos[k - 1, 1], ppos[k, 2] - ppos[k - 1, 2])
                if vnorm(want) > TINY:
                    basis = qnormalize(qmul(qfrom_two_vectors(cur, want), basis))
        d = qmul(qconj(basis), t)  # QDiff(Θ_kQ, τ): the rotation asked of the joint
        if jf[k, 0] == 1:
            tw = twist_angle(d, ax)
            if k == n - 1 and sym:
                # Algorithm 8, lines 36–39: a symmetric end-point never rolls more than
                # a quarter turn; the rest is a half-turn flip of the target about its
                # aim axis (τ · QAA(Ŷ, π)), which the error function accepts as equal.
                if tw > 0.5 * math.pi or tw < -0.5 * math.pi:
                    t = qmul(t, qaa(geo_vec(geo, k, G_SDIR), math.pi))
                    qstore(fT, k, t)
                    d = qmul(qconj(basis), t)
                    tw = twist_angle(d, ax)
            # Algorithm 8, lines 35 and 41 take SafeTwist(yaw + roll) of the YPR split
            # (Algorithm 11); we take the swing-twist angle about the axis, which equals
            # yaw + roll when the pitch is zero and measured better on skeleton C (mean
            # combined error 0.0219 against 0.0282 with yaw + roll).
            a = safe_twist(lim, k, tw)
        else:
            tseg = qrot(d, geo_vec(geo, k, G_SDIR))
            a0, a1 = local_swing(geo, lim, lut, k, tseg)
            a = a0
            s0 = vdot(qrot(qaa(ax, a0), geo_vec(geo, k, G_SDIR)), tseg)
            s1 = vdot(qrot(qaa(ax, a1), geo_vec(geo, k, G_SDIR)), tseg)
            if s1 > s0:
                a = a1
        th[k] = a
        t = finish_forward(t, ax, a)
        qstore(fQ, k, t)


@njit
def backward_child_roll(geo: FloatArray, lim: FloatArray, f: Frames, k: int, d_world: Vec3) -> None:
    """Re-twist joint k's twister parent in the frames ``f`` so that d_world falls in k's
    rotation plane; ``geo``, ``lim`` as in ``Chain`` (per joint: the arrays, not the
    bundle, as ``local_swing``).

    BackwardChildRoll (Algorithm 16) with Algorithm 15, lines 27–40: the parent turns
    about its world axis r_p until joint k's world axis is perpendicular to d_world
    (in the plane ⊥ r_p its projection becomes ±(r_p × d)); of the two half-turn
    solutions the one needing no clamping, then the smaller turn, wins. FK is re-run
    from the parent.
    """
    th = f.th
    p = k - 1
    rp = qrot(qfrom_array(f.Q, p), geo_vec(geo, p, G_AXIS))
    rk = qrot(qfrom_array(f.Q, k), geo_vec(geo, k, G_AXIS))
    rkp = vproj_plane(rk, rp)
    dn = vcross(rp, d_world)
    if vnorm(rkp) <= TINY or vnorm(dn) <= TINY:
        return
    best = th[p]
    cost = 1e9
    for c in range(2):
        g = vec_angle(rkp, dn if c == 0 else vscale(dn, -1.0), rp)
        want = nearest_turn(lim[p, 0], lim[p, 1], wrap_pi(th[p] + g))
        got = safe_twist(lim, p, want)
        e = abs(got - want) + 1e-3 * abs(g)
        if e < cost:
            cost = e
            best = got
    th[p] = best
    fk_from(geo, f, p)


@njit
def backward_phase(chain: Chain, lut: Lut, prm: KernelParams, f: Frames, fT: FloatArray) -> None:
    """BackwardPhase (Algorithm 15) of the solution frames ``f`` over the whole chain,
    root → end-point, towards the forward phase's per-joint targets ``fT`` (n, 4).

    Each joint's basis comes from its parent (SetFrameFromParent); it then realises its
    forward target τ_k as well as one degree of freedom can:

    * a twister twists by BWTwist towards τ_k (the end-point twister also tries τ
      flipped about its aim axis under SymmetricEndpoint, lines 6–10);
    * any other joint whose parent is a twister first re-twists that parent so that
      the target direction of its segment falls in its rotation plane (lines 27–40),
      choosing the smaller of the two half-turn solutions;
    * then it takes the LALUT angle of the target segment direction, in its own
      hemisphere or the other, whichever points closer (lines 12–26).
    """
    geo, lim, jf = chain.geo, chain.lim, chain.jf
    th, Q, Om, pos = f.th, f.Q, f.Om, f.pos
    n = th.shape[0]
    Q[0, 0] = 1.0
    Q[0, 1] = 0.0
    Q[0, 2] = 0.0
    Q[0, 3] = 0.0
    pos[0, 0] = 0.0
    pos[0, 1] = 0.0
    pos[0, 2] = 0.0
    fk_from(geo, f, 0)
    for k in range(n):
        # SetFrameFromParent: Q[k] is current, as FK is re-run after every change below
        ax = geo_vec(geo, k, G_AXIS)
        tk = qfrom_array(fT, k)
        if jf[k, 0] == 1:
            if k == n - 1:
                end_twist(chain, prm, f, tk)
            else:
                th[k] = safe_twist(lim, k, th[k] + bw_twist(tk, qfrom_array(Om, k), ax))
                finish_backward(geo, f, k)
            continue
        d_world = qrot(tk, geo_vec(geo, k, G_SDIR))
        if k > 0 and jf[k - 1, 0] == 1:
            backward_child_roll(geo, lim, f, k, d_world)
        th[k] = best_swing(geo, lim, lut, k, qfrom_array(Q, k), d_world)
        finish_backward(geo, f, k)


@njit
def propagate_roll_up(lim: FloatArray, th: FloatArray, flip: IntArray, k: int) -> None:
    """PropagateRollUp(QAA(Ŷ, π), k, Θ, bFlip=True) (Algorithm 10) on angles.

    Twister k turns by half a turn and every later joint whose axis is perpendicular to
    the twister's negates its angle: the chain's joint positions stay exactly where they
    were, and the end-point only rolls by π about the twister's axis (``flip[k, j]`` = 1
    marks the joints to negate; row k is all zero when the chain below k does not allow
    the flip).
    """
    n = th.shape[0]
    a = th[k] + math.pi
    if a > math.pi:
        a -= 2.0 * math.pi
    th[k] = nearest_turn(lim[k, 0], lim[k, 1], a)
    for j in range(k + 1, n):
        if flip[k, j] == 1:
            th[j] = -th[j]


@njit
def _outside(lim: FloatArray, th: FloatArray) -> float:
    """Total distance [rad] of the angles outside their limits."""
    s = 0.0
    for k in range(th.shape[0]):
        if th[k] < lim[k, 0]:
            s += lim[k, 0] - th[k]
        elif th[k] > lim[k, 1]:
            s += th[k] - lim[k, 1]
    return s


@njit
def safe_twist_posture(chain: Chain, pth: FloatArray) -> None:
    """SafeTwist (Algorithm 12, lines 3–6) on the warped posture.

    Twists are wrapped into (−π, π] and then to the turn nearest their range; a
    twister the warp turned out of its range takes its half-turn alternative with the
    pitches above it flipped (PropagateRollUp with bFlip) when that brings the posture
    nearer its limits. The shape is unchanged. ``pth`` (n,) [rad] is changed in place.
    """
    jf, lim, flip = chain.jf, chain.lim, chain.flip
    for k in range(pth.shape[0]):
        if jf[k, 0] == 1:
            pth[k] = nearest_turn(lim[k, 0], lim[k, 1], wrap_pi(pth[k]))
    for k in range(pth.shape[0]):
        if flip[k, k] == 1:
            alt = pth.copy()
            propagate_roll_up(lim, alt, flip, k)
            if _outside(lim, alt) < _outside(lim, pth) - 1e-9:
                pth[:] = alt[:]
