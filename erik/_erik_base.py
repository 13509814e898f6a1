"""Shared pieces of the ERIK kernels: data layout, FK, CCDTest, the solution error, BWTwist.

The ERIK solver (paper §3, §7–8, Algorithms 2–22) is written as compiled kernels in four
modules, by phase (docs/erik-algorithm.md):

* ``_erik_base``: this module, what every phase uses;
* ``_erik_ccd``: BWCD_Posture, BWCD_Solution, CCD and the orientation CCD (Algorithms 19–22);
* ``_erik_phases``: ForwardPhase and BackwardPhase with their helpers (Algorithms 8–18);
* ``_erik_pipeline``: CalculateERIK (Algorithm 3), best-solution bookkeeping, batch entry points.

Everything works on float64 arrays and tuples so that it compiles with numba and runs
unchanged as plain Python. Naming follows the paper: Θ (``th``/``Q``/``Om``/``pos``) is
the solution, Ψ (``p*``) the working posture, τ the target orientation and τ⃗ its
direction (the target applied to the end-point's aim axis, +Y for the presets).

The kernels' inputs travel in named bundles: ``Chain`` (the skeleton), ``Lut`` (the
LALUTs), ``erik.hyperparameters.KernelParams``, ``Scratch`` (working memory) and
``Frames`` (one set of frames: the solution's or the working posture's). Geometry
array ``geo`` has shape (n, 6, 3): per joint the rotation axis RA, segment σ,
segment direction S, parent direction P, OA and POA (``erik.joint_model``), indexed by
``G_AXIS`` … ``G_POA``. ``lim`` (n, 2) holds [min, max] [rad]; ``jf`` (n, 2) int64 holds
[IsTwister, counted in the posture error]. Bases Q and orientations Ω are (n, 4) arrays of
(w, x, y, z); positions ρ are (n + 1, 3) (row n: the Superpoint).

Where the extracted paper is garbled or silent (docs/conventions.md §5) the reading chosen is
written next to the code, and docs/erik-algorithm.md collects them.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._jit import njit
from ._types import FloatArray, IntArray
from .error_function import orientation_error_kernel, posture_error_kernel
from .hyperparameters import KernelParams
from .joint_model import safe_angle, turn_distance
from .kinematics import fk_from_kernel, fk_kernel
from .rotations import Quat, Vec3, qaa, qconj, qdist, qfrom_array, qmul, qrot, twist_angle, vdot

G_AXIS, G_SEG, G_SDIR, G_PDIR, G_OA, G_POA = 0, 1, 2, 3, 4, 5
TINY = 1e-9

#: Slots of ``Scratch.state`` beyond [combined, orientation, posture, iterations].
ST_CANDIDATES, ST_LITERAL, ST_HALF_TURN = 4, 5, 6

#: Result codes of the solve kernels (``erik.result.STATUSES`` by name in ``erik.solver``).
CODE_CONVERGED, CODE_MAX_ITERATIONS, CODE_STUCK = 0, 1, 2
#: Refusals of the solve kernel (a NaN or infinite angle; nothing was solved).
CODE_BAD_POSTURE, CODE_BAD_PREVIOUS = -1, -2


class Chain(NamedTuple):
    """The skeleton as the kernels read it (built once per ``erik.Solver``).

    geo (n, 6, 3) [RA, σ, S, P, OA, POA per joint], lim (n, 2) [min, max] [rad] as the
    kernels work on them: the user's limits moved by ``turn``, jf (n, 2) int64 [IsTwister,
    counted in the posture error], flip (n, n) int64 (``erik.solver.flip_table``), aim
    (3,) the end-point's aim axis, root (3,) the root's rest direction (Algorithm 6, line
    3), turn (n,) [rad] the whole turns each range was moved by (``lim`` = user's − turn:
    ``erik.joint_model.kernel_turns``; 0 for every preset), ulim (n, 2) [rad] the user's
    own limits, which the solution is clamped into on the way out.
    """

    geo: FloatArray
    lim: FloatArray
    jf: IntArray
    flip: IntArray
    aim: FloatArray
    root: FloatArray
    turn: FloatArray
    ulim: FloatArray


class Lut(NamedTuple):
    """Every joint's LALUT (``erik.joint_model.JointModel``): lat, ang (n, 2, M), len (n, 2)."""

    lat: FloatArray
    ang: FloatArray
    len: IntArray


class Scratch(NamedTuple):
    """Working memory of one solve (n joints), allocated once and reused.

    Inputs: ``target`` (4,) τ (w, x, y, z), ``posture`` (n,) Ψ, ``previous`` (n,) [rad].
    The solution Θ: ``th`` (n,), bases ``Q`` and orientations ``Om`` (n, 4), positions
    ``pos`` (n + 1, 3). The working posture: ``pth``, ``pQ``, ``pOm``, ``ppos``; the
    original posture's positions ``opos``. The forward phase's targets and bases ``fT``,
    ``fQ`` (n, 4). The best solution ``best`` (n,) and ``state`` (8,) [best error, its
    orientation and posture errors, iterations, candidates kept in ``cand``, the literal
    orientation error (no §3.9 half-turn), 1.0 when the half-turn was used, spare].
    ``step`` (n,) the refinement's per-joint step [rad]. With a previous solution, the
    candidates of the continuity rule (docs/erik-algorithm.md, "Continuity"):
    ``cand`` (2n + 4, n) [rad] and ``cerr`` (2n + 4, 4) [combined, orientation, posture,
    distance to ``previous`` = max_k |θ_k − previous_k| rad]; ``box`` (n, 2) [rad] the
    limits of the continuity rule's step-limited search (``erik._erik_pipeline``).
    """

    target: FloatArray
    posture: FloatArray
    previous: FloatArray
    th: FloatArray
    Q: FloatArray
    Om: FloatArray
    pos: FloatArray
    pth: FloatArray
    pQ: FloatArray
    pOm: FloatArray
    ppos: FloatArray
    opos: FloatArray
    fT: FloatArray
    fQ: FloatArray
    best: FloatArray
    state: FloatArray
    step: FloatArray
    cand: FloatArray
    cerr: FloatArray
    box: FloatArray


class Frames(NamedTuple):
    """One set of frames of an n-joint chain: angles ``th`` (n,) [rad], bases ``Q`` and
    orientations ``Om`` (n, 4) (w, x, y, z), positions ``pos`` (n + 1, 3) (row n: the
    Superpoint). Views of ``Scratch``: the solution Θ (``solution_frames``) or the working
    posture Ψ (``posture_frames``); the kernels that move a chain take one."""

    th: FloatArray
    Q: FloatArray
    Om: FloatArray
    pos: FloatArray


@njit
def solution_frames(s: Scratch) -> Frames:
    """The solution Θ of ``s``: (``th``, ``Q``, ``Om``, ``pos``)."""
    return Frames(s.th, s.Q, s.Om, s.pos)


@njit
def posture_frames(s: Scratch) -> Frames:
    """The working posture Ψ of ``s``: (``pth``, ``pQ``, ``pOm``, ``ppos``)."""
    return Frames(s.pth, s.pQ, s.pOm, s.ppos)


@njit
def make_scratch(n: int) -> Scratch:
    """Fresh ``Scratch`` for a chain of n joints."""
    return Scratch(
        np.zeros(4),
        np.zeros(n),
        np.zeros(n),
        np.zeros(n),
        np.zeros((n, 4)),
        np.zeros((n, 4)),
        np.zeros((n + 1, 3)),
        np.zeros(n),
        np.zeros((n, 4)),
        np.zeros((n, 4)),
        np.zeros((n + 1, 3)),
        np.zeros((n + 1, 3)),
        np.zeros((n, 4)),
        np.zeros((n, 4)),
        np.zeros(n),
        np.zeros(8),
        np.zeros(n),
        np.zeros((2 * n + 4, n)),
        np.zeros((2 * n + 4, 4)),
        np.zeros((n, 2)),
    )


@njit
def hash01(seed: float, a: float, b: float, c: float, d: float) -> float:
    """Deterministic pseudo-random number in [0, 1) from the seed and four floats (a sine
    hash: no state, so the same inputs give the same number in every entry point)."""
    h = math.sin(seed * 12.9898 + a * 78.233 + b * 37.719 + c * 11.131 + d * 93.989) * 43758.5453
    return h - math.floor(h)


@njit
def aim_of(chain: Chain) -> Vec3:
    """The end-point's aim axis as a tuple."""
    return (chain.aim[0], chain.aim[1], chain.aim[2])


@njit
def geo_vec(geo: FloatArray, k: int, i: int) -> Vec3:
    return (geo[k, i, 0], geo[k, i, 1], geo[k, i, 2])


@njit
def fk_from(geo: FloatArray, f: Frames, start: int) -> None:
    """ApplyFK(Θ, k) (§7.1) on the frames ``f``: joints ``start``… from joint ``start``'s
    basis and position."""
    fk_from_kernel(geo[:, G_AXIS], geo[:, G_SEG], f.th, f.Q, f.Om, f.pos, start)


@njit
def fk_all(geo: FloatArray, f: Frames) -> None:
    """ApplyFK(Θ) of the frames ``f`` from the root (SetFrameFromParent with Q_0 = I, ρ_0 = 0)."""
    fk_kernel(geo[:, G_AXIS], geo[:, G_SEG], f.th, f.Q, f.Om, f.pos)


@njit
def end_direction(Om: FloatArray, aim: Vec3) -> Vec3:
    """Θ_EE_d: the world direction the end-point aims at."""
    return qrot(qfrom_array(Om, Om.shape[0] - 1), aim)


@njit
def ccd_test(t: Vec3, ee: Vec3, precision: float) -> tuple[bool, float]:
    """CCDTest (Algorithm 20), read as ε = (1 − t·ee)/2 ≤ Λ_CCDPrecision (docs/conventions.md §5)."""
    e = (1.0 - vdot(t, ee)) * 0.5
    return e <= precision, e


@njit(inline="always")
def solution_error(
    chain: Chain, prm: KernelParams, target: Quat, Om: FloatArray, pos: FloatArray, opos: FloatArray
) -> tuple[float, float, float]:
    """CalculateSolutionError (Algorithm 4) of the frames (Om, pos) against τ and Ψ's
    positions ``opos``: returns (combined, orientation, posture)."""
    n = Om.shape[0]
    eo = orientation_error_kernel(qfrom_array(Om, n - 1), target, aim_of(chain), prm.symmetric)
    ep = posture_error_kernel(chain.jf[:, 1], chain.root, prm.alpha, pos, opos)
    return prm.w_orientation * eo + prm.w_posture * ep, eo, ep


@njit
def bw_twist(tau: Quat, omega: Quat, axis_local: Vec3) -> float:
    """BWTwist (Algorithm 17; body missing in the paper, docs/conventions.md §5).

    The angle [rad] the joint must add about its own axis so that, from its current
    world orientation Ω, its roll matches τ's: the twist of Ω⁻¹·τ about the axis.
    """
    return twist_angle(qmul(qconj(omega), tau), axis_local)


@njit
def end_twist(chain: Chain, prm: KernelParams, f: Frames, tau: Quat) -> None:
    """Set the end-point twister of the frames ``f`` so that its roll matches τ (or τ
    flipped, SymmetricEndpoint); FK is re-run from the end-point.

    Used at the end of BWCD_Solution and CCD (Algorithms 21–22) and by BackwardPhase on
    the end-point (Algorithm 15, lines 6–10). The candidate that ends closer to τ after
    clamping wins (the paper compares |θ'| < |θ|, which ignores the limits).
    """
    geo, lim, th = chain.geo, chain.lim, f.th
    n = th.shape[0]
    k = n - 1
    if chain.jf[k, 0] == 0:
        return
    ax = geo_vec(geo, k, G_AXIS)
    base = qfrom_array(f.Q, k)
    cur = th[k]
    best = cur
    besterr = 1e9
    ncand = 2 if prm.symmetric else 1
    for c in range(ncand):
        t = tau
        if c == 1:
            # τ_M · QAA(Ŷ, π): the target flipped about its own aim axis
            t = qmul(tau, qaa(geo_vec(geo, k, G_SDIR), math.pi))
        cand = safe_angle(lim[k, 0], lim[k, 1], cur + bw_twist(t, qfrom_array(f.Om, k), ax), True)
        om = qmul(base, qaa(ax, cand))
        e = qdist(t, om)
        if e < besterr - 1e-12:
            besterr = e
            best = cand
    th[k] = best
    fk_from(geo, f, k)


@njit
def score_keep(chain: Chain, prm: KernelParams, tau: Quat, s: Scratch) -> float:
    """SolutionOK's bookkeeping (Algorithm 7): score Θ (``s.th`` and its frames), keep it
    in ``s.best`` / ``s.state`` if it is the best so far; returns its combined error."""
    e, eo, ep = solution_error(chain, prm, tau, s.Om, s.pos, s.opos)
    if e <= s.state[0]:
        s.state[0] = e
        s.state[1] = eo
        s.state[2] = ep
        for k in range(s.th.shape[0]):  # an element loop: a slice copy costs reference counting
            s.best[k] = s.th[k]
    return e


@njit
def push_candidate(chain: Chain, s: Scratch, src: FloatArray, e: float, eo: float, ep: float) -> None:
    """Keep ``src`` (n,) [rad] with its errors (combined, orientation, posture) as a
    candidate of the continuity rule, with its distance max_k |src_k − previous_k| [rad]
    (a full turn's the short way round, ``turn_distance``; nothing when ``cand`` is full)."""
    c = int(s.state[ST_CANDIDATES])
    if c >= s.cand.shape[0]:
        return
    d = 0.0
    for k in range(src.shape[0]):
        s.cand[c, k] = src[k]
        d = max(d, turn_distance(chain.lim[k, 0], chain.lim[k, 1], src[k], s.previous[k]))
    s.cerr[c, 0] = e
    s.cerr[c, 1] = eo
    s.cerr[c, 2] = ep
    s.cerr[c, 3] = d
    s.state[ST_CANDIDATES] = c + 1.0


@njit
def literal_orientation(chain: Chain, prm: KernelParams, tau: Quat, Om: FloatArray) -> tuple[float, bool]:
    """The literal orientation error Z(τ, Ω_EE) (Algorithm 5 without the §3.9 half-turn)
    and whether SymmetricEndpoint's half-turned end-point is the closer one (the
    orientation error reported is then the half-turned one's)."""
    om = qfrom_array(Om, Om.shape[0] - 1)
    lit = qdist(tau, om)
    if not prm.symmetric:
        return lit, False
    return lit, orientation_error_kernel(om, tau, aim_of(chain), True) < lit
