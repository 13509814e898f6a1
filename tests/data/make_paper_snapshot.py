"""Make tests/data/paper_snapshot.npz: ERIK's results before posture refinement existed.

Recorded with the code of commit 6ec9143 (before issue 12: no posture_refinement, no
rescue), so that tests/test_erik_paper_mode.py can check that
``Hyperparameters(posture_refinement=False, rescue=False)`` (the paper's algorithm)
still gives those results bit for bit. Run from the repository root:

    .venv/bin/python tests/data/make_paper_snapshot.py

C-DH's entries were made again on 2026-12-15 with ``--only C-DH`` (the current code,
``posture_refinement=False``), when the posture term began to count the twister after a
zero-length bender (docs/conventions.md §2): C-DH's joint 3 has a zero-length segment, and
its bend now counts in joint 4's segment. Every other entry is 6ec9143's.

On 2026-12-24 the machine changed (an AMD Zen 5, ``znver5``, numba 0.68.1), and the old
snapshot no longer matched bit for bit: the code of 6ec9143 itself differed from it by up
to 6.6e-10 rad (numba compiled for the host CPU). erik now compiles for x86-64-v3 on every
host that has it (``erik._jit.PORTABLE_CPU``). So the whole file was made again with
6ec9143's code compiled for that level (``NUMBA_CPU_NAME=x86-64-v3 NUMBA_CPU_FEATURES=
PYTHONPATH=<a worktree of 6ec9143>``, this script), then ``--only C-DH`` with the current
code, and it records the CPU, its features and numba (``machine``).

Samples: every preset, 16 postures (uniform in 1.3 × the limits, so some lie outside)
× 16 unit quaternions (seeded), through ``solve_batch``; and 8 single solves with a
``previous`` solution. Also two non-preset chains (tilted axes, symmetric limits).
"""

from __future__ import annotations

import pathlib

import numpy as np

import erik

HERE = pathlib.Path(__file__).parent


def rigs() -> dict[str, erik.Skeleton]:
    out = {name: erik.preset(name) for name in erik.presets.PRESET_NAMES}
    rng = np.random.default_rng(12)
    for r in range(2):
        n = 4 + r
        joints = []
        for k in range(n):
            ax = rng.normal(size=3)
            seg = rng.normal(size=3) * (0.0 if k == 1 else 1.0)
            lim = float(rng.uniform(0.5, 3.0))
            joints.append(erik.Joint(f"j{k}", ax, seg, -lim, lim))
        out[f"tilted{r}"] = erik.Skeleton(tuple(joints), name=f"tilted{r}")
    return out


def samples(sk: erik.Skeleton, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    P = rng.uniform(1.3 * sk.lower, 1.3 * sk.upper, size=(16, sk.n_joints))
    T = rng.normal(size=(16, 4))
    T /= np.linalg.norm(T, axis=1, keepdims=True)
    return P, T


def collect(hp: erik.Hyperparameters | None = None, only: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for i, (name, sk) in enumerate(rigs().items()):
        if only and name not in only:
            continue
        P, T = samples(sk, 100 + i)
        s = erik.Solver(sk, hp)
        b = s.solve_batch(P, T)
        out[f"{name}/angles"] = np.asarray(b.angles)
        out[f"{name}/errors"] = np.stack([b.error, b.orientation_error, b.posture_error], axis=-1)
        out[f"{name}/iterations"] = np.asarray(b.iterations)
        prev = []
        for j in range(8):
            r = s.solve(T[j], P[j], previous=np.clip(P[(j + 1) % 16], sk.lower, sk.upper))
            prev.append(np.concatenate([r.angles, [r.error, r.iterations]]))
        out[f"{name}/previous"] = np.array(prev)
    return out


def machine() -> dict[str, np.ndarray]:
    """What the bits were made for: the CPU and the features numba compiled for (erik's
    ``PORTABLE_CPU``, x86-64-v3 with its own features, on a host that has it, else the
    host's; FMA and vector instructions change the last bits) and numba's version.
    tests/test_erik_paper_mode.py compares bit for bit when all are the same, and to 1e-8
    elsewhere."""
    import llvmlite.binding as llvm
    import numba

    cpu = numba.config.CPU_NAME or llvm.get_host_cpu_name()
    features = numba.config.CPU_FEATURES
    if features is None:
        features = llvm.get_host_cpu_features().flatten()
    return {
        "meta/cpu": np.array(cpu),
        "meta/features": np.array(features),
        "meta/numba": np.array(numba.__version__),
    }


if __name__ == "__main__":
    import sys

    if sys.argv[1:2] == ["--only"]:  # re-make some rigs' entries, keep the others as they are
        names = tuple(sys.argv[2:])
        kept = dict(np.load(HERE / "paper_snapshot.npz"))
        if any(str(kept.get(k, "")) != str(v) for k, v in machine().items()):
            sys.exit("the snapshot was made on another CPU or numba: make it whole again (no --only)")
        kept.update(collect(erik.Hyperparameters(posture_refinement=False), only=names))
        np.savez_compressed(HERE / "paper_snapshot.npz", **kept)
    else:
        np.savez_compressed(HERE / "paper_snapshot.npz", **collect(), **machine())
    print("wrote", HERE / "paper_snapshot.npz")
