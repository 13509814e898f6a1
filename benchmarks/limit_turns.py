"""Does a rig solve the same when its limits are written a turn away?

A range [lo, hi] and [lo + 2πk, hi + 2πk] allow the same poses (docs/any-rig.md, "Limits
written in another turn"). For ``--rigs`` random rigs (``erik.random_rig.random_samples``,
``--seed``), each joint's range and posture angle moved by k ∈ {−1, 0, 1} turns (drawn
uniformly per joint), this prints per setting (the defaults, ``rescue=False``, the
paper's algorithm):

* ``moved``: on how many rigs the answer for the moved rig differs from the unmoved one's
  (any joint more than 1e-9 rad apart, modulo 2π), the mean combined error of each, and
  on how many rigs the two errors differ by more than 0.005;
* ``posture``: the same counts for the unmoved rig solved with only its posture moved,
  each angle by −1, 0 or +1 turn (drawn per joint): the same pose written in another turn;
* ``1 ulp``: the same counts for the unmoved rig solved again with its posture changed
  by one part in 2⁵² (each angle × (1 ± 2⁻⁵²), about one unit in the last place): the
  solver's own sensitivity to rounding, the floor below which the moved rig cannot be
  expected to agree (moving by 2πk itself rounds each angle by about that much).

Then, on the same rigs, every joint whose lower limit is below −1 and whose upper limit
lies in (−3, π − 10⁻³) given a lower limit of −π, against the same rig with a float32 −π
(−π − 8.7·10⁻⁸, what a rig file stored in single precision gives back): ``−π short``,
the same counts (its "mean error" the −π rig's). A lower limit a hair short of −π is a
different range, but by 10⁻⁷ rad: the answers should be no more apart than a nudge makes
them (a review found the kernels' turn at first changed exactly there).

One ``Solver.solve`` per rig and setting, default thread count (one call at a time).
Uses only the public API, so it runs on older code too (``PYTHONPATH``).

Usage: python benchmarks/limit_turns.py [--rigs 300] [--seed 4]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import erik
from erik.random_rig import random_samples
from erik.skeleton import Joint, Skeleton

SETTINGS = (("defaults", {}), ("rescue=False", {"rescue": False}), ("paper", {"posture_refinement": False}))


def with_limits(sk: Skeleton, lower: np.ndarray, upper: np.ndarray) -> Skeleton:
    """``sk`` with joint j's limits set to ``lower[j]``, ``upper[j]`` [rad]."""
    joints = [
        Joint(j.name, j.axis, j.segment, float(lo), float(hi))
        for j, lo, hi in zip(sk.joints, lower, upper, strict=True)
    ]
    return Skeleton(joints, name=sk.name, aim=sk.aim)


def apart(a: np.ndarray, b: np.ndarray) -> float:
    """Largest joint distance [rad] modulo 2π."""
    d = (np.asarray(a) - np.asarray(b) + math.pi) % (2.0 * math.pi) - math.pi
    return float(np.max(np.abs(d)))


def pi_short(args: argparse.Namespace, H: erik.Hyperparameters) -> list[tuple[float, float, float]]:
    """(error at −π, error at float32 −π, joint distance) per rig with a joint to set."""
    f32 = float(-np.float32(math.pi))
    out = []
    for smp in random_samples(np.random.default_rng(args.seed), args.rigs):
        sk = smp.skeleton
        pick = (sk.lower < -1.0) & (sk.upper > -3.0) & (sk.upper < math.pi - 1e-3)
        if not np.any(pick):
            continue
        a_sk = with_limits(sk, np.where(pick, -math.pi, sk.lower), sk.upper)
        b_sk = with_limits(sk, np.where(pick, f32, sk.lower), sk.upper)
        psi = np.clip(smp.posture, b_sk.lower, b_sk.upper)
        a = erik.Solver(a_sk, H).solve(smp.target, psi)
        b = erik.Solver(b_sk, H).solve(smp.target, psi)
        out.append((a.error, b.error, apart(a.angles, b.angles)))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rigs", type=int, default=300)
    ap.add_argument("--seed", type=int, default=4)
    args = ap.parse_args(argv)
    print(f"{args.rigs} random rigs (seed {args.seed}), ranges moved by -1, 0 or +1 turn per joint")
    print(f"{'setting':14s} {'compared':9s} {'differ':>7s} {'mean error':>11s} {'other':>9s} {'|diff|>0.005':>13s}")
    for label, hp in SETTINGS:
        H = erik.Hyperparameters(**hp)
        rng = np.random.default_rng(args.seed)
        rows = []
        for smp in random_samples(rng, args.rigs):
            sk = smp.skeleton
            k = rng.integers(-1, 2, size=sk.n_joints).astype(np.float64)
            a = erik.Solver(sk, H).solve(smp.target, smp.posture)
            turn = 2.0 * math.pi * k
            b = erik.Solver(with_limits(sk, sk.lower + turn, sk.upper + turn), H).solve(smp.target, smp.posture + turn)
            nudge = smp.posture * (1.0 + 2.0**-52 * rng.choice([-1.0, 1.0], size=sk.n_joints))
            c = erik.Solver(sk, H).solve(smp.target, nudge)
            kp = rng.integers(-1, 2, size=sk.n_joints).astype(np.float64)
            d = erik.Solver(sk, H).solve(smp.target, smp.posture + 2.0 * math.pi * kp)
            rows.append(
                (a.error, b.error, c.error, d.error)
                + (apart(a.angles, b.angles), apart(a.angles, c.angles), apart(a.angles, d.angles))
            )
        r = np.array(rows)
        short = np.array(pi_short(args, H))
        for name, col, dcol in (("moved", 1, 4), ("posture", 3, 6), ("1 ulp", 2, 5)):
            print(
                f"{label:14s} {name:9s} {int(np.sum(r[:, dcol] > 1e-9)):7d} {r[:, 0].mean():11.5f} "
                f"{r[:, col].mean():9.5f} {int(np.sum(np.abs(r[:, col] - r[:, 0]) > 0.005)):13d}"
            )
        print(
            f"{label:14s} {'-pi short':9s} {int(np.sum(short[:, 2] > 1e-9)):7d} {short[:, 0].mean():11.5f} "
            f"{short[:, 1].mean():9.5f} {int(np.sum(np.abs(short[:, 1] - short[:, 0]) > 0.005)):13d}"
            f"   (on the {len(short)} rigs with such a joint)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
