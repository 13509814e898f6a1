"""True look-at: the end-point's aim axis passes through a point, seen from the end-point itself.

Issue 14 item 4, docs/motion.md ("Look-at"). A target given as a point P is not an
orientation: which orientation aims the end-point at P depends on where the solve puts
the end-point, so the point stays a point until the solve (``erik.io.target_set``) and is
turned into an orientation here, by a fixed-point iteration on the direction:

1. ``d`` = the unit direction from the tip (the Superpoint ρ_N of docs/conventions.md §1,
   the end of the end-point's segment; from FK of the reference pose at first) to P;
2. the target τ = the orientation whose aim axis points along the command ``c`` (at first
   ``d``; roll: below); solve it (``Solver.solve`` with the caller's ``previous``), FK;
3. the new tip gives the new ``d``; ``c`` is turned by the rotation carrying the solved
   aim onto ``d`` (a fixed-point step that also absorbs the solver's own orientation
   residual), damped by λ — halved from the best iterate when the aim error grows,
   doubled back when it shrinks;
4. stop when the aim is within ``direction_tol`` (0.01°) of ``d``, or after
   ``max_iterations`` solves;
5. if the aim is still more than ``aim_tol`` off (the solutions jumped between families,
   or the limits bind), polish the angles on the aim constraint alone (``_polish``: damped
   least squares, the least change from its start, inside the limits) from the best
   iterate and the reference pose, then from further starts; the aimed pose nearest the
   best iterate wins (it carries the solver's posture preference), among those within
   ``CONTINUITY`` (10°) of the previous frame when there are any.

The result then says whether the aim axis really passes through P: ``aim_error_rad``
is the angle between the end-point's aim axis (from FK of the solution) and the
tip → P direction. Status ``"aimed"`` when it is ≤ ``aim_tol`` (0.1°);
``"inside_end_segment"`` when P lies within the end-point's own segment (closer to the
end joint than the tip is: nothing at the tip can aim at it); ``"unreachable"`` when
after ``max_iterations`` the aim does not pass through P within ``aim_tol`` (the limits
forbid it, or the direction did not settle).

Roll: with no ``up`` the roll is the one nearest the reference pose (``previous``
when given, else the posture): the shortest rotation carrying the reference end-point's
aim onto ``d``, applied to the reference orientation. With ``up`` (a direction, in the
point's space) the end-point's ``up_axis`` is turned, about ``d``, as close to ``up`` as
the aim allows.

``from_root=True`` keeps the old meaning (the aim parallel to the root → P line, no
iteration; ``erik.io.target_set.look_at_orientations`` did this when the file was read).

Spaces: for a ``Skeleton``, P and ``up`` are in the solver's chain space (the root joint at
the origin) and ``aim_axis``/``up_axis`` in the end-point's frame; for a ``Rig``
(``erik.rig_model``), P and ``up`` are in the skeleton's space (the root joint at
``t_0``) and ``aim_axis``/``up_axis`` in the tip's rest frame (docs/conventions.md §7).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._types import ArrayLike, FloatArray
from .error_function import aim_axis as skeleton_aim_axis
from .errors import ErikError, TargetError
from .interface import IKSolver
from .kinematics import forward_kinematics
from .result import Result
from .rig_model import Rig
from .rotations import qfrom_two_vectors, quat_from_axis_angle, quat_multiply, quat_normalize, quat_rotate
from .skeleton import Skeleton

LOOK_AT_AIMED = "aimed"
LOOK_AT_INSIDE = "inside_end_segment"
LOOK_AT_UNREACHABLE = "unreachable"
#: Every status ``solve_look_at`` reports.
LOOK_AT_STATUSES = (LOOK_AT_AIMED, LOOK_AT_INSIDE, LOOK_AT_UNREACHABLE)

#: Stop iterating when the tip → point direction turns by less than this [rad] (0.01°).
DIRECTION_TOL = math.radians(0.01)
#: "aimed" when the aim axis and the tip → point direction differ by at most this [rad] (0.1°).
AIM_TOL = math.radians(0.1)
#: Direction iterations before giving up.
MAX_ITERATIONS = 16
#: A polished pose farther than this from the previous frame (max over the joints [rad],
#: 10°) is taken only when no aimed pose lies nearer.
CONTINUITY = math.radians(10.0)


@dataclass(frozen=True, eq=False)
class LookAtResult:
    """One look-at solve.

    Attributes:
        angles: Solution [rad], shape (n,), inside the limits (the last solve's).
        status: One of ``LOOK_AT_STATUSES``.
        aim_error_rad: Angle between the end-point's aim axis and the tip → point
            direction [rad] (from the root → point direction with ``from_root``).
        direction: The last direction aimed at, unit, shape (3,), in the point's space.
        target_wxyz: The solver target of the last solve (w, x, y, z), shape (4,).
        tip: The tip (end of the end-point's segment) [length unit], shape (3,), in the point's space.
        iterations: Direction iterations run (solves made).
        result: The last solve's ``Result`` (errors against ``target_wxyz`` and the posture).
    """

    angles: FloatArray
    status: str
    aim_error_rad: float
    direction: FloatArray
    target_wxyz: FloatArray
    tip: FloatArray
    iterations: int
    result: Result

    @property
    def aimed(self) -> bool:
        """The aim axis passes through the point within ``AIM_TOL``."""
        return self.status == LOOK_AT_AIMED

    @property
    def message(self) -> str:
        """One line for people: the status and the aim error in degrees."""
        what = {
            LOOK_AT_AIMED: "aimed at the point",
            LOOK_AT_INSIDE: "the point lies within the end-point's own segment: the tip cannot aim at it",
            LOOK_AT_UNREACHABLE: "the aim cannot pass through the point within the joint limits",
        }[self.status]
        return f"look-at: {what} (aim off by {math.degrees(self.aim_error_rad):.3f}° after {self.iterations} solves)"


def _vec3(v: ArrayLike, what: str) -> FloatArray:
    try:
        a = np.array(v, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise TargetError(f"look-at: {what} must be 3 numbers, got {v!r}") from None
    if a.shape != (3,) or not np.isfinite(a).all():
        raise TargetError(f"look-at: {what} must be 3 finite numbers, got {np.asarray(v).tolist()!r}")
    return a


def _unit(v: ArrayLike, what: str) -> FloatArray:
    a = _vec3(v, what)
    n = float(np.linalg.norm(a))
    if n < 1e-12:
        raise TargetError(f"look-at: {what} must not be zero")
    return a / n


def _angle(u: FloatArray, v: FloatArray) -> float:
    """Angle between two unit vectors [rad] (atan2: accurate near 0)."""
    return math.atan2(float(np.linalg.norm(np.cross(u, v))), float(np.dot(u, v)))


def _default_up_axis(aim: FloatArray) -> FloatArray:
    """+Z made perpendicular to ``aim`` (+X when the aim is near Z)."""
    ref = np.array([0.0, 0.0, 1.0]) if abs(float(aim[2])) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = ref - float(np.dot(ref, aim)) * aim
    out: FloatArray = u / np.linalg.norm(u)
    return out


#: One iterate of ``solve_look_at``: (aim error, command, wanted direction, target, angles,
#: Result, tip, inside the end segment, aim direction).
_Iterate = tuple[float, FloatArray, FloatArray, FloatArray, FloatArray, Result, FloatArray, bool, FloatArray]


class _Chain:
    """The solver's chain seen in the point's space: origin, aim and up axes in the end-point's frame."""

    def __init__(self, solver: IKSolver, rig_or_skeleton: Rig | Skeleton, aim: ArrayLike | None, up: ArrayLike | None):
        sk = solver.skeleton
        if isinstance(rig_or_skeleton, Rig):
            rig = rig_or_skeleton
            chain = rig.skeleton
            self.origin = np.array(rig.rest_translations[0], dtype=np.float64)
            m = rig.cumulative_rest[-1]  # tip rest frame → the solver's end-point frame (conventions §7)
            aim_local = _unit(rig.aim_axis if aim is None else aim, "aim_axis")  # type: ignore[arg-type]
            self.aim = _unit(quat_rotate(m, aim_local), "aim_axis")
            up_local = _default_up_axis(_unit(aim_local, "aim_axis")) if up is None else _unit(up, "up_axis")
            self.up_axis = _unit(quat_rotate(m, up_local), "up_axis")
        elif isinstance(rig_or_skeleton, Skeleton):
            chain = rig_or_skeleton
            self.origin = np.zeros(3)
            self.aim = skeleton_aim_axis(chain) if aim is None else _unit(aim, "aim_axis")
            self.up_axis = _default_up_axis(self.aim) if up is None else _unit(up, "up_axis")
        else:
            raise ErikError(f"look-at needs an erik.Rig or an erik.Skeleton, got {type(rig_or_skeleton).__name__}")
        if chain.n_joints != sk.n_joints or not (
            np.allclose(chain.axes, sk.axes, atol=1e-9) and np.allclose(chain.segments, sk.segments, atol=1e-9)
        ):
            raise ErikError(f"look-at: the solver's skeleton {sk.name!r} is not the chain of {chain.name!r}")
        self.skeleton = sk
        perp = self.up_axis - float(np.dot(self.up_axis, self.aim)) * self.aim
        if np.linalg.norm(perp) < 1e-6:
            raise TargetError("look-at: up_axis must not be parallel to the aim axis")
        self.up_axis = perp / np.linalg.norm(perp)

    def pose(self, angles: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(end-point orientation (4,), end joint position (3,), tip (3,)) in the point's space."""
        fk = forward_kinematics(self.skeleton, angles)
        return fk.orientations[-1], fk.positions[-2] + self.origin, fk.positions[-1] + self.origin

    def target(self, ref_q: FloatArray, d: FloatArray, up: FloatArray | None) -> FloatArray:
        """The orientation that aims along ``d``: roll nearest ``ref_q``, or the up axis toward ``up``."""
        cur = quat_rotate(ref_q, self.aim)
        shortest = qfrom_two_vectors((cur[0], cur[1], cur[2]), (d[0], d[1], d[2]))
        q = quat_normalize(quat_multiply(shortest, ref_q))
        if up is None:
            return q
        want = up - float(np.dot(up, d)) * d
        if np.linalg.norm(want) < 1e-9:  # up along the aim: no roll to choose, keep the nearest one
            return q
        have = quat_rotate(q, self.up_axis)
        have = have - float(np.dot(have, d)) * d
        ang = math.atan2(float(np.dot(np.cross(have, want), d)), float(np.dot(have, want)))
        return quat_normalize(quat_multiply(quat_from_axis_angle(d, ang), q))


def solve_look_at(
    solver: IKSolver,
    rig_or_skeleton: Rig | Skeleton,
    point: ArrayLike,
    posture: ArrayLike,
    *,
    aim_axis: ArrayLike | None = None,
    up: ArrayLike | None = None,
    up_axis: ArrayLike | None = None,
    from_root: bool = False,
    previous: ArrayLike | None = None,
    max_iterations: int = MAX_ITERATIONS,
    direction_tol: float = DIRECTION_TOL,
    aim_tol: float = AIM_TOL,
) -> LookAtResult:
    """Aim the end-point at ``point`` (module docstring: the iteration, the roll, the statuses).

    Args:
        solver: The solver of the chain (``erik.Solver`` or any ``IKSolver``).
        rig_or_skeleton: The ``Rig`` (point in the skeleton's space) or the solver's
            ``Skeleton`` (point in the chain's space, root at the origin).
        point: The point to look at, shape (3,) [length unit].
        posture: The target posture Ψ [rad], shape (n,).
        aim_axis: The end-point's aim in its own frame (the tip's rest frame for a rig),
            shape (3,); default the rig's declared aim / the end segment's direction.
        up: A direction, shape (3,), in the point's space, that ``up_axis`` turns toward
            (roll fixed); None: roll free, nearest the reference pose.
        up_axis: The end-point's axis that looks "up", shape (3,), in its own frame;
            default +Z made perpendicular to the aim (+X when the aim is near Z).
        from_root: Aim parallel to the root → point line (the old meaning), no iteration.
        previous: The previous frame's solution [rad], shape (n,): warm start and roll reference.
        max_iterations: Solves at most (≥ 1).
        direction_tol: Stop when the direction turns by less than this [rad].
        aim_tol: "aimed" when the aim error is at most this [rad].
    Returns:
        LookAtResult (status, aim error, angles); never raises for an unreachable point.
    Raises:
        TargetError: a point, axis or direction that is not 3 finite numbers, a zero
            axis, a point on the root with ``from_root``.
        ErikError: a rig or skeleton that is not the solver's chain.
    """
    ch = _Chain(solver, rig_or_skeleton, aim_axis, up_axis)
    p = _vec3(point, "point")
    upv = None if up is None else _unit(up, "up")
    if int(max_iterations) < 1:
        raise ErikError(f"look-at: max_iterations must be >= 1, got {max_iterations!r}")
    post = np.ascontiguousarray(np.asarray(posture, dtype=np.float64))
    warm = None if previous is None else np.array(previous, dtype=np.float64)
    ref = np.clip(post if warm is None else warm, ch.skeleton.lower, ch.skeleton.upper)
    ref_q, _, tip = ch.pose(ref)
    if from_root:
        v = p - ch.origin
        if np.linalg.norm(v) < 1e-12:
            raise TargetError("look-at: the point coincides with the chain's root (from_root needs a direction)")
        d = v / np.linalg.norm(v)
        tau = ch.target(ref_q, d, upv)
        r = solver.solve(tau, post, previous=warm)
        q, _, tip = ch.pose(r.angles)
        err = _angle(quat_rotate(q, ch.aim), d)
        st = LOOK_AT_AIMED if err <= aim_tol else LOOK_AT_UNREACHABLE
        return LookAtResult(_ro(r.angles), st, err, _ro(d), _ro(tau), _ro(tip), 1, r)
    # the commanded direction ``cmd`` is corrected by the rotation carrying the solved aim onto
    # the tip → point direction (a fixed-point step that also absorbs the solver's own residual),
    # damped by λ: halved from the best iterate when the residual grows, doubled back when it shrinks
    cmd = _towards(p, tip, ch.aim if previous is None else quat_rotate(ref_q, ch.aim))
    lam = 1.0
    best: tuple[float, FloatArray, FloatArray, FloatArray, FloatArray, Result, FloatArray, bool, FloatArray] | None = (
        None
    )
    first = ref
    it = 0
    while it < int(max_iterations):
        it += 1
        tau = ch.target(ref_q, cmd, upv)
        r = solver.solve(tau, post, previous=warm)
        sol = np.array(r.angles, dtype=np.float64)
        q, end, tip = ch.pose(sol)
        aim_now = quat_rotate(q, ch.aim)
        inside = float(np.linalg.norm(p - end)) <= float(np.linalg.norm(tip - end)) + 1e-12
        want = _towards(p, tip, aim_now)
        err = _angle(aim_now, want)
        if best is None:
            first = sol
        if best is None or err < best[0]:
            if best is not None:
                lam = min(1.0, 2.0 * lam)
            best = (err, cmd, want, tau, sol, r, tip, inside, aim_now)
        else:
            lam *= 0.5
        if best[7] or best[0] < direction_tol:
            break
        # step from the best iterate: cmd turned by λ · (the rotation aim → wanted direction)
        b_err, b_cmd, b_want, _, _, _, _, _, b_aim = best
        axis = np.cross(b_aim, b_want)
        na = float(np.linalg.norm(axis))
        if na < 1e-15:
            break
        cmd = quat_rotate(quat_from_axis_angle(axis / na, lam * b_err), b_cmd)
    assert best is not None
    err, _, want, tau, sol, r, tip, inside, _ = best
    if inside or err > aim_tol:
        # the iteration left the aim off (the solver's answer jumped between families, or the
        # limits bind): polish the angles on the aim constraint alone (``_polish``) from the
        # best iterate and the reference pose, then (if neither aims) from the first solve and
        # the middle of the limits, then from the quarter points of the limits; of the polished
        # poses that aim, the one nearest the best iterate wins (it carries the solver's posture
        # preference), among those within CONTINUITY of the previous frame when there are any
        near = sol
        found: list[tuple[float, FloatArray, FloatArray, FloatArray]] = []
        lo, hi = ch.skeleton.lower, ch.skeleton.upper
        spread = (lo + 0.25 * (hi - lo), lo + 0.75 * (hi - lo))
        for group in ((sol, ref), (first, 0.5 * (lo + hi)), spread):
            found += [pol for pol in (_polish(ch, p, start, aim_tol * 0.1) for start in group) if pol is not None]
            if any(f[0] <= aim_tol for f in found):
                break
        ok = [f for f in found if f[0] <= aim_tol]
        if ok and previous is not None:  # keep within CONTINUITY of the previous frame when one aims so
            close = [f for f in ok if float(np.abs(f[1] - ref).max()) <= CONTINUITY]
            ok, near = (close, near) if close else (ok, ref)
        if found:
            pick = min(ok, key=lambda f: float(np.abs(f[1] - near).max())) if ok else min(found, key=lambda f: f[0])
            if inside or pick[0] < err:
                err, sol, want, tip = pick
                inside = False
                tau = ch.target(ref_q, want, upv)
                r = _rescore(solver, r, sol, tau, post)
    if inside:
        st = LOOK_AT_INSIDE
    else:
        st = LOOK_AT_AIMED if err <= aim_tol else LOOK_AT_UNREACHABLE
    return LookAtResult(_ro(sol), st, err, _ro(want), _ro(tau), _ro(tip), it, r)


def _aim_residual(ch: _Chain, p: FloatArray, th: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, bool]:
    """(aim − wanted direction (3,), wanted direction, tip, inside the end segment) at angles ``th``."""
    q, end, tip = ch.pose(th)
    aim = quat_rotate(q, ch.aim)
    want = _towards(p, tip, aim)
    inside = float(np.linalg.norm(p - end)) <= float(np.linalg.norm(tip - end)) + 1e-12
    return aim - want, want, tip, inside


def _aim_jacobian(ch: _Chain, p: FloatArray, th: FloatArray) -> FloatArray:
    """∂(aim − wanted)/∂θ, shape (3, n), from one FK (docs/conventions.md §1).

    Joint k turns everything below it about its world axis ``w_k = Ω_k RA_k`` through its
    position ``ρ_k``: ``∂aim/∂θ_k = w_k × aim``, ``∂tip/∂θ_k = w_k × (tip − ρ_k)``, and the
    wanted direction ``u = (p − tip)/|p − tip|`` moves by ``−(I − u uᵀ) ∂tip / |p − tip|``.
    """
    fk = forward_kinematics(ch.skeleton, th)
    w = quat_rotate(fk.orientations, ch.skeleton.axes)  # (n, 3)
    tip = fk.positions[-1]
    aim = quat_rotate(fk.orientations[-1], ch.aim)
    v = p - (tip + ch.origin)
    dist = max(float(np.linalg.norm(v)), 1e-12)
    u = v / dist
    d_aim = np.cross(w, aim)  # (n, 3)
    d_tip = np.cross(w, tip - fk.positions[:-1])  # (n, 3)
    d_want = -(d_tip - np.outer(d_tip @ u, u)) / dist
    out: FloatArray = (d_aim - d_want).T
    return out


def _polish(
    ch: _Chain, p: FloatArray, th0: FloatArray, tol: float, steps: int = 100
) -> tuple[float, FloatArray, FloatArray, FloatArray] | None:
    """Least-change angles that aim through ``p``: Levenberg–Marquardt on ``aim − (tip → p)``.

    Damped least squares (as erik.classic's DLS, docs/classic-solvers.md) on the 3-vector
    residual with the Jacobian of ``_aim_jacobian``; a joint on a limit whose step points
    outward is held (its column dropped), each step clamped into the limits and kept only
    when it lowers the residual. Starts at ``th0`` (the solver's best iterate or the
    previous frame), so the pose is changed as little as the aim needs.

    Returns:
        ``(aim error [rad], angles (n,), wanted direction (3,), tip (3,))`` of the best
        point found off the end segment, or None when none is.
    """
    sk = ch.skeleton
    lo, hi = sk.lower, sk.upper
    th = np.clip(np.array(th0, dtype=np.float64), lo, hi)
    res, want, tip, inside = _aim_residual(ch, p, th)
    cost = float(res @ res)
    lam = 1e-3
    eye = np.eye(3)
    for _ in range(steps):
        if cost < (2.0 * math.sin(tol / 2.0)) ** 2:
            break
        J = _aim_jacobian(ch, p, th)
        for _pass in range(2):  # the step, then once more with the held joints' columns dropped
            A = J @ J.T
            step = -J.T @ np.linalg.solve(A + (lam * np.trace(A) / 3.0 + 1e-15) * eye, res)
            held = ((th <= lo) & (step < 0.0)) | ((th >= hi) & (step > 0.0))
            if not held.any():
                break
            J = J * ~held  # hold the joints pressed against a limit and solve again
        t_new = np.clip(th + step, lo, hi)
        r2, w2, tip2, in2 = _aim_residual(ch, p, t_new)
        c2 = float(r2 @ r2)
        if c2 < cost and not in2:
            th, res, want, tip, cost, inside = t_new, r2, w2, tip2, c2, in2
            lam = max(lam / 3.0, 1e-9)
        else:
            lam *= 4.0
            if lam > 1e6:
                break
    if inside:
        return None
    err = 2.0 * math.asin(min(1.0, math.sqrt(cost) / 2.0))  # |a − w| = 2 sin(angle / 2)
    return err, th, want, tip


def _rescore(solver: IKSolver, r: Result, th: FloatArray, tau: FloatArray, posture: FloatArray) -> Result:
    """A ``Result`` for polished angles: errors re-scored against the aimed target and the
    posture (``erik.error_function.score``), the literal orientation error without the §3.9
    half-turn, and the status made to agree with ``converged``."""
    from .error_function import score
    from .result import STATUS_CONVERGED, STATUS_STUCK

    hp = solver.hyperparameters
    e = score(solver.skeleton, th, tau, posture, hyperparameters=hp)
    literal = score(solver.skeleton, th, tau, posture, hyperparameters=hp, symmetric_endpoint=False).orientation
    conv = e.combined <= hp.threshold
    status = STATUS_CONVERGED if conv else (STATUS_STUCK if r.status == STATUS_CONVERGED else r.status)
    half = bool(hp.symmetric_endpoint) and literal > e.orientation + 1e-12
    return Result(th, e.combined, e.orientation, e.posture, r.iterations, conv, status, literal, half)


def _towards(p: FloatArray, tip: FloatArray, fallback: FloatArray) -> FloatArray:
    """Unit direction tip → p (``fallback`` when p is on the tip)."""
    v = p - tip
    n = float(np.linalg.norm(v))
    out: FloatArray = v / n if n > 1e-12 else np.asarray(fallback, dtype=np.float64)
    return out


def _ro(a: ArrayLike) -> FloatArray:
    out = np.array(a, dtype=np.float64)
    out.flags.writeable = False
    return out
