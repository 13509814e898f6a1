"""The stateful ERIK solver: owns the joint model and LALUTs of one skeleton."""

from __future__ import annotations

import numpy as np

from ._erik_base import (
    CODE_BAD_POSTURE,
    G_AXIS,
    G_OA,
    G_PDIR,
    G_POA,
    G_SDIR,
    G_SEG,
    Chain,
    Lut,
    make_scratch,
)
from ._erik_batch import Many, erik_solve_many
from ._jit import JIT_ENABLED, get_num_threads
from ._types import ArrayLike, FloatArray, IntArray
from .error_function import aim_axis, counted_joints, root_direction
from .errors import SolverError, TargetError
from .hyperparameters import Hyperparameters
from .inputs import batch_inputs, check_target
from .joint_model import build_joint_model, kernel_turns
from .result import STATUSES, BatchResult, Result
from .skeleton import Skeleton
from .solver_call import make_call

# the fast path of ``Solver.solve`` takes exactly these (anything else is validated in full)
_NDARRAY = np.ndarray
_F64 = np.dtype(np.float64)
_make_result = Result._make  # bound once (a classmethod binds on every attribute read)
_ROWS = 32  # rows per block of Result arrays (a kept Result keeps its block: 32 · n · 8 bytes)


def flip_table(skeleton: Skeleton) -> IntArray:
    """int64 (n, n): row k marks the joints a half-turn of twister k negates (Algorithm 10).

    ``flip[k, k] = 1`` when twister k can flip: every later joint's axis is parallel or
    perpendicular to its axis and every later segment is parallel to it (or zero), so
    that turning k by π and negating the perpendicular joints leaves every joint
    position unchanged (the rotation by π about the axis conjugates each later local
    rotation into its inverse and maps each later segment onto itself).
    """
    n = skeleton.n_joints
    out = np.zeros((n, n), dtype=np.int64)
    for k in range(n - 1):
        if not skeleton.is_twister[k]:
            continue
        a = skeleton.axes[k]
        ok = True
        row = np.zeros(n, dtype=np.int64)
        for j in range(k + 1, n):
            c = abs(float(np.dot(a, skeleton.axes[j])))
            seg = skeleton.segments[j]
            L = float(np.linalg.norm(seg))
            if L > 1e-12 and abs(abs(float(np.dot(a, seg))) / L - 1.0) > 1e-9:
                ok = False
            if c < 1e-9:
                row[j] = 1
            elif abs(c - 1.0) > 1e-9:
                ok = False
        if ok:
            row[k] = 1
            out[k] = row
    return out


class Solver:
    """ERIK for one skeleton.

    Construction builds the ERIK Joint Model and every joint's LALUT once (§3.4.1), for
    each range moved by the whole turns that start it in [−π − ε, π − ε), ε = 10⁻⁴
    (``erik.joint_model.kernel_turns``; ``joint_model``'s table angles are in that turn:
    add ``kernel_turns(skeleton.lower)`` to read them in the skeleton's); angles go in and
    come out in the skeleton's own.

    Args:
        skeleton: The chain to solve.
        hyperparameters: ``Hyperparameters`` (the paper's values by default).

    Example::

        >>> import erik, numpy as np
        >>> solver = erik.Solver(erik.preset("C"))
        >>> r = solver.solve([1.0, 0.0, 0.0, 0.0], np.zeros(5))
        >>> bool(r.converged)
        True
    """

    name = "erik"

    def __init__(self, skeleton: Skeleton, hyperparameters: Hyperparameters | None = None) -> None:
        if not isinstance(skeleton, Skeleton):
            raise SolverError(f"Solver needs an erik.Skeleton, got {type(skeleton).__name__}")
        hp = Hyperparameters() if hyperparameters is None else hyperparameters
        if not isinstance(hp, Hyperparameters):
            raise SolverError(f"hyperparameters must be erik.Hyperparameters, got {type(hp).__name__}")
        self.skeleton = skeleton
        self.hyperparameters = hp
        # the kernels work on each range moved by whole turns to start near [−π, π), so
        # that a range written a turn away solves the same (erik.joint_model.kernel_turns)
        turn = kernel_turns(skeleton.lower)
        jm = build_joint_model(skeleton, hp.lalut_step, turn)
        self.joint_model = jm
        n = skeleton.n_joints
        geo = np.zeros((n, 6, 3))
        geo[:, G_AXIS] = skeleton.axes
        geo[:, G_SEG] = skeleton.segments
        geo[:, G_SDIR] = jm.s_dir
        geo[:, G_PDIR] = jm.p_dir
        geo[:, G_OA] = jm.oa
        geo[:, G_POA] = jm.poa
        ulim = np.ascontiguousarray(np.stack([skeleton.lower, skeleton.upper], axis=1))
        lim = np.ascontiguousarray(ulim - turn[:, None])
        jf = np.ascontiguousarray(np.stack([skeleton.is_twister.astype(np.int64), counted_joints(skeleton)], axis=1))
        aim = np.array(aim_axis(skeleton), dtype=np.float64)
        root = np.array(root_direction(skeleton), dtype=np.float64)
        self._chain = Chain(geo, lim, jf, flip_table(skeleton), aim, root, turn, ulim)
        self._lut = Lut(
            np.ascontiguousarray(jm.lut_lat, dtype=np.float64),
            np.ascontiguousarray(jm.lut_ang, dtype=np.float64),
            np.ascontiguousarray(jm.lut_len, dtype=np.int64),
        )
        self._prm = hp.kernel_params()
        # working memory of ``solve``, allocated once (the kernel holds the GIL, so
        # calls from several Python threads do not share it at the same time)
        self._scratch = make_scratch(n)
        # the one compiled call of ``solve`` (erik.solver_call): the bundles travel as one object
        self._n = n
        # the arrays of the Results ``solve`` returns: read-only rows of small blocks,
        # made 32 at a time (``_refill``) and each handed out once (a list pop, atomic
        # under the GIL); the compiled call writes the solution into one (numba's entry
        # point does not look at the read-only flag). Plain Python: a fresh array per call.
        self._rows: list[FloatArray] = []
        self._pop = self._rows.pop if JIT_ENABLED else self._fresh_row
        self._box, self._call = make_call(self._chain, self._lut, self._prm, self._scratch)

    def __repr__(self) -> str:
        return f"Solver(skeleton={self.skeleton.name!r}, n_joints={self.skeleton.n_joints})"

    def solve(self, target_wxyz: ArrayLike, posture_angles: ArrayLike, previous: ArrayLike | None = None) -> Result:
        """Warp ``posture_angles`` so that the end-point takes orientation ``target_wxyz``.

        Args:
            target_wxyz: Target orientation τ of the end-point, (w, x, y, z), unit
                (normalised like ``solve_batch`` does, ``erik.inputs.unit_rows``).
            posture_angles: Target posture Ψ [rad], shape (n_joints,); may lie outside
                the limits (an animator's pose).
            previous: Optional previous solution [rad], shape (n_joints,), e.g. the last
                frame's. With ``posture_refinement`` (the default) the continuity rule
                applies (docs/erik-algorithm.md, "Continuity"): it is refined first, and
                when that is within the rescue's level (``rescue_fraction ×
                threshold``, 0.02 by default) it is kept without a cold search — so a
                ``previous`` far from this target's optimum can cost up to that much
                error where a solve without it would find less; otherwise, of the
                solutions within ``continuity_tolerance`` of the best the one nearest it
                wins, a jump of more than 20° only for a gain of more than 0.01. Pass the
                last frame's answer, not an unrelated pose. In paper mode it is the
                paper's warm start (scored first, kept if nothing better is found).
        Returns:
            Result; ``angles`` lie inside every joint's limits.
        Raises:
            TargetError: a target that is not a finite unit quaternion, angles of the
                wrong shape, non-finite, complex or boolean.
        """
        t, p, v = target_wxyz, posture_angles, previous
        # the fast path (issue 12 item 5): float64 1-D arrays (any stride) go to the
        # compiled call as they are; erik.solver_call checks lengths, unit length and
        # finiteness and refuses (code < 0) what needs the full validation. numba's entry
        # point checks neither dtype nor dimensions: these tests are what keeps it safe.
        if (
            type(t) is _NDARRAY
            and type(p) is _NDARRAY
            and t.dtype is _F64
            and p.dtype is _F64
            and t.ndim == p.ndim == 1
        ):
            try:
                angles = self._pop()
            except IndexError:
                self._refill()
                angles = self._pop()
            if v is None:
                code, e, o, q, it, lit, half = self._call(self._box, t, p, p, False, False, angles)
            elif type(v) is _NDARRAY and v.dtype is _F64 and v.ndim == 1:
                code, e, o, q, it, lit, half = self._call(self._box, t, p, v, True, False, angles)
            else:
                code = -1
            if code >= 0:
                if not JIT_ENABLED:
                    angles.setflags(write=False)
                return _make_result(angles, e, o, q, it, code == 0, STATUSES[code], lit, half)
        return self._solve_checked(t, p, v)

    def _solve_checked(self, target_wxyz: ArrayLike, posture_angles: ArrayLike, previous: ArrayLike | None) -> Result:
        """``solve`` for any input: the full validation (raises its one-line
        ``TargetError``), then the compiled call on float64 contiguous copies."""
        t = check_target(target_wxyz)
        p = np.ascontiguousarray(self._angles(posture_angles, "posture"))
        has = previous is not None
        v = np.ascontiguousarray(self._angles(previous, "previous")) if has else p  # type: ignore[arg-type]
        angles = self._fresh_row()
        code, e, o, q, it, lit, half = self._call(self._box, t, p, v, has, True, angles)
        if code < 0:  # a non-finite posture or previous (``_angles`` leaves that check to the kernel)
            what = "posture" if code == CODE_BAD_POSTURE else "previous"
            raise TargetError(f"{what}: contains NaN or infinite angles")
        angles.setflags(write=False)
        return Result._make(angles, e, o, q, it, code == 0, STATUSES[code], lit, half)

    def _refill(self) -> None:
        """32 more read-only (n_joints,) rows for the Results of ``solve``."""
        block = np.empty((_ROWS, self._n))
        block.setflags(write=False)
        self._rows.extend(block)  # the rows of a read-only array are read-only views

    def _fresh_row(self) -> FloatArray:
        """A fresh writable (n_joints,) float64 array (the full path; plain Python)."""
        return np.empty(self._n)

    def _angles(self, a: ArrayLike, what: str) -> FloatArray:
        """(n_joints,) float64 angles [rad]: well-formed arrays pass as they are (the
        kernel checks finiteness); anything else is validated and converted."""
        n = self.skeleton.n_joints
        if type(a) is np.ndarray and a.dtype == np.float64 and a.shape == (n,):
            return a
        v = self.skeleton.check_angles(a, what)
        if v.shape != (n,):
            raise TargetError(
                f"{what}: expected shape ({n},) for one solve, got {v.shape}; use solve_batch or solve_pairs"
            )
        return v

    def solve_batch(self, postures: ArrayLike, targets: ArrayLike) -> BatchResult:
        """Every posture × every target, spread over all cores (numba threads).

        Equal bit for bit to ``solve(targets[j], postures[i])`` for every pair.

        Args:
            postures: shape (P, n_joints) [rad].
            targets: shape (T, 4), unit quaternions (w, x, y, z).
        Returns:
            BatchResult with arrays of shape (P, T, …).
        """
        P, T = batch_inputs(self.skeleton, postures, targets)
        return self._many(P, T, True, (P.shape[0], T.shape[0]))

    def solve_pairs(self, postures: ArrayLike, targets: ArrayLike) -> BatchResult:
        """Independent pairs: posture i with target i, spread over all cores like ``solve_batch``.

        Equal bit for bit to ``solve(targets[i], postures[i])`` for every i.

        Args:
            postures: shape (N, n_joints) [rad].
            targets: shape (N, 4), unit quaternions (w, x, y, z).
        Returns:
            BatchResult with arrays of shape (N, …).
        """
        P, T = batch_inputs(self.skeleton, postures, targets)
        if P.shape[0] != T.shape[0]:
            raise SolverError(
                f"solve_pairs needs one target per posture, got {P.shape[0]} postures, {T.shape[0]} targets"
            )
        return self._many(P, T, False, (P.shape[0],))

    def _many(self, P: FloatArray, T: FloatArray, grid: bool, shape: tuple[int, ...]) -> BatchResult:
        count = int(np.prod(shape))
        n = self.skeleton.n_joints
        io = Many(
            P,
            T,
            1 if grid else 0,
            np.empty((count, n)),
            np.empty((count, 5)),
            np.empty(count, dtype=np.int64),
            np.empty(count, dtype=np.int64),
            np.empty(count),
        )
        if count:
            erik_solve_many(self._chain, self._lut, self._prm, io)
        codes = io.codes.reshape(shape)
        return BatchResult(
            io.angles.reshape(*shape, n),
            io.errors[:, 0].reshape(shape).copy(),
            io.errors[:, 1].reshape(shape).copy(),
            io.errors[:, 2].reshape(shape).copy(),
            io.iterations.reshape(shape),
            codes == 0,
            codes.astype(np.int8),
            io.seconds.reshape(shape),
            io.errors[:, 3].reshape(shape).copy(),
            io.errors[:, 4].reshape(shape) != 0.0,
        )

    @staticmethod
    def threads() -> int:
        """Threads ``solve_batch`` spreads over."""
        return get_num_threads()
