"""ERIK's gap to the oracle, per preset (A–G) and on random rigs (issue 12, docs/any-rig.md).

For every sample the oracle (benchmarks/oracle.py: its own FK and error maths, a
bounded multi-start search seeded with every solver's answer plus random starts)
returns the best combined error it finds; every solver's answer is scored with the same
independent maths. Printed per group and ERIK mode (``paper`` / ``refined`` when the
solver has the ``posture_refinement`` hyperparameter, else ``erik`` as it is): mean
ERIK combined, mean best, mean gap, % of samples within 0.005 of the best, the worst
sample, and for each classic solver the number of samples where it beats ERIK by more
than 0.01; then the issue's "Done when" verdict (≥ 97 % within 0.005, mean gap ≤ 0.002,
no classic solver better by > 0.01).

Samples: presets — postures uniform in the limits with a root and an end-point twister
at 0 (as the paper's sweep, §4.0.3) × uniform unit quaternions; random rigs —
``erik.random_rig.random_samples`` (3–10 joints, default probabilities), postures
inside the limits; plus the regression rig of issue 12 (group ``issue``). The error is
the solver's default: w_o = 1, w_p = 0.2, α = 1.2, SymmetricEndpoint on.

    .venv/bin/python benchmarks/oracle_gap.py                        # 12 per preset, 24 rigs, 2 processes (≈ 5–8 min)
    .venv/bin/python benchmarks/oracle_gap.py --samples 120 --rigs 500 --jobs 2
    .venv/bin/python benchmarks/oracle_gap.py --presets C --samples 120 --rigs 0 --refined
    .venv/bin/python benchmarks/oracle_gap.py --presets D,G --samples 60 --rigs 0 --refined --why

``--why`` prints, for every sample beyond 0.005, how the best point differs from ERIK's
answer joint by joint (docs/erik-algorithm.md, "Posture refinement and rescue"): each
joint moved by more than 0.05 rad with its kind (T twister / B bender), ERIK's and the
best angle, and what the move looks like — ``half-turn`` (≈ ±π), ``−ψ`` (the best angle
is the negated posture angle), ``−erik`` (ERIK's angle negated), ``at limit``; and ERIK's
error with the refinement alone (``rescue=False``) and which of the rescue's seeds that
error let run (the sign seeds above 0.125 × threshold, the half-turns above the rescue's
level; docs/erik-algorithm.md, "Posture refinement and rescue").
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
import sys
import time
from typing import Any

import numpy as np

# erik before oracle (which imports numba): erik points numba's cache at the folder of
# today's kernels only when it comes first (else a stale cached kernel could run)
import erik as _erik_first  # noqa: E402, F401

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import oracle as orc  # noqa: E402  (benchmarks/oracle.py, beside this file)

#: The issue's regression case: axes, segments, limits, posture, target (issue 12, "Why").
ISSUE_CASE: dict[str, Any] = {
    "axes": [
        (0.914873, -0.323977, -0.240929),
        (-0.722669, -0.575152, -0.38334),
        (-0.100423, 0.935378, 0.339093),
        (0.578568, -0.337987, -0.74231),
    ],
    "segments": [
        (0.485587, -0.206554, 0.324645),
        (0.379326, 0.099689, -0.050665),
        (0.607986, -0.340757, 1.234393),
        (0.157102, -0.091776, -0.201564),
    ],
    "limits": [(-1.724039, 0.097794), (-math.pi, math.pi), (-0.3, 2.0), (-math.pi, math.pi)],
    "posture": (-1.504072, 0.206999, 0.095324, -2.997043),
    "target": (0.106813, 0.944676, 0.233378, -0.204236),
}

WITHIN = 0.005  # "within 0.005 of the best"
BEATS = 0.01  # "a classic solver beats ERIK by more than 0.01"


def issue_skeleton(erik: Any) -> Any:
    c = ISSUE_CASE
    joints = [
        erik.Joint(f"j{k}", a, s, lo, hi)
        for k, (a, s, (lo, hi)) in enumerate(zip(c["axes"], c["segments"], c["limits"], strict=True))
    ]
    return erik.Skeleton(tuple(joints), name="issue12")


# ---------------------------------------------------------------- worker side
_STATE: dict[str, Any] = {}


def _init(random_starts: int, modes: tuple[str, ...]) -> None:
    import erik
    from erik._jit import set_num_threads

    set_num_threads(1)
    all_modes = orc.erik_modes(erik)
    _STATE.update(erik=erik, random_starts=random_starts, modes={k: all_modes[k] for k in modes}, cache={})


def _solvers(skeleton: Any) -> tuple[dict[str, Any], orc.Oracle]:
    cache = _STATE["cache"]
    if skeleton not in cache:
        if len(cache) > 16:
            cache.clear()
        erik = _STATE["erik"]
        hp = erik.Hyperparameters()
        cache[skeleton] = (
            orc.make_solvers(erik, skeleton, _STATE["modes"]),
            orc.Oracle(
                skeleton,
                hp.orientation_weight,
                hp.posture_weight,
                hp.error_aggravation,
                hp.symmetric_endpoint,
                n_random=_STATE["random_starts"],
            ),
        )
    out: tuple[dict[str, Any], orc.Oracle] = cache[skeleton]
    return out


def _mirror_level(erik: Any) -> float:
    """The refined error above which the rescue's sign seeds run (0 when this erik has none)."""
    try:
        from erik._erik_rescue import MIRROR_FRACTION
    except ImportError:
        return 0.0
    return float(MIRROR_FRACTION * erik.Hyperparameters().threshold)


def run_one(task: tuple[int, Any, np.ndarray, np.ndarray, int]) -> dict[str, Any]:
    """Every solver and the oracle on one sample: scores by the oracle's own maths."""
    index, skeleton, posture, target, seed = task
    solvers, oracle = _solvers(skeleton)
    answers = orc.solve_all(solvers, posture, target)
    found = oracle.search(posture, target, list(answers.items()), np.random.default_rng([seed, index]))
    lo, hi = np.asarray(skeleton.lower), np.asarray(skeleton.upper)
    alone = None
    if "refined" in _STATE["modes"]:  # the refinement without the rescue, for --why
        erik = _STATE["erik"]
        key = ("alone", skeleton)
        if key not in _STATE["cache"]:
            _STATE["cache"][key] = erik.Solver(skeleton, erik.Hyperparameters(rescue=False))
        alone = oracle.score(np.array(_STATE["cache"][key].solve(target, posture).angles), posture, target)[0]
    return {
        "posture": posture,
        "angles": answers,
        "best_x": found.angles,
        "alone": alone,
        "level": _STATE["erik"].Hyperparameters().kernel_params().rescue_level,
        "mirror": _mirror_level(_STATE["erik"]),
        "twister": np.asarray(skeleton.is_twister),
        "lower": lo,
        "upper": hi,
        "scores": {name: oracle.score(a, posture, target)[0] for name, a in answers.items()},
        "violations": {name: int(np.sum((a < lo) | (a > hi) | ~np.isfinite(a))) for name, a in answers.items()},
        "best": found.error,
        "from": found.start,
        "n": skeleton.n_joints,
    }


# ---------------------------------------------------------------- report
def why(row: dict[str, Any], mode: str, index: int, erik_error: float) -> str:
    """How the best point differs from ERIK's answer on one sample (module docstring, ``--why``)."""
    a, x, psi = row["angles"][f"erik:{mode}"], row["best_x"], row["posture"]
    lo, hi = row["lower"], row["upper"]
    parts = []
    for k in range(len(a)):
        d = math.remainder(float(x[k] - a[k]), 2 * math.pi)
        if abs(d) <= 0.05:
            continue
        tags = []
        if abs(abs(d) - math.pi) < 0.1:
            tags.append("half-turn")
        if abs(x[k] + psi[k]) < 0.05 and abs(psi[k]) > 0.05:
            tags.append("−ψ")
        if abs(x[k] + a[k]) < 0.05 and abs(a[k]) > 0.05:
            tags.append("−erik")
        if min(x[k] - lo[k], hi[k] - x[k]) < 1e-5:
            tags.append("at limit")
        kind = "T" if row["twister"][k] else "B"
        parts.append(f"j{k}{kind} {a[k]:+.2f}→{x[k]:+.2f}" + (f" ({', '.join(tags)})" if tags else ""))
    alone = row["alone"]
    ran = ""
    if alone is not None:
        seeds = "no seed ran" if alone <= row["mirror"] else "sign seeds ran"
        if alone > row["level"]:
            seeds += ", half-turns ran"
        ran = f"; refinement alone {alone:.4f} ({seeds})"
    return f"      #{index}: erik {erik_error:.4f} best {row['best']:.4f}{ran}: " + ("; ".join(parts) or "same joints")


def report(
    group: str, rows: list[dict[str, Any]], modes: list[str], seconds: float, explain: bool = False
) -> list[bool]:
    best = np.array([r["best"] for r in rows])
    names = list(rows[0]["scores"])
    classic = [n for n in names if not n.startswith("erik:")]
    verdicts = []
    viol = {n: sum(r["violations"][n] for r in rows) for n in names}
    bad = {n: v for n, v in viol.items() if v}
    print(
        f"\n[{group}] {len(rows)} samples, {seconds:.0f} s; oracle best mean {best.mean():.6f}; "
        f"limit violations / NaN: {bad or 'none'}"
    )
    for mode in modes:
        e = np.array([r["scores"][f"erik:{mode}"] for r in rows])
        gap = e - best
        w = int(np.argmax(gap))
        within = 100.0 * float(np.mean(gap <= WITHIN))
        beats = {c: int(np.sum(np.array([r["scores"][c] for r in rows]) < e - BEATS)) for c in classic}
        print(
            f"  erik {mode:8s} mean {e.mean():.6f}  best {best.mean():.6f}  gap {gap.mean():.6f}  "
            f"within {WITHIN}: {within:5.1f}%  worst sample #{w}: erik {e[w]:.4f} best {best[w]:.4f} "
            f"(gap {gap[w]:.4f}, {rows[w]['n']} joints)"
        )
        print("    classic better by > 0.01: " + ", ".join(f"{c} {k}" for c, k in beats.items()))
        far = [rows[i]["from"] for i in np.nonzero(gap > WITHIN)[0]]
        if far:
            counts = {k: far.count(k) for k in sorted(set(far))}
            print(f"    where the best came from on the {len(far)} samples beyond {WITHIN}: {counts}")
            if explain:
                for i in np.nonzero(gap > WITHIN)[0]:
                    print(why(rows[i], mode, int(i), float(e[i])))
        ok = within >= 97.0 and gap.mean() <= 0.002 and max(beats.values(), default=0) == 0
        verdicts.append(ok)
        print(
            f"    Done-when (≥ 97 % within {WITHIN}, mean gap ≤ 0.002, no classic better by > {BEATS}): "
            f"{'MET' if ok else 'NOT met'}"
        )
    return verdicts


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--presets", default="A,B,C,D,E,F,G", help="comma-separated preset names ('' for none)")
    ap.add_argument("--samples", type=int, default=12, help="uniform samples per preset (default 12)")
    ap.add_argument("--rigs", type=int, default=24, help="random-rig samples, one rig each (default 24)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2), one numba thread each")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--random-starts", type=int, default=8, help="random starts of the oracle (>= 8)")
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--paper-mode", action="store_true", help="ERIK with posture_refinement=False only")
    mode.add_argument("--refined", action="store_true", help="ERIK with posture_refinement=True only")
    ap.add_argument("--why", action="store_true", help="per sample beyond 0.005: how the best differs from ERIK")
    args = ap.parse_args(argv)

    import erik
    from erik.random_rig import random_samples

    available = list(orc.erik_modes(erik))
    if (args.paper_mode or args.refined) and "paper" not in available:
        print("this erik has no posture_refinement hyperparameter: --paper-mode / --refined unavailable")
        return 2
    modes = ["paper"] if args.paper_mode else ["refined"] if args.refined else available

    rng = np.random.default_rng(args.seed)
    groups: dict[str, list[tuple[int, Any, np.ndarray, np.ndarray, int]]] = {}
    for name in [p.strip() for p in args.presets.split(",") if p.strip()]:
        sk = erik.preset(name)
        samples = orc.uniform_preset_samples(sk, args.samples, rng)
        groups[name] = [(i, sk, p, q, args.seed) for i, (p, q) in enumerate(samples)]
    if args.rigs:
        rigs = random_samples(rng, args.rigs)
        groups["random rigs"] = [(i, s.skeleton, s.posture, s.target, args.seed) for i, s in enumerate(rigs)]
    c = ISSUE_CASE
    groups["issue"] = [(0, issue_skeleton(erik), np.array(c["posture"]), np.array(c["target"]), args.seed)]

    probe = orc.Oracle(erik.preset("A"), n_random=args.random_starts)
    total = sum(len(v) for v in groups.values())
    print(
        f"oracle gap: {total} samples (presets {args.presets or '-'}: {args.samples} each; random rigs {args.rigs}; "
        f"issue case 1), seed {args.seed}, {args.jobs} process(es) × 1 numba thread, "
        f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs at start"
    )
    print(f"oracle: {probe.method}; {args.random_starts} random starts + the clamped posture + every solver's answer")
    print(f"ERIK modes: {', '.join(modes)}; error: w_o 1, w_p 0.2, α 1.2, SymmetricEndpoint on (solver defaults)")

    t_all = time.perf_counter()
    verdicts: list[bool] = []
    ctx = mp.get_context("spawn")
    os.environ["NUMBA_NUM_THREADS"] = "1"
    with ctx.Pool(max(1, args.jobs), initializer=_init, initargs=(args.random_starts, tuple(modes))) as pool:
        for group, tasks in groups.items():
            t0 = time.perf_counter()
            rows = list(pool.imap(run_one, tasks, chunksize=2))
            v = report(group, rows, modes, time.perf_counter() - t0, args.why)
            if group != "issue":  # one sample: shown, not counted
                verdicts += v
    print(
        f"\ntotal {time.perf_counter() - t_all:.0f} s; load average {os.getloadavg()[0]:.1f} at the end; "
        f"Done-when met in {sum(verdicts)} of {len(verdicts)} group × mode rows"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
