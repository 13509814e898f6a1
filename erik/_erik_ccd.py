"""Coordinate descent kernels of ERIK: BWCD_Posture, BWCD_Solution, CCD (Algorithms 19–22).

Also the orientation CCD for chains whose end-point is not a twister (outside the paper)
and one NonConvCCDTrick attempt (Algorithm 3, lines 23–28). Each works on one set of
frames (``Frames``: the solution Θ or the working posture Ψ) of the chain; data layout
and the bundles: ``erik._erik_base``.
"""

from __future__ import annotations

import math

from ._erik_base import (
    G_AXIS,
    TINY,
    Chain,
    Frames,
    Scratch,
    aim_of,
    ccd_test,
    end_direction,
    end_twist,
    fk_from,
    geo_vec,
    score_keep,
    solution_frames,
)
from ._jit import njit
from ._types import FloatArray
from .error_function import orientation_error_kernel
from .hyperparameters import KernelParams
from .joint_model import safe_angle
from .rotations import Quat, Vec3, qaa, qconj, qfrom_array, qmul, qrot, twist_angle, vec_angle, vnorm, vproj_plane


@njit
def bwcd_posture(chain: Chain, prm: KernelParams, f: Frames, tdir: Vec3) -> None:
    """BWCD_Posture (Algorithm 19): aim the posture ``f`` at τ⃗, root first, no joint limits.

    Worked in angle space with FK after each joint, which moves the positions exactly as
    the Cartesian listing does (lines 15–26). At most ``prm.max_ccd`` sweeps, until
    CCDTest meets ``prm.ccd_precision``.
    """
    geo = chain.geo
    aim = aim_of(chain)
    precision = prm.ccd_precision
    pth, pQ, pOm = f.th, f.Q, f.Om
    n = pth.shape[0]
    for _ in range(prm.max_ccd):
        for k in range(n):
            pd = end_direction(pOm, aim)
            ok, _e = ccd_test(tdir, pd, precision)
            if ok:
                return
            r = qrot(qfrom_array(pQ, k), geo_vec(geo, k, G_AXIS))
            pdp = vproj_plane(pd, r)
            tdp = vproj_plane(tdir, r)
            if vnorm(pdp) > TINY and vnorm(tdp) > TINY:
                a = vec_angle(pdp, tdp, r)
                if abs(a) > 1e-12:
                    pth[k] += a
                    fk_from(geo, f, k)
        ok, _e = ccd_test(tdir, end_direction(pOm, aim), precision)
        if ok:
            return


@njit
def avoid_joint_edge(lim: FloatArray, th: FloatArray, k: int, delta: float) -> None:
    """AvoidJointEdge (§7.1): step δ [rad] away from a limit joint k of ``th`` sits on."""
    if th[k] <= lim[k, 0] + 1e-12:
        th[k] = min(lim[k, 0] + delta, lim[k, 1])
    elif th[k] >= lim[k, 1] - 1e-12:
        th[k] = max(lim[k, 1] - delta, lim[k, 0])


@njit
def bwcd_solution(chain: Chain, prm: KernelParams, f: Frames, tau: Quat, tdir: Vec3) -> None:
    """BWCD_Solution (Algorithm 21): root-first coordinate descent on the frames ``f``,
    within limits, towards τ⃗ ``tdir``; then the end-point twister's roll towards τ."""
    geo, lim = chain.geo, chain.lim
    aim = aim_of(chain)
    precision = prm.ccd_precision
    th, Q, Om = f.th, f.Q, f.Om
    n = th.shape[0]
    for _ in range(prm.max_ccd):
        eod = end_direction(Om, aim)
        for k in range(n):
            ok, _e = ccd_test(tdir, eod, precision)
            if ok:
                end_twist(chain, prm, f, tau)
                return
            r = qrot(qfrom_array(Q, k), geo_vec(geo, k, G_AXIS))
            top = vproj_plane(tdir, r)
            eop = vproj_plane(eod, r)
            if vnorm(top) > TINY and vnorm(eop) > TINY:
                th[k] = safe_angle(lim[k, 0], lim[k, 1], th[k] + vec_angle(eop, top, r), False)
                fk_from(geo, f, k)
                eod = end_direction(Om, aim)
        ok, _e = ccd_test(tdir, eod, precision)
        if ok:
            break
    end_twist(chain, prm, f, tau)


@njit
def ccd(chain: Chain, prm: KernelParams, f: Frames, tau: Quat, tdir: Vec3) -> None:
    """CCD (Algorithm 22): end-point-first coordinate descent on the frames ``f``, within
    limits (δ off them with ``prm.avoid_edges``), towards τ⃗ ``tdir``; then the
    end-point twister's roll towards τ."""
    geo, lim = chain.geo, chain.lim
    aim = aim_of(chain)
    precision = prm.ccd_precision
    avoid = prm.avoid_edges
    delta = prm.delta
    th, Q, Om = f.th, f.Q, f.Om
    n = th.shape[0]
    err = 1e4
    ed = end_direction(Om, aim)
    for _ in range(prm.max_ccd):
        last = err
        for kk in range(n):
            k = n - 1 - kk
            ok, err = ccd_test(tdir, ed, precision)
            if ok:
                end_twist(chain, prm, f, tau)
                return
            r = qrot(qfrom_array(Q, k), geo_vec(geo, k, G_AXIS))
            tdp = vproj_plane(tdir, r)
            edp = vproj_plane(ed, r)
            if vnorm(tdp) > TINY and vnorm(edp) > TINY:
                th[k] = safe_angle(lim[k, 0], lim[k, 1], th[k] + vec_angle(edp, tdp, r), False)
                if avoid:
                    avoid_joint_edge(lim, th, k, delta)
                fk_from(geo, f, k)
                ed = end_direction(Om, aim)
        ok, err = ccd_test(tdir, ed, precision)
        if ok:
            break
        # Algorithm 22, line 29: stop when the error no longer changes
        if abs(err - last) <= precision:
            break
    end_twist(chain, prm, f, tau)


@njit
def orientation_ccd(chain: Chain, prm: KernelParams, f: Frames, tau: Quat) -> None:
    """End-point-first coordinate descent of the frames ``f`` on the full end orientation
    (the lecture's CCD with an orientation goal), for chains whose end-point is not a
    twister.

    Outside the paper: its skeletons all end in a twister, which sets the end roll
    (BWTwist) once the direction is reached. Without one, the roll must come from the
    other joints, which the direction-only CCD (Algorithm 22) never asks of them. Each
    joint takes the rotation about its axis closest to what the end needs (the twist of
    Q_k⁻¹·τ·R_k⁻¹, R_k the rotation of the chain after it), within its limits, also
    against τ flipped about its aim axis when SymmetricEndpoint is on. At most
    ``prm.max_ccd`` sweeps.
    """
    geo, lim, jf = chain.geo, chain.lim, chain.jf
    aim = aim_of(chain)
    sym = prm.symmetric
    th, Q, Om = f.th, f.Q, f.Om
    n = th.shape[0]
    for _ in range(prm.max_ccd):
        before = orientation_error_kernel(qfrom_array(Om, n - 1), tau, aim, sym)
        for kk in range(n):
            k = n - 1 - kk
            ax = geo_vec(geo, k, G_AXIS)
            qk = qfrom_array(Q, k)
            rest = qmul(qconj(qfrom_array(Om, k)), qfrom_array(Om, n - 1))
            best = th[k]
            besterr = orientation_error_kernel(qfrom_array(Om, n - 1), tau, aim, sym)
            for c in range(2 if sym else 1):
                t = tau if c == 0 else qmul(tau, qaa(aim, math.pi))
                want = twist_angle(qmul(qmul(qconj(qk), t), qconj(rest)), ax)
                cand = safe_angle(lim[k, 0], lim[k, 1], want, jf[k, 0] == 1)
                e = orientation_error_kernel(qmul(qmul(qk, qaa(ax, cand)), rest), tau, aim, sym)
                if e < besterr - 1e-15:
                    besterr = e
                    best = cand
            if best != th[k]:
                th[k] = best
                fk_from(geo, f, k)
        after = orientation_error_kernel(qfrom_array(Om, n - 1), tau, aim, sym)
        if before - after < 1e-9:
            break


@njit
def ccd_trick(chain: Chain, prm: KernelParams, f: Frames, tau: Quat, tdir: Vec3) -> None:
    """One NonConvCCDTrick attempt from the frames ``f``: CCD (Algorithm 22), then BWCD.

    CCD keeps joints δ off their limits (AvoidEdges, Algorithm 22 line 18); one
    BWCD_Solution pass without that margin then recovers the aiming precision. A chain
    whose end-point is not a twister also gets the orientation CCD.
    """
    ccd(chain, prm, f, tau, tdir)
    bwcd_solution(chain, prm, f, tau, tdir)
    if chain.jf[f.th.shape[0] - 1, 0] == 0:
        orientation_ccd(chain, prm, f, tau)


@njit
def ccd_attempt(chain: Chain, prm: KernelParams, tau: Quat, tdir: Vec3, s: Scratch) -> float:
    """One NonConvCCDTrick attempt from Θ = ``s.th`` (frames current): ``ccd_trick``, then
    SolutionOK's bookkeeping (``score_keep``); returns the attempt's combined error."""
    ccd_trick(chain, prm, solution_frames(s), tau, tdir)
    return score_keep(chain, prm, tau, s)
