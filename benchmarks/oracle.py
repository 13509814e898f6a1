"""An oracle for ERIK: a bounded multi-start optimiser of the paper's combined error.

The yardstick of issue 12 (docs/any-rig.md). For one problem — a skeleton, a posture Ψ,
a target τ — it searches the joint box ``[min_k, max_k]`` for the lowest combined error

    ε = w_o · Z_sym(τ, Ω_{N-1}) + w_p · ε_posture(α)          (Eq. 19–22, docs/conventions.md §2)

with its OWN forward kinematics and error maths, written here from docs/conventions.md
§1–2 and nowhere importing erik's ``kinematics`` or ``error_function``: the chain
``Ω_k = Ω_{k-1} · QAA(RA_k, θ_k)``, ``ρ_{k+1} = ρ_k + R(Ω_k) σ_k`` (rotation matrix of
the quaternion), ``Z(τ, ω) = min(|τ − ω|, |τ + ω|)/√2``, the symmetric end-point
``Ω · (0, aim)`` (a half turn about the aim axis in the end-point's own frame, which
equals ``QAA(Ω aim, π) · Ω``), and Algorithm 6's posture term with unit directions,
twisters and zero-length segments skipped, weights α^i over the counted joints.

Starts: every solver's answer (ERIK and each classic solver of ``erik.registry``,
given by the caller), the clamped posture, and at least eight uniform random points of
the box. Local search: with scipy, L-BFGS-B (central-difference gradient) from every
start, then bounded Powell and a compass search (one step per joint) from the three best;
without scipy, the compass search alone from every start. ``Oracle.method`` says which.
The error is non-smooth (the min of Z, the |·| of the posture term), which is why a
derivative-free polish follows the gradient method.

Run as a script it checks the independent error against ``erik.score`` on ERIK's own
answers (max difference printed) and prints the oracle's mean on uniform random samples
of skeleton C (end twisters at 0) — the issue's reference is 0.017–0.019::

    .venv/bin/python benchmarks/oracle.py --samples 120
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

try:  # the kernels below are plain Python; numba only makes them fast
    from numba import njit as _numba_njit

    def _jit(f: Callable[..., Any]) -> Callable[..., Any]:
        return _numba_njit(cache=True)(f)

except ImportError:  # pragma: no cover

    def _jit(f: Callable[..., Any]) -> Callable[..., Any]:
        return f


try:
    from scipy.optimize import minimize as _minimize
except ImportError:  # pragma: no cover
    _minimize = None

PARALLEL_TOL = 1e-6  # docs/conventions.md §1: |RA·S| > 1 − 10⁻⁶ is a twister
SQRT2 = math.sqrt(2.0)


# ---------------------------------------------------------------- kernels (own maths)
@_jit
def chain(theta: np.ndarray, axes: np.ndarray, segs: np.ndarray, pos: np.ndarray) -> tuple[float, float, float, float]:
    """Forward kinematics (docs/conventions.md §1, Eq. 18): fills ``pos`` (n + 1, 3), returns Ω_{N-1}."""
    w, x, y, z = 1.0, 0.0, 0.0, 0.0
    pos[0, 0] = 0.0
    pos[0, 1] = 0.0
    pos[0, 2] = 0.0
    for k in range(theta.shape[0]):
        c = math.cos(0.5 * theta[k])
        s = math.sin(0.5 * theta[k])
        bx, by, bz = s * axes[k, 0], s * axes[k, 1], s * axes[k, 2]
        # Ω_k = Ω_{k-1} · L_k (Hamilton product, L_k = (c, s·RA_k))
        w, x, y, z = (
            w * c - x * bx - y * by - z * bz,
            w * bx + x * c + y * bz - z * by,
            w * by - x * bz + y * c + z * bx,
            w * bz + x * by - y * bx + z * c,
        )
        # ρ_{k+1} = ρ_k + R(Ω_k) σ_k, R the rotation matrix of the unit quaternion
        sx, sy, sz = segs[k, 0], segs[k, 1], segs[k, 2]
        pos[k + 1, 0] = pos[k, 0] + (1 - 2 * (y * y + z * z)) * sx + 2 * (x * y - w * z) * sy + 2 * (x * z + w * y) * sz
        pos[k + 1, 1] = pos[k, 1] + 2 * (x * y + w * z) * sx + (1 - 2 * (x * x + z * z)) * sy + 2 * (y * z - w * x) * sz
        pos[k + 1, 2] = pos[k, 2] + 2 * (x * z - w * y) * sx + 2 * (y * z + w * x) * sy + (1 - 2 * (x * x + y * y)) * sz
    return w, x, y, z


@_jit
def zdist(t: np.ndarray, w: float, x: float, y: float, z: float) -> float:
    """Z(τ, ω) = min(|τ − ω|, |τ + ω|) / √2 (Eq. 20)."""
    a = (t[0] - w) ** 2 + (t[1] - x) ** 2 + (t[2] - y) ** 2 + (t[3] - z) ** 2
    b = (t[0] + w) ** 2 + (t[1] + x) ** 2 + (t[2] + y) ** 2 + (t[3] + z) ** 2
    return math.sqrt(min(a, b)) / SQRT2


@_jit
def terms(
    theta: np.ndarray, m: np.ndarray, geo: np.ndarray, post_dir: np.ndarray, pos: np.ndarray
) -> tuple[float, float]:
    """(ε_orientation, ε_posture) of ``theta`` (n,) [rad].

    ``m`` (n,) 1.0 for a counted joint (Algorithm 6: not a twister, non-zero segment; or a
    twister right after a zero-length bender, docs/conventions.md §2);
    ``geo`` (6n + 14,) packs axes, segments, root direction, aim axis, target (w, x, y, z),
    α, the SymmetricEndpoint switch, w_o and w_p (``Rig.pack``); ``post_dir`` (n, 3) the
    posture's unit segment directions; ``pos`` scratch (n + 1, 3) for the positions.
    """
    n = theta.shape[0]
    axes = geo[: 3 * n].reshape(n, 3)
    segs = geo[3 * n : 6 * n].reshape(n, 3)
    root = geo[6 * n : 6 * n + 3]
    aim = geo[6 * n + 3 : 6 * n + 6]
    target = geo[6 * n + 6 : 6 * n + 10]
    alpha = geo[6 * n + 10]
    sym = geo[6 * n + 11]
    w, x, y, z = chain(theta, axes, segs, pos)
    eo = zdist(target, w, x, y, z)
    if sym > 0.5:  # SymmetricEndpoint: Ω · (0, aim), the half turn about the aim axis
        ax, ay, az = aim[0], aim[1], aim[2]
        e2 = zdist(
            target,
            -x * ax - y * ay - z * az,
            w * ax + y * az - z * ay,
            w * ay - x * az + z * ax,
            w * az + x * ay - y * ax,
        )
        eo = min(eo, e2)
    s0, s1, s2 = root[0], root[1], root[2]
    t0, t1, t2 = s0, s1, s2
    err = 0.0
    norm = 0.0
    wt = 1.0
    for k in range(n):
        if m[k] < 0.5:
            continue
        u0 = pos[k + 1, 0] - pos[k, 0]
        u1 = pos[k + 1, 1] - pos[k, 1]
        u2 = pos[k + 1, 2] - pos[k, 2]
        lu = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        if lu < 1e-12:
            continue
        u0, u1, u2 = u0 / lu, u1 / lu, u2 / lu
        v0, v1, v2 = post_dir[k, 0], post_dir[k, 1], post_dir[k, 2]
        d_su = 0.5 * (1.0 - (s0 * u0 + s1 * u1 + s2 * u2))
        d_tv = 0.5 * (1.0 - (t0 * v0 + t1 * v1 + t2 * v2))
        err += wt * abs(d_tv - d_su)
        norm += wt
        wt *= alpha
        s0, s1, s2 = u0, u1, u2
        t0, t1, t2 = v0, v1, v2
    ep = err / norm if norm > 0.0 else 0.0
    return eo, ep


@_jit
def combined(theta: np.ndarray, m: np.ndarray, geo: np.ndarray, post_dir: np.ndarray, pos: np.ndarray) -> float:
    """w_o · ε_orientation + w_p · ε_posture (Eq. 19); the weights are ``geo[-2:]``."""
    eo, ep = terms(theta, m, geo, post_dir, pos)
    return geo[-2] * eo + geo[-1] * ep


@_jit
def value_and_gradient(
    theta: np.ndarray, m: np.ndarray, geo: np.ndarray, post_dir: np.ndarray, pos: np.ndarray, h: float
) -> tuple[float, np.ndarray]:
    """The combined error and its central-difference gradient (h [rad]) for L-BFGS-B."""
    f = combined(theta, m, geo, post_dir, pos)
    g = np.zeros(theta.shape[0])
    th = theta.copy()
    for i in range(theta.shape[0]):
        th[i] = theta[i] + h
        fp = combined(th, m, geo, post_dir, pos)
        th[i] = theta[i] - h
        fm = combined(th, m, geo, post_dir, pos)
        th[i] = theta[i]
        g[i] = (fp - fm) / (2.0 * h)
    return f, g


@_jit
def pattern_search(
    theta: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    m: np.ndarray,
    geo: np.ndarray,
    post_dir: np.ndarray,
    pos: np.ndarray,
    step: float,
    min_step: float,
) -> float:
    """Bounded compass search in place, one step size per joint [rad]: a joint's step
    doubles when a move along it helps and halves when neither direction does; it
    stops when every step is below ``min_step`` (or after 200 000 evaluations)."""
    n = theta.shape[0]
    th = theta.copy()
    f = combined(th, m, geo, post_dir, pos)
    steps = np.full(n, step)
    evals = 0
    while evals < 200_000:
        active = False
        for i in range(n):
            if hi[i] <= lo[i] or steps[i] < min_step:
                continue
            active = True
            old = th[i]
            moved = False
            for sgn in (1.0, -1.0):
                cand = min(max(old + sgn * steps[i], lo[i]), hi[i])
                if cand == old:
                    continue
                th[i] = cand
                fc = combined(th, m, geo, post_dir, pos)
                evals += 1
                if fc < f:
                    f = fc
                    moved = True
                    break
                th[i] = old
            steps[i] = min(2.0 * steps[i], step) if moved else 0.5 * steps[i]
        if not active:
            break
    theta[:] = th
    return f


# ---------------------------------------------------------------- the rig, own derivation
@dataclass(frozen=True)
class Rig:
    """A skeleton's numbers and what docs/conventions.md §1–2 derive from them, computed here.

    Attributes:
        axes, segments: (n, 3) unit axes RA_k and segments σ_k (the skeleton's data).
        lower, upper: (n,) limits [rad].
        counted: (n,) 1.0 where a joint is counted by the posture term.
        root, aim: (3,) the root's rest direction (Algorithm 6 line 3) and the end-point's aim axis.
    """

    axes: np.ndarray
    segments: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    counted: np.ndarray
    root: np.ndarray
    aim: np.ndarray

    @classmethod
    def of(cls, skeleton: Any) -> Rig:
        axes = np.array(skeleton.axes, dtype=np.float64)
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        segs = np.array(skeleton.segments, dtype=np.float64)
        n = len(segs)
        lengths = np.sqrt((segs**2).sum(axis=1))
        # a zero-length segment borrows the next non-zero one's direction, +Y when none (§1)
        eff = np.zeros((n, 3))
        below = np.array([0.0, 1.0, 0.0])
        for k in range(n - 1, -1, -1):
            if lengths[k] > 1e-12:
                below = segs[k] / lengths[k]
            eff[k] = below
        twister = np.abs((axes * eff).sum(axis=1)) > 1.0 - PARALLEL_TOL
        counted = ((~twister) & (lengths > 1e-12)).astype(np.float64)
        # docs/conventions.md §2: a twister's segment right after a zero-length bender
        # (only zero-length segments between) carries that bender's bend: counted
        below_zero_bender = False
        for k in range(len(lengths)):
            if lengths[k] > 1e-12:
                if twister[k] and below_zero_bender:
                    counted[k] = 1.0
                below_zero_bender = False
            elif not twister[k]:
                below_zero_bender = True
        return cls(
            axes,
            segs,
            np.array(skeleton.lower, dtype=np.float64),
            np.array(skeleton.upper, dtype=np.float64),
            counted,
            eff[0].copy(),
            eff[-1].copy(),
        )

    def pack(self, target: np.ndarray, alpha: float, symmetric: bool, w_o: float, w_p: float) -> np.ndarray:
        """The flat parameter vector ``terms`` reads."""
        return np.concatenate(
            [
                self.axes.ravel(),
                self.segments.ravel(),
                self.root,
                self.aim,
                np.asarray(target, dtype=np.float64),
                [alpha, 1.0 if symmetric else 0.0, w_o, w_p],
            ]
        )

    def directions(self, posture: np.ndarray) -> np.ndarray:
        """(n, 3) unit segment directions of a posture (zero rows for zero segments)."""
        pos = np.zeros((len(self.axes) + 1, 3))
        chain(np.asarray(posture, dtype=np.float64), self.axes, self.segments, pos)
        d = np.diff(pos, axis=0)
        L = np.sqrt((d**2).sum(axis=1))
        return np.where(L[:, None] > 1e-12, d / np.maximum(L, 1e-300)[:, None], 0.0)


@dataclass(frozen=True)
class Found:
    """The oracle's answer for one problem.

    Attributes:
        angles: (n,) the best point found [rad], inside the limits.
        error, orientation, posture: its combined error and the unweighted terms.
        start: label of the start the best point came from.
    """

    angles: np.ndarray
    error: float
    orientation: float
    posture: float
    start: str


class Oracle:
    """Bounded multi-start search of the combined error for one skeleton.

    Args:
        skeleton: an ``erik.Skeleton`` (only its axes, segments and limits are read).
        orientation_weight, posture_weight, alpha, symmetric: w_o, w_p, α and the
            SymmetricEndpoint switch (take them from the solver's ``Hyperparameters``).
        n_random: uniform random starts (≥ 8).
        polish: how many of the best local results get the Powell + pattern polish.
        use_scipy: False forces the pattern-search fallback.
    """

    def __init__(
        self,
        skeleton: Any,
        orientation_weight: float = 1.0,
        posture_weight: float = 0.2,
        alpha: float = 1.2,
        symmetric: bool = True,
        n_random: int = 8,
        polish: int = 3,
        use_scipy: bool = True,
    ) -> None:
        self.rig = Rig.of(skeleton)
        self.weights = (float(orientation_weight), float(posture_weight), float(alpha), bool(symmetric))
        self.n_random = max(8, int(n_random))
        self.polish = max(1, int(polish))
        self.scipy = use_scipy and _minimize is not None
        self.method = (
            "scipy L-BFGS-B (central differences) from every start, bounded Powell + compass search on the best "
            f"{self.polish}"
            if self.scipy
            else "bounded compass search from every start (scipy not importable)"
        )
        self._pos = np.zeros((len(self.rig.axes) + 1, 3))

    def _problem(self, posture: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w_o, w_p, alpha, sym = self.weights
        t = np.asarray(target, dtype=np.float64)
        return self.rig.pack(t / np.linalg.norm(t), alpha, sym, w_o, w_p), self.rig.directions(posture)

    def score(self, angles: np.ndarray, posture: np.ndarray, target: np.ndarray) -> tuple[float, float, float]:
        """(combined, orientation, posture) of ``angles`` by the oracle's own maths."""
        geo, pd = self._problem(posture, target)
        eo, ep = terms(np.asarray(angles, dtype=np.float64), self.rig.counted, geo, pd, self._pos)
        return geo[-2] * eo + geo[-1] * ep, eo, ep

    def search(
        self,
        posture: np.ndarray,
        target: np.ndarray,
        starts: Sequence[tuple[str, np.ndarray]],
        rng: np.random.Generator,
    ) -> Found:
        """The best point found from ``starts`` (clipped into the limits), the clamped
        posture and ``n_random`` uniform random points."""
        r = self.rig
        geo, pd = self._problem(posture, target)
        m, pos = r.counted, self._pos
        free = r.upper > r.lower
        points = [(label, np.clip(np.asarray(a, dtype=np.float64), r.lower, r.upper)) for label, a in starts]
        points.append(("posture", np.clip(np.asarray(posture, dtype=np.float64), r.lower, r.upper)))
        for i in range(self.n_random):
            points.append((f"random{i}", r.lower + (r.upper - r.lower) * rng.random(len(r.lower))))
        seen: set[bytes] = set()
        local: list[tuple[float, str, np.ndarray]] = []
        for label, x0 in points:
            key = np.round(x0, 12).tobytes()
            if key in seen:
                continue
            seen.add(key)
            x = x0.copy()
            if self.scipy and free.any():
                f, x = self._lbfgsb(x, free, geo, pd)
            else:
                f = pattern_search(x, r.lower, r.upper, m, geo, pd, pos, 0.25, 1e-9)
            f0 = combined(x0, m, geo, pd, pos)
            if f0 < f:  # a local method may end above a kinked start
                f, x = f0, x0.copy()
            local.append((f, label, x))
        local.sort(key=lambda item: item[0])
        best_f, best_label, best_x = local[0]
        if self.scipy:
            for f, label, x in local[: self.polish]:
                if free.any():
                    f, x = self._powell(x, free, geo, pd, f)
                f = pattern_search(x, r.lower, r.upper, m, geo, pd, pos, 1e-3, 1e-10)
                if f < best_f:
                    best_f, best_label, best_x = f, label, x
        eo, ep = terms(best_x, m, geo, pd, pos)
        return Found(best_x, float(geo[-2] * eo + geo[-1] * ep), float(eo), float(ep), best_label)

    def _full(self, xf: np.ndarray, base: np.ndarray, free: np.ndarray) -> np.ndarray:
        th = base.copy()
        th[free] = xf
        return th

    def _lbfgsb(self, x: np.ndarray, free: np.ndarray, geo: np.ndarray, pd: np.ndarray) -> tuple[float, np.ndarray]:
        r, m, pos = self.rig, self.rig.counted, self._pos

        def fg(xf: np.ndarray) -> tuple[float, np.ndarray]:
            f, g = value_and_gradient(self._full(xf, x, free), m, geo, pd, pos, 1e-7)
            return f, g[free]

        bounds = list(zip(r.lower[free], r.upper[free], strict=True))
        res = _minimize(
            fg,
            x[free],
            jac=True,
            method="L-BFGS-B",
            bounds=bounds,
            options={"maxiter": 200, "ftol": 1e-12, "gtol": 1e-9},
        )
        th = np.clip(self._full(res.x, x, free), r.lower, r.upper)
        return float(combined(th, m, geo, pd, pos)), th

    def _powell(
        self, x: np.ndarray, free: np.ndarray, geo: np.ndarray, pd: np.ndarray, f: float
    ) -> tuple[float, np.ndarray]:
        r, m, pos = self.rig, self.rig.counted, self._pos

        def fun(xf: np.ndarray) -> float:
            return float(combined(self._full(xf, x, free), m, geo, pd, pos))

        bounds = list(zip(r.lower[free], r.upper[free], strict=True))
        res = _minimize(
            fun, x[free], method="Powell", bounds=bounds, options={"xtol": 1e-9, "ftol": 1e-14, "maxfev": 6000}
        )
        th = np.clip(self._full(res.x, x, free), r.lower, r.upper)
        fp = float(combined(th, m, geo, pd, pos))
        return (fp, th) if fp < f else (f, x.copy())


# ---------------------------------------------------------------- the solvers as seeds
def erik_modes(erik: Any) -> dict[str, Any]:
    """ERIK's hyperparameter sets by label: ``paper`` and ``refined`` when the solver has
    ``posture_refinement`` (issue 12 item 2), else ``erik`` (as the solver is)."""
    fields = getattr(erik.Hyperparameters, "__dataclass_fields__", {})
    if "posture_refinement" in fields:
        return {
            "paper": erik.Hyperparameters(posture_refinement=False),
            "refined": erik.Hyperparameters(posture_refinement=True),
        }
    return {"erik": erik.Hyperparameters()}


def make_solvers(erik: Any, skeleton: Any, modes: dict[str, Any]) -> dict[str, Any]:
    """ERIK in every mode (label ``erik:<mode>``) and every classic solver of the registry
    with its default options and the default hyperparameters."""
    out = {f"erik:{label}": erik.Solver(skeleton, hp) for label, hp in modes.items()}
    hp = erik.Hyperparameters()
    for name in erik.registry.available():
        if name != "erik":
            out[name] = erik.registry.get(name, skeleton, hp)
    return out


def solve_all(solvers: dict[str, Any], posture: np.ndarray, target: np.ndarray) -> dict[str, np.ndarray]:
    """Every solver's answer (angles [rad]) for one problem."""
    return {name: np.array(s.solve(target, posture).angles, dtype=np.float64) for name, s in solvers.items()}


def uniform_preset_samples(skeleton: Any, count: int, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """Uniform postures in the limits (a root and an end-point twister at 0, as the paper's
    sweep, §4.0.3) × uniform unit quaternions."""
    from erik.random_rig import random_posture, random_target

    n = skeleton.n_joints
    fixed = [k for k in (0, n - 1) if skeleton.is_twister[k]]
    out = []
    for _ in range(count):
        p = random_posture(rng, skeleton)
        p[fixed] = 0.0
        out.append((p, random_target(rng)))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=120, help="uniform C samples for the oracle's mean (default 120)")
    ap.add_argument("--check", type=int, default=2000, help="samples for the erik.score check (default 2000)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--random-starts", type=int, default=8)
    ap.add_argument("--no-scipy", action="store_true", help="use the pattern-search fallback")
    args = ap.parse_args(argv)

    import erik
    from erik._jit import set_num_threads

    set_num_threads(1)
    sk = erik.preset("C")
    rng = np.random.default_rng(args.seed)
    modes = erik_modes(erik)
    hp = erik.Hyperparameters()
    oracle = Oracle(
        sk,
        hp.orientation_weight,
        hp.posture_weight,
        hp.error_aggravation,
        hp.symmetric_endpoint,
        n_random=args.random_starts,
        use_scipy=not args.no_scipy,
    )
    print(
        f"oracle: {oracle.method}; α = {hp.error_aggravation}, w_o = {hp.orientation_weight}, "
        f"w_p = {hp.posture_weight}, symmetric end-point {hp.symmetric_endpoint}"
    )

    # 1. the independent error equals erik.score on ERIK's own answers
    worst = 0.0
    for mhp in modes.values():
        solver = erik.Solver(sk, mhp)
        for p, q in uniform_preset_samples(sk, args.check, rng):
            a = solver.solve(q, p).angles
            mine = oracle.score(a, p, q)
            theirs = erik.score(sk, a, q, p, hyperparameters=hp)
            worst = max(
                worst, abs(mine[0] - theirs.combined), abs(mine[1] - theirs.orientation), abs(mine[2] - theirs.posture)
            )
    print(
        f"check: own error vs erik.score on ERIK's answers, {args.check} uniform C samples × {len(modes)} mode(s): "
        f"max |difference| = {worst:.3e} (combined, orientation, posture)"
    )

    # 2. the oracle's mean on uniform C samples
    solvers = make_solvers(erik, sk, modes)
    samples = uniform_preset_samples(sk, args.samples, rng)
    t0 = time.perf_counter()
    best, own = [], {name: [] for name in solvers if name.startswith("erik:")}
    inside, drift = True, 0.0
    for p, q in samples:
        answers = solve_all(solvers, p, q)
        found = oracle.search(p, q, list(answers.items()), rng)
        best.append(found.error)
        inside &= bool(np.all((found.angles >= sk.lower) & (found.angles <= sk.upper)))
        drift = max(drift, abs(erik.score(sk, found.angles, q, p, hyperparameters=hp).combined - found.error))
        for name in own:
            own[name].append(oracle.score(answers[name], p, q)[0])
    dt = time.perf_counter() - t0
    print(
        f"skeleton C, {len(samples)} uniform samples (end twisters at 0) × uniform targets, seed {args.seed}: "
        f"oracle best mean {np.mean(best):.6f} (issue: 0.017–0.019); "
        f"{dt:.1f} s, {1e3 * dt / len(samples):.0f} ms/sample (1 process, load {os.getloadavg()[0]:.1f})"
    )
    print(f"  the oracle's best points: inside the limits {inside}; erik.score of them differs by at most {drift:.1e}")
    for name, v in own.items():
        print(f"  {name:14s} mean {np.mean(v):.6f}, gap to best {np.mean(np.subtract(v, best)):.6f}")
    return 0 if worst <= 1e-12 else 1


if __name__ == "__main__":
    os.environ.setdefault("NUMBA_NUM_THREADS", "2")
    sys.exit(main())
