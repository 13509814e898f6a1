"""The continuity rule: which solution a tracking frame keeps (beyond the paper; issue 14).

With a ``previous`` solution (the last frame's answer) and the posture refinement on,
``erik._erik_pipeline.erik_solve`` gathers candidates (the refined previous solution,
the pipeline's best, the rescue's refined seeds) and ``continuity_select`` picks one
(docs/erik-algorithm.md, "Continuity"):

1. **Ties go to previous** (``_nearest``): of the candidates whose combined error is
   within ``prm.tie`` (``continuity_tolerance``) of the lowest — and within the threshold
   when the lowest is — the one nearest ``previous`` (max_k |θ_k − previous_k|, a full
   turn's the short way round across its seam: ``turn_distance``) wins.
2. **A far jump must pay** (``_nearest``): when that winner lies more than ``FAR`` from
   ``previous`` while a candidate within ``FAR`` has a combined error within ``FAR_GAIN``
   of it (and within the threshold when the winner is), the rule is applied to the near
   candidates only. A jump of more than ``FAR`` is kept only for a gain of more than
   ``FAR_GAIN`` — the "forced" test of ``benchmarks/continuity.py``.
3. **Half-turns**: each twister's half-turn alternative of the winner (PropagateRollUp's
   flips where the chain allows them, Algorithm 10) joins the candidates; the rule again.
4. **Small steps** (``_step_limited``): when the winner moves a joint by more than
   ``STEP`` while it lies within ``FAR``, the best solution inside the box
   previous ± ``STEP`` (intersected with the limits; a full turn's box crosses its
   seam) is sought — the winner clamped into the box, refined there
   (``erik._erik_refine.refine`` on the box as limits) — and kept when its combined
   error is within ``prm.tie`` of the winner's (within the threshold when the winner
   is). Near a singular configuration (two axes nearly aligned) the optimum can move by
   several times the target's own step while solutions a degree behind it are worse by
   only ~1e-4: ties, by rule 1, that a discrete candidate list does not contain.

Data layout and bundles: ``erik._erik_base``.
"""

from __future__ import annotations

import math

from ._erik_base import ST_CANDIDATES, Chain, Scratch, push_candidate, solution_error
from ._erik_refine import refine
from ._erik_refine_eval import fk_flat
from ._erik_rescue import half_turn
from ._jit import njit
from .hyperparameters import KernelParams
from .joint_model import full_turn, step_into
from .rotations import Quat

#: A far jump [rad, any joint]: 20°.
FAR = math.pi / 9.0
#: The combined-error gain a far jump must bring over the best near candidate.
FAR_GAIN = 0.01
#: The step [rad, any joint] above which a step-limited solution is sought: 1.5°.
STEP = math.radians(1.5)
#: How much more orientation error [Eq. 19's orientation term] the step-limited solution
#: may have than the winner: it trades posture, not aim (≈ 0.003°).
STEP_ORIENTATION = 1e-5


@njit
def _bound(prm: KernelParams, e: float, slack: float) -> float:
    """The highest combined error that counts as tied with ``e``: ``e + slack``, and no
    higher than the threshold when ``e`` is within it (a converged solve stays converged)."""
    if e <= prm.threshold:
        return min(e + slack, prm.threshold)
    return e + slack


@njit
def _pick(prm: KernelParams, s: Scratch, near_only: bool) -> int:
    """Rule 1 over the kept candidates (all, or only those within ``FAR``); -1 if none."""
    c = int(s.state[ST_CANDIDATES])
    emin = math.inf
    for i in range(c):
        if near_only and s.cerr[i, 3] > FAR:
            continue
        emin = min(emin, s.cerr[i, 0])
    if emin == math.inf:
        return -1
    bound = _bound(prm, emin, prm.tie)
    win = -1
    for i in range(c):
        e, d = s.cerr[i, 0], s.cerr[i, 3]
        if e > bound or (near_only and d > FAR):
            continue
        if win < 0 or d < s.cerr[win, 3] or (d == s.cerr[win, 3] and e < s.cerr[win, 0]):
            win = i
    return win


@njit
def _nearest(prm: KernelParams, s: Scratch) -> int:
    """Rules 1 and 2: the winner among the kept candidates."""
    win = _pick(prm, s, False)
    if s.cerr[win, 3] <= FAR:
        return win
    near = _pick(prm, s, True)
    if near < 0:
        return win
    return near if s.cerr[near, 0] <= _bound(prm, s.cerr[win, 0], FAR_GAIN) else win


@njit
def _step_limited(chain: Chain, prm: KernelParams, s: Scratch, tau: Quat, w: int) -> int:
    """Rule 4: the best solution within ``STEP`` of ``previous``, as a candidate; returns
    the winner (``w`` or the new candidate)."""
    n = s.th.shape[0]
    box = s.box
    for k in range(n):
        lo, hi, p, th = chain.lim[k, 0], chain.lim[k, 1], s.previous[k], s.cand[w, k]
        if full_turn(lo, hi):
            # no limit to stop at: the box about previous as it is, the candidate's angle the
            # short way round from previous (it is wrapped back into [lo, hi] below)
            box[k, 0], box[k, 1] = p - STEP, p + STEP
            th = p + ((th - p + math.pi) % (2.0 * math.pi) - math.pi)
        else:
            box[k, 0] = max(lo, min(p - STEP, hi))
            box[k, 1] = min(hi, max(p + STEP, lo))
        s.th[k] = min(max(th, box[k, 0]), box[k, 1])
    boxed = Chain(chain.geo, box, chain.jf, chain.flip, chain.aim, chain.root, chain.turn, chain.ulim)
    fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
    refine(boxed, prm, tau, s)
    for k in range(n):
        s.th[k] = step_into(chain.lim[k, 0], chain.lim[k, 1], s.th[k])  # a full turn's: by whole turns
    # the same pose, unless a range within FULL_TURN_TOL short of a turn clamped an angle
    # in its gap: the frames of what is kept
    fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
    e, eo, ep = solution_error(chain, prm, tau, s.Om, s.pos, s.opos)
    c = int(s.state[ST_CANDIDATES])
    if e > _bound(prm, s.cerr[w, 0], prm.tie) or eo > s.cerr[w, 1] + STEP_ORIENTATION or c >= s.cand.shape[0]:
        return w
    push_candidate(chain, s, s.th, e, eo, ep)
    return c


@njit
def continuity_select(chain: Chain, prm: KernelParams, s: Scratch, tau: Quat) -> None:
    """The continuity rule (module docstring) over the candidates kept; the winner goes
    to ``s.best`` / ``s.state``."""
    if s.state[ST_CANDIDATES] < 1.0:
        return
    n = s.th.shape[0]
    w = _nearest(prm, s)
    s.best[:] = s.cand[w]
    for k in range(n):
        if chain.jf[k, 0] == 1:
            half_turn(chain, s, k)
            fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
            e, eo, ep = solution_error(chain, prm, tau, s.Om, s.pos, s.opos)
            push_candidate(chain, s, s.th, e, eo, ep)
    w = _nearest(prm, s)
    if STEP < s.cerr[w, 3] <= FAR:
        w = _step_limited(chain, prm, s, tau, w)
    s.best[:] = s.cand[w]
    s.state[0] = s.cerr[w, 0]
    s.state[1] = s.cerr[w, 1]
    s.state[2] = s.cerr[w, 2]
