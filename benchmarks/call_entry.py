"""Where one ``Solver.solve`` call spends its time outside the kernel: entry-point variants.

Samples: skeleton C (or ``--preset``), postures uniform within the limits with the end
twister at 0, targets uniform random unit quaternions (seeded, as
``benchmarks/call_path.py``). One numba thread. Prints [µs], median / mean / p99:

1. **Crossing into numba**, on empty compiled bodies given the very argument types of
   the call (so only the wrapper's unboxing, the call and the boxing of the result are
   timed; mean of ``--loops`` calls, best of 5): no argument; ``solve_call``'s arguments
   (the Solver's StructRef bundle, target, posture, previous, two bools, ``out``) through
   the entry point and through the ``Dispatcher`` (type resolution per argument on every
   call); the named bundles (``Chain``, ``Lut``, ``KernelParams``, ``Scratch``, 26
   arrays) passed field by field as the kernel used to be called.
2. **The kernel as compiled in each caller**, timed inside compiled code (libc's clock,
   ``erik._clock.now``) on the same pairs with the Solver's own scratch: the batch kernel
   (``solve_pairs``' seconds), ``solve_call``'s body with ``has_prev`` passed on to
   ``erik_solve`` as a run-time bool (before) and as a constant per branch (now: numba
   compiles ``erik_solve`` for ``Literal[bool]``, the specialisation the batch runs).
3. **From Python, per call**: the entry point of each body above, ``Solver.solve`` end
   to end; then the Python parts alone (fast-path tests, ``Result._make``).

Parts 2 and 3 are interleaved pair by pair over ``--rounds`` rounds; besides the plain
statistics the per-pair minimum over the rounds is shown (what the machine's load adds
falls out of it), with the same pairs for every variant.

Usage: python benchmarks/call_entry.py [--preset C] [--mode paper|refined] [--pairs 2000] [--rounds 5]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import timeit
from collections.abc import Callable
from typing import Any

import numba
import numpy as np

import erik
from erik._clock import now
from erik._erik_pipeline import erik_solve
from erik._jit import set_num_threads
from erik.result import STATUSES, Result
from erik.solver_call import FAST_TOLERANCE, REFUSED, solve_call

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from call_path import samples  # noqa: E402  (benchmarks/call_path.py: the same pairs)


@numba.njit(cache=True)
def _before_body(box: Any, target: np.ndarray, posture: np.ndarray, previous: np.ndarray, has_prev: bool) -> int:
    """``solve_call``'s work as it was before: ``has_prev`` passed on as a run-time bool."""
    s = box.s
    n = s.posture.shape[0]
    w, x, y, z = target[0], target[1], target[2], target[3]
    nn = math.sqrt(((w * w + x * x) + y * y) + z * z)
    if not abs(nn - 1.0) <= FAST_TOLERANCE:
        return REFUSED
    s.target[0], s.target[1], s.target[2], s.target[3] = w / nn, x / nn, y / nn, z / nn
    for k in range(n):
        s.posture[k] = posture[k]
    if has_prev:
        for k in range(n):
            s.previous[k] = previous[k]
    return erik_solve(box.chain, box.lut, box.prm, s, has_prev)


@numba.njit(cache=True)
def _before_call(
    box: Any, target: np.ndarray, posture: np.ndarray, previous: np.ndarray, has_prev: bool, out: np.ndarray
) -> tuple[int, float, float, float, int, float, bool]:
    code = _before_body(box, target, posture, previous, has_prev)
    s = box.s
    for k in range(out.shape[0]):
        out[k] = s.best[k]
    st = s.state
    return code, st[0], st[1], st[2], int(st[3]), st[5], st[6] != 0.0


@numba.njit(cache=True)
def _loop_before(box: Any, P: np.ndarray, T: np.ndarray, sec: np.ndarray, has_prev: bool) -> None:
    """Per-pair seconds of the before body, timed inside compiled code (``has_prev`` a
    run-time bool, as from Python: a constant here would specialise the body)."""
    for i in range(P.shape[0]):
        t0 = now()
        _before_body(box, T[i], P[i], P[i], has_prev)
        sec[i] = now() - t0


@numba.njit(cache=True)
def _loop_now(box: Any, P: np.ndarray, T: np.ndarray, out: np.ndarray, sec: np.ndarray, has_prev: bool) -> None:
    """Per-pair seconds of ``solve_call`` (now), timed inside compiled code (``has_prev`` a run-time bool)."""
    for i in range(P.shape[0]):
        t0 = now()
        solve_call(box, T[i], P[i], P[i], has_prev, False, out)
        sec[i] = now() - t0


@numba.njit(cache=True)
def _nop0() -> int:
    return 0


@numba.njit(cache=True)
def _nop_call(
    box: Any, t: np.ndarray, p: np.ndarray, v: np.ndarray, h: bool, c: bool, out: np.ndarray
) -> tuple[int, float, float, float, int, float, bool]:
    return 0, 0.0, 0.0, 0.0, 0, 0.0, False


@numba.njit(cache=True)
def _nop_bundles(
    chain: Any, lut: Any, prm: Any, s: Any, t: np.ndarray, p: np.ndarray, v: np.ndarray, h: bool, out: np.ndarray
) -> tuple[int, float, float, float, int, float, bool]:
    return 0, 0.0, 0.0, 0.0, 0, 0.0, False


def entry(dispatcher: Any, *args: Any) -> Callable[..., Any]:
    """The compiled entry point of ``dispatcher`` for the types of ``args`` (compiled on first use)."""
    dispatcher(*args)
    want = tuple(dispatcher.typeof_pyval(a) for a in args)
    return next(r.entry_point for sig, r in dispatcher.overloads.items() if tuple(sig) == want)


def line(name: str, x: np.ndarray) -> str:
    """``x`` [s], (rounds, pairs): plain statistics and those of the per-pair minimum [µs]."""
    m = x.min(axis=0) * 1e6
    a = x.reshape(-1) * 1e6
    return (
        f"{name:<44} median {np.median(a):7.2f}  mean {np.mean(a):7.2f}  p99 {np.percentile(a, 99):8.2f}"
        f"   | per-pair min: median {np.median(m):7.2f}  mean {np.mean(m):7.2f}  p99 {np.percentile(m, 99):8.2f}"
    )


def crossing(solver: erik.Solver, loops: int) -> dict[str, float]:
    """Seconds per call of the empty bodies (mean of ``loops`` calls, best of 5)."""
    n = solver.skeleton.n_joints
    t, p, out = np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(n), np.empty(n)
    box = solver._box
    bundles = (solver._chain, solver._lut, solver._prm, solver._scratch)
    args = (box, t, p, p, False, False, out)
    cases: dict[str, tuple[Callable[..., Any], tuple[Any, ...]]] = {
        "no argument, entry point": (entry(_nop0), ()),
        "solve_call's arguments, entry point": (entry(_nop_call, *args), args),
        "solve_call's arguments, Dispatcher": (_nop_call, args),
        "named bundles (26 arrays) + arrays, entry point": (
            entry(_nop_bundles, *bundles, t, p, p, False, out),
            (*bundles, t, p, p, False, out),
        ),
    }
    res = {}
    for name, (f, a) in cases.items():
        res[name] = min(timeit.repeat(lambda f=f, a=a: f(*a), number=loops, repeat=5)) / loops
    return res


def _make_before(
    cls: type, angles: Any, e: float, o: float, q: float, it: int, conv: bool, st: str, lit: float, half: bool
) -> Any:
    """``Result._make`` as it was: a new ``__dict__`` assigned with ``object.__setattr__``."""
    r = object.__new__(cls)
    d = {
        "angles": angles,
        "error": e,
        "orientation_error": o,
        "posture_error": q,
        "iterations": it,
        "converged": conv,
        "status": st,
        "literal_orientation_error": lit,
        "half_turn_used": half,
    }
    object.__setattr__(r, "__dict__", d)
    return r


def python_parts(solver: erik.Solver, loops: int) -> dict[str, float]:
    """Seconds per call of the Python side of ``Solver.solve`` alone (best of 15, round robin)."""
    n = solver.skeleton.n_joints
    t, p = np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(n)
    a = np.empty(n)
    a.setflags(write=False)
    nd, f64 = np.ndarray, np.dtype(np.float64)
    g = {
        "t": t,
        "p": p,
        "nd": nd,
        "f64": f64,
        "a": a,
        "R": Result,
        "S": STATUSES,
        "u": (8,),
        "_make_before": _make_before,
    }
    stmts = {
        "fast-path tests (type, dtype, ndim), now": (
            "type(t) is nd and type(p) is nd and t.dtype is f64 and p.dtype is f64 and t.ndim == p.ndim == 1"
        ),
        "fast-path tests with strides == (8,), before": (
            "type(t) is nd and type(p) is nd and t.dtype is f64 and p.dtype is f64 and t.strides == u "
            "and p.strides == u"
        ),
        "Result._make, now (fields into its own __dict__)": "R._make(a, 0.1, 0.01, 0.2, 3, True, S[0], 0.01, False)",
        "Result._make, before (a new __dict__)": "_make_before(R, a, 0.1, 0.01, 0.2, 3, True, S[0], 0.01, False)",
    }
    best = dict.fromkeys(stmts, math.inf)
    for _ in range(15):  # round robin, so that the machine's load falls on each alike
        for k, s in stmts.items():
            best[k] = min(best[k], timeit.timeit(s, globals=g, number=loops) / loops)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="C")
    ap.add_argument("--mode", choices=("paper", "refined"), default="paper")
    ap.add_argument("--pairs", type=int, default=2000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--loops", type=int, default=20000, help="calls per timing of the empty bodies")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    set_num_threads(1)
    sk = erik.preset(args.preset)
    hp = erik.Hyperparameters()
    if args.mode == "paper":
        hp = hp.replace(posture_refinement=False, rescue=False)
    solver = erik.Solver(sk, hp)
    P, T = samples(sk, args.pairs, args.seed)
    n, N, R = sk.n_joints, len(P), args.rounds
    box, call = solver._box, solver._call
    out = np.empty(n)
    before = entry(_before_call, box, T[0], P[0], P[0], False, out)
    sec = np.empty(N)
    _loop_before(box, P[:2], T[:2], sec[:2], False)
    _loop_now(box, P[:2], T[:2], out, sec[:2], False)
    print(
        f"preset {args.preset}, mode {args.mode}, numba {numba.__version__}, threads {erik.Solver.threads()}, "
        f"{N} pairs x {R} rounds, load average {os.getloadavg()[0]:.2f} (2-core machine shared); times in µs"
    )
    print("1. crossing into numba, empty bodies (mean of a loop, best of 5):")
    for k, v in crossing(solver, args.loops).items():
        print(f"   {k:<52} {v * 1e9:7.0f} ns")
    names = (
        "kernel: batch (solve_pairs seconds)",
        "kernel: solve_call body, run-time has_prev",
        "kernel: solve_call body, constant has_prev",
        "Python: entry point, run-time has_prev",
        "Python: entry point, constant has_prev",
        "Python: Solver.solve",
    )
    x = {k: np.empty((R, N)) for k in names}
    clock = time.perf_counter
    solve = solver.solve
    for r in range(R):
        x[names[0]][r] = solver.solve_pairs(P, T).seconds
        _loop_before(box, P, T, sec, False)
        x[names[1]][r] = sec
        _loop_now(box, P, T, out, sec, False)
        x[names[2]][r] = sec
        a, b, c = x[names[3]][r], x[names[4]][r], x[names[5]][r]
        for i in range(N):
            t, p = T[i], P[i]
            t0 = clock()
            before(box, t, p, p, False, out)
            t1 = clock()
            call(box, t, p, p, False, False, out)
            t2 = clock()
            solve(t, p)
            t3 = clock()
            a[i], b[i], c[i] = t1 - t0, t2 - t1, t3 - t2
    print("2.-3. per pair:")
    for k in names:
        print("   " + line(k, x[k]))
    print("   Python parts alone (best of 15, round robin):")
    for k, v in python_parts(solver, args.loops).items():
        print(f"   {k:<52} {v * 1e9:7.0f} ns")


if __name__ == "__main__":
    main()
