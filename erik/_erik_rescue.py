"""The rescue and the continuity seed: beyond the paper, after the ERIK pipeline.

``refine_and_rescue`` refines the pipeline's best solution (``erik._erik_refine``), then
the posture seed (Ψ clamped, refined when it scores lower: ``_posture_seed``); when
it is still above ``MIRROR_FRACTION`` × threshold, the sign seeds: the posture Ψ with one
bender negated (θ_k = −ψ_k into its range), for every bender; each is descended
(``nullspace_refine``), and the lowest, when within ``MIRROR_MARGIN`` of the best so far,
refined in full. When still above
``PAIR_FRACTION`` × threshold, the pair seeds: Ψ with two benders negated, for every two,
compared and refined the same way. When still above ``RANDOM_FRACTION`` × threshold, the
random seeds: ``RANDOM_SEEDS`` postures drawn deterministically from τ and Ψ, every joint
uniform in its limits, every second seed with Ψ's bend sizes instead (each bender ±ψ_k),
compared and refined the same way. When still above ``HALF_TURN_SHARE`` × the rescue's
level, the half-turn alternative of each twister of the best solution (with
PropagateRollUp's flips where the chain allows them, Algorithm 10); when still above the
rescue's level, the posture clamped into the limits, each seed after the CCD attempt of
the NonConvCCDTrick; then the zero pose clamped; last the
branch seeds, Ψ moved by a few damped least-squares steps of the orientation alone toward
τ and toward its SymmetricEndpoint twin; and when still above ``FAR_FRACTION`` ×
threshold, ``FAR_SEEDS`` uniform random seeds more (docs/erik-algorithm.md, "Posture
refinement and rescue", "Branch seeds", "Random seeds and far seeds").
``refine_previous`` is the continuity rule's seed (docs/erik-algorithm.md, "Continuity").
Data layout and bundles: ``erik._erik_base``.
"""

from __future__ import annotations

import math

from ._erik_base import G_AXIS, Chain, Scratch, aim_of, geo_vec, hash01, push_candidate, score_keep, solution_error
from ._erik_ccd import ccd_attempt
from ._erik_refine import MAX_ITER, SAME_BASIN, _directions, nullspace_refine, refine, residual
from ._erik_refine_eval import fk_flat
from ._jit import njit
from .hyperparameters import KernelParams
from .joint_model import full_turn, nearest_turn, posture_into, safe_angle, step_into, turn_distance
from .rotations import Quat, qaa, qfrom_array, qmul, qrot

#: The sign seeds run while the refined error is above this fraction of the threshold
#: (0.125 × 0.04 = 0.005: below it no seed can gain more than 0.005, issue 12's yardstick).
MIRROR_FRACTION = 0.125
#: The lowest descended sign seed is refined in full only when its error is below the
#: best so far plus this [combined error] (the full refinement rarely gains more).
MIRROR_MARGIN = 0.002
#: Descent iterations of each sign seed before they are compared: the refinement's own
#: ``MAX_ITER`` (shorter descents mis-rank them: docs/erik-algorithm.md).
SEED_ITER = MAX_ITER
#: The pair seeds (Ψ with two benders negated) run while the result after the sign seeds
#: is above this fraction of the threshold (0.25 × 0.04 = 0.01; docs/erik-algorithm.md,
#: "Pair seeds": what they buy and cost).
PAIR_FRACTION = 0.25
#: The random seeds: how many, run while the result after the pair seeds is above this
#: fraction of the threshold (the sign seeds' level, 0.005 by default); every second one
#: keeps Ψ's bend sizes (docs/erik-algorithm.md, "Random seeds and far seeds").
RANDOM_SEEDS = 8
RANDOM_FRACTION = MIRROR_FRACTION
#: The far seeds: uniform random seeds after every other, while the result is still above
#: this multiple of the threshold (2.5 × 0.04 = 0.1: a target out of reach, where the
#: basins are many and a classic solver can land in a lower one).
FAR_SEEDS = 8
FAR_FRACTION = 2.5
#: The half-turn seeds run while the result after the pair seeds is above this share of
#: the rescue's level (0.5 × 0.5 × 0.04 = 0.01 by default), the seeds after them above the
#: level itself (docs/erik-algorithm.md, "Branch seeds": seed 10's random rigs).
HALF_TURN_SHARE = 0.5


@njit
def _refine_keep(chain: Chain, prm: KernelParams, tau: Quat, s: Scratch, has_prev: bool) -> None:
    """Refine Θ = ``s.th`` (frames current) and keep it if it is the best so far; with a
    previous solution also as a candidate of the continuity rule."""
    refine(chain, prm, tau, s)
    score_keep(chain, prm, tau, s)
    if has_prev:
        e, eo, ep = solution_error(chain, prm, tau, s.Om, s.pos, s.opos)
        push_candidate(chain, s, s.th, e, eo, ep)


@njit
def half_turn(chain: Chain, s: Scratch, k: int) -> None:
    """Θ = best with twister k turned by π (into its range), PropagateRollUp's flips."""
    s.th[:] = s.best[:]
    lo = chain.lim[k, 0]
    hi = chain.lim[k, 1]
    s.th[k] = safe_angle(lo, hi, nearest_turn(lo, hi, s.th[k] + math.pi), False)
    if chain.flip[k, k] == 1:
        for j in range(k + 1, s.th.shape[0]):
            if chain.flip[k, j] == 1:
                s.th[j] = safe_angle(chain.lim[j, 0], chain.lim[j, 1], -s.th[j], False)


@njit
def mirror_seed(chain: Chain, s: Scratch, k: int) -> bool:
    """Θ = Ψ clamped into the limits with bender k negated: θ_k = −ψ_k into its range.

    On a chain whose segments follow the twisters' axes (every preset) the posture term
    (Algorithm 6) depends on each bend's size only, so Θ costs ≈ no posture error and
    reaches another orientation; the refinement then trades the two (docs/erik-algorithm.md,
    "Posture refinement and rescue"). Returns False (Θ unset) when the negated angle
    clamps back to ψ_k (ψ_k = 0, or −ψ_k outside the range on the same side)."""
    lo = chain.lim[k, 0]
    hi = chain.lim[k, 1]
    a = posture_into(lo, hi, s.posture[k], False)
    # −ψ_k clamped, also on a range beyond ±π: its representative modulo 2π inside the
    # range (the same pose) was measured worse on random rigs (docs/erik-algorithm.md);
    # on a full turn every pose is inside, and step_into takes it
    m = step_into(lo, hi, -s.posture[k])
    if abs(m - a) < 1e-9:
        return False
    for j in range(s.th.shape[0]):
        s.th[j] = posture_into(chain.lim[j, 0], chain.lim[j, 1], s.posture[j], chain.jf[j, 0] == 1)
    s.th[k] = m
    return True


@njit(inline="always")
def _descend_seed(chain: Chain, prm: KernelParams, tau: Quat, s: Scratch, low: float) -> float:
    """Descend the seed Θ = ``s.th`` (``nullspace_refine``, ``SEED_ITER`` iterations, no
    certification); when it ends below ``low``, keep it in ``s.pth``. Returns the lower
    of the two errors. Inlined: a call taking the bundles costs their reference counting."""
    fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
    e = nullspace_refine(chain, prm, tau, s, SEED_ITER)
    if e < low:
        s.pth[:] = s.th[:]
        return e
    return low


@njit(inline="always")
def _refine_lowest(chain: Chain, prm: KernelParams, tau: Quat, s: Scratch, has_prev: bool, low: float) -> None:
    """The lowest descended seed (``s.pth``, error ``low``), when below the best so far
    plus ``MIRROR_MARGIN``, refined in full and kept if better."""
    if low < s.state[0] + MIRROR_MARGIN:
        s.th[:] = s.pth[:]
        fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
        _refine_keep(chain, prm, tau, s, has_prev)


@njit
def _sign_rescue(chain: Chain, prm: KernelParams, tau: Quat, s: Scratch, has_prev: bool) -> None:
    """The sign seeds (module docstring): for every bender k, ``mirror_seed`` (Ψ with k
    negated), descended by ``nullspace_refine`` from where it stands (``SEED_ITER``
    iterations, no certification); the lowest, when below the best plus
    ``MIRROR_MARGIN``, is refined in full (descent and certification) and kept if better.
    ``s.best`` does not change until then (a descent leaves it alone). Working memory:
    ``s.pth``, the lowest descended seed (free once the pipeline has ended)."""
    n = s.th.shape[0]
    low = math.inf
    for k in range(n):
        if chain.jf[k, 0] == 1 or not mirror_seed(chain, s, k):
            continue
        low = _descend_seed(chain, prm, tau, s, low)
    _refine_lowest(chain, prm, tau, s, has_prev, low)


@njit
def pair_seed(chain: Chain, s: Scratch, k1: int, k2: int) -> bool:
    """Θ = Ψ clamped into the limits with benders k1 and k2 negated (``mirror_seed`` for
    k1, then θ_k2 = −ψ_k2 into its range). Returns False (no seed; Θ may have been
    overwritten) when either negated angle clamps back to the posture's."""
    if not mirror_seed(chain, s, k1):
        return False
    m = step_into(chain.lim[k2, 0], chain.lim[k2, 1], -s.posture[k2])
    if abs(m - s.th[k2]) < 1e-9:
        return False
    s.th[k2] = m
    return True


@njit
def _pair_rescue(chain: Chain, prm: KernelParams, tau: Quat, s: Scratch, has_prev: bool) -> None:
    """The pair seeds: for every two benders k1 < k2, ``pair_seed`` descended by
    ``nullspace_refine`` (``SEED_ITER`` iterations, no certification); the lowest, when
    below the best plus ``MIRROR_MARGIN``, refined in full and kept if better (as
    ``_sign_rescue``; working memory ``s.pth``)."""
    n = s.th.shape[0]
    low = math.inf
    for k1 in range(n):
        if chain.jf[k1, 0] == 1:
            continue
        for k2 in range(k1 + 1, n):
            if chain.jf[k2, 0] == 1 or not pair_seed(chain, s, k1, k2):
                continue
            low = _descend_seed(chain, prm, tau, s, low)
    _refine_lowest(chain, prm, tau, s, has_prev, low)


#: The branch seeds: damped least-squares steps on the orientation alone from Ψ, and
#: the bound [rad] on each step's norm (docs/erik-algorithm.md, "Branch seeds": 4 steps
#: miss the seed-9 rig that led to them, 8 and 16 find it).
BRANCH_ITER = 8
BRANCH_STEP = 0.5


@njit
def branch_seed(chain: Chain, s: Scratch, qt: Quat) -> None:
    """Θ = Ψ clamped into the limits, then ``BRANCH_ITER`` damped least-squares steps of the
    orientation toward ``qt`` alone, as a classic DLS solver takes them (the IK lecture,
    "Rotational DOFs"): e the rotation vector of q_t·ω⁻¹ [rad], the columns of J the
    joints' world axes a_k, dθ = Jᵀ(J Jᵀ + λ² I)⁻¹ e (λ² the descent's ``DAMP``; every
    joint in J, also one at a limit: freezing it, as the descent's active set does, left
    the rest ill-conditioned on a seed-11 rig), each step bounded to ``BRANCH_STEP`` and
    clamped into the limits; no posture term, no line search (docs/erik-algorithm.md,
    "Branch seeds"). Leaves Θ in ``s.th`` with its frames current."""
    n = s.th.shape[0]
    for k in range(n):
        s.th[k] = posture_into(chain.lim[k, 0], chain.lim[k, 1], s.posture[k], chain.jf[k, 0] == 1)
    fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
    for _ in range(BRANCH_ITER):
        e = residual(qt, qfrom_array(s.Om, n - 1))  # e_w ≥ 0: the shorter way
        v = math.sqrt(e[1] * e[1] + e[2] * e[2] + e[3] * e[3])
        f = 2.0 * math.atan2(v, e[0]) / v if v > 1e-12 else 2.0
        for k in range(n):
            a = qrot(qfrom_array(s.Q, k), geo_vec(chain.geo, k, G_AXIS))
            # _directions solves with −J (the descent's sign) and a null-space gradient: none
            s.fT[k, 0], s.fT[k, 1], s.fT[k, 2] = -a[0], -a[1], -a[2]
            s.fT[k, 3] = 0.0
            s.fQ[k, 3] = 1.0  # every joint in J, also one at a limit (clamped below)
        _directions(s.fT, s.fQ, (f * e[1], f * e[2], f * e[3]))
        size = 0.0
        for k in range(n):
            size += s.fQ[k, 0] * s.fQ[k, 0]
        if size < 1e-24:
            break
        b = min(1.0, BRANCH_STEP / math.sqrt(size))
        for k in range(n):
            s.th[k] = step_into(chain.lim[k, 0], chain.lim[k, 1], s.th[k] + b * s.fQ[k, 0])
        fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)


@njit
def _branch_rescue(chain: Chain, prm: KernelParams, tau: Quat, s: Scratch, has_prev: bool) -> None:
    """The branch seeds: ``branch_seed`` toward τ and (SymmetricEndpoint) toward
    τ·QAA(aim, π), each descended by ``nullspace_refine`` (``SEED_ITER``); the lower is
    refined in full, whatever its error after the short descent, and kept if better
    (working memory ``s.pth``). In full means also past ``HOPELESS``: a branch seed can
    start its descent far above the best and end below it after the certification
    (docs/erik-algorithm.md, "Branch seeds")."""
    low = math.inf
    flip = qmul(tau, qaa(aim_of(chain), math.pi))
    for c in range(2 if prm.symmetric else 1):
        branch_seed(chain, s, tau if c == 0 else flip)
        low = _descend_seed(chain, prm, tau, s, low)
    s.th[:] = s.pth[:]
    fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
    best = s.state[0]
    s.state[0] = math.inf  # refine() reads it as the best so far: no HOPELESS stop
    refine(chain, prm, tau, s)
    s.state[0] = best
    score_keep(chain, prm, tau, s)
    if has_prev:
        e, eo, ep = solution_error(chain, prm, tau, s.Om, s.pos, s.opos)
        push_candidate(chain, s, s.th, e, eo, ep)


@njit
def random_seed(chain: Chain, s: Scratch, base: float, i: int, keep_bends: bool) -> None:
    """Θ = seed i of the random seeds: every joint uniform in its limits, drawn from
    ``hash01(base + 1.618 i, 0.731 k + 0.1 i, 0, 0, 0)`` (a full turn's draw the same
    pose wherever its seam lies); with ``keep_bends`` every bender instead
    takes Ψ's angle clamped into its range, negated (then clamped) when that draw is ≥ ½ —
    on a chain whose segments follow its twisters' axes that seed costs no posture error
    (as the sign seeds) and its twisters are random."""
    for k in range(s.th.shape[0]):
        lo = chain.lim[k, 0]
        hi = chain.lim[k, 1]
        u = hash01(base + 1.618 * i, 0.731 * k + 0.1 * i, 0.0, 0.0, 0.0)
        if keep_bends and chain.jf[k, 0] == 0:
            a = posture_into(lo, hi, s.posture[k], False)
            s.th[k] = a if u < 0.5 else step_into(lo, hi, -a)
        elif full_turn(lo, hi):
            # the same pose wherever the turn's seam lies: drawn in [−π, π), then taken
            # by a whole turn into [lo, hi] (on [−π, π] itself: lo + (hi − lo) u, bit for bit)
            a = -math.pi + 2.0 * math.pi * u
            if a < lo:
                a += 2.0 * math.pi
            s.th[k] = min(a, hi)
        else:
            s.th[k] = lo + (hi - lo) * u


@njit
def _random_rescue(chain: Chain, prm: KernelParams, tau: Quat, s: Scratch, has_prev: bool, far: bool) -> None:
    """The random seeds (``RANDOM_SEEDS``, every second one keeping Ψ's bend sizes) or,
    with ``far``, the far seeds (``FAR_SEEDS``, all uniform, other draws): ``random_seed``
    drawn from τ, Ψ and ``prm.seed``; each descended by ``nullspace_refine``
    (``SEED_ITER``), the lowest, when below the best plus ``MIRROR_MARGIN``, refined in
    full and kept if better (as ``_sign_rescue``)."""
    count = FAR_SEEDS if far else RANDOM_SEEDS
    base = tau[0] * 3.1 + tau[1] * 5.3 + tau[2] * 7.7 + tau[3] * 11.9 + prm.seed + (0.5 if far else 0.0)
    for k in range(s.th.shape[0]):
        base += 0.37 * (k + 1) * s.posture[k]
    low = math.inf
    for i in range(count):
        random_seed(chain, s, base, i, not far and i % 2 == 1)
        low = _descend_seed(chain, prm, tau, s, low)
    _refine_lowest(chain, prm, tau, s, has_prev, low)


@njit
def refine_previous(chain: Chain, prm: KernelParams, s: Scratch, tau: Quat) -> float:
    """The continuity rule's seed: the previous solution clamped into the limits,
    refined, kept if it is the best so far and as the first candidate (docs/erik-algorithm.md,
    "Continuity"). Returns its combined error."""
    n = s.th.shape[0]
    for k in range(n):
        s.th[k] = step_into(chain.lim[k, 0], chain.lim[k, 1], s.previous[k])  # a full turn: wrapped
    fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
    refine(chain, prm, tau, s)
    e, eo, ep = solution_error(chain, prm, tau, s.Om, s.pos, s.opos)
    if e <= s.state[0]:
        s.state[0], s.state[1], s.state[2] = e, eo, ep
        s.best[:] = s.th[:]
    push_candidate(chain, s, s.th, e, eo, ep)
    return e


@njit
def _posture_seed(chain: Chain, prm: KernelParams, tau: Quat, s: Scratch, has_prev: bool) -> None:
    """The posture Ψ itself, clamped into the limits: scored (one FK and error) and, when
    lower than the refined best, refined from there and kept. Ψ costs no posture error,
    so for a target near Ψ's own end orientation it is the better start, and a target
    Ψ already faces gets Ψ back; the pipeline can end elsewhere on a rig with tilted axes
    (docs/erik-algorithm.md, "The posture seed")."""
    for k in range(s.th.shape[0]):
        s.th[k] = posture_into(chain.lim[k, 0], chain.lim[k, 1], s.posture[k], chain.jf[k, 0] == 1)
    fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
    e, eo, ep = solution_error(chain, prm, tau, s.Om, s.pos, s.opos)
    if e < s.state[0]:
        _refine_keep(chain, prm, tau, s, has_prev)


@njit
def refine_and_rescue(chain: Chain, prm: KernelParams, s: Scratch, tau: Quat, has_prev: bool) -> None:
    """Refine the pipeline's best solution; then, with ``prm.rescue``, the seeds of the
    module docstring, each above its level, keeping the best.

    With a previous solution (``refine_previous`` ran before the pipeline: candidate 0),
    the pipeline's best joins the candidates as it is, the better of it and candidate 0
    is the best so far, and the pipeline's best is refined only when it lies farther
    than ``SAME_BASIN`` from candidate 0 (mostly one refinement per tracking frame);
    every refined seed is a candidate of the continuity rule."""
    n = s.th.shape[0]
    if has_prev:
        e_pipe = s.state[0]
        s.pth[:] = s.best[:]
        push_candidate(chain, s, s.best, s.state[0], s.state[1], s.state[2])
        e_prev = s.cerr[0, 0]
        if e_prev <= e_pipe:
            s.state[0], s.state[1], s.state[2] = e_prev, s.cerr[0, 1], s.cerr[0, 2]
            s.best[:] = s.cand[0]
        far = 0.0
        for k in range(n):
            far = max(far, turn_distance(chain.lim[k, 0], chain.lim[k, 1], s.pth[k], s.cand[0, k]))
        if far > SAME_BASIN:
            s.th[:] = s.pth[:]
            fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
            _refine_keep(chain, prm, tau, s, has_prev)
    else:
        s.th[:] = s.best[:]
        fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
        _refine_keep(chain, prm, tau, s, has_prev)
    _posture_seed(chain, prm, tau, s, has_prev)
    if not prm.rescue:
        return
    if s.state[0] > MIRROR_FRACTION * prm.threshold:
        _sign_rescue(chain, prm, tau, s, has_prev)
    if s.state[0] > PAIR_FRACTION * prm.threshold:
        _pair_rescue(chain, prm, tau, s, has_prev)
    if s.state[0] > RANDOM_FRACTION * prm.threshold:
        _random_rescue(chain, prm, tau, s, has_prev, False)
    ht_level = HALF_TURN_SHARE * prm.rescue_level
    if s.state[0] <= ht_level:
        return
    tdir = qrot(tau, aim_of(chain))
    # seeds: the half-turn alternative of every twister of the best solution
    for k in range(n):
        if s.state[0] <= ht_level:
            break
        if chain.jf[k, 0] == 1:
            half_turn(chain, s, k)
            fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
            ccd_attempt(chain, prm, tau, tdir, s)
            _refine_keep(chain, prm, tau, s, has_prev)
    if s.state[0] <= prm.rescue_level:
        return
    # the posture clamped into the limits, then the CCD attempt (after the half-turns,
    # which on C make it redundant: docs/erik-algorithm.md)
    for k in range(n):
        s.th[k] = posture_into(chain.lim[k, 0], chain.lim[k, 1], s.posture[k], chain.jf[k, 0] == 1)
    fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
    ccd_attempt(chain, prm, tau, tdir, s)
    _refine_keep(chain, prm, tau, s, has_prev)
    if s.state[0] <= prm.rescue_level:
        return
    # the zero pose clamped into the limits, refined without the CCD attempt
    # (the NonConvCCDTrick's second start, Algorithm 3 line 28, walks away from it; here
    # the descent keeps its basin: docs/erik-algorithm.md)
    for k in range(n):
        s.th[k] = safe_angle(chain.lim[k, 0], chain.lim[k, 1], 0.0, False)
    fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
    _refine_keep(chain, prm, tau, s, has_prev)
    if s.state[0] <= prm.rescue_level:
        return
    # the branch seeds: Ψ moved by a few DLS steps toward each branch of τ
    _branch_rescue(chain, prm, tau, s, has_prev)
    # last, far above the threshold (a target out of reach), more uniform random seeds
    if s.state[0] > FAR_FRACTION * prm.threshold:
        _random_rescue(chain, prm, tau, s, has_prev, True)
