"""Posture refinement and rescue: beyond the paper, after the ERIK pipeline.

The pipeline (Algorithm 3) stops at the first solution within the threshold, or at the
best one it saw, and neither is a local optimum of the error it is scored with (Eq. 19).
With ``Hyperparameters.posture_refinement`` the best solution is then refined
(docs/erik-algorithm.md, "Posture refinement and rescue"):

* ``nullspace_refine``: the orientation error Z(τ, ω) = min(|τ−ω|, |τ+ω|)/√2
  (Algorithm 5) grows linearly with any single-joint move away from an exact solution,
  so a coordinate search stops at the first solution found. This descent moves along
  the set of orientation solutions instead, trading posture (Algorithm 6) against
  orientation. Per iteration, from Θ with its frames current: the residual r = vec(e),
  e = q_t·ω⁻¹, q_t the target on the SymmetricEndpoint branch chosen once at the start
  (τ or τ·QAA(aim, π)) with the sign that makes e_w ≥ 0 (Z = √(1 − e_w) there); its
  Jacobian J (3 × n) analytic from FK, ∂vec(e)/∂θ_k = −½ (e_w a_k + vec(e) × a_k) with
  a_k the world axis of joint k; the posture term's gradient g (n,), analytic (the bend
  d = (1 − s·u)/2 of counted segment u against the previous counted one s changes only
  with the joints between them, ∂d/∂θ_k = −½ a_k·(u × s)); the step
  dθ = −J⁺ r − η (I − J⁺J) g with J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹ (a 3 × 3 Cholesky solve),
  the columns of joints at a limit whose step points outward removed (active set);
  backtracking on the combined error itself, every trial clamped into the limits (a
  full-turn range wrapped instead: ``erik.joint_model.step_into``). It
  stops when an iteration gains less than ``TOL``, or after its ``iterations``
  (``MAX_ITER`` for a refinement); a Θ already
  stationary (projected gradient and residual ≈ 0) costs one evaluation of J and g.
* ``certify``: a coordinate pattern search ending at ±``STEP_MIN`` on every joint, so
  that no such step lowers the error (issue 12's certification).
* ``refine_and_rescue`` (``erik._erik_rescue``): when the refined result is still above
  ``MIRROR_FRACTION`` × threshold, the sign seeds (for every bender, Ψ with it
  negated, each descended, the lowest refined in full); above
  ``PAIR_FRACTION`` × threshold the pair seeds (Ψ with two benders negated, likewise);
  above ``RANDOM_FRACTION`` × threshold the random seeds (uniform in the limits, or with
  Ψ's bend sizes, likewise);
  when above half the rescue's level (``rescue_fraction`` × threshold), the half-turn
  alternative of each twister of the best solution (with PropagateRollUp's flips where
  the chain allows them, Algorithm 10), then, above the level itself, the posture
  clamped into the limits, each followed by the CCD attempt of the NonConvCCDTrick and
  refined, then the zero pose clamped, refined, then the branch seeds (Ψ moved by 8
  orientation-only damped least-squares steps toward τ and toward τ·QAA(aim, π), each
  descended, the lower refined in full), and far above the threshold more uniform random
  seeds; the best solution seen kept, no seed after one within its level.

Working memory (no allocation per call): the pipeline's forward-phase and posture frames
of ``Scratch``, free once the pipeline has ended: ``pQ[:, :3]`` the world axes a_k,
``fT[:, :3]`` the columns of J, ``fT[:, 3]`` w_p·g, ``fQ[:, 0]`` −J⁺r, ``fQ[:, 1]`` the
current Θ, ``fQ[:, 2]`` −(I − J⁺J) g, ``fQ[:, 3]`` 1 for a free joint, 0 for a frozen
one; ``step`` the pattern search's steps. Data layout and bundles: ``erik._erik_base``.

Speed (docs/erik-algorithm.md, "Posture refinement and rescue"): a compiled function
that takes the bundles and calls a function numba did not inline increfs and decrefs
every array of ``Chain`` and ``Scratch`` on each call (≈ 50 runtime calls, ≈ 0.4 µs,
against ≈ 70 ns of arithmetic in an error evaluation). So the helpers called per
iteration are ``inline="always"`` or take the arrays they read, and certify's per-joint
step is written out in its loop.
"""

from __future__ import annotations

import math

from ._erik_base import G_AXIS, Chain, Scratch, aim_of, geo_vec
from ._erik_refine_eval import error_flat, fk_flat, predict
from ._jit import njit
from ._types import FloatArray
from .hyperparameters import KernelParams
from .joint_model import full_turn, step_into
from .rotations import Quat, qaa, qconj, qdist, qdot, qfrom_array, qmul, qrot

#: With a previous solution: the pipeline's best within this [rad, every joint] of the
#: refined previous solution is taken to lie in its basin and is not refined again.
SAME_BASIN = 0.05
#: Iterations at most, and the smallest decrease of the combined error that continues.
MAX_ITER, TOL = 10, 1e-7
#: Damping λ² of the 3 × 3 normal equations; first and largest null-space gain η.
DAMP, ETA0, ETA_MAX = 1e-6, 2.0, 16.0
#: Backtracking halvings per iteration; distance [rad] within which a joint is at a limit.
HALVINGS, AT_LIMIT = 8, 1e-12
#: The projected gradient and residual norms below which Θ is already stationary.
STATIONARY = 1e-9


@njit
def branch(chain: Chain, prm: KernelParams, tau: Quat, om: Quat) -> Quat:
    """The target on the SymmetricEndpoint branch closest to the end orientation ω:
    τ, or τ·QAA(aim, π) (Algorithm 5: the end-point rolled by π about its aim)."""
    if not prm.symmetric:
        return tau
    flip = qmul(tau, qaa(aim_of(chain), math.pi))
    return flip if qdist(flip, om) < qdist(tau, om) else tau


@njit
def residual(qt: Quat, om: Quat) -> Quat:
    """e = q_t·ω⁻¹ with the sign that makes e_w ≥ 0: (e_w, r) with r the residual (3,)."""
    e = qmul(qt, qconj(om))
    if e[0] < 0.0:
        return (-e[0], -e[1], -e[2], -e[3])
    return e


@njit
def _derivatives(chain: Chain, prm: KernelParams, s: Scratch, e: Quat) -> None:
    """World axes (``s.pQ[:, :3]``), J (``s.fT[:, :3]``) and w_p·g (``s.fT[:, 3]``) at Θ."""
    n = s.th.shape[0]
    for k in range(n):
        a = qrot(qfrom_array(s.Q, k), geo_vec(chain.geo, k, G_AXIS))
        s.pQ[k, 0], s.pQ[k, 1], s.pQ[k, 2] = a
        # ∂vec(e)/∂θ_k = −½ (e_w a + vec(e) × a)
        s.fT[k, 0] = -0.5 * (e[0] * a[0] + e[2] * a[2] - e[3] * a[1])
        s.fT[k, 1] = -0.5 * (e[0] * a[1] + e[3] * a[0] - e[1] * a[2])
        s.fT[k, 2] = -0.5 * (e[0] * a[2] + e[1] * a[1] - e[2] * a[0])
        s.fT[k, 3] = 0.0
    # posture gradient, Algorithm 6 read as in error_function.posture_error_kernel
    pos, opos, jf = s.pos, s.opos, chain.jf
    s0, s1, s2 = chain.root[0], chain.root[1], chain.root[2]
    t0, t1, t2 = s0, s1, s2
    w = 1.0
    norm = 0.0
    prev = -1
    for k in range(n):
        if jf[k, 1] == 0:
            continue
        u0, u1, u2 = pos[k + 1, 0] - pos[k, 0], pos[k + 1, 1] - pos[k, 1], pos[k + 1, 2] - pos[k, 2]
        v0, v1, v2 = opos[k + 1, 0] - opos[k, 0], opos[k + 1, 1] - opos[k, 1], opos[k + 1, 2] - opos[k, 2]
        nu = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        nv = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        if nu < 1e-12 or nv < 1e-12:
            continue
        u0, u1, u2 = u0 / nu, u1 / nu, u2 / nu
        v0, v1, v2 = v0 / nv, v1 / nv, v2 / nv
        diff = (s0 * u0 + s1 * u1 + s2 * u2) - (t0 * v0 + t1 * v1 + t2 * v2)  # 2 (d_tv − d_su)
        sg = 1.0 if diff > 0.0 else (-1.0 if diff < 0.0 else 0.0)
        # u × s
        c0, c1, c2 = u1 * s2 - u2 * s1, u2 * s0 - u0 * s2, u0 * s1 - u1 * s0
        for j in range(prev + 1, k + 1):
            s.fT[j, 3] += 0.5 * w * sg * (s.pQ[j, 0] * c0 + s.pQ[j, 1] * c1 + s.pQ[j, 2] * c2)
        norm += w
        w *= prm.alpha
        prev = k
        s0, s1, s2 = u0, u1, u2
        t0, t1, t2 = v0, v1, v2
    if norm > 0.0:
        f = prm.w_posture / norm
        for k in range(n):
            s.fT[k, 3] *= f


@njit(inline="always")
def _solve3(
    a00: float, a01: float, a02: float, a11: float, a12: float, a22: float, b: tuple[float, float, float]
) -> tuple[float, float, float]:
    """y with A y = b, A symmetric positive definite 3 × 3 (upper triangle given): Cholesky."""
    l00 = math.sqrt(a00)
    l10 = a01 / l00
    l20 = a02 / l00
    l11 = math.sqrt(max(a11 - l10 * l10, 1e-300))
    l21 = (a12 - l20 * l10) / l11
    l22 = math.sqrt(max(a22 - l20 * l20 - l21 * l21, 1e-300))
    z0 = b[0] / l00
    z1 = (b[1] - l10 * z0) / l11
    z2 = (b[2] - l20 * z0 - l21 * z1) / l22
    y2 = z2 / l22
    y1 = (z1 - l21 * y2) / l11
    y0 = (z0 - l10 * y1 - l20 * y2) / l00
    return y0, y1, y2


@njit(inline="always")
def _directions(J: FloatArray, F: FloatArray, r: tuple[float, float, float]) -> float:
    """−J⁺r into ``F[:, 0]`` and −(I − J⁺J) g into ``F[:, 2]`` over the free joints
    (``F[:, 3]``), J = ``s.fT`` and F = ``s.fQ`` (n, 4); returns |(I − J⁺J) g|² + |r|²
    (0 at a stationary point). Arrays, not the bundle: inlined into a loop, a bundle
    argument costs the reference counting of its 19 arrays per pass."""
    n = J.shape[0]
    a00 = a01 = a02 = a11 = a12 = a22 = DAMP
    a01 = a02 = a12 = 0.0
    b0 = b1 = b2 = 0.0
    for k in range(n):
        if F[k, 3] == 0.0:
            continue
        j0, j1, j2, gk = J[k, 0], J[k, 1], J[k, 2], J[k, 3]
        a00 += j0 * j0
        a01 += j0 * j1
        a02 += j0 * j2
        a11 += j1 * j1
        a12 += j1 * j2
        a22 += j2 * j2
        b0 += j0 * gk
        b1 += j1 * gk
        b2 += j2 * gk
    y = _solve3(a00, a01, a02, a11, a12, a22, r)
    z = _solve3(a00, a01, a02, a11, a12, a22, (b0, b1, b2))
    size = r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
    for k in range(n):
        if F[k, 3] == 0.0:
            F[k, 0] = 0.0
            F[k, 2] = 0.0
            continue
        F[k, 0] = -(J[k, 0] * y[0] + J[k, 1] * y[1] + J[k, 2] * y[2])
        F[k, 2] = -(J[k, 3] - (J[k, 0] * z[0] + J[k, 1] * z[1] + J[k, 2] * z[2]))
        size += F[k, 2] * F[k, 2]
    return size


@njit(inline="always")
def _plan(
    lim: FloatArray, th: FloatArray, J: FloatArray, F: FloatArray, r: tuple[float, float, float], eta: float
) -> float:
    """The step's directions with the active set: a joint at a limit whose step
    −J⁺r + η·(null part) points outward is frozen and the directions recomputed.
    ``lim`` (n, 2) [rad], Θ = ``th`` (n,), J = ``s.fT``, F = ``s.fQ`` (``_directions``)."""
    n = th.shape[0]
    for k in range(n):
        F[k, 3] = 1.0
    size = 0.0
    for _ in range(n + 1):
        size = _directions(J, F, r)
        changed = False
        for k in range(n):
            if F[k, 3] == 0.0:
                continue
            if full_turn(lim[k, 0], lim[k, 1]):
                continue  # no limit to stop at (step_into wraps)
            d = F[k, 0] + eta * F[k, 2]
            if (d < 0.0 and th[k] <= lim[k, 0] + AT_LIMIT) or (d > 0.0 and th[k] >= lim[k, 1] - AT_LIMIT):
                F[k, 3] = 0.0
                changed = True
        if not changed:
            break
    return size


@njit(inline="always")
def _ns_trial(chain: Chain, prm: KernelParams, tau: Quat, s: Scratch, beta: float, eta: float) -> float:
    """Θ = clamp(Θ₀ + β (−J⁺r + η·null part)), Θ₀ = ``fQ[:, 1]``; FK; its combined error."""
    n = s.th.shape[0]
    for k in range(n):
        v = s.fQ[k, 1] + beta * (s.fQ[k, 0] + eta * s.fQ[k, 2])
        s.th[k] = step_into(chain.lim[k, 0], chain.lim[k, 1], v)
    fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
    return error_flat(chain, prm, tau, s)


@njit
def nullspace_refine(chain: Chain, prm: KernelParams, tau: Quat, s: Scratch, iterations: int) -> float:
    """Refine Θ = ``s.th`` (frames current, inside the limits) along the orientation
    solutions (module docstring), at most ``iterations`` iterations; leaves the refined Θ
    and its frames in the scratch and returns its combined error (never above the
    starting one)."""
    n = s.th.shape[0]
    cur = error_flat(chain, prm, tau, s)
    qt = branch(chain, prm, tau, qfrom_array(s.Om, n - 1))
    eta = ETA0
    for _ in range(iterations):
        om = qfrom_array(s.Om, n - 1)
        if qdot(qt, om) < 0.0:
            qt = (-qt[0], -qt[1], -qt[2], -qt[3])
        e = residual(qt, om)
        _derivatives(chain, prm, s, e)
        r = (e[1], e[2], e[3])
        if _plan(chain.lim, s.th, s.fT, s.fQ, r, eta) < STATIONARY:
            break
        for k in range(n):
            s.fQ[k, 1] = s.th[k]
        beta = 1.0
        found = False
        for _h in range(HALVINGS):
            et = _ns_trial(chain, prm, tau, s, beta, eta)
            if et < cur:
                found = True
                break
            beta *= 0.5
        if not found:
            for k in range(n):
                s.th[k] = s.fQ[k, 1]
            fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
            break
        gain = cur - et
        cur = et
        eta = min(2.0 * eta, ETA_MAX) if beta == 1.0 else max(eta * beta, 1e-3)
        if gain < TOL:
            break
    return cur


#: Resolution of the certifying coordinate pass [rad] (issue 12: steps of 1e-4 rad).
STEP_MIN = 1e-4
#: Largest step of the certifying pass [rad] (it grows while steps keep helping).
STEP_MAX = 0.02
#: Sweeps of the certifying pass at most (a bound; it normally ends after one or two).
MAX_SWEEPS = 400
#: Decrease [combined error] of the certifying pass after which the descent runs again.
RETRY = 1e-6
#: A descent ending this far [combined error] above the best so far is not certified.
HOPELESS = 0.01


#: Slack of the FK-free prediction: a step predicted within it of the current error is
#: tried with FK all the same (rounding of the two sums differs by ~1e-16).
PREDICT_SLACK = 1e-12


@njit
def certify(chain: Chain, prm: KernelParams, tau: Quat, s: Scratch) -> float:
    """Coordinate pattern search ending at the resolution ``STEP_MIN``: per joint a step h
    (first ``STEP_MIN``) is tried both ways (clipped into the limits); one that lowers the
    combined error is kept and h doubles (at most ``STEP_MAX``), otherwise h halves. It
    ends when a whole sweep at h = ``STEP_MIN`` on every joint lowers nothing: then no
    step of ±``STEP_MIN`` on any joint lowers the error (issue 12's certification).
    Returns the combined error of Θ = ``s.th`` (frames current)."""
    n = s.th.shape[0]
    lim = chain.lim
    cur = error_flat(chain, prm, tau, s)
    s.step[:] = STEP_MIN
    for _ in range(MAX_SWEEPS):
        found = False
        for k in range(n):
            h = s.step[k]
            old = s.th[k]
            e = cur
            # joint k at +h, then −h (clipped into its limits), each scored by predict()
            # first; the first that lowers the error is kept (written out here: a helper
            # taking the bundles costs their reference counting per call)
            for c in range(2):
                a = step_into(lim[k, 0], lim[k, 1], old + (h if c == 0 else -h))
                if a == old or predict(chain, prm, tau, s, k, a) >= cur + PREDICT_SLACK:
                    continue
                s.th[k] = a
                fk_flat(chain, s.th, s.Q, s.Om, s.pos, k)
                e = error_flat(chain, prm, tau, s)
                if e < cur:
                    break
                s.th[k] = old
                fk_flat(chain, s.th, s.Q, s.Om, s.pos, k)
                e = cur
            if e < cur:
                cur = e
                found = True
                s.step[k] = min(2.0 * h, STEP_MAX)
            else:
                s.step[k] = max(0.5 * h, STEP_MIN)
                if h > STEP_MIN:
                    found = True  # not yet at the resolution: sweep again
        if not found:
            break
    return cur


@njit
def refine(chain: Chain, prm: KernelParams, tau: Quat, s: Scratch) -> float:
    """Refine Θ = ``s.th`` (frames current) within the limits: ``nullspace_refine``, then
    ``certify``; when the coordinate pass still found
    more than ``RETRY`` (the descent had stalled on a kink of the error), once more
    both. Returns the combined error.

    ``s.state[0]`` is read as the best error so far: a descent that ends more than
    ``HOPELESS`` (or the continuity tie ``prm.tie``, if wider) above it is returned
    uncertified — SolutionOK's bookkeeping keeps a result only when it is not above the
    best, and the continuity rule takes none beyond the tie, so it can never be the answer.
    """
    e = 0.0
    for _ in range(2):
        e0 = nullspace_refine(chain, prm, tau, s, MAX_ITER)
        if e0 > s.state[0] + max(HOPELESS, prm.tie):
            return e0  # a rescue seed far above the best so far: not kept, not certified
        e = certify(chain, prm, tau, s)
        if e0 - e < RETRY:
            break
    return e
