"""The iterative loop of Algorithm 1 (paper §2.3) and the bookkeeping every classic loop shares.

Every solve keeps the best angles seen (Algorithm 1, lines 8–10) and stops on the
lecture's three conditions (close enough, the iteration cap, no improvement) or on the
time budget; ``measure``, ``track_best``, ``stop_status`` and ``finish_stuck`` are those
pieces, used by the Jacobian loop here, by CCD (``_ccd``) and by FABRIK (``_fabrik``).
The bookkeeping array ``st`` (3,) is [best metric, its residual, iterations without
improvement]. In the registry interface (``registry``) the metric is the paper's
combined error (Algorithms 4–6), in the single tasks the task's residual.

Arrays shared by every solve (one skeleton, n joints): ``axes`` (n, 3) rotation axes
RA_k and ``segs`` (n, 3) segments σ_k (``erik.Skeleton``); ``lim`` (n, 2) [min, max]
[rad]; ``counted`` (n,) int64, the posture error's joints (``erik.error_function.counted_joints``:
a non-zero segment that is not a twister's, or a twister's right after a zero-length bender;
FABRIK's plain hinges are the counted joints that are not twisters, ``_fabrik.plain_hinge``); ``pmask`` (n,) the
diagonal of the posture Jacobian J₂ (§4.0.4: identity with the first and the last joint
zeroed when they are twisters); ``root_dir`` (3,) and ``aim_arr`` (3,) the root's rest
segment direction and the end-point's pointing axis (``erik.error_function``); ``fp`` /
``ip`` the options (``erik.classic._layout``). Every solve returns ``(status, iterations,
residual)`` with ``status`` an index into ``erik.result.STATUSES`` and writes the best
angles seen [rad], which always lie inside the limits, to ``out``.
"""

from __future__ import annotations

import math

import numpy as np

from .._clock import now
from .._jit import njit
from .._types import FloatArray, IntArray
from ..error_function import orientation_error_kernel, posture_error_kernel
from ..kinematics import fk_kernel
from ..rotations import Quat, Vec3, qfrom_array, wrap_pi
from ._layout import (
    F_AGGR,
    F_BUDGET,
    F_DMAX,
    F_MAXSTEP,
    F_STALLTOL,
    F_THR,
    F_TOL,
    F_WO,
    F_WP,
    I_LIMITS,
    I_MAXIT,
    I_METHOD,
    I_POSTURE,
    I_REGISTRY,
    I_STALL,
    I_SYM,
    INF,
    LIMITS_ZERO_COLUMN,
    ST_CONVERGED,
    ST_MAX_ITERATIONS,
    ST_STUCK,
    ST_TIME_BUDGET,
)
from ._steps import clamp_max_abs, jacobian_step
from ._tasks import task_error, task_jacobian


@njit
def score_solution(
    counted: IntArray,
    root_dir: FloatArray,
    aim: Vec3,
    fp: FloatArray,
    sym: bool,
    tau: Quat,
    orients: FloatArray,
    pos: FloatArray,
    opos: FloatArray,
) -> tuple[float, float, float]:
    """The paper's error function (Algorithms 4–6): (combined, orientation, posture).

    ``opos`` (n + 1, 3) are the posture's joint positions (forward kinematics of Ψ).
    """
    n = orients.shape[0]
    eo = orientation_error_kernel(qfrom_array(orients, n - 1), tau, aim, sym)
    ep = posture_error_kernel(counted, root_dir, fp[F_AGGR], pos, opos)
    return fp[F_WO] * eo + fp[F_WP] * ep, eo, ep


@njit
def measure(
    task: int,
    goal: FloatArray,
    aim: Vec3,
    registry: bool,
    counted: IntArray,
    root_dir: FloatArray,
    fp: FloatArray,
    sym: bool,
    tau: Quat,
    orients: FloatArray,
    pos: FloatArray,
    opos: FloatArray,
    e: FloatArray,
) -> tuple[float, float]:
    """(residual of the task, value the loop minimises and tests); fills the task error ``e`` (3,)."""
    res = task_error(task, goal, aim, orients, pos, e)
    if registry:
        c, _eo, _ep = score_solution(counted, root_dir, aim, fp, sym, tau, orients, pos, opos)
        return res, c
    return res, res


@njit
def finish_stuck(
    task: int,
    goal: FloatArray,
    aim: Vec3,
    registry: bool,
    counted: IntArray,
    root_dir: FloatArray,
    fp: FloatArray,
    sym: bool,
    tau: Quat,
    orients: FloatArray,
    pos: FloatArray,
    opos: FloatArray,
    e: FloatArray,
    th: FloatArray,
    best: FloatArray,
    st: FloatArray,
) -> int:
    """Nothing can move any more (a local minimum, or every joint on a limit): score the
    final pose, keep it if best, and say whether it is nevertheless within tolerance."""
    res, metric = measure(task, goal, aim, registry, counted, root_dir, fp, sym, tau, orients, pos, opos, e)
    track_best(metric, res, th, best, st, fp[F_STALLTOL])
    if (registry and metric <= fp[F_THR]) or (not registry and res <= fp[F_TOL]):
        return ST_CONVERGED
    return ST_STUCK


@njit
def track_best(metric: float, res: float, th: FloatArray, best: FloatArray, st: FloatArray, stall_tol: float) -> None:
    """Best-solution tracking (Algorithm 1, lines 8–10) and the no-improvement counter.

    ``st`` = [best metric, its residual, iterations without improvement].
    """
    improved = st[0] == INF or metric < st[0] - stall_tol * abs(st[0]) - 1e-15
    if metric < st[0]:
        st[0] = metric
        st[1] = res
        best[:] = th[:]
    if improved:
        st[2] = 0.0
    else:
        st[2] += 1.0


@njit
def stop_status(
    registry: bool, metric: float, res: float, fp: FloatArray, ip: IntArray, it: int, st: FloatArray, t0: float
) -> int:
    """The lecture's three stopping conditions and the time budget: a status, or -1 to go on.

    ``t0`` [s] is the start time (``erik._clock.now``), read only with a finite budget.
    """
    if registry:
        if metric <= fp[F_THR]:
            return ST_CONVERGED
    elif res <= fp[F_TOL]:
        return ST_CONVERGED
    if it >= ip[I_MAXIT]:
        return ST_MAX_ITERATIONS
    if ip[I_STALL] > 0 and st[2] >= ip[I_STALL]:
        return ST_STUCK
    if fp[F_BUDGET] < INF and now() - t0 >= fp[F_BUDGET]:
        return ST_TIME_BUDGET
    return -1


@njit
def clamp_angle(desired: float, lo: float, hi: float) -> float:
    """``desired`` [rad] if some 2π-equivalent of it lies in [lo, hi], else the limit
    closest to it on the circle (the best feasible angle of a one-joint rotation whose
    error grows with the angular distance from ``desired``); used by CCD and FABRIK."""
    two_pi = 2.0 * math.pi
    for c in range(3):
        a = desired
        if c == 1:
            a = desired + two_pi
        elif c == 2:
            a = desired - two_pi
        if lo <= a <= hi:
            return a
    if abs(wrap_pi(desired - lo)) <= abs(wrap_pi(desired - hi)):
        return lo
    return hi


@njit
def clamp_mag(e: FloatArray, d_max: float) -> None:
    """ClampMag (Eq. 8): scale the task error ``e`` (3,) in place so that |e| <= D_max."""
    en = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    if en > d_max:
        f = d_max / en
        e[0] *= f
        e[1] *= f
        e[2] *= f


@njit
def limited_step(
    method: int,
    J: FloatArray,
    e: FloatArray,
    fp: FloatArray,
    use_posture: bool,
    zero_column: bool,
    lim: FloatArray,
    pmask: FloatArray,
    posture: FloatArray,
    th: FloatArray,
    Jw: FloatArray,
    pm: FloatArray,
    post_err: FloatArray,
    locked: IntArray,
    U: FloatArray,
    s: FloatArray,
    V: FloatArray,
    work: FloatArray,
    dth: FloatArray,
) -> None:
    """Δθ (n,) [rad] of the step rule with step clamping and the lecture's zero-column limit rule.

    A joint that would leave its range is marked in ``locked`` (+1 upper, −1 lower
    limit), its Jacobian column (in ``Jw``) and posture row (in ``pm``) are zeroed and
    Δθ is solved again, until no new joint locks (at most n + 1 solves). With
    ``zero_column`` False the first Δθ is kept (plain clipping follows).
    """
    n = J.shape[1]
    for j in range(n):
        post_err[j] = posture[j] - th[j]
        locked[j] = 0
    for _rep in range(n + 1):
        for j in range(n):
            keep = 1.0 if locked[j] == 0 else 0.0
            Jw[0, j] = J[0, j] * keep
            Jw[1, j] = J[1, j] * keep
            Jw[2, j] = J[2, j] * keep
            pm[j] = pmask[j] * keep
        jacobian_step(method, Jw, e, fp, use_posture, pm, post_err, U, s, V, work, dth)
        clamp_max_abs(dth, fp[F_MAXSTEP])
        if not zero_column:
            break
        newlock = False
        for j in range(n):
            if locked[j] == 0:
                if th[j] + dth[j] > lim[j, 1] + 1e-12:
                    locked[j] = 1
                    newlock = True
                elif th[j] + dth[j] < lim[j, 0] - 1e-12:
                    locked[j] = -1
                    newlock = True
        if not newlock:
            break


@njit
def apply_step(th: FloatArray, dth: FloatArray, locked: IntArray, lim: FloatArray) -> float:
    """θ ← clip(θ + Δθ) in place, a locked joint moved exactly onto its limit; returns max |Δθ| [rad]."""
    n = th.shape[0]
    mx = 0.0
    for j in range(n):
        if locked[j] == 1:
            dth[j] = lim[j, 1] - th[j]
        elif locked[j] == -1:
            dth[j] = lim[j, 0] - th[j]
        th[j] = min(max(th[j] + dth[j], lim[j, 0]), lim[j, 1])
        if abs(dth[j]) > mx:
            mx = abs(dth[j])
    return mx


@njit
def jacobian_solve(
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
    """Algorithm 1 with one of the Jacobian step rules and the lecture's practicalities.

    Per iteration: e = ClampMag(t − s, D_max) (Eq. 8); Δθ from the step rule;
    Δθ scaled so that no joint moves more than ``max_step``; with the zero-column
    limit rule, a joint that would leave its range gets its Jacobian column (and its
    posture row) zeroed and Δθ is solved again, the locked joint being moved exactly
    onto the limit it was heading for; θ ← clip(θ + Δθ).

    ``goal`` (4,) the task's goal, ``tau_arr`` (4,) τ for the scoring, ``init`` (n,) the
    start and ``posture`` (n,) Ψ [rad], ``opos`` (n + 1, 3) Ψ's joint positions.
    """
    n = axes.shape[0]
    aim = (aim_arr[0], aim_arr[1], aim_arr[2])
    tau = (tau_arr[0], tau_arr[1], tau_arr[2], tau_arr[3])
    method = ip[I_METHOD]
    registry = ip[I_REGISTRY] == 1
    sym = ip[I_SYM] == 1
    use_posture = ip[I_POSTURE] == 1
    zero_column = ip[I_LIMITS] == LIMITS_ZERO_COLUMN
    k = min(3, n)
    th = init.copy()
    best = init.copy()
    bases = np.empty((n, 4))
    orients = np.empty((n, 4))
    pos = np.empty((n + 1, 3))
    J = np.empty((3, n))
    Jw = np.empty((3, n))
    e = np.empty(3)
    U = np.empty((3, k))
    s = np.empty(k)
    V = np.empty((n, k))
    work = np.empty(n)
    dth = np.empty(n)
    post_err = np.empty(n)
    pm = np.empty(n)
    locked = np.zeros(n, dtype=np.int64)
    st = np.array([INF, INF, 0.0])
    t0 = now() if fp[F_BUDGET] < INF else 0.0
    status = ST_MAX_ITERATIONS
    it = 0
    fk_kernel(axes, segs, th, bases, orients, pos)
    while True:
        res, metric = measure(task, goal, aim, registry, counted, root_dir, fp, sym, tau, orients, pos, opos, e)
        track_best(metric, res, th, best, st, fp[F_STALLTOL])
        status = stop_status(registry, metric, res, fp, ip, it, st, t0)
        if status >= 0:
            break
        it += 1
        clamp_mag(e, fp[F_DMAX])
        task_jacobian(task, axes, aim, bases, orients, pos, J)
        limited_step(
            method,
            J,
            e,
            fp,
            use_posture,
            zero_column,
            lim,
            pmask,
            posture,
            th,
            Jw,
            pm,
            post_err,
            locked,
            U,
            s,
            V,
            work,
            dth,
        )
        mx = apply_step(th, dth, locked, lim)
        fk_kernel(axes, segs, th, bases, orients, pos)
        if mx < 1e-14:
            # nothing can move any more: a local minimum (or every joint on a limit)
            status = finish_stuck(
                task, goal, aim, registry, counted, root_dir, fp, sym, tau, orients, pos, opos, e, th, best, st
            )
            break
    out[:] = best[:]
    return status, it, st[1]
