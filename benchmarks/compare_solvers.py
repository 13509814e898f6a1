"""ERIK beside the classic solvers on skeleton C, scored with the paper's error function.

Draws a fixed seeded sample of postures (from ``posture_sweep``) and target
orientations (from ``orientation_cloud``), solves every posture × target pair with each
solver's ``solve_batch`` and prints, per solver: mean orientation error, mean posture
error (raw, and weighted by w_p as in the paper's Table 9), mean combined error, the
share of converged solves, mean iterations and the median and mean µs per solve (each
solve timed inside the batch kernel). ``erik`` is ERIK with the default hyperparameters
(posture refinement and rescue on), ``erik_paper`` the paper's algorithm
(``posture_refinement=False, rescue=False``).

The paper's DLS comparison (§4.0.4) runs the two-priority DLS with the target flip
for skeleton C and then drops the samples on which DLS100_nopost leaves an orientation
error above 3 × threshold; both the full table and the filtered one are printed.

    .venv/bin/python benchmarks/compare_solvers.py                 # 40 × 50 = 2000 pairs
    .venv/bin/python benchmarks/compare_solvers.py --postures 10 --targets 20 --solvers erik,dls100

The first run of a process compiles the kernels (tens of seconds); a warm-up solve of
every solver runs before anything is timed.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--skeleton", default="C", help="preset name (default C)")
    ap.add_argument("--postures", type=int, default=40, help="postures drawn from posture_sweep(steps=5)")
    ap.add_argument("--targets", type=int, default=50, help="targets drawn from orientation_cloud(steps=9)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--threads", type=int, default=1, help="numba threads (default 1: per-solve times unaffected by sharing)"
    )
    ap.add_argument(
        "--solvers",
        default="erik,erik_paper,dls100,dls400,sdls,ccd,fabrik,dls100_nopost",
        help="comma-separated registry names, or erik_paper (ERIK without refinement and rescue: the paper)",
    )
    ap.add_argument("--no-flip", action="store_true", help="run the DLS variants without the §4.0.4 target flip")
    args = ap.parse_args(argv)

    import erik
    from erik._jit import set_num_threads
    from erik.evaluation.samples import orientation_cloud, posture_sweep

    set_num_threads(args.threads)
    sk = erik.preset(args.skeleton)
    hp = erik.Hyperparameters()
    rng = np.random.default_rng(args.seed)
    all_p = posture_sweep(sk, steps=5)
    all_t = orientation_cloud(steps=9)
    P = all_p[np.sort(rng.choice(len(all_p), size=min(args.postures, len(all_p)), replace=False))]
    T = all_t[np.sort(rng.choice(len(all_t), size=min(args.targets, len(all_t)), replace=False))]
    names = [s.strip() for s in args.solvers.split(",") if s.strip()]
    flip = not args.no_flip and args.skeleton.upper() == "C"

    print(
        f"skeleton {sk.name}: {len(P)} postures × {len(T)} targets = {len(P) * len(T)} pairs (seed {args.seed}); "
        f"threads {args.threads}; α = {hp.error_aggravation}, w_o = {hp.orientation_weight}, "
        f"w_p = {hp.posture_weight}, threshold = {hp.threshold}"
    )
    print(f"DLS variants: target flip (§4.0.4) {'on' if flip else 'off'}; FABRIK: aim goal + end roll")
    results: dict[str, erik.BatchResult] = {}
    for name in names:
        opts = {}
        if name.startswith("dls") and name[3:4].isdigit() and flip:
            opts["flip_targets"] = True
        if name.lower() == "erik_paper":
            solver = erik.registry.get("erik", sk, hp.replace(posture_refinement=False, rescue=False))
        else:
            solver = erik.registry.get(name, sk, hp, **opts)
        t0 = time.perf_counter()
        solver.solve_batch(P[:1], T[:1])  # compile / load the kernels
        t1 = time.perf_counter()
        r = solver.solve_batch(P, T)
        t2 = time.perf_counter()
        results[name] = r
        print(f"  {name:14s} warm-up {t1 - t0:6.1f} s, batch {t2 - t1:7.2f} s", file=sys.stderr)

    def table(mask: np.ndarray, title: str) -> None:
        print(f"\n{title} ({int(mask.sum())} pairs)")
        print(
            f"{'solver':15s} {'orientation':>11s} {'posture':>9s} {'w_p·post.':>9s} {'combined':>9s} "
            f"{'converged':>9s} {'iter':>6s} {'median µs':>10s} {'mean µs':>9s}"
        )
        for name, r in results.items():
            m = mask
            print(
                f"{name:15s} {r.orientation_error[m].mean():11.6f} {r.posture_error[m].mean():9.6f} "
                f"{hp.posture_weight * r.posture_error[m].mean():9.6f} {r.error[m].mean():9.6f} "
                f"{100 * r.converged[m].mean():8.1f}% {r.iterations[m].mean():6.1f} "
                f"{1e6 * np.median(r.seconds[m]):10.1f} {1e6 * r.seconds[m].mean():9.1f}"
            )

    full = np.ones((len(P), len(T)), dtype=bool)
    table(full, "all pairs")
    if "dls100_nopost" in results:
        keep = results["dls100_nopost"].orientation_error <= 3 * hp.threshold
        table(keep, "paper's filter: pairs where DLS100_nopost leaves orientation error <= 3 × threshold")
    print(
        "\norientation, posture: unweighted ε (Eq. 20, 21); w_p·post. = the paper's Table 9 posture column; "
        "combined = w_o·orientation + w_p·posture (Eq. 19)"
    )
    return 0


if __name__ == "__main__":
    os.environ.setdefault("NUMBA_NUM_THREADS", os.environ.get("NUMBA_NUM_THREADS", "2"))
    sys.exit(main())
