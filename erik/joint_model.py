"""The ERIK Joint Model (paper §3.4, Eq. 16–17, §7.1) and the LALUT (§3.4.1).

Per joint, in the joint's basis frame: the rotation axis ``RA``, the parent direction
``P`` (docs/conventions.md §7: the direction of the parent's segment; +Y for the root), the
segment direction ``S``, and the auxiliary axes

* ``OA = RA × S`` (Eq. 17, with the fallbacks when RA ∥ S),
* ``POA = RA × P`` (Eq. 17, with the fallbacks when RA ∥ P).

The latitude of a unit direction t is ``λ(t) = sign(t·POA) · (t·P + 1)/2`` (Eq. 16):
0 at the south pole (−P), 1 at the north pole (P), the sign telling the hemisphere.
The LALUT stores, for each hemisphere, the local angle that gives each latitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import njit
from ._types import ArrayLike, FloatArray, IntArray
from .hyperparameters import Hyperparameters
from .rotations import Vec3, qaa, qrot, vdot
from .skeleton import PARALLEL_TOL, Skeleton, effective_segment_directions, parent_directions

_X = np.array([1.0, 0.0, 0.0])
_Y = np.array([0.0, 1.0, 0.0])
_Z = np.array([0.0, 0.0, 1.0])


def _unit(v: FloatArray) -> FloatArray:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else v * 0.0


def _oa(ra: FloatArray, s: FloatArray) -> FloatArray:
    """Eq. 17, OA."""
    if abs(float(np.dot(ra, s))) < 1.0 - PARALLEL_TOL:
        return _unit(np.cross(ra, s))
    if abs(float(np.dot(s, _X))) > 1.0 - PARALLEL_TOL:
        return _unit(np.cross(ra, _Y))
    return _unit(np.cross(ra, _Z))


def _poa(ra: FloatArray, p: FloatArray) -> FloatArray:
    """Eq. 17, POA (the fallbacks keep a unit vector orthogonal to RA)."""
    if abs(float(np.dot(ra, p))) < 1.0 - PARALLEL_TOL:
        return _unit(np.cross(ra, p))
    if abs(float(np.dot(ra, _X))) < 1e-9:
        return _X.copy()
    if abs(float(np.dot(ra, _Z))) < 1.0 - PARALLEL_TOL:
        return _unit(np.cross(ra, _Z))
    return _Z.copy()


@njit
def latitude(t: Vec3, p: Vec3, poa: Vec3) -> float:
    """Eq. 16: signed latitude of unit direction t (sign + for t·POA >= 0)."""
    lam = (vdot(t, p) + 1.0) * 0.5
    if vdot(t, poa) < 0.0:
        return -lam
    return lam


@dataclass(frozen=True, eq=False)
class JointModel:
    """Precomputed joint model arrays for a skeleton (shapes: n joints, M table rows).

    Attributes:
        p_dir, s_dir, oa, poa: shape (n, 3), unit, joint basis frame.
        lut_lat: shape (n, 2, M): latitudes (|λ|, ascending) of the positive [:, 0] and
            negative [:, 1] tables; padded past ``lut_len``.
        lut_ang: shape (n, 2, M): the local angle [rad] stored for each latitude.
        lut_len: shape (n, 2), int64: rows used in each table.
    """

    p_dir: FloatArray
    s_dir: FloatArray
    oa: FloatArray
    poa: FloatArray
    lut_lat: FloatArray
    lut_ang: FloatArray
    lut_len: IntArray


def build_joint_model(skeleton: Skeleton, step_rad: float | None = None, turn: FloatArray | None = None) -> JointModel:
    """Twister detection, OA / POA and the LALUT of every joint (built once per Solver).

    Table construction (§3.4.1): sweep ``a`` from min to max in steps of ``step_rad``
    (both ends included), rotate the segment direction by QAA(RA, a), store ``a`` under
    the latitude of the result in the positive or negative table by its sign. Each table
    is then sorted by latitude for interpolated look-up; where a latitude occurs twice
    in one hemisphere (tilted axes), the entry nearer the joint's zero angle is kept.
    ``step_rad`` [rad] defaults to ``Hyperparameters().lalut_step``. ``turn`` (n,) [rad]:
    the tables are built for every range moved by −turn (the kernels' ranges,
    ``kernel_turns``); None: the skeleton's own.
    """
    if step_rad is None:
        step_rad = Hyperparameters().lalut_step
    lower, upper = skeleton.lower, skeleton.upper
    if turn is not None:
        lower, upper = lower - turn, upper - turn
    n = skeleton.n_joints
    p_dir = parent_directions(skeleton.segments)
    s_dir = effective_segment_directions(skeleton.segments)
    oa = np.zeros((n, 3))
    poa = np.zeros((n, 3))
    tables = []
    for k in range(n):
        ra = skeleton.axes[k]
        oa[k] = _oa(ra, s_dir[k])
        poa[k] = _poa(ra, p_dir[k])
        lo, hi = float(lower[k]), float(upper[k])
        steps = max(2, int(math.ceil((hi - lo) / step_rad)) + 1)
        pos_rows: list[tuple[float, float]] = []
        neg_rows: list[tuple[float, float]] = []
        for a in np.linspace(lo, hi, steps):
            u = np.array(qrot(qaa(tuple(ra), float(a)), tuple(s_dir[k])))
            lam = latitude(tuple(u), tuple(p_dir[k]), tuple(poa[k]))
            (pos_rows if lam >= 0 else neg_rows).append((abs(lam), float(a)))
        tables.append((_monotone(pos_rows), _monotone(neg_rows)))
    m = max(1, max(max(len(t[0]), len(t[1])) for t in tables))
    lut_lat = np.zeros((n, 2, m))
    lut_ang = np.zeros((n, 2, m))
    lut_len = np.zeros((n, 2), dtype=np.int64)
    for k, (tp, tn) in enumerate(tables):
        for h, rows in enumerate((tp, tn)):
            lut_len[k, h] = len(rows)
            for i, (lam, a) in enumerate(rows):
                lut_lat[k, h, i] = lam
                lut_ang[k, h, i] = a
    for arr in (p_dir, s_dir, oa, poa, lut_lat, lut_ang, lut_len):
        arr.flags.writeable = False
    return JointModel(p_dir, s_dir, oa, poa, lut_lat, lut_ang, lut_len)


def _monotone(rows: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Sort (latitude, angle) rows by latitude, one angle per latitude.

    Where one latitude occurs more than once (the poles of a ±π joint, where −π and π
    meet, or a tilted axis), the angle closest to the neighbouring latitude's angle is
    kept, so that interpolation never spans a jump.
    """
    groups: dict[float, list[float]] = {}
    for lam, a in rows:
        groups.setdefault(round(lam, 12), []).append(a)
    keys = sorted(groups)
    out = []
    for i, key in enumerate(keys):
        cands = groups[key]
        if len(cands) > 1:
            j = i + 1 if i + 1 < len(keys) else i - 1
            ref = [a for a in groups[keys[j]]] if 0 <= j < len(keys) and j != i else [0.0]
            cands = sorted(cands, key=lambda a: (min(abs(a - r) for r in ref), abs(a)))
        out.append((key, cands[0]))
    return out


@njit
def lalut_query(lut_lat: FloatArray, lut_ang: FloatArray, lut_len: IntArray, k: int, lam: float) -> float:
    """LALUT(k, λ): interpolated angle for signed latitude λ (TargetLatitude-clamped).

    Queries the table of λ's sign; |λ| is clamped into the range that table covers
    (TargetLatitude, §7.1). If that hemisphere's table is empty (a joint that can only
    reach one side), the other table's entry nearest the pole closest to λ is used.
    """
    h = 0 if lam >= 0.0 else 1
    a = abs(lam)
    m = lut_len[k, h]
    if m == 0:
        h = 1 - h
        m = lut_len[k, h]
        if m == 0:
            return 0.0
        if a >= 0.5:
            return lut_ang[k, h, m - 1]
        return lut_ang[k, h, 0]
    if a <= lut_lat[k, h, 0]:
        return lut_ang[k, h, 0]
    if a >= lut_lat[k, h, m - 1]:
        return lut_ang[k, h, m - 1]
    lo = 0
    hi = m - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if lut_lat[k, h, mid] <= a:
            lo = mid
        else:
            hi = mid
    l0 = lut_lat[k, h, lo]
    l1 = lut_lat[k, h, hi]
    f = 0.0 if l1 - l0 < 1e-15 else (a - l0) / (l1 - l0)
    return lut_ang[k, h, lo] + f * (lut_ang[k, h, hi] - lut_ang[k, h, lo])


@njit
def nearest_turn(lo: float, hi: float, theta: float) -> float:
    """The representative θ + 2πm nearest the range [lo, hi] [rad], θ itself on a tie.

    Only a representative strictly nearer the range than θ replaces it, so an angle
    already inside, or one whose range is symmetric about 0 with |θ| ≤ π, is returned
    bit for bit.
    """
    if lo <= theta <= hi:
        return theta
    two_pi = 2.0 * math.pi
    mid = 0.5 * (lo + hi)
    m = math.floor((mid - theta) / two_pi + 0.5)
    best = theta
    bd = lo - theta if theta < lo else theta - hi
    for dm in range(-1, 2):
        c = theta + two_pi * (m + dm)
        d = 0.0 if lo <= c <= hi else (lo - c if c < lo else c - hi)
        if d < bd:
            bd = d
            best = c
    return best


def kernel_turns(lower: FloatArray) -> FloatArray:
    """The whole turns [rad], shape (n,), the solver moves each joint's range by inside,
    from the lower limits ``lower`` (n,) [rad].

    A range [lo, hi] and the same range written one or more turns away, [lo + 2πk,
    hi + 2πk], allow the same poses, and a solve must not depend on which of the two the
    user wrote (issue 12: a servo range of 0..270° against −90..180° is a different
    range, but [−0.5, 1.0] and [2π − 0.5, 2π + 1.0] are not). So the kernels work on the
    range moved by whole turns t = 2π·m, m = ⌊(lo + π + ε) / 2π⌋ (ε = ``FULL_TURN_TOL``),
    whose lower limit lies in [−π − ε, π − ε): the seam is kept ε below −π, where no one
    writes a limit, so that a lower limit of −π written a hair short (a float32 −π, a
    URDF's −3.1416) takes the turn of −π itself. The posture and the previous solution are
    moved by −t on the way in and the solution by +t on the way out, then clamped into
    the user's own limits (docs/any-rig.md, "Limits written in another turn"). A range
    whose lower limit already lies in [−π − ε, π − ε) (every preset) gets t = 0 and is
    solved as before, bit for bit.

        >>> import numpy as np
        >>> t = kernel_turns(np.array([-0.5, 2 * np.pi - 0.5, -3 * np.pi]))  # lower limits [rad]
        >>> [round(float(v / (2 * np.pi)), 12) for v in t]
        [0.0, 1.0, -1.0]
    """
    lo = np.asarray(lower, dtype=np.float64)
    two_pi = 2.0 * math.pi
    # the seam a hair below −π, not at it: −π is the commonest lower limit, and a
    # float32 −π, a URDF's −3.1416 or −3.14159265359 must take the turn −π takes
    turns = two_pi * np.floor((lo + math.pi + FULL_TURN_TOL) / two_pi)
    turns[turns == 0.0] = 0.0  # no −0.0
    return turns


#: A range at least this close to 2π [rad] is a full turn: its two limits are one pose
#: (10⁻⁴ rad, 0.006°: also a URDF's ±3.14159, 5.3 · 10⁻⁶ short of a turn).
FULL_TURN_TOL = 1e-4


@njit(inline="always")
def full_turn(lo: float, hi: float) -> bool:
    """True when the range [lo, hi] [rad] spans a whole turn (within ``FULL_TURN_TOL``)."""
    return hi - lo >= 2.0 * math.pi - FULL_TURN_TOL


@njit(inline="always")
def step_into(lo: float, hi: float, theta: float) -> float:
    """θ [rad], the result of a step of the posture refinement, into the range [lo, hi]:
    on a full turn (``full_turn``) wrapped by whole turns into [lo, lo + 2π), then
    clamped (rounding only); otherwise clamped. A full-turn joint has no limit to stop
    at: its two limits are one pose, and clamping there would stop a descent at a seam
    whose place depends only on where the user wrote the range (docs/any-rig.md, "Full
    turns and the posture seed"). A range short of a full turn clamps exactly as before,
    bit for bit."""
    if full_turn(lo, hi):
        two_pi = 2.0 * math.pi
        theta = lo + (theta - lo) % two_pi  # float %: in [0, 2π), no integer overflow
    if theta < lo:
        return lo
    if theta > hi:
        return hi
    return theta


@njit(inline="always")
def turn_distance(lo: float, hi: float, a: float, b: float) -> float:
    """|a − b| [rad] between two angles of a joint with range [lo, hi]; on a full turn
    (``full_turn``) the short way round, across the seam: its two limits are one pose, so
    hi − ε and lo + ε are 2ε apart (the continuity rule's distances, docs/erik-algorithm.md,
    "Continuity")."""
    d = abs(a - b)
    if full_turn(lo, hi):
        two_pi = 2.0 * math.pi
        d = d % two_pi
        d = min(d, two_pi - d)
    return d


def joint_distance(lower: FloatArray, upper: FloatArray, a: ArrayLike, b: ArrayLike) -> FloatArray:
    """``turn_distance`` per joint over arrays: |a − b| [rad], shape of a − b (last axis n);
    a full turn's the short way round, across its seam."""
    d: FloatArray = np.abs(np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64))
    full = np.asarray(upper) - np.asarray(lower) >= 2.0 * math.pi - FULL_TURN_TOL
    if full.any():
        w = d % (2.0 * math.pi)
        d = np.where(full, np.minimum(w, 2.0 * math.pi - w), d)
    return d


@njit(inline="always")
def posture_into(lo: float, hi: float, theta: float, cycle: bool) -> float:
    """A posture (or previous) angle θ [rad] into [lo, hi] for the refinement's seeds: on
    a full turn by whole turns (``step_into``: every pose is inside, so Ψ's own pose is
    kept, also an angle past ±π on a range of exactly [−π, π]); otherwise SafeAngle."""
    if full_turn(lo, hi):
        return step_into(lo, hi, theta)
    return safe_angle(lo, hi, theta, cycle)


@njit
def safe_angle(lo: float, hi: float, theta: float, cycle: bool) -> float:
    """SafeAngle(k, θ, bCycle) (§7.1): θ [rad] clamped into [lo, hi].

    With ``cycle`` (twisters) θ is first wrapped by θ − 2π·round(θ/2π) into [−π, π], as
    the paper reads, and then moved to its representative modulo 2π nearest the joint's
    own range (``nearest_turn``), so a twister whose limits lie outside (−π, π] (a servo
    range of 0..270°) is not pinned at a limit. Without ``cycle``, a joint whose range
    reaches beyond [−π, π] by more than ``FULL_TURN_TOL`` also takes the representative
    nearest its range; a range inside (also a float32 ±π, a URDF's ±3.1416) only clamps
    (the paper's SafeAngle, bit for bit).
    docs/conventions.md §3.
    """
    if cycle:
        two_pi = 2.0 * math.pi
        theta = two_pi * (theta / two_pi - math.floor(theta / two_pi + 0.5))
        theta = nearest_turn(lo, hi, theta)
    elif lo < -math.pi - FULL_TURN_TOL or hi > math.pi + FULL_TURN_TOL:
        theta = nearest_turn(lo, hi, theta)
    if theta < lo:
        return lo
    if theta > hi:
        return hi
    return theta


__all__ = [
    "FULL_TURN_TOL",
    "JointModel",
    "build_joint_model",
    "full_turn",
    "joint_distance",
    "kernel_turns",
    "latitude",
    "lalut_query",
    "nearest_turn",
    "posture_into",
    "safe_angle",
    "step_into",
    "turn_distance",
]
