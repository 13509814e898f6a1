"""CalculateERIK (Algorithm 3): the main loop, the non-convergence tricks, one solve.

``erik_pipeline`` is the paper's algorithm for one posture and target; ``erik_solve``
adds the posture refinement and the rescue of ``erik._erik_refine`` when the
hyperparameters ask for them. The batch entry points are in ``erik._erik_batch``;
``erik.solver.Solver`` calls them. The best-solution bookkeeping of SolutionOK
(Algorithm 7) and SelectBestSolution (§7.1) live here too. Data layout and the bundles
(``Chain``, ``Lut``, ``Scratch``): ``erik._erik_base``.
"""

from __future__ import annotations

import math

from ._erik_base import (
    CODE_BAD_POSTURE,
    CODE_BAD_PREVIOUS,
    CODE_CONVERGED,
    CODE_MAX_ITERATIONS,
    CODE_STUCK,
    G_AXIS,
    ST_CANDIDATES,
    ST_HALF_TURN,
    ST_LITERAL,
    Chain,
    Frames,
    Lut,
    Scratch,
    aim_of,
    fk_all,
    geo_vec,
    hash01,
    literal_orientation,
    posture_frames,
    score_keep,
    solution_error,
    solution_frames,
)
from ._erik_ccd import avoid_joint_edge, bwcd_posture, bwcd_solution, ccd_attempt
from ._erik_continuity import continuity_select
from ._erik_phases import backward_phase, forward_phase, safe_twist_posture
from ._erik_refine_eval import fk_flat
from ._erik_rescue import refine_and_rescue, refine_previous
from ._jit import njit
from ._types import FloatArray
from .hyperparameters import KernelParams
from .joint_model import nearest_turn, safe_angle
from .rotations import Quat, Vec3, qaa, qfrom_array, qmul, qnormalize, qrot


@njit
def offset_trick(chain: Chain, th: FloatArray, Q: FloatArray, tau: Quat, delta: float) -> Quat:
    """NonConvOffsetTrick (§7.1): turn aux_τ by ±δ about the root's and its child's axes."""
    n = th.shape[0]
    lim = chain.lim
    out = tau
    for k in range(min(2, n) - 1, -1, -1):
        r = qrot(qfrom_array(Q, k), geo_vec(chain.geo, k, G_AXIS))
        s = delta if abs(th[k] - lim[k, 0]) > abs(th[k] - lim[k, 1]) else -delta
        out = qmul(qaa(r, s), out)
    return qnormalize(out)


@njit
def _main_loop(chain: Chain, lut: Lut, prm: KernelParams, s: Scratch, tau: Quat, tdir0: Vec3) -> int:
    """Algorithm 3, lines 6–22, from the warped posture in (s.pQ, s.ppos).

    Updates ``s.best`` / ``s.state`` (``state[3]`` counts the iterations). Returns
    ``CODE_CONVERGED`` when a solution within the threshold was found, ``CODE_STUCK``
    when non-convergence was detected (after the offset trick, Algorithm 3 lines 20–22,
    was tried once), ``CODE_MAX_ITERATIONS`` at the iteration cap.
    """
    aim = aim_of(chain)
    sol = solution_frames(s)
    aux_tau = tau
    tdir = tdir0
    tried_offset = False
    hist0 = 1e9
    hist1 = 1e9
    it = 0
    while it < prm.max_iterations:
        it += 1
        s.state[3] += 1.0
        forward_phase(chain, lut, prm, s, aux_tau, it == 1)
        backward_phase(chain, lut, prm, sol, s.fT)
        # SolutionOK (Algorithm 7) with best-solution tracking
        if score_keep(chain, prm, tau, s) <= prm.threshold:
            return CODE_CONVERGED
        bwcd_solution(chain, prm, sol, aux_tau, tdir)
        e = score_keep(chain, prm, tau, s)
        if e <= prm.threshold:
            return CODE_CONVERGED
        # NonConversionDetected (§3.1, §3.3.1): the best error has not improved over
        # the last two iterations, or the error repeats itself (a cycle). A single
        # worse step is allowed (a root twist may be readjusting the chain).
        stalled = s.state[0] >= hist1 - 1e-9 and hist1 >= hist0 - 1e-9 and it >= 3
        cycling = abs(e - hist0) < 1e-12 and it >= 3
        hist0 = hist1
        hist1 = s.state[0]
        if stalled or cycling:
            if prm.offset_trick and not tried_offset:
                # NonConvOffsetTrick (Algorithm 3, lines 20–22), seeded magnitude
                tried_offset = True
                u = hash01(prm.seed, tau[0], tau[1], tau[2], tau[3] + s.ppos[1, 0])
                aux_tau = offset_trick(chain, s.th, s.Q, aux_tau, prm.delta * (0.5 + u))
                tdir = qrot(aux_tau, aim)
                hist0 = 1e9
                hist1 = 1e9
                continue
            return CODE_STUCK
    return CODE_MAX_ITERATIONS


@njit
def _start(chain: Chain, prm: KernelParams, s: Scratch, has_prev: bool) -> None:
    """InitializeSolution (Algorithm 2): the target posture's positions ``s.opos`` (for
    the posture error, Algorithm 6), the previous solution (the zero pose when none is
    given, clamped) scored as the first best; ``s.pth`` = Ψ, the state reset."""
    n = s.posture.shape[0]
    lim = chain.lim
    geo = chain.geo
    s.pth[:] = s.posture[:]
    s.th[:] = 0.0
    s.best[:] = 0.0
    s.state[:] = 0.0
    tg = s.target
    tau = (tg[0], tg[1], tg[2], tg[3])
    # Ψ's own positions go to ``s.opos`` (``s.ppos`` will hold the warped posture's)
    fk_all(geo, Frames(s.pth, s.pQ, s.pOm, s.opos))
    for k in range(n):
        s.th[k] = safe_angle(lim[k, 0], lim[k, 1], s.previous[k] if has_prev else 0.0, False)
    fk_all(geo, solution_frames(s))
    s.state[0], s.state[1], s.state[2] = solution_error(chain, prm, tau, s.Om, s.pos, s.opos)
    s.best[:] = s.th[:]


@njit
def erik_pipeline(chain: Chain, lut: Lut, prm: KernelParams, s: Scratch, has_prev: bool) -> int:
    """CalculateERIK (Algorithm 3) of ``s.target`` and ``s.posture`` (warm start
    ``s.previous`` when ``has_prev``). The best solution is left in ``s.best`` and its
    errors in ``s.state`` [combined, orientation, posture, iterations]; returns a
    ``CODE_*`` (why the main loop stopped; converged also when a CCD trick got there).
    """
    n = s.posture.shape[0]
    lim = chain.lim
    geo = chain.geo
    aim = aim_of(chain)
    tg = s.target
    tau = (tg[0], tg[1], tg[2], tg[3])
    # Algorithm 2 (InitializeSolution). Line 5 (end-point twister: τ · twist of Ψ) is
    # not applied: the target prescribes the end-point's roll and the error is scored
    # against the unmodified τ, so adding the posture's end twist could only hurt.
    tdir = qrot(tau, aim)
    _start(chain, prm, s, has_prev)

    # Algorithm 3, line 3: BWCD-warp the posture towards τ⃗ (no limits)
    psi = posture_frames(s)
    fk_all(geo, psi)
    bwcd_posture(chain, prm, psi, tdir)
    safe_twist_posture(chain, s.pth)
    if prm.avoid_edges:
        # AvoidPostureJointEdges (line 5)
        for k in range(n):
            avoid_joint_edge(lim, s.pth, k, prm.delta)
    fk_all(geo, psi)

    code = _main_loop(chain, lut, prm, s, tau, tdir)
    if code != CODE_CONVERGED and prm.ccd_trick:
        # NonConvCCDTrick: CCD from the current solution (Algorithm 3, line 24) ...
        if ccd_attempt(chain, prm, tau, tdir, s) > prm.threshold:
            # ... and from the zero pose (line 28)
            for k in range(n):
                s.th[k] = safe_angle(lim[k, 0], lim[k, 1], 0.0, False)
            fk_all(geo, solution_frames(s))
            ccd_attempt(chain, prm, tau, tdir, s)
    if s.state[0] <= prm.threshold:
        code = CODE_CONVERGED
    return code


@njit
def erik_solve(chain: Chain, lut: Lut, prm: KernelParams, s: Scratch, has_prev: bool) -> int:
    """One solve: the pipeline (SelectBestSolution: ``s.best``), then, with
    ``prm.refine``, the posture refinement and the rescue (``erik._erik_refine``).

    Results: ``s.best`` (n,) [rad] and ``s.state`` [combined, orientation, posture,
    iterations]; returns the ``CODE_*`` status (``CODE_BAD_POSTURE`` /
    ``CODE_BAD_PREVIOUS`` for a non-finite input, nothing solved).
    """
    n = s.posture.shape[0]
    for k in range(n):
        if not math.isfinite(s.posture[k]):
            return CODE_BAD_POSTURE
        if has_prev and not math.isfinite(s.previous[k]):
            return CODE_BAD_PREVIOUS
    for k in range(n):
        # into the kernels' turn of each range (Chain.turn): the same poses, whichever
        # turn the limits were written in (docs/any-rig.md, "Limits written in another
        # turn"); a range already starting in [−π − ε, π − ε) is left alone
        t = chain.turn[k]
        if t != 0.0:
            s.posture[k] -= t
            if has_prev:
                s.previous[k] -= t
        if prm.refine:
            # beyond the paper: each angle its representative modulo 2π nearest the
            # range (the same pose, whichever turn it was written in); the paper's
            # SafeAngle clamps a bender's angle as written (§7.1). Inside: left alone.
            s.posture[k] = nearest_turn(chain.lim[k, 0], chain.lim[k, 1], s.posture[k])
            if has_prev:
                s.previous[k] = nearest_turn(chain.lim[k, 0], chain.lim[k, 1], s.previous[k])
    tg = s.target
    tau = (tg[0], tg[1], tg[2], tg[3])
    if prm.refine and has_prev:
        # continuity (docs/erik-algorithm.md, "Continuity"): the previous solution,
        # refined, first (candidate 0); where a cold solve would stop looking (within
        # the rescue's level, or the threshold without rescue) it is kept without the
        # pipeline; otherwise the pipeline, its best refined when it lies elsewhere
        # (``refine_and_rescue``), the rescue, and the rule
        _start(chain, prm, s, True)
        if refine_previous(chain, prm, s, tau) <= (prm.rescue_level if prm.rescue else prm.threshold):
            code = CODE_CONVERGED
        else:
            code = erik_pipeline(chain, lut, prm, s, True)
            s.state[ST_CANDIDATES] = 1.0
            refine_and_rescue(chain, prm, s, tau, True)
        continuity_select(chain, prm, s, tau)
        if s.state[0] <= prm.threshold:
            code = CODE_CONVERGED
    else:
        code = erik_pipeline(chain, lut, prm, s, has_prev)
        if prm.refine:
            refine_and_rescue(chain, prm, s, tau, False)
            if s.state[0] <= prm.threshold:
                code = CODE_CONVERGED
    for k in range(n):
        # back into the user's turn; the user's limits hold exactly (the kernels clamp;
        # this guards the last bit, also of the move back)
        if chain.turn[k] != 0.0:
            s.best[k] += chain.turn[k]
        s.best[k] = min(max(s.best[k], chain.ulim[k, 0]), chain.ulim[k, 1])
        s.th[k] = s.best[k]
    # the literal orientation error and whether the §3.9 half-turn was used (issue 14)
    fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
    s.state[ST_LITERAL], used = literal_orientation(chain, prm, tau, s.Om)
    s.state[ST_HALF_TURN] = 1.0 if used else 0.0
    return code
