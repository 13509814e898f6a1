"""Continuity of ERIK from frame to frame (issue 14 item 1): random-walk target tracks.

Tracks: per rig and seed, a posture Ψ drawn uniform within the limits (end twister at 0)
and a target τ that starts as a uniform random unit quaternion and turns, each frame,
about a uniform random axis by an angle uniform in [0.5°, 1°] (so ≤ 1° per frame), for
``--frames`` frames; on the presets also a yaw sweep (τ turned about the world +Y, the
presets' root axis, by 1° per frame over a full turn from a random start). Rigs: the
presets C, D, E, G and ``--random`` rigs of ``erik.random_rig`` (seeded).

Each track is solved twice, one numba thread:

* ``warm``: frame by frame, ``Solver.solve(τ_f, Ψ, previous=θ_{f−1})`` (the first
  frame without ``previous``) — the way ``erik animate`` and Live use it;
* ``cold``: every frame on its own (``solve_pairs``, no ``previous``).

Printed per rig (all tracks of the rig pooled): the joint jump per frame,
max_k |θ_f,k − θ_{f−1},k| [°] — max, p99 — and the frames with a jump > 20°, of warm and
of cold; how many of the warm jumps are *forced*; the mean combined error of warm and
cold scored by the oracle's own FK and error maths (``benchmarks/oracle.py``, not
erik's), and warm − cold.

Forced (our rule): a warm jump > 20° at frame f is forced when no solution within 20°
(every joint) of θ_{f−1} has a combined error ≤ the cold solve's + 0.01, as found by a
local search of our own seeded at θ_{f−1} (``oracle.Oracle``'s bounded L-BFGS-B with its
own maths, then its compass search; a search that leaves the 20° box does not count).

Usage: python benchmarks/continuity.py [--frames 300] [--seeds 3] [--random 6]
       [--tolerance 1e-3] [--paper]
"""

from __future__ import annotations

import argparse
import math
import os
import pathlib
import sys
import time

import numpy as np

# erik first: it points numba's cache at the folder of today's kernels, which works only
# before numba is imported (benchmarks/oracle.py imports numba; imported first, a stale
# cached kernel of an older erik could run)
import erik  # noqa: I001
from erik._jit import set_num_threads
from erik.random_rig import random_rig

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import oracle as orc  # noqa: E402  (benchmarks/oracle.py, own FK and error maths)

JUMP = 20.0  # [deg] a jump
FORCE_SLACK = 0.01  # a nearby solution this much above the cold solve still makes a jump unforced


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def qaxis(axis: np.ndarray, angle: float) -> np.ndarray:
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * a])


def random_walk(rng: np.random.Generator, frames: int) -> np.ndarray:
    """(frames, 4) unit quaternions, each turned from the last by ≤ 1° (world frame)."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    out = np.empty((frames, 4))
    for f in range(frames):
        out[f] = q
        q = qmul(qaxis(rng.normal(size=3), math.radians(rng.uniform(0.5, 1.0))), q)
        q /= np.linalg.norm(q)
    return out


def yaw_sweep(rng: np.random.Generator) -> np.ndarray:
    """(361, 4): a random start turned about world +Y by 1° per frame, a full turn."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return np.array([qmul(qaxis(np.array([0.0, 1.0, 0.0]), math.radians(d)), q) for d in range(361)])


def posture(sk: erik.Skeleton, rng: np.random.Generator) -> np.ndarray:
    p = rng.uniform(sk.lower, sk.upper)
    if sk.is_twister[-1]:
        p[-1] = min(max(0.0, sk.lower[-1]), sk.upper[-1])
    return p


def jumps(angles: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """(F − 1,) max_k |Δθ_k| between consecutive frames [deg]; a full turn's (a range of
    2π, within 1e-4) the short way round across its seam, as erik's continuity rule
    measures it (written apart here: the two limits of a full turn are one pose)."""
    d = np.abs(np.diff(angles, axis=0))
    full = upper - lower >= 2 * math.pi - 1e-4
    w = d % (2 * math.pi)
    d = np.where(full, np.minimum(w, 2 * math.pi - w), d)
    return np.degrees(d.max(axis=1))


def forced(oracle: orc.Oracle, prev: np.ndarray, posture_: np.ndarray, target: np.ndarray, cold: float) -> bool:
    """The rule of the module docstring: True when the local search seeded at ``prev``
    finds nothing within 20° of it with combined error ≤ ``cold`` + 0.01."""
    r = oracle.rig
    geo, pd = oracle._problem(posture_, target)
    box = math.radians(JUMP)
    full = r.upper - r.lower >= 2 * math.pi - 1e-4  # a full turn's box crosses its seam
    lo = np.where(full, prev - box, np.maximum(r.lower, prev - box))
    hi = np.where(full, prev + box, np.minimum(r.upper, prev + box))
    free = hi > lo
    x = np.clip(prev, lo, hi)
    if oracle.scipy and free.any():
        from scipy.optimize import minimize

        def fg(xf: np.ndarray) -> tuple[float, np.ndarray]:
            th = x.copy()
            th[free] = xf
            f, g = orc.value_and_gradient(th, r.counted, geo, pd, oracle._pos, 1e-7)
            return f, g[free]

        res = minimize(fg, x[free], jac=True, method="L-BFGS-B", bounds=list(zip(lo[free], hi[free], strict=True)))
        x[free] = np.clip(res.x, lo[free], hi[free])
    f = orc.pattern_search(x, lo, hi, r.counted, geo, pd, oracle._pos, 1e-2, 1e-9)
    return not f <= cold + FORCE_SLACK


def run_rig(name: str, sk: erik.Skeleton, hp: erik.Hyperparameters, tracks: list[np.ndarray], rng: np.random.Generator):
    solver = erik.Solver(sk, hp)
    oracle = orc.Oracle(sk, hp.orientation_weight, hp.posture_weight, hp.error_aggravation, hp.symmetric_endpoint)
    wj, cj, we, ce = [], [], [], []
    n_forced = n_jump = 0
    seconds = 0.0
    for T in tracks:
        P = posture(sk, rng)
        cold = solver.solve_pairs(np.tile(P, (len(T), 1)), T)
        warm = np.empty((len(T), sk.n_joints))
        prev = None
        t0 = time.perf_counter()
        for f in range(len(T)):
            r = solver.solve(T[f], P, previous=prev)
            warm[f] = r.angles
            prev = r.angles
        seconds += time.perf_counter() - t0
        ew = np.array([oracle.score(warm[f], P, T[f])[0] for f in range(len(T))])
        ec = np.array([oracle.score(cold.angles[f], P, T[f])[0] for f in range(len(T))])
        j = jumps(warm, sk.lower, sk.upper)
        for f in np.nonzero(j > JUMP)[0] + 1:
            n_jump += 1
            n_forced += forced(oracle, warm[f - 1], P, T[f], ec[f])
        wj.append(j)
        cj.append(jumps(cold.angles, sk.lower, sk.upper))
        we.append(ew)
        ce.append(ec)
    w, c = np.concatenate(wj), np.concatenate(cj)
    ew_, ec_ = np.concatenate(we), np.concatenate(ce)
    frames = sum(len(T) for T in tracks)
    print(
        f"{name:<10} {frames:6d} | warm max {w.max():6.1f} p99 {np.percentile(w, 99):5.2f} >20° {n_jump:4d} "
        f"(forced {n_forced:3d}, unforced {n_jump - n_forced:3d}) | cold max {c.max():6.1f} p99 "
        f"{np.percentile(c, 99):6.2f} >20° {int((c > JUMP).sum()):4d} | mean combined warm {ew_.mean():.5f} "
        f"cold {ec_.mean():.5f} diff {ew_.mean() - ec_.mean():+.5f} | {seconds / frames * 1e6:5.1f} µs/warm call",
        flush=True,
    )
    return n_jump - n_forced


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--random", type=int, default=6, help="random rigs (erik.random_rig)")
    ap.add_argument("--presets", default="C,D,E,G")
    ap.add_argument("--tolerance", type=float, default=None, help="continuity_tolerance (default: erik's)")
    ap.add_argument("--paper", action="store_true", help="posture_refinement off (the paper's algorithm)")
    ap.add_argument("--no-yaw", action="store_true", help="skip the yaw sweeps")
    args = ap.parse_args()
    set_num_threads(1)
    hp = erik.Hyperparameters()
    if args.tolerance is not None:
        hp = hp.replace(continuity_tolerance=args.tolerance)
    if args.paper:
        hp = hp.replace(posture_refinement=False)
    print(
        f"continuity: {args.frames} frames x {args.seeds} seeds per rig, random walk <= 1°/frame; "
        f"continuity_tolerance {hp.continuity_tolerance}, posture_refinement {hp.posture_refinement}; "
        f"1 numba thread; load average {os.getloadavg()[0]:.2f} (shared 2-core machine)"
    )
    print(
        f"jumps: max_k |Δθ_k| per frame [°] (a full turn's the short way); forced: no solution within {JUMP}°"
        f" of the last frame <= cold + {FORCE_SLACK}"
    )
    unforced_presets = 0
    for name in args.presets.split(","):
        sk = erik.preset(name)
        rng = np.random.default_rng(1000 + ord(name[0]))
        tracks = [random_walk(rng, args.frames) for _ in range(args.seeds)]
        unforced_presets += run_rig(name, sk, hp, tracks, rng)
        if not args.no_yaw:
            run_rig(f"{name} yaw", sk, hp, [yaw_sweep(rng) for _ in range(args.seeds)], rng)
    for i in range(args.random):
        rng = np.random.default_rng(2000 + i)
        sk = random_rig(rng)
        tracks = [random_walk(rng, args.frames) for _ in range(args.seeds)]
        run_rig(f"random{i}/{sk.n_joints}", sk, hp, tracks, rng)
    print(f"unforced jumps > {JUMP}° on the presets' random walks: {unforced_presets}")


if __name__ == "__main__":
    main()
