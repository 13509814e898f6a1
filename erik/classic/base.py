"""The classic IK solvers behind ERIK's interface (``erik.registry.get(name, skeleton)``).

Every solver has ``name``, ``skeleton``, ``hyperparameters``, ``config`` (its frozen
option dataclass, ``erik.classic.options``), ``options`` (the same as a read-only
mapping) and

* ``solve(target_wxyz, posture_angles, previous=None) -> erik.Result`` — the
  orientation task (full quaternion), with the posture as secondary task where the
  method has one, scored with the paper's error function exactly as ERIK is;
* ``solve_batch(postures (P, n), targets (T, 4)) -> erik.BatchResult`` — every pair,
  spread over numba's threads, each solve timed;
* ``solve_position(target_xyz, initial_angles)``, ``solve_orientation(target_wxyz,
  initial_angles)`` and ``solve_aim(direction_xyz, initial_angles)`` — the single
  tasks, returning a ``TaskResult`` whose ``residual`` is in the task's units.

Options are keyword arguments (radians, seconds, the rig's length unit); an unknown
name or a bad value raises ``erik.SolverError`` naming it. docs/classic-solvers.md
lists them all. The methods themselves are in ``erik.classic.jacobian_methods`` and
``erik.classic.heuristic_methods``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np

from .._jit import get_num_threads
from .._types import ArrayLike, FloatArray, IntArray
from ..error_function import aim_axis, counted_joints, literal_orientation, orientation_error_kernel, root_direction
from ..errors import SolverError, TargetError
from ..hyperparameters import Hyperparameters
from ..inputs import batch_inputs, check_target
from ..kinematics import forward_kinematics
from ..result import STATUS_CONVERGED, STATUS_STUCK, STATUSES, BatchResult, Result
from ..skeleton import Skeleton
from . import _layout as L
from ._dispatch import registry_batch, registry_solve, solve_one
from .options import Check, ClassicOptions


@dataclass(frozen=True, eq=False)
class TaskResult(Result):
    """Result of a single-task solve (``solve_position`` / ``solve_orientation`` / ``solve_aim``).

    Attributes (besides ``Result``'s):
        task: ``"position"``, ``"orientation"`` or ``"aim"``.
        residual: Remaining task error of the returned angles: distance of the
            Superpoint to the target [length unit], or the angle [rad] of the remaining
            rotation (orientation) or between the pointing and the goal direction (aim).
        tolerance: The tolerance ``residual`` was tested against (same unit).

    ``error`` equals ``residual``; ``converged`` is ``residual <= tolerance``;
    ``orientation_error`` is the paper's ε_orientation for the orientation task and
    NaN otherwise; ``posture_error`` is NaN (no posture in a single task).
    """

    task: str = "position"
    residual: float = math.nan
    tolerance: float = math.nan


class ClassicSolver:
    """Base of the classic solvers: options, validation, the kernel calls.

    ``Cls(skeleton, hyperparameters=None, *, registry_name=None, **options)``: the
    options are those of ``Cls.Options`` (docs/classic-solvers.md); ``registry_name``
    is the name the solver was looked up by (``dls400``, …), used in messages.
    """

    name: str = "classic"
    method: ClassVar[int] = L.M_JT
    supports_posture: ClassVar[bool] = False
    Options: ClassVar[type[ClassicOptions]] = ClassicOptions

    def __init__(
        self,
        skeleton: Skeleton,
        hyperparameters: Hyperparameters | None = None,
        *,
        registry_name: str | None = None,
        **options: Any,
    ) -> None:
        if registry_name is not None:
            self.name = registry_name
        if not isinstance(skeleton, Skeleton):
            raise SolverError(f"{self.name} needs an erik.Skeleton, got {type(skeleton).__name__}")
        hp = Hyperparameters() if hyperparameters is None else hyperparameters
        if not isinstance(hp, Hyperparameters):
            raise SolverError(f"hyperparameters must be erik.Hyperparameters, got {type(hp).__name__}")
        self.config = self.Options.parse(self.name, options).resolved(hp)
        self.skeleton = skeleton
        self.hyperparameters = hp
        n = skeleton.n_joints
        self._lim = np.ascontiguousarray(np.stack([skeleton.lower, skeleton.upper], axis=1))
        self._counted = counted_joints(skeleton)
        pmask = np.ones(n)
        # §4.0.4: J₂ = I with the first and the last joint zeroed when they are twisters
        if skeleton.is_twister[0]:
            pmask[0] = 0.0
        if skeleton.is_twister[-1]:
            pmask[-1] = 0.0
        self._pmask = pmask
        self._root = np.ascontiguousarray(root_direction(skeleton))
        self._aim = np.ascontiguousarray(aim_axis(skeleton))
        self._reach = float(np.linalg.norm(skeleton.segments, axis=1).sum())

    @property
    def options(self) -> Mapping[str, Any]:
        """The resolved options, name → value (read-only; ``config`` is the dataclass)."""
        return MappingProxyType(self.config.as_dict())

    @classmethod
    def option_spec(cls) -> dict[str, tuple[Any, Check, str]]:
        """Every option of this method: name → (default, check, help)."""
        return cls.Options.spec()

    def __repr__(self) -> str:
        sk = self.skeleton
        return f"{type(self).__name__}(name={self.name!r}, skeleton={sk.name!r}, n_joints={sk.n_joints})"

    # ------------------------------------------------------------------ kernel options

    def _arrays(self, registry: bool, task: int) -> tuple[FloatArray, IntArray]:
        """The kernels' ``fp`` (NF,) and ``ip`` (NI,) for the registry interface or a single task.

        A method without an option gets the value that makes the kernel ignore it.
        """
        o = self.config
        hp = self.hyperparameters
        fp = np.zeros(L.NF)
        ip = np.zeros(L.NI, dtype=np.int64)
        tol = o.tolerance
        if tol is None:
            tol = 1e-3 * max(self._reach, 1e-12) if task == L.TASK_POSITION else 1e-3
        clamp_error = getattr(o, "clamp_error", None)
        max_step = getattr(o, "max_step", None)
        alpha = getattr(o, "alpha", None)
        fp[L.F_TOL] = tol
        fp[L.F_DMAX] = math.inf if clamp_error is None else clamp_error
        fp[L.F_MAXSTEP] = math.inf if max_step is None else max_step
        fp[L.F_ALPHA] = 0.0 if alpha is None else alpha
        fp[L.F_EPS] = getattr(o, "epsilon", 1e-3)
        fp[L.F_LAMBDA] = getattr(o, "damping", 0.0)
        fp[L.F_GAMMA] = getattr(o, "gamma_max", math.pi / 4)
        fp[L.F_BMAX] = getattr(o, "b_max", 1.0)
        fp[L.F_GAIN] = getattr(o, "posture_gain", 0.0)
        fp[L.F_STALLTOL] = o.stall_tolerance
        fp[L.F_BUDGET] = math.inf if o.time_budget is None else o.time_budget
        fp[L.F_THR] = hp.threshold
        fp[L.F_WO] = hp.orientation_weight
        fp[L.F_WP] = hp.posture_weight
        fp[L.F_AGGR] = hp.error_aggravation
        ip[L.I_METHOD] = self.method
        ip[L.I_MAXIT] = o.max_iterations
        ip[L.I_LIMITS] = L.LIMITS_CLAMP if getattr(o, "limits", None) == "clamp" else L.LIMITS_ZERO_COLUMN
        ip[L.I_STALL] = o.stall_iterations
        ip[L.I_POSTURE] = int(registry and self._uses_posture())
        ip[L.I_SYM] = int(hp.symmetric_endpoint)
        ip[L.I_REGISTRY] = int(registry)
        ip[L.I_SYMGOAL] = int(bool(o.symmetric_goal))
        ip[L.I_FLIP] = int(o.flip_targets)
        return fp, ip

    def _uses_posture(self) -> bool:
        return self.supports_posture

    def _geometry(self) -> tuple[FloatArray, FloatArray, FloatArray, IntArray, FloatArray, FloatArray, FloatArray]:
        sk = self.skeleton
        return (sk.axes, sk.segments, self._lim, self._counted, self._pmask, self._root, self._aim)

    def _angles(self, angles: ArrayLike, what: str) -> FloatArray:
        a = np.ascontiguousarray(self.skeleton.check_angles(angles, what), dtype=np.float64)
        if a.ndim != 1:
            raise SolverError(f"{what} must have shape ({self.skeleton.n_joints},), got {a.shape}; use solve_batch")
        return a

    # ------------------------------------------------------------------ the interface

    def solve(self, target_wxyz: ArrayLike, posture_angles: ArrayLike, previous: ArrayLike | None = None) -> Result:
        """Orient the end-point towards ``target_wxyz`` starting from the posture.

        Args:
            target_wxyz: Target orientation τ, (w, x, y, z), unit.
            posture_angles: Target posture Ψ [rad], shape (n_joints,); may lie outside
                the limits. It is the start (clamped into the limits) and, for methods
                with a posture task, the secondary goal.
            previous: Optional start [rad], shape (n_joints,), instead of Ψ (a warm
                start from the last frame).
        Returns:
            ``erik.Result`` scored with the paper's error function (the solver's
            hyperparameters); ``converged`` is ``error <= threshold``.
        """
        t = check_target(target_wxyz)
        p = self._angles(posture_angles, "posture")
        if previous is None:
            prev, has = np.zeros_like(p), False
        else:
            prev, has = self._angles(previous, "previous"), True
        fp, ip = self._arrays(True, L.TASK_ORIENTATION)
        out = np.empty_like(p)
        errs = np.empty(3)
        st, it = registry_solve(*self._geometry(), fp, ip, t, p, prev, has, out, errs)
        return self._registry_result(out, errs, int(st), int(it), t)

    def _registry_result(self, out: FloatArray, errs: FloatArray, st: int, it: int, target: FloatArray) -> Result:
        ok = bool(errs[0] <= self.hyperparameters.threshold)
        status = STATUSES[st]
        if ok:
            status = STATUS_CONVERGED
        elif status == STATUS_CONVERGED:
            # the method met its own tolerance but the combined error stays above the
            # threshold (its posture is off): it cannot improve further
            status = STATUS_STUCK
        out = np.clip(out, self.skeleton.lower, self.skeleton.upper)
        lit, used = literal_orientation(self.skeleton, out, target, bool(self.hyperparameters.symmetric_endpoint))
        return Result(out, float(errs[0]), float(errs[1]), float(errs[2]), it, ok, status, float(lit), bool(used))

    def solve_batch(self, postures: ArrayLike, targets: ArrayLike) -> BatchResult:
        """Every posture × every target, spread over numba's threads.

        Args:
            postures: shape (P, n_joints) [rad].
            targets: shape (T, 4), unit quaternions (w, x, y, z).
        Returns:
            ``erik.BatchResult`` with arrays of shape (P, T, …); ``seconds`` is each
            solve's wall-clock time measured inside the kernel.
        """
        P, T = batch_inputs(self.skeleton, postures, targets)
        nP, nT, n = P.shape[0], T.shape[0], self.skeleton.n_joints
        angles = np.empty((nP, nT, n))
        errs = np.empty((nP, nT, 3))
        iters = np.zeros((nP, nT), dtype=np.int64)
        status = np.zeros((nP, nT), dtype=np.int64)
        secs = np.zeros((nP, nT))
        if nP * nT:
            fp, ip = self._arrays(True, L.TASK_ORIENTATION)
            registry_batch(*self._geometry(), fp, ip, T, P, angles, errs, iters, status, secs)
        np.clip(angles, self.skeleton.lower, self.skeleton.upper, out=angles)
        conv = errs[..., 0] <= self.hyperparameters.threshold
        st = status.astype(np.int8)
        st[conv] = STATUSES.index(STATUS_CONVERGED)
        st[(~conv) & (status == STATUSES.index(STATUS_CONVERGED))] = STATUSES.index(STATUS_STUCK)
        lit, used = literal_orientation(
            self.skeleton, angles, T[None, :, :], bool(self.hyperparameters.symmetric_endpoint)
        )
        e0, e1, e2 = (errs[..., i].copy() for i in range(3))
        return BatchResult(angles, e0, e1, e2, iters, conv, st, secs, lit, used)

    def _task(self, task: int, goal4: FloatArray, initial_angles: ArrayLike) -> TaskResult:
        """One single-task solve; ``goal4`` (4,) is the point, quaternion or direction."""
        if task not in self.tasks_supported():
            raise SolverError(f"solver {self.name!r} does not solve {L.TASK_NAMES[task]} goals")
        init = np.clip(self._angles(initial_angles, "initial angles"), self.skeleton.lower, self.skeleton.upper)
        fp, ip = self._arrays(False, task)
        out = np.empty_like(init)
        dummy_post = np.zeros_like(init)
        opos = np.zeros((self.skeleton.n_joints + 1, 3))
        st, it, res = solve_one(
            *self._geometry(),
            fp,
            ip,
            task,
            goal4,
            goal4 if task == L.TASK_ORIENTATION else np.array([1.0, 0, 0, 0]),
            init,
            dummy_post,
            opos,
            out,
        )
        out = np.clip(out, self.skeleton.lower, self.skeleton.upper)
        tol = float(fp[L.F_TOL])
        res = float(res)
        eo = math.nan
        if task == L.TASK_ORIENTATION:
            pose = forward_kinematics(self.skeleton, out)
            eo = float(
                orientation_error_kernel(
                    tuple(pose.orientations[-1]),
                    tuple(goal4),
                    tuple(self._aim),
                    bool(self.hyperparameters.symmetric_endpoint),
                )
            )
        ok = res <= tol
        status = STATUSES[int(st)]
        if ok:
            status = STATUS_CONVERGED
        return TaskResult(
            out, res, eo, math.nan, int(it), ok, status, task=L.TASK_NAMES[task], residual=res, tolerance=tol
        )

    @staticmethod
    def threads() -> int:
        """Threads ``solve_batch`` spreads over (numba's; 1 without numba)."""
        return get_num_threads()

    def tasks_supported(self) -> tuple[int, ...]:
        """The task codes (``erik.classic.TASKS`` values) this method solves."""
        return (L.TASK_POSITION, L.TASK_ORIENTATION, L.TASK_AIM)

    def solve_position(self, target_xyz: ArrayLike, initial_angles: ArrayLike) -> TaskResult:
        """Bring the Superpoint (tip of the end-point's segment) to ``target_xyz``.

        Args:
            target_xyz: Target point, shape (3,), in the chain's root frame [length unit].
            initial_angles: Start [rad], shape (n_joints,) (clamped into the limits).
        """
        g = _point(target_xyz, "position target")
        return self._task(L.TASK_POSITION, np.array([g[0], g[1], g[2], 0.0]), initial_angles)

    def solve_orientation(self, target_wxyz: ArrayLike, initial_angles: ArrayLike) -> TaskResult:
        """Give the end-point the orientation ``target_wxyz`` (w, x, y, z), no posture task.

        Tracks τ as given (use ``solve`` for the SymmetricEndpoint choice and the posture).
        """
        t = check_target(target_wxyz)
        return self._task(L.TASK_ORIENTATION, np.ascontiguousarray(t), initial_angles)

    def solve_aim(self, direction_xyz: ArrayLike, initial_angles: ArrayLike) -> TaskResult:
        """Point the end-point's pointing axis along ``direction_xyz`` (2 DoF, roll free).

        Args:
            direction_xyz: Goal direction, shape (3,), non-zero (normalised here).
            initial_angles: Start [rad], shape (n_joints,).
        """
        d = _point(direction_xyz, "aim direction")
        nd = float(np.linalg.norm(d))
        if nd < 1e-12:
            raise TargetError(f"aim direction must be non-zero, got {d.tolist()}")
        d = d / nd
        return self._task(L.TASK_AIM, np.array([d[0], d[1], d[2], 0.0]), initial_angles)


def _point(value: ArrayLike, what: str) -> FloatArray:
    """A finite point or direction, shape (3,), as float64."""
    try:
        v = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise TargetError(f"{what}: not 3 numbers: {value!r}") from exc
    if v.shape != (3,):
        raise TargetError(f"{what}: expected 3 numbers (x, y, z), got {v.size}")
    if not np.all(np.isfinite(v)):
        raise TargetError(f"{what}: contains NaN or infinity: {v.tolist()}")
    return v
