"""ERIK beside two peer IK libraries (mink, roboticstoolbox) on the same samples, scored alike.

The peers need numpy ≥ 2 and erik's environment pins numpy < 2 (bpy), so the run has
three steps in two environments; ``make bench-peers`` does all three::

    .venv/bin/python benchmarks/peer_ik.py erik --samples 200 --out runs/peers.npz
    .venv-peers/bin/python benchmarks/peer_ik.py peers --data runs/peers.npz
    .venv-peers/bin/python benchmarks/peer_ik.py report --data runs/peers.npz

``.venv-peers`` holds only numpy, mink (with mujoco) and roboticstoolbox-python
(``make peers-venv``); it never imports erik.

**Samples.** Skeleton C (its axes, segments and limits are stored in the data file),
uniform random postures in the limits with the end twisters at 0, × uniform random unit
quaternions (``oracle.uniform_preset_samples``, seeded), one target per posture.

**Scoring.** Every library's answer is scored by ``benchmarks/oracle.py``'s own FK and
error maths (written apart from erik's): the paper's combined error (Eq. 19, w_o = 1,
w_p = 0.2, α = 1.2) with the *literal* orientation error (symmetric end-point off: the
end-point's roll about its aim counts), and whether every angle is inside the limits.

**How each is called** (as a user calls it; one target orientation, the posture as the
start / the posture to keep):

- erik: ``Solver(C, Hyperparameters(symmetric_endpoint=False)).solve(target, posture)``,
  defaults otherwise (posture refinement on).
- mink: a MuJoCo model of the chain (hinge joints, ``range`` = limits), a ``FrameTask``
  on the end-point site with orientation cost 1 and position cost 0, a ``PostureTask``
  toward the posture (cost 0.05), ``ConfigurationLimit``; ``solve_ik`` (daqp) from the
  posture, integrated with dt = 1 for up to 200 steps or until the orientation error is
  below 1e-6 rad.
- roboticstoolbox: the chain as an ``ETS`` (``qlim`` = limits), ``ik_LM`` with the
  orientation-only mask ``[0, 0, 0, 1, 1, 1]``, ``q0`` = the posture, its defaults
  otherwise (30 iterations, up to 100 searches from random restarts when the first fails).

Times are per call, as above, one thread, medians over the samples (first call of each
library excluded as warm-up); they include each library's own Python overhead.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import time
from types import SimpleNamespace
from typing import Any

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import oracle  # noqa: E402  (benchmarks/oracle.py: its own FK and error maths, no erik import)

W_P = 0.2
ALPHA = 1.2


def _erik(args: argparse.Namespace) -> int:
    import erik
    from erik.hyperparameters import Hyperparameters

    sk = erik.preset(args.skeleton)
    rng = np.random.default_rng(args.seed)
    samples = oracle.uniform_preset_samples(sk, args.samples, rng)
    postures = np.array([p for p, _ in samples])
    targets = np.array([t for _, t in samples])
    solver = erik.Solver(sk, Hyperparameters(symmetric_endpoint=False))
    solver.solve(targets[0], postures[0])  # warm-up (compiles on a cold cache)
    angles = np.empty_like(postures)
    times = np.empty(len(samples))
    for i in range(len(samples)):
        t0 = time.perf_counter()
        r = solver.solve(targets[i], postures[i])
        times[i] = time.perf_counter() - t0
        angles[i] = r.angles
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez(
        out,
        skeleton=np.array(args.skeleton),
        axes=np.array(sk.axes),
        segments=np.array(sk.segments),
        lower=np.array(sk.lower),
        upper=np.array(sk.upper),
        postures=postures,
        targets=targets,
        seed=np.array(args.seed),
        angles_erik=angles,
        seconds_erik=times,
    )
    print(f"erik: {len(samples)} samples of {args.skeleton} solved; wrote {out}")
    return 0


def _mjcf(axes: np.ndarray, segs: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> str:
    """A MuJoCo model of the chain: body k at σ_{k-1} in body k−1, hinge about RA_k (rest frames coincide)."""
    n = len(axes)
    body = '<site name="tip" pos="{} {} {}"/>'.format(*segs[n - 1])
    for k in range(n - 1, -1, -1):
        pos = segs[k - 1] if k else np.zeros(3)
        joint = '<joint name="j{}" type="hinge" axis="{} {} {}" range="{} {}" limited="true"/>'.format(
            k, *axes[k], lower[k], upper[k]
        )
        geom = '<geom type="sphere" size="0.01" mass="0.1"/>'
        body = '<body name="b{}" pos="{} {} {}">{}{}{}</body>'.format(k, *pos, joint, geom, body)
    return f'<mujoco><compiler angle="radian"/><worldbody>{body}</worldbody></mujoco>'


def _ets(axes: np.ndarray, segs: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> Any:
    from roboticstoolbox import ET
    from spatialmath import SE3

    ets = None
    for k in range(len(axes)):
        a = axes[k]
        lim = [float(lower[k]), float(upper[k])]
        i = int(np.argmax(np.abs(a)))
        if abs(abs(a[i]) - 1.0) < 1e-12:
            mk = (ET.Rx, ET.Ry, ET.Rz)[i]
            part = mk(qlim=lim, flip=bool(a[i] < 0), jindex=k)
        else:  # rotate Z onto the axis, turn about Z, rotate back
            z = np.array([0.0, 0.0, 1.0])
            v = np.cross(z, a)
            s, c = np.linalg.norm(v), float(np.dot(z, a))
            vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
            r = np.eye(3) + vx + vx @ vx * ((1 - c) / (s * s))
            part = ET.SE3(SE3.Rt(r, np.zeros(3))) * ET.Rz(qlim=lim, jindex=k) * ET.SE3(SE3.Rt(r.T, np.zeros(3)))
        part = part * ET.SE3(SE3.Trans(*segs[k]))
        ets = part if ets is None else ets * part
    return ets


def _peers(args: argparse.Namespace) -> int:
    import mink
    import mujoco
    from spatialmath import SE3, UnitQuaternion

    d = dict(np.load(args.data))
    axes, segs, lower, upper = d["axes"], d["segments"], d["lower"], d["upper"]
    P, T = d["postures"], d["targets"]
    model = mujoco.MjModel.from_xml_string(_mjcf(axes, segs, lower, upper))
    conf = mink.Configuration(model)
    frame = mink.FrameTask("tip", "site", position_cost=0.0, orientation_cost=1.0, lm_damping=1e-6)
    keep = mink.PostureTask(model, cost=0.05)
    limits = [mink.ConfigurationLimit(model)]
    ets = _ets(axes, segs, lower, upper)

    def solve_mink(target: np.ndarray, posture: np.ndarray) -> np.ndarray:
        conf.update(posture.copy())
        frame.set_target(mink.SE3.from_rotation_and_translation(mink.SO3(target), np.zeros(3)))
        keep.set_target(posture.copy())
        for _ in range(200):
            vel = mink.solve_ik(conf, [frame, keep], 1.0, "daqp", damping=1e-6, limits=limits)
            conf.integrate_inplace(vel, 1.0)
            if np.linalg.norm(frame.compute_error(conf)[3:]) < 1e-6:
                break
        return np.clip(conf.q.copy(), lower, upper)

    def solve_rtb(target: np.ndarray, posture: np.ndarray) -> np.ndarray:
        tep = SE3.Rt(UnitQuaternion(target).R, np.zeros(3))
        sol = ets.ik_LM(tep, q0=posture, mask=[0, 0, 0, 1, 1, 1], joint_limits=True)
        return np.asarray(sol.q, dtype=np.float64)

    # each library's model of the chain against the oracle's FK, on random angles in the limits
    rng = np.random.default_rng(1)
    data = mujoco.MjData(model)
    worst = {"mink": 0.0, "rtb": 0.0}
    for _ in range(50):
        q = rng.uniform(lower, upper)
        pos = np.zeros((len(q) + 1, 3))
        ref = np.array(oracle.chain(q, axes, segs, pos))
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        got = {"mink": np.empty(4), "rtb": UnitQuaternion(ets.fkine(q).R).vec}
        mujoco.mju_mat2Quat(got["mink"], data.site("tip").xmat)
        for name, g in got.items():
            worst[name] = max(worst[name], float(min(np.abs(g - ref).max(), np.abs(g + ref).max())))
    print(
        "FK check vs the oracle's chain (50 random postures, max |Δq| of the end-point quaternion): "
        + ", ".join(f"{k} {v:.1e}" for k, v in worst.items())
    )

    for name, fn in (("mink", solve_mink), ("rtb", solve_rtb)):
        fn(T[0], P[0])  # warm-up
        angles = np.empty_like(P)
        secs = np.empty(len(P))
        for i in range(len(P)):
            t0 = time.perf_counter()
            angles[i] = fn(T[i], P[i])
            secs[i] = time.perf_counter() - t0
        d[f"angles_{name}"] = angles
        d[f"seconds_{name}"] = secs
        print(f"{name}: {len(P)} samples solved")
    np.savez(args.data, **d)
    return 0


def _report(args: argparse.Namespace) -> int:
    d = dict(np.load(args.data))
    sk = SimpleNamespace(axes=d["axes"], segments=d["segments"], lower=d["lower"], upper=d["upper"])
    judge = oracle.Oracle(sk, posture_weight=W_P, alpha=ALPHA, symmetric=False)
    P, T = d["postures"], d["targets"]
    print(
        f"skeleton {d['skeleton']}, {len(P)} samples (uniform postures, end twisters at 0, × uniform unit "
        f"quaternions, seed {int(d['seed'])}); scored by benchmarks/oracle.py's own maths: combined = "
        f"literal orientation + {W_P} · posture (α = {ALPHA}); per call as a user calls it, one thread"
    )
    print(f"{'library':<8} {'combined':>9} {'orient.':>9} {'posture':>9} {'≤0.04':>7} {'in lim.':>8} {'median µs':>10}")
    for name in ("erik", "mink", "rtb"):
        if f"angles_{name}" not in d:
            print(f"{name:<8} (not run)")
            continue
        A = d[f"angles_{name}"]
        sc = np.array([judge.score(A[i], P[i], T[i]) for i in range(len(P))])
        inside = np.all((A >= d["lower"] - 1e-9) & (A <= d["upper"] + 1e-9), axis=1)
        med = 1e6 * float(np.median(d[f"seconds_{name}"]))
        print(
            f"{name:<8} {sc[:, 0].mean():9.5f} {sc[:, 1].mean():9.5f} {sc[:, 2].mean():9.5f} "
            f"{100 * np.mean(sc[:, 0] <= 0.04):6.1f}% {100 * inside.mean():7.1f}% {med:10.1f}"
        )
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="step", required=True)
    e = sub.add_parser("erik", help="draw the samples and solve them with erik (erik's venv)")
    e.add_argument("--skeleton", default="C")
    e.add_argument("--samples", type=int, default=200)
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--out", default="runs/peers.npz")
    p = sub.add_parser("peers", help="solve the same samples with mink and roboticstoolbox (.venv-peers)")
    p.add_argument("--data", default="runs/peers.npz")
    r = sub.add_parser("report", help="score every library's answers with the oracle's maths and print")
    r.add_argument("--data", default="runs/peers.npz")
    args = ap.parse_args(argv)
    return {"erik": _erik, "peers": _peers, "report": _report}[args.step](args)


if __name__ == "__main__":
    sys.exit(main())
