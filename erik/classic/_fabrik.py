"""FABRIK (Aristidou & Lasenby 2011; paper §2.3) with 1-DoF hinge constraints and joint limits.

One iteration is one pass of named phases (docs/classic-solvers.md, "FABRIK with 1-DoF
joints"): ``forward_reach`` (end → root: joint positions towards the goal point,
segment lengths kept, unconstrained), ``backward_reach`` (root → end: the positions
turned back into joint angles, where the hinge constraints and the limits are
enforced) and, for the orientation goal, ``end_roll`` (the end-point twister takes τ's
roll). ``goal_point`` is the point FABRIK chases. Arrays and return values as in
``erik.classic._loop``; P (n + 1, 3) are FABRIK's working joint positions.
"""

from __future__ import annotations

import math

import numpy as np

from .._clock import now
from .._jit import njit
from .._types import FloatArray, IntArray
from ..kinematics import fk_from_kernel, fk_kernel
from ..rotations import (
    Quat,
    Vec3,
    qaa,
    qconj,
    qdist,
    qfrom_array,
    qmul,
    qrot,
    twist_angle,
    vcross,
    vdot,
    vfrom_array,
    vnorm,
    vproj_plane,
    wrap_pi,
)
from ._layout import (
    F_BUDGET,
    F_STALLTOL,
    I_REGISTRY,
    I_SYM,
    INF,
    ST_MAX_ITERATIONS,
    TASK_AIM,
    TASK_ORIENTATION,
    TASK_POSITION,
    TINY,
)
from ._loop import clamp_angle, finish_stuck, measure, stop_status, track_best


@njit
def chain_reach(segs: FloatArray, seglen: FloatArray) -> float:
    """Fill ``seglen`` (n,) with |σ_k| and return the chain's reach Σ |σ_k| [length unit]."""
    n = segs.shape[0]
    reach = 0.0
    for k in range(n):
        seglen[k] = math.sqrt(segs[k, 0] ** 2 + segs[k, 1] ** 2 + segs[k, 2] ** 2)
        reach += seglen[k]
    return reach


@njit
def goal_point(task: int, goal: FloatArray, aim: Vec3, reach: float, pos: FloatArray) -> Vec3:
    """The point FABRIK chases: the position goal itself; for aim (goal = direction) and
    orientation (direction τ·aim) the point at the chain's reach along it, from the base."""
    gq = (goal[0], goal[1], goal[2], goal[3])
    if task == TASK_POSITION:
        gp = (goal[0], goal[1], goal[2])
    elif task == TASK_AIM:
        gp = (pos[0, 0] + reach * goal[0], pos[0, 1] + reach * goal[1], pos[0, 2] + reach * goal[2])
    else:
        d = qrot(gq, aim)
        gp = (pos[0, 0] + reach * d[0], pos[0, 1] + reach * d[1], pos[0, 2] + reach * d[2])
    return gp


@njit
def forward_reach(pos: FloatArray, gp: Vec3, seglen: FloatArray, reach: float, P: FloatArray) -> None:
    """Forward reaching, end → root: P (n + 1, 3) from the current positions ``pos``.

    The end goes to ``gp``; each joint moves onto the line to its successor at its
    segment's length. A goal at or beyond the reach (the aim goal always is) puts every
    joint on the line from the base to it (FABRIK's unreachable case).
    """
    n = seglen.shape[0]
    P[:, :] = pos[:, :]
    P[n, 0] = gp[0]
    P[n, 1] = gp[1]
    P[n, 2] = gp[2]
    gd = (gp[0] - pos[0, 0], gp[1] - pos[0, 1], gp[2] - pos[0, 2])
    gdn = vnorm(gd)
    if gdn >= reach * (1.0 - 1e-9) and gdn > TINY:
        cum = 0.0
        for m in range(n + 1):
            P[m, 0] = pos[0, 0] + cum * gd[0] / gdn
            P[m, 1] = pos[0, 1] + cum * gd[1] / gdn
            P[m, 2] = pos[0, 2] + cum * gd[2] / gdn
            if m < n:
                cum += seglen[m]
    for kk in range(n if gdn < reach * (1.0 - 1e-9) else 0):
        k = n - 1 - kk
        L = seglen[k]
        if L < TINY:
            P[k, :] = P[k + 1, :]
            continue
        dv = (P[k, 0] - P[k + 1, 0], P[k, 1] - P[k + 1, 1], P[k, 2] - P[k + 1, 2])
        dn = vnorm(dv)
        if dn < TINY:
            dv = (pos[k, 0] - pos[k + 1, 0], pos[k, 1] - pos[k + 1, 1], pos[k, 2] - pos[k + 1, 2])
            dn = vnorm(dv)
        if dn < TINY:
            continue
        P[k, 0] = P[k + 1, 0] + L * dv[0] / dn
        P[k, 1] = P[k + 1, 1] + L * dv[1] / dn
        P[k, 2] = P[k + 1, 2] + L * dv[2] / dn


@njit(inline="always")
def plain_hinge(axes: FloatArray, segs: FloatArray, counted: IntArray, k: int) -> bool:
    """Joint k is one of FABRIK's plain hinges: counted by the posture term and not
    turning about its own segment (the posture term also counts a twister right after a
    zero-length bender, docs/conventions.md §2; FABRIK treats that one as a twister)."""
    if counted[k] == 0:
        return False
    a0, a1, a2 = axes[k, 0], axes[k, 1], axes[k, 2]
    s0, s1, s2 = segs[k, 0], segs[k, 1], segs[k, 2]
    dot = a0 * s0 + a1 * s1 + a2 * s2
    return dot * dot < (1.0 - 1e-6) ** 2 * (a0 * a0 + a1 * a1 + a2 * a2) * (s0 * s0 + s1 * s1 + s2 * s2)


@njit
def backward_reach(
    axes: FloatArray,
    segs: FloatArray,
    lim: FloatArray,
    counted: IntArray,
    it: int,
    P: FloatArray,
    th: FloatArray,
    bases: FloatArray,
    orients: FloatArray,
    pos: FloatArray,
) -> None:
    """Backward reaching, root → end: the hinge projection and the limits, angles ``th`` [rad].

    A 1-DoF joint can only turn the rest of the chain rigidly about its axis; it takes
    the turn that best carries the current joints k+1 … n onto their forward-reaching
    positions P (weighted least squares on the plane ⊥ the axis, weight 1/(m − k): the
    next joint counts most, as in FABRIK's own rule), clamped into its limits. With one
    point this is FABRIK's hinge projection; the further points let twisters and hinges
    whose children bend about other axes turn the child's plane where the goal needs
    it. FK after every joint keeps ``pos`` and ``th`` consistent.
    """
    n = axes.shape[0]
    for k in range(n):
        a = qrot(qfrom_array(bases, k), vfrom_array(axes, k))
        sn = 0.0
        cs = 0.0
        for m in range(k + 1, n + 1):
            # every other pass a hinge uses the next joint only (FABRIK's own rule),
            # so that the passes share no fixed point but the goal's
            if it % 2 == 1 and plain_hinge(axes, segs, counted, k) and m > k + 1:
                break
            u = vproj_plane((pos[m, 0] - pos[k, 0], pos[m, 1] - pos[k, 1], pos[m, 2] - pos[k, 2]), a)
            v = vproj_plane((P[m, 0] - pos[k, 0], P[m, 1] - pos[k, 1], P[m, 2] - pos[k, 2]), a)
            wgt = 1.0 / (m - k)
            sn += wgt * vdot(a, vcross(u, v))
            cs += wgt * vdot(u, v)
        if abs(sn) + abs(cs) > 1e-12:
            th[k] = clamp_angle(th[k] + math.atan2(sn, cs), lim[k, 0], lim[k, 1])
        fk_from_kernel(axes, segs, th, bases, orients, pos, k)


@njit
def end_roll(
    axes: FloatArray,
    segs: FloatArray,
    lim: FloatArray,
    th: FloatArray,
    bases: FloatArray,
    orients: FloatArray,
    pos: FloatArray,
    goal_q: Quat,
    aim: Vec3,
    sym: bool,
) -> None:
    """Turn the end-point twister (if any) to the roll closest to goal_q (or to goal_q
    turned by π about the aim axis under SymmetricEndpoint)."""
    n = axes.shape[0]
    k = n - 1
    a = qrot(qfrom_array(bases, k), vfrom_array(axes, k))
    best = th[k]
    besterr = INF
    for c in range(2 if sym else 1):
        g = goal_q
        if c == 1:
            g = qmul(goal_q, qaa(aim, math.pi))
        phi = wrap_pi(twist_angle(qmul(g, qconj(qfrom_array(orients, k))), a))
        cand = clamp_angle(th[k] + phi, lim[k, 0], lim[k, 1])
        om = qmul(qmul(qfrom_array(bases, k), qaa(vfrom_array(axes, k), cand)), (1.0, 0.0, 0.0, 0.0))
        err = qdist(goal_q, om)
        if sym:
            err = min(err, qdist(qmul(goal_q, qaa(aim, math.pi)), om))
        if err < besterr - 1e-15:
            besterr = err
            best = cand
    th[k] = best
    fk_from_kernel(axes, segs, th, bases, orients, pos, k)


@njit
def max_change(th: FloatArray, before: FloatArray) -> float:
    """max_k |θ_k − θ_k before| [rad]."""
    moved = 0.0
    for k in range(th.shape[0]):
        moved = max(moved, abs(th[k] - before[k]))
    return moved


@njit
def fabrik_solve(
    axes: FloatArray,
    segs: FloatArray,
    lim: FloatArray,
    counted: IntArray,
    pmask: FloatArray,
    root_dir: FloatArray,
    aim_arr: FloatArray,
    fp: FloatArray,
    ip: IntArray,
    task: int,
    goal: FloatArray,
    tau_arr: FloatArray,
    init: FloatArray,
    posture: FloatArray,
    opos: FloatArray,
    out: FloatArray,
) -> tuple[int, int, float]:
    """FABRIK (Aristidou & Lasenby 2011) with 1-DoF hinge constraints and joint limits.

    Per pass: ``forward_reach`` towards ``goal_point``, ``backward_reach`` back into
    joint angles, and ``end_roll`` for the orientation goal when the end-point is a
    twister; FK after every joint keeps positions and angles consistent, so the result
    is a valid joint vector.

    Goals: position (goal = point); aim (goal = direction; FABRIK chases the point at
    the chain's reach along it, from the base); orientation (aim at τ's pointing
    direction, then the end-point twister takes τ's roll). ``pmask`` and ``posture``
    are unused (no posture task).
    """
    n = axes.shape[0]
    aim = (aim_arr[0], aim_arr[1], aim_arr[2])
    tau = (tau_arr[0], tau_arr[1], tau_arr[2], tau_arr[3])
    registry = ip[I_REGISTRY] == 1
    sym = ip[I_SYM] == 1
    th = init.copy()
    best = init.copy()
    bases = np.empty((n, 4))
    orients = np.empty((n, 4))
    pos = np.empty((n + 1, 3))
    P = np.empty((n + 1, 3))
    e = np.empty(3)
    seglen = np.empty(n)
    reach = chain_reach(segs, seglen)
    st = np.array([INF, INF, 0.0])
    t0 = now() if fp[F_BUDGET] < INF else 0.0
    gq = (goal[0], goal[1], goal[2], goal[3])
    fk_kernel(axes, segs, th, bases, orients, pos)
    gp = goal_point(task, goal, aim, reach, pos)
    status = ST_MAX_ITERATIONS
    it = 0
    while True:
        res, metric = measure(task, goal, aim, registry, counted, root_dir, fp, sym, tau, orients, pos, opos, e)
        track_best(metric, res, th, best, st, fp[F_STALLTOL])
        status = stop_status(registry, metric, res, fp, ip, it, st, t0)
        if status >= 0:
            break
        it += 1
        forward_reach(pos, gp, seglen, reach, P)
        before = th.copy()
        backward_reach(axes, segs, lim, counted, it, P, th, bases, orients, pos)
        if task == TASK_ORIENTATION and not plain_hinge(axes, segs, counted, n - 1):
            end_roll(axes, segs, lim, th, bases, orients, pos, gq, aim, sym)
        if max_change(th, before) < 1e-14:
            status = finish_stuck(
                task, goal, aim, registry, counted, root_dir, fp, sym, tau, orients, pos, opos, e, th, best, st
            )
            break
    out[:] = best[:]
    return status, it, st[1]
