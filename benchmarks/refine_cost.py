"""Where the default solve's time goes: the pipeline, the refinement and each rescue stage.

Issue 12 item 5 asks for ``Solver.solve`` ≤ 10 µs with refinement and rescue on, or the
reason why not, measured. This script gives the measurement inside the compiled kernel
(no Python call around it), on uniform pairs of one preset (postures uniform in the
limits with the end twister at 0, uniform unit quaternions, ``call_path.samples``), one
numba thread, per-sample minimum of ``--runs`` runs:

* **stages**: each stage of ``erik._erik_pipeline.erik_solve`` without ``previous``,
  timed separately by a compiled replica that calls the kernel's own functions in the
  kernel's order (``erik._erik_rescue.refine_and_rescue``; without ``erik_solve``'s entry
  step, the kernels' turn and each posture angle's representative nearest its range, a
  no-op on a preset's postures inside its limits): the pipeline (Algorithm 3),
  the refinement of its best, the sign seeds (above ``MIRROR_FRACTION`` × threshold)
  with the pair seeds after them (above ``PAIR_FRACTION`` × threshold; one stage, its
  share the sign seeds'), the random seeds (above ``RANDOM_FRACTION`` × threshold), the
  half-turn seeds, the clamped posture, the zero pose and the branch seeds (above the
  rescue's level), the far seeds (above ``FAR_FRACTION`` × threshold). For each: median and mean [µs] over all
  pairs, the share of pairs it ran on, and the mean
  combined error after it. The replica's final errors are compared with
  ``Solver.solve_pairs``' (the same algorithm: equal means; compiled apart, its last bits
  may differ, and a few descents then end on another solution, mostly of equal error);
* **unit costs** [ns, one call, averaged over 200,000 in a compiled loop]: FK of the
  whole chain (Eq. 18), the combined error (Eq. 19), one descent trial (clamped step,
  FK, error), the Jacobian and posture gradient, the step's directions with the active
  set, and the FK-free one-joint ``predict`` of the certification;
* with ``--counts N``, the counts behind them, per solve on the first N pairs (counted in
  a plain-Python run of the same kernels, ``NUMBA_DISABLE_JIT=1``, in a subprocess):
  descents and their iterations (J, gradient and directions) and trials, certification
  passes and their ``predict`` calls — what multiplies the unit costs.

Usage: python benchmarks/refine_cost.py [--preset C] [--pairs 2000] [--runs 3] [--counts 200]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

import numpy as np

import erik
from erik._clock import now
from erik._erik_base import aim_of, make_scratch
from erik._erik_ccd import ccd_attempt
from erik._erik_pipeline import erik_pipeline
from erik._erik_refine import _derivatives, _ns_trial, _plan, branch, residual
from erik._erik_refine_eval import error_flat, fk_flat, predict
from erik._erik_rescue import (
    FAR_FRACTION,
    HALF_TURN_SHARE,
    MIRROR_FRACTION,
    PAIR_FRACTION,
    RANDOM_FRACTION,
    _branch_rescue,
    _pair_rescue,
    _random_rescue,
    _refine_keep,
    _sign_rescue,
    half_turn,
)
from erik._jit import njit, set_num_threads
from erik.inputs import unit_rows
from erik.joint_model import safe_angle
from erik.rotations import qfrom_array, qrot

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from call_path import samples  # noqa: E402  (benchmarks/call_path.py, beside this file)

STAGES = (
    "pipeline",
    "refinement",
    "sign + pair seeds",
    "random seeds",
    "half-turn seeds",
    "clamped posture",
    "zero pose",
    "branch seeds",
    "far seeds",
)


@njit
def staged(chain, lut, prm, P, T, sec, err, ran, angles):  # type: ignore[no-untyped-def]
    """``erik_solve`` (no previous, refinement and rescue on) stage by stage: the time
    of stage j of pair i in ``sec[i, j]`` [s], the best error after it in ``err[i, j]``,
    1.0 in ``ran[i, j]`` when it ran; the final angles in ``angles[i]``."""
    n = P.shape[1]
    for i in range(P.shape[0]):
        s = make_scratch(n)
        s.posture[:] = P[i]
        s.target[:] = T[i]
        tau = (T[i, 0], T[i, 1], T[i, 2], T[i, 3])
        t0 = now()
        erik_pipeline(chain, lut, prm, s, False)
        t1 = now()
        # erik._erik_rescue.refine_and_rescue, has_prev False, in its order
        s.th[:] = s.best[:]
        fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
        _refine_keep(chain, prm, tau, s, False)
        t2 = now()
        err[i, 1] = s.state[0]
        if s.state[0] > MIRROR_FRACTION * prm.threshold:
            ran[i, 2] = 1.0
            _sign_rescue(chain, prm, tau, s, False)
        if s.state[0] > PAIR_FRACTION * prm.threshold:
            _pair_rescue(chain, prm, tau, s, False)
        t3 = now()
        err[i, 2] = s.state[0]
        if s.state[0] > RANDOM_FRACTION * prm.threshold:
            ran[i, 3] = 1.0
            _random_rescue(chain, prm, tau, s, False, False)
        t3r = now()
        err[i, 3] = s.state[0]
        tdir = qrot(tau, aim_of(chain))
        for k in range(n):
            if s.state[0] <= HALF_TURN_SHARE * prm.rescue_level:
                break
            if chain.jf[k, 0] == 1:
                ran[i, 4] = 1.0
                half_turn(chain, s, k)
                fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
                ccd_attempt(chain, prm, tau, tdir, s)
                _refine_keep(chain, prm, tau, s, False)
        t4 = now()
        err[i, 4] = s.state[0]
        if s.state[0] > prm.rescue_level:
            ran[i, 5] = 1.0
            for k in range(n):
                s.th[k] = safe_angle(chain.lim[k, 0], chain.lim[k, 1], s.posture[k], chain.jf[k, 0] == 1)
            fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
            ccd_attempt(chain, prm, tau, tdir, s)
            _refine_keep(chain, prm, tau, s, False)
        t5 = now()
        err[i, 5] = s.state[0]
        if s.state[0] > prm.rescue_level:
            ran[i, 6] = 1.0
            for k in range(n):
                s.th[k] = safe_angle(chain.lim[k, 0], chain.lim[k, 1], 0.0, False)
            fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
            _refine_keep(chain, prm, tau, s, False)
        t6 = now()
        err[i, 6] = s.state[0]
        if s.state[0] > prm.rescue_level:
            ran[i, 7] = 1.0
            _branch_rescue(chain, prm, tau, s, False)
        t7 = now()
        err[i, 7] = s.state[0]
        if s.state[0] > prm.rescue_level and s.state[0] > FAR_FRACTION * prm.threshold:
            ran[i, 8] = 1.0
            _random_rescue(chain, prm, tau, s, False, True)
        t8 = now()
        err[i, 8] = s.state[0]
        err[i, 0] = err[i, 1]  # the pipeline's own error is not the refined one; see below
        ran[i, 0] = ran[i, 1] = 1.0
        for k in range(n):
            angles[i, k] = min(max(s.best[k], chain.lim[k, 0]), chain.lim[k, 1])
        sec[i, 0], sec[i, 1], sec[i, 2], sec[i, 3], sec[i, 4] = t1 - t0, t2 - t1, t3 - t2, t3r - t3, t4 - t3r
        sec[i, 5], sec[i, 6], sec[i, 7], sec[i, 8] = t5 - t4, t6 - t5, t7 - t6, t8 - t7


@njit
def units(chain, lut, prm, p, t, reps, out):  # type: ignore[no-untyped-def]
    """Unit costs [s per call] at the pipeline's answer for one pair (module docstring)."""
    n = p.shape[0]
    s = make_scratch(n)
    s.posture[:] = p
    s.target[:] = t
    tau = (t[0], t[1], t[2], t[3])
    erik_pipeline(chain, lut, prm, s, False)
    s.th[:] = s.best[:]
    fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
    e = residual(branch(chain, prm, tau, qfrom_array(s.Om, n - 1)), qfrom_array(s.Om, n - 1))
    r = (e[1], e[2], e[3])
    acc = 0.0
    t0 = now()
    for _ in range(reps):
        fk_flat(chain, s.th, s.Q, s.Om, s.pos, 0)
    t1 = now()
    for _ in range(reps):
        acc += error_flat(chain, prm, tau, s)
    t2 = now()
    _derivatives(chain, prm, s, e)
    _plan(chain.lim, s.th, s.fT, s.fQ, r, 2.0)
    for k in range(n):
        s.fQ[k, 1] = s.th[k]
    t3 = now()
    for _ in range(reps):
        acc += _ns_trial(chain, prm, tau, s, 1e-12, 2.0)
    t4 = now()
    for _ in range(reps):
        _derivatives(chain, prm, s, e)
    t5 = now()
    for _ in range(reps):
        acc += _plan(chain.lim, s.th, s.fT, s.fQ, r, 2.0)
    t6 = now()
    for _ in range(reps):
        acc += predict(chain, prm, tau, s, 1, s.th[1] + 1e-4)
    t7 = now()
    out[0], out[1], out[2] = (t1 - t0) / reps, (t2 - t1) / reps, (t4 - t3) / reps
    out[3], out[4], out[5] = (t5 - t4) / reps, (t6 - t5) / reps, (t7 - t6) / reps
    return acc


def counts(preset: str, pairs: int, total: int, seed: int) -> None:
    """Print the calls per solve of the refinement's parts (plain Python: run this with
    ``NUMBA_DISABLE_JIT=1``, as ``--counts`` does in a subprocess)."""
    import collections

    from erik import _erik_refine, _erik_rescue
    from erik._jit import JIT_ENABLED

    if JIT_ENABLED:
        raise SystemExit("refine_cost.py --count-only: run with NUMBA_DISABLE_JIT=1 (compiled calls are not counted)")
    seen: collections.Counter[str] = collections.Counter()

    def wrap(mod: object, name: str, alias: str) -> None:
        f = getattr(mod, name)

        def counted(*a: object) -> object:
            seen[alias] += 1
            return f(*a)

        setattr(mod, name, counted)

    wrap(_erik_refine, "nullspace_refine", "descents of a refinement")
    wrap(_erik_rescue, "nullspace_refine", "descents of a sign, pair or branch seed")
    wrap(_erik_refine, "_derivatives", "descent iterations")
    wrap(_erik_refine, "_ns_trial", "descent trials")
    wrap(_erik_refine, "certify", "certification passes")
    wrap(_erik_refine, "predict", "predict calls")
    sk = erik.preset(preset)
    P, T = samples(sk, total, seed)  # the timed pairs' first ``pairs`` (same draw)
    solver = erik.Solver(sk)
    for i in range(pairs):
        solver.solve(T[i], P[i])
    print(f"per solve (first {pairs} pairs): " + ", ".join(f"{k} {v / pairs:.1f}" for k, v in seen.items()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="C")
    ap.add_argument("--pairs", type=int, default=2000)
    ap.add_argument("--runs", type=int, default=3, help="runs (per-sample minimum of the times)")
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--counts", type=int, default=0, metavar="N", help="also count the calls on N pairs")
    ap.add_argument("--count-only", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.count_only:
        counts(args.preset, min(args.counts, args.pairs), args.pairs, args.seed)
        return
    set_num_threads(1)
    sk = erik.preset(args.preset)
    P, T = samples(sk, args.pairs, args.seed)
    T = unit_rows(T)  # as Solver.solve_pairs normalises them (the same bits)
    solver = erik.Solver(sk)
    c, lut, prm = solver._chain, solver._lut, solver._prm
    # the replica follows the default path: refinement and rescue on
    assert prm.refine and prm.rescue, "refine_cost.py replicates the default hyperparameters only"
    sec = None
    err = np.zeros((len(P), len(STAGES)))
    ran = np.zeros((len(P), len(STAGES)))
    angles = np.zeros_like(P)
    for _ in range(args.runs):
        s = np.zeros((len(P), len(STAGES)))
        staged(c, lut, prm, P, T, s, err, ran, angles)
        sec = s if sec is None else np.minimum(sec, s)
    assert sec is not None
    paper = erik.Solver(sk, erik.Hyperparameters(posture_refinement=False)).solve_pairs(P, T)
    err[:, 0] = paper.error
    full = solver.solve_pairs(P, T)
    differ = int(np.sum(np.any(angles != full.angles, axis=1)))
    gap = float(np.max(np.abs(err[:, -1] - full.error)))
    print(
        f"preset {args.preset}, {len(P)} uniform pairs, one numba thread, kernel time per stage "
        f"(per-sample minimum of {args.runs} runs), load average {os.getloadavg()[0]:.2f}"
    )
    print(f"{'stage':17s} {'median µs':>10s} {'mean µs':>9s} {'ran on':>7s} {'mean combined after':>20s}")
    for j, name in enumerate(STAGES):
        x = sec[:, j] * 1e6
        share = 100 * ran[:, j].mean()
        print(f"{name:17s} {np.median(x):10.2f} {x.mean():9.2f} {share:6.1f}% {err[:, j].mean():20.6f}")
    tot = sec.sum(axis=1) * 1e6
    print(f"{'whole solve':17s} {np.median(tot):10.2f} {tot.mean():9.2f}")
    off = int(np.sum(np.abs(err[:, -1] - full.error) > 1e-9))
    print(
        f"replica vs Solver.solve_pairs: mean combined {err[:, -1].mean():.8f} vs {full.error.mean():.8f}; "
        f"angles differ on {differ} of {len(P)} pairs, the error by more than 1e-9 on {off} (largest {gap:.1e}): "
        "the replica is compiled apart, its last bits may differ and a descent then end elsewhere"
    )
    out = np.zeros(6)
    best = np.full(6, np.inf)
    for _ in range(3):
        units(c, lut, prm, P[0], T[0], 200_000, out)
        best = np.minimum(best, out)
    names = ("FK (Eq. 18)", "combined error", "descent trial", "J and posture gradient", "directions", "predict")
    print(
        "unit costs, ns per call (mean of 200,000): "
        + ", ".join(f"{a} {b * 1e9:.0f}" for a, b in zip(names, best, strict=True))
    )
    if args.counts:
        cmd = [sys.executable, os.path.abspath(__file__), "--preset", args.preset, "--seed", str(args.seed)]
        cmd += ["--pairs", str(args.pairs)]
        cmd += ["--counts", str(args.counts), "--count-only"]
        subprocess.run(cmd, check=True, env={**os.environ, "NUMBA_DISABLE_JIT": "1"})


if __name__ == "__main__":
    main()
