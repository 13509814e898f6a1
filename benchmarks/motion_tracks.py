"""Motion figures of the sequence API and of the true look-at (issue 14 items 2, 4, 5; docs/motion.md).

**Tracks.** Random-walk target tracks: each frame turns the previous target by 0.5–1°
about a random axis (≤ 1° per frame), starting at the end-point orientation of a random
pose inside the limits; the posture is a random pose inside the limits, fixed per track.
Each track is solved with ``erik.sequence.solve_sequence`` (warm-started from the
previous frame's solution) and, on the same targets and postures, cold
(``Solver.solve_pairs``: no ``previous``). Printed per rig: the max and p99 of the
per-frame jump ``max_k |θ_f,k − θ_f−1,k|`` [deg], the frames whose jump exceeds 20°, the
mean combined error of the sequence and of the cold solves, and the default filter's
(``erik.motion_filter.DEFAULT_PRESET`` at 50 Hz) deviation from the solutions (mean and
max [deg]) with the filtered frames over the threshold (``FilterReport``). Rigs: C, D,
E, G and random rigs (``erik.random_rig.random_rig``, seed = track seed). Whether a jump
is *forced* by the limits is not decided here (the solver's continuity benchmark does).

**Look-at.** On the bundled lamp robot (assets/skeletons/lamp6.usda) and on random
rigs: points at 0.3–5 × the chain's length from the root. *Reachable* points are made
by construction — a random pose inside the limits, its tip and aim from FK written in
this file, a point on that aim ray at the drawn distance; *random* points are uniform in
direction at the drawn distance (some unreachable). Printed: how many are aimed, the
max and p99 angle [deg] between the end-point's aim axis and the tip → point direction
(this file's FK) over the reachable ones, and the statuses of the random ones.

    .venv/bin/python benchmarks/motion_tracks.py                    # 3 seeds x 300 frames, 60 points
    .venv/bin/python benchmarks/motion_tracks.py --seeds 5 --frames 600 --points 200
    .venv/bin/python benchmarks/motion_tracks.py --no-look-at --rigs C,D
"""

from __future__ import annotations

import argparse
import collections
import math
import pathlib
import time

import numpy as np

import erik
from erik.look_at import LOOK_AT_AIMED, solve_look_at
from erik.motion_filter import DEFAULT_PRESET
from erik.random_rig import random_posture, random_rig
from erik.sequence import FilterSpec, solve_sequence

REPO = pathlib.Path(__file__).resolve().parents[1]


# ---- maths of this file (not erik's): quaternions (w, x, y, z), FK of docs/conventions.md §1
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


def qaa(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    qc = q * np.array([1.0, -1.0, -1.0, -1.0])
    return qmul(qmul(q, np.concatenate([[0.0], v])), qc)[1:]


def fk(sk: erik.Skeleton, th: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(end orientation, tip, aim direction): Ω_k = Ω_{k-1} QAA(RA_k, θ_k), ρ_{k+1} = ρ_k + Ω_k σ_k."""
    q = np.array([1.0, 0.0, 0.0, 0.0])
    p = np.zeros(3)
    for k in range(sk.n_joints):
        q = qmul(q, qaa(sk.axes[k], th[k]))
        p = p + rotate(q, sk.segments[k])
    segs = [s for s in sk.segments if np.linalg.norm(s) > 1e-12]
    aim = segs[-1] / np.linalg.norm(segs[-1]) if np.linalg.norm(sk.segments[-1]) > 1e-12 else np.array([0, 1.0, 0])
    return q, p, rotate(q, aim)


def angle_deg(u: np.ndarray, v: np.ndarray) -> float:
    return math.degrees(math.atan2(float(np.linalg.norm(np.cross(u, v))), float(np.dot(u, v))))


# ---- tracks
def random_walk(sk: erik.Skeleton, rng: np.random.Generator, frames: int) -> tuple[np.ndarray, np.ndarray]:
    """(targets (F, 4), posture (n,)): a ≤ 1°-per-frame walk from a reachable orientation."""
    q = fk(sk, random_posture(rng, sk))[0]
    out = np.empty((frames, 4))
    for f in range(frames):
        q = qmul(qaa(rng.normal(size=3), math.radians(rng.uniform(0.5, 1.0))), q)
        q /= np.linalg.norm(q)
        out[f] = q
    return out, random_posture(rng, sk)


def track_figures(name: str, make: object, seeds: int, frames: int) -> None:
    jumps, seq_err, cold_err, over20 = [], [], [], 0
    dev_mean, dev_max, over_thr, n_frames = [], [], 0, 0
    t0 = time.perf_counter()
    for seed in range(seeds):
        sk = make(seed)  # type: ignore[operator]
        solver = erik.Solver(sk)
        rng = np.random.default_rng(1000 + seed)
        targets, posture = random_walk(sk, rng, frames)
        seq = solve_sequence(solver, targets, posture, filter=FilterSpec(DEFAULT_PRESET, 50.0))
        cold = solver.solve_pairs(np.tile(posture, (frames, 1)), targets)
        j = np.degrees(seq.jump_rad[1:])
        jumps.append(j)
        over20 += int((j > 20.0).sum())
        seq_err.append(seq.error)
        cold_err.append(cold.error)
        rep = seq.report
        assert rep is not None
        dev_mean.append(rep.deviation_mean_deg)
        dev_max.append(rep.deviation_max_deg)
        over_thr += rep.frames_over_threshold
        n_frames += frames
    allj = np.concatenate(jumps)
    print(
        f"{name:>8}  {seeds}x{frames} frames  jump max {allj.max():7.2f}°  p99 {np.percentile(allj, 99):6.2f}°  "
        f"frames>20° {over20:4d}  mean combined seq {np.mean(np.concatenate(seq_err)):.5f} "
        f"cold {np.mean(np.concatenate(cold_err)):.5f}  filter ({DEFAULT_PRESET}, 50 Hz) deviation mean "
        f"{np.mean(dev_mean):6.2f}° max {np.max(dev_max):6.2f}°, filtered frames over threshold {over_thr}/{n_frames}"
        f"  [{time.perf_counter() - t0:.1f} s]",
        flush=True,
    )


# ---- look-at
def reachable_points(sk: erik.Skeleton, rng: np.random.Generator, count: int) -> list[np.ndarray]:
    length = float(np.linalg.norm(sk.segments, axis=1).sum())
    out: list[np.ndarray] = []
    while len(out) < count:
        _, tip, aim = fk(sk, random_posture(rng, sk))
        dist = length * rng.uniform(0.3, 5.0)
        b = float(tip @ aim)
        disc = b * b - (float(tip @ tip) - dist * dist)
        if disc < 0:
            continue
        s = -b + math.sqrt(disc)
        if s > 1e-3 * length:
            out.append(tip + s * aim)
    return out


def look_at_figures(name: str, sk: erik.Skeleton, points: int, seed: int) -> None:
    solver = erik.Solver(sk)
    rng = np.random.default_rng(seed)
    posture = np.zeros(sk.n_joints)
    t0 = time.perf_counter()
    errs, aimed = [], 0
    for p in reachable_points(sk, rng, points):
        r = solve_look_at(solver, sk, p, posture)
        _, tip, aim = fk(sk, np.asarray(r.angles))
        errs.append(angle_deg(aim, p - tip))
        aimed += r.status == LOOK_AT_AIMED
    e = np.array(errs)
    length = float(np.linalg.norm(sk.segments, axis=1).sum())
    statuses: collections.Counter[str] = collections.Counter()
    for _ in range(points):
        d = rng.normal(size=3)
        r = solve_look_at(solver, sk, d / np.linalg.norm(d) * length * rng.uniform(0.3, 5.0), posture)
        statuses[r.status] += 1
    print(
        f"{name:>8}  look-at reachable: {aimed}/{points} aimed, aim angle max {e.max():.4f}° p99 "
        f"{np.percentile(e, 99):.4f}°, {int((e > 0.1).sum())} over 0.1°;  random points: {dict(statuses)}"
        f"  [{(time.perf_counter() - t0) / (2 * points) * 1e3:.1f} ms per look-at]",
        flush=True,
    )


def look_at_track_figures(sk: erik.Skeleton) -> None:
    """The bundled look-at track (assets/targets/look_at.usda: the figure of eight of
    assets/build_assets.py, 8 s at 24 fps) through ``solve_sequence(look_at=…)``, against
    the old root-direction reading, both judged from the tip with this file's FK."""
    from erik.sequence import LookAtSpec

    t = np.arange(0, 8 * 24 + 1) / 24.0
    w = 2 * math.pi * t / 8.0
    pts = np.stack([0.35 * np.sin(w), 0.35 + 0.15 * np.sin(2 * w), 0.6 + 0.1 * np.cos(w)], axis=1)
    solver = erik.Solver(sk)
    for label, spec in (("true look-at", LookAtSpec(sk)), ("from the root", LookAtSpec(sk, from_root=True))):
        seq = solve_sequence(solver, pts, np.zeros(sk.n_joints), look_at=spec)
        seen = np.array([angle_deg(fk(sk, a)[2], p - fk(sk, a)[1]) for a, p in zip(seq.angles, pts, strict=True)])
        j = np.degrees(seq.jump_rad[1:])
        print(
            f"   lamp6  look_at.usda track ({len(pts)} frames), {label:>13}: seen from the tip max {seen.max():7.3f}° "
            f"mean {seen.mean():7.3f}°; jump max {j.max():5.2f}° p99 {np.percentile(j, 99):5.2f}°",
            flush=True,
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rigs", default="C,D,E,G,random", help="presets and/or 'random' (comma separated)")
    ap.add_argument("--seeds", type=int, default=3, help="tracks per rig")
    ap.add_argument("--frames", type=int, default=300, help="frames per track")
    ap.add_argument("--points", type=int, default=60, help="look-at points per rig (reachable, and as many random)")
    ap.add_argument("--look-at-rigs", type=int, default=3, help="random rigs for the look-at figures")
    ap.add_argument("--no-look-at", action="store_true")
    args = ap.parse_args()
    print(f"erik {erik.__version__}: random-walk tracks (0.5-1° per frame), solve_sequence vs cold solves")
    for name in args.rigs.split(","):
        name = name.strip()
        if name == "random":
            track_figures(name, lambda s: random_rig(np.random.default_rng(s)), args.seeds, args.frames)
        else:
            track_figures(name, lambda s, nm=name: erik.preset(nm), args.seeds, args.frames)
    if args.no_look_at:
        return
    from erik.io.usd import read_skeleton

    print("true look-at: points at 0.3-5 x the chain's length from the root (aim through the point, seen from the tip)")
    lamp = read_skeleton(REPO / "assets" / "skeletons" / "lamp6.usda")
    look_at_track_figures(lamp)
    look_at_figures("lamp6", lamp, args.points, 1)
    for s in range(args.look_at_rigs):
        look_at_figures(f"random{s}", random_rig(np.random.default_rng(s)), args.points, 10 + s)


if __name__ == "__main__":
    main()
