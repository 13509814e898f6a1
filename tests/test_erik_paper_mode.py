"""posture_refinement=False is the paper's algorithm: the results recorded before issue 12.

tests/data/paper_snapshot.npz was made by tests/data/make_paper_snapshot.py with the code
of commit 6ec9143 (see that script), C-DH's entries again when its posture term began to
count the twister after its zero-length bender (docs/conventions.md §2; the error function
changed, not the algorithm); on 2026-12-24 it was made again on a new machine (see that
script). Batches must match bit for bit on the CPU and numba that made it (to 1e-8 elsewhere). Single solves
match wherever the old and the new target normalisation agree; where they did not (the
old ``solve`` divided by a 1-D ``np.linalg.norm``, ``solve_batch`` by ``norm(axis=1)``;
issue 12 item 4 makes both use ``erik.inputs.unit_rows``) the last bits may differ.
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np
import pytest

import erik
from erik.inputs import unit_rows

DATA = pathlib.Path(__file__).parent / "data"
sys.path.insert(0, str(DATA))
import make_paper_snapshot as snap  # noqa: E402

REF = np.load(DATA / "paper_snapshot.npz")
PAPER = erik.Hyperparameters(posture_refinement=False)
#: Bit for bit on the CPU, features and numba that made the snapshot; numba compiles for the host CPU,
#: whose FMA and vector instructions change last bits (6ec9143's own code differed from a
#: snapshot made on another machine by up to 6.6e-10 rad), so elsewhere to 1e-8 with the
#: same iteration counts (make_paper_snapshot.machine).
EXACT = all(k in REF.files and str(REF[k]) == str(v) for k, v in snap.machine().items())


def _same(ref, got, tol=1e-8):
    ref, got = np.asarray(ref), np.asarray(got)
    if EXACT:
        return np.array_equal(ref, got)
    return ref.shape == got.shape and bool(np.all(np.abs(ref - got) <= tol))


@pytest.mark.parametrize("index, name", list(enumerate(snap.rigs())))
def test_paper_mode_matches_the_snapshot(index, name):
    sk = snap.rigs()[name]
    P, T = snap.samples(sk, 100 + index)
    s = erik.Solver(sk, PAPER)
    b = s.solve_batch(P, T)
    assert _same(REF[f"{name}/angles"], b.angles)
    assert _same(REF[f"{name}/errors"], np.stack([b.error, b.orientation_error, b.posture_error], axis=-1))
    assert np.array_equal(REF[f"{name}/iterations"], b.iterations)
    same = 0
    for j in range(8):
        if not np.array_equal(T[j] / np.linalg.norm(T[j]), unit_rows(T[j : j + 1])[0]):
            continue
        same += 1
        r = s.solve(T[j], P[j], previous=np.clip(P[(j + 1) % 16], sk.lower, sk.upper))
        assert _same(REF[f"{name}/previous"][j], np.concatenate([r.angles, [r.error, r.iterations]]))
    assert same >= 5
