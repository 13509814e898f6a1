"""Cost of one ERIK solve, as a user calls it and inside the kernel, on random C pairs.

Samples: skeleton C (or ``--preset``), postures uniform within the limits with the end
twister at 0, targets uniform random unit quaternions (seeded). One numba thread.

Prints, for each mode (``paper``: ``posture_refinement=False`` and no rescue, i.e. the
paper's algorithm; ``refined``: the default hyperparameters):

* ``per call``: wall time of one ``Solver.solve(target, posture)`` call from Python
  (validation, the compiled kernel, the Result) — median, mean and p99 [µs]; and the
  same pairs once more, each solved without and with ``previous=`` a tracking frame
  (the solution for the target turned by 1° about a random axis, same posture) one
  right after the other (order alternating), with the ratio of the medians;
* ``kernel``: time of one solve measured inside the compiled batch kernel
  (``BatchResult.seconds`` of ``solve_batch`` over a postures × targets grid) —
  median, mean and p99 [µs];
* the mean combined and orientation errors of those kernel samples;
* ``kernel`` on the very pairs of the per-call line (``solve_pairs``' ``seconds``) and
  the ``overhead``: per-call median − kernel median on those pairs, the Python cost of
  one call (the batch kernel allocates its scratch per solve, which ``solve`` does not:
  the overhead printed is, if anything, a little low);
* with ``--steps``, the parts of one call on those pairs, medians interleaved call by
  call: the compiled call alone (``erik.solver_call``, as ``Solver.solve`` makes it), the
  fast-path checks, ``Result._make``, and the old way of calling the kernel (the named
  bundles unboxed by numba's entry point, no dispatch) for comparison;

and then ERIK (default options) beside ``dls400`` (default options) on the first
min(``--calls``, 1000) pairs: wall time per call from Python, the two called pair by pair
one right after the other (order alternating), the median over pairs of each pair's
minimum of 3 rounds, and the medians of the first round alone (one timing per call).

With ``--before REV``, also the call path of an older commit side by side: its
``erik/solver.py`` (``git show REV:erik/solver.py``) loaded against today's kernel, and
both Solvers called alternately on the same pairs (same results checked bit for bit):
call medians, and the median of the paired differences (before − after) [µs].

With ``--kernel-pairs N`` only the kernel per mode (paper / no rescue / default) on N
uniform pairs, per-sample minimum of ``--runs`` runs (the modes interleaved run by run), and
the ratio of its mean to the paper mode's (docs/erik-algorithm.md, "Posture refinement and rescue").

Usage: python benchmarks/call_path.py [--preset C] [--calls 3000] [--grid 60x60] [--steps] [--before REV]
       python benchmarks/call_path.py --kernel-pairs 3000 [--runs 3]
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

import erik
from erik import registry
from erik._jit import set_num_threads


def samples(sk: erik.Skeleton, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` postures (uniform in the limits, end twister at 0) and ``n`` unit quaternions."""
    rng = np.random.default_rng(seed)
    P = rng.uniform(sk.lower, sk.upper, size=(n, sk.n_joints))
    if sk.is_twister[-1]:
        P[:, -1] = 0.0
    T = rng.normal(size=(n, 4))
    T /= np.linalg.norm(T, axis=1, keepdims=True)
    return P, T


def stats(x: np.ndarray) -> str:
    x = np.asarray(x) * 1e6
    return f"median {np.median(x):7.2f}  mean {np.mean(x):7.2f}  p99 {np.percentile(x, 99):7.2f}"


def per_call(solver: object, P: np.ndarray, T: np.ndarray, V: np.ndarray | None = None) -> np.ndarray:
    """Wall time [s] of each ``solver.solve(T[i], P[i])`` call (``previous=V[i]`` when given)."""
    solve = solver.solve  # type: ignore[attr-defined]
    for i in range(min(50, len(P))):  # warm up (compile / load the cache)
        solve(T[i], P[i], None if V is None else V[i])
    out = np.empty(len(P))
    clock = time.perf_counter
    if V is None:
        for i in range(len(P)):
            t0 = clock()
            solve(T[i], P[i])
            out[i] = clock() - t0
    else:
        for i in range(len(P)):
            v = V[i]
            t0 = clock()
            solve(T[i], P[i], previous=v)
            out[i] = clock() - t0
    return out


def with_and_without(solver: erik.Solver, P: np.ndarray, T: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wall times [s] of ``solve(T[i], P[i])`` and ``solve(T[i], P[i], previous=V[i])``,
    called one after the other on each pair (which goes first alternates), so that the
    machine's load falls on both alike."""
    solve = solver.solve
    a, b = np.empty(len(P)), np.empty(len(P))
    clock = time.perf_counter
    for i in range(len(P)):
        t, p, v = T[i], P[i], V[i]
        if i % 2:
            t0 = clock()
            solve(t, p)
            t1 = clock()
            solve(t, p, previous=v)
            t2 = clock()
            a[i], b[i] = t1 - t0, t2 - t1
        else:
            t0 = clock()
            solve(t, p, previous=v)
            t1 = clock()
            solve(t, p)
            t2 = clock()
            b[i], a[i] = t1 - t0, t2 - t1
    return a, b


def tracking_previous(solver: erik.Solver, P: np.ndarray, T: np.ndarray, seed: int) -> np.ndarray:
    """(N, n) a previous frame for each pair, as when tracking: the solution for the
    target turned by 1° about a random axis (the same posture)."""
    rng = np.random.default_rng(seed)
    out = np.empty_like(P)
    for i in range(len(P)):
        a = rng.normal(size=3)
        a *= math.sin(math.radians(0.5)) / np.linalg.norm(a)
        w1, x1, y1, z1 = math.cos(math.radians(0.5)), a[0], a[1], a[2]
        w2, x2, y2, z2 = T[i]
        q = np.array(
            [
                w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            ]
        )
        out[i] = solver.solve(q / np.linalg.norm(q), P[i]).angles
    return out


def steps(solver: erik.Solver, P: np.ndarray, T: np.ndarray) -> dict[str, np.ndarray]:
    """Wall time [s] of the parts of ``solver.solve(T[i], P[i])``, interleaved pair by pair."""
    from erik._erik_pipeline import erik_solve
    from erik.result import STATUSES, Result

    box, call = solver._box, solver._call  # the compiled call Solver.solve makes
    chain, lut, prm, s = solver._chain, solver._lut, solver._prm, solver._scratch
    erik_solve(chain, lut, prm, s, False)
    typ = erik_solve.typeof_pyval  # type: ignore[attr-defined]
    want = tuple(typ(v) for v in (chain, lut, prm, s, False))
    old = next(r.entry_point for sig, r in erik_solve.overloads.items() if tuple(sig) == want)  # type: ignore[attr-defined]
    nd, f64, unit = np.ndarray, np.dtype(np.float64), (8,)
    clock = time.perf_counter
    out = {k: np.empty(len(P)) for k in ("solve", "compiled call", "checks", "Result._make", "old bundles call")}
    for i in range(len(P)):
        t, p = T[i], P[i]
        t0 = clock()
        solver.solve(t, p)
        t1 = clock()
        a = np.empty(len(p))
        code, e, o, q, it, lit, half = call(box, t, p, p, False, False, a)
        t2 = clock()
        _ = (
            type(t) is nd
            and type(p) is nd
            and t.dtype is f64
            and p.dtype is f64
            and t.strides == unit
            and p.strides == unit
        )
        t3 = clock()
        a.setflags(write=False)
        Result._make(a, e, o, q, it, code == 0, STATUSES[code], lit, half)
        t4 = clock()
        old(chain, lut, prm, s, False)  # the scratch still holds pair i (the call above)
        t5 = clock()
        for k, a0, b0 in (
            ("solve", t0, t1),
            ("compiled call", t1, t2),
            ("checks", t2, t3),
            ("Result._make", t3, t4),
            ("old bundles call", t4, t5),
        ):
            out[k][i] = b0 - a0
    return out


def old_solver_class(rev: str) -> type:
    """``Solver`` of ``erik/solver.py`` at git revision ``rev``, importing today's modules."""
    import importlib.util
    import pathlib
    import re
    import subprocess
    import sys
    import tempfile

    root = pathlib.Path(__file__).resolve().parents[1]
    src = subprocess.run(["git", "show", f"{rev}:erik/solver.py"], cwd=root, check=True, capture_output=True, text=True)
    text = re.sub(r"^from \.", "from erik.", src.stdout, flags=re.M)
    path = pathlib.Path(tempfile.mkdtemp()) / "erik_solver_before.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location("erik_solver_before", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["erik_solver_before"] = mod
    spec.loader.exec_module(mod)
    return mod.Solver  # type: ignore[no-any-return]


def before_after(old: object, new: object, P: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wall times [s] of ``old.solve`` and ``new.solve`` on each pair, alternating which goes first."""
    a, b = old.solve, new.solve  # type: ignore[attr-defined]
    for i in range(min(50, len(P))):
        a(T[i], P[i])
        b(T[i], P[i])
    ta, tb = np.empty(len(P)), np.empty(len(P))
    clock = time.perf_counter
    for i in range(len(P)):
        t, p = T[i], P[i]
        if i % 2:
            t0 = clock()
            ra = a(t, p)
            t1 = clock()
            rb = b(t, p)
            t2 = clock()
            ta[i], tb[i] = t1 - t0, t2 - t1
        else:
            t0 = clock()
            rb = b(t, p)
            t1 = clock()
            ra = a(t, p)
            t2 = clock()
            tb[i], ta[i] = t1 - t0, t2 - t1
        if not (np.array_equal(ra.angles, rb.angles) and ra.error == rb.error):
            raise SystemExit(f"pair {i}: the two call paths differ")
    return ta, tb


def hp_modes() -> dict[str, erik.Hyperparameters]:
    modes = {"default": erik.Hyperparameters()}
    names = {f for f in erik.Hyperparameters().as_dict()}
    if "posture_refinement" in names:
        paper = {"posture_refinement": False}
        if "rescue" in names:
            paper["rescue"] = False
        modes = {"paper": erik.Hyperparameters().replace(**paper), "refined": erik.Hyperparameters()}
    return modes


def kernel_pairs(sk: erik.Skeleton, n: int, runs: int) -> None:
    """Kernel time per solve (``solve_pairs``' ``seconds``, per-sample minimum of ``runs``
    runs, which drops most of the other work's preemptions; the modes interleaved run by
    run in a rotating order, so that a change of the machine's speed weighs on all alike)
    on ``n`` uniform pairs — postures ``erik.random_rig.random_posture`` (end twister at
    0), uniform unit quaternions, numpy seed 5 — in the paper mode, the refinement without
    the rescue and the default; with the mean combined and orientation errors."""
    from erik.random_rig import random_posture

    rng = np.random.default_rng(5)
    P = np.array([random_posture(rng, sk) for _ in range(n)])
    T = rng.normal(size=(n, 4))
    T /= np.linalg.norm(T, axis=1, keepdims=True)
    modes = {"paper": erik.Hyperparameters(posture_refinement=False, rescue=False)}
    modes["no rescue"] = erik.Hyperparameters(rescue=False)
    modes["default"] = erik.Hyperparameters()
    solvers = {mode: erik.Solver(sk, hp) for mode, hp in modes.items()}
    best = {mode: np.full(n, np.inf) for mode in modes}
    last = {}
    for solver in solvers.values():
        solver.solve_pairs(P[:2], T[:2])
    # the modes interleaved run by run: a change of the shared machine's speed during the
    # measurement then weighs on every mode alike, not on whichever ran last
    names = list(solvers)
    for run in range(runs):
        # the order rotates run by run: no mode always runs right after the same other one
        for mode in names[run % len(names) :] + names[: run % len(names)]:
            b = solvers[mode].solve_pairs(P, T)
            best[mode] = np.minimum(best[mode], b.seconds)
            last[mode] = b  # the errors: the same every run (deterministic)
    paper_mean = float(best["paper"].mean())
    for mode in modes:
        b = last[mode]
        print(
            f"kernel pairs {mode:<9} ({n} pairs, min of {runs} interleaved runs): {stats(best[mode])}, "
            f"mean / paper's mean {best[mode].mean() / paper_mean:.2f}; mean combined {b.error.mean():.6f}, "
            f"orientation {b.orientation_error.mean():.6f}"
        )


def side_by_side(
    sk: erik.Skeleton, P: np.ndarray, T: np.ndarray, rounds: int = 3
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Wall time [s] per ``solve(T[i], P[i])`` call from Python of ERIK and ``dls400``
    (default options both) on the same pairs, called pair by pair one right after the
    other (which goes first alternates): the per-pair minimum over ``rounds`` rounds of
    each, and each one's times of the first round alone (one timing per call)."""
    erik_solve = erik.Solver(sk).solve
    dls_solve = registry.get("dls400", sk).solve
    for i in range(min(50, len(P))):  # warm up (compile / load the cache)
        erik_solve(T[i], P[i])
        dls_solve(T[i], P[i])
    te = np.full(len(P), np.inf)
    td = np.full(len(P), np.inf)
    first_e = np.empty(len(P))
    first_d = np.empty(len(P))
    clock = time.perf_counter
    for r in range(rounds):
        for i in range(len(P)):
            for which in (0, 1) if (i + r) % 2 == 0 else (1, 0):
                t0 = clock()
                (erik_solve if which == 0 else dls_solve)(T[i], P[i])
                dt = clock() - t0
                if which == 0:
                    te[i] = min(te[i], dt)
                    if r == 0:
                        first_e[i] = dt
                else:
                    td[i] = min(td[i], dt)
                    if r == 0:
                        first_d[i] = dt
    return te, td, first_e, first_d


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="C")
    ap.add_argument("--calls", type=int, default=3000)
    ap.add_argument("--grid", default="60x60", help="postures x targets of the kernel-timed batch")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--steps", action="store_true", help="also time the parts of one call")
    ap.add_argument("--before", metavar="REV", help="also compare with erik/solver.py at this git revision")
    ap.add_argument(
        "--kernel-pairs",
        type=int,
        metavar="N",
        help="only: kernel per mode on N uniform pairs (docs/erik-algorithm.md)",
    )
    ap.add_argument("--runs", type=int, default=3, help="runs of --kernel-pairs (per-sample minimum)")
    args = ap.parse_args()
    set_num_threads(1)
    sk = erik.preset(args.preset)
    if args.kernel_pairs:
        print(f"preset {args.preset}, numba threads {erik.Solver.threads()}, load average {os.getloadavg()[0]:.2f}")
        kernel_pairs(sk, args.kernel_pairs, args.runs)
        return
    P, T = samples(sk, args.calls, args.seed)
    gp, gt = (int(v) for v in args.grid.split("x"))
    GP, GT = samples(sk, max(gp, gt), args.seed + 1)
    print(
        f"preset {args.preset}, numba threads {erik.Solver.threads()}, load average "
        f"{os.getloadavg()[0]:.2f} (2-core machine shared with other work); times in µs"
    )
    for mode, hp in hp_modes().items():
        solver = erik.Solver(sk, hp)
        t = per_call(solver, P, T)
        solver.solve_batch(GP[:1], GT[:1])
        b = solver.solve_batch(GP[:gp], GT[:gt])
        print(f"{mode:<8} per call ({args.calls} solves): {stats(t)}")
        V = tracking_previous(solver, P, T, args.seed + 2)
        t0_, tv = with_and_without(solver, P, T, V)
        print(
            f"{mode:<8} per call, interleaved pair by pair: without previous {stats(t0_)}; with previous (the "
            f"solution for the target turned by 1°) {stats(tv)}; ratio of medians {np.median(tv) / np.median(t0_):.3f}"
        )
        print(f"{mode:<8} kernel   ({b.error.size} solves): {stats(b.seconds)}")
        print(
            f"{mode:<8} errors   mean combined {b.error.mean():.5f}, orientation {b.orientation_error.mean():.6f}, "
            f"converged {b.converged.mean():.1%}"
        )
        same = solver.solve_pairs(P, T).seconds
        print(f"{mode:<8} kernel   (the {len(P)} per-call pairs): {stats(same)}")
        print(
            f"{mode:<8} overhead per call: {(np.median(t) - np.median(same)) * 1e6:.2f} µs "
            f"(call median − kernel median, same pairs); {(np.median(t) - np.median(b.seconds)) * 1e6:.2f} µs "
            "against the grid's kernel median"
        )
        if args.steps:
            for k, v in steps(solver, P, T).items():
                print(f"{mode:<8} step {k:<17} median {np.median(v) * 1e6:7.2f}  mean {np.mean(v) * 1e6:7.2f}")
        if args.before:
            ta, tb = before_after(old_solver_class(args.before)(sk, hp), solver, P, T)
            k = np.median(same)
            print(
                f"{mode:<8} before ({args.before}) / after, alternating on the same pairs: call median "
                f"{np.median(ta) * 1e6:.2f} / {np.median(tb) * 1e6:.2f} µs (overhead {(np.median(ta) - k) * 1e6:.2f} / "
                f"{(np.median(tb) - k) * 1e6:.2f}), mean {np.mean(ta) * 1e6:.2f} / {np.mean(tb) * 1e6:.2f}, "
                f"median paired difference {np.median(ta - tb) * 1e6:.2f} µs"
            )
    n = min(args.calls, 1000)
    rounds = 3
    te, td, fe, fd = side_by_side(sk, P[:n], T[:n], rounds)
    print(
        f"side by side (the first {n} of these pairs; per pair ERIK and dls400 called one right after the "
        f"other, order alternating; wall time per call from Python, default options, numba threads 1): "
        f"median of the per-pair minima of {rounds} rounds: erik {np.median(te) * 1e6:.2f} µs, dls400 "
        f"{np.median(td) * 1e6:.2f} µs, ratio {np.median(td) / np.median(te):.1f}x; first round alone "
        f"(one timing per call): erik {np.median(fe) * 1e6:.2f} µs, dls400 {np.median(fd) * 1e6:.2f} µs, "
        f"ratio {np.median(fd) / np.median(fe):.1f}x"
    )


if __name__ == "__main__":
    main()
