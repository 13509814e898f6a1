"""The batch entry points of ERIK: many solves spread over numba's threads.

``erik_solve_many`` solves ``count`` independent (posture, target) pairs, each with its
own ``Scratch``; ``erik.solver.Solver.solve_batch`` (every posture × every target) and
``Solver.solve_pairs`` (one target per posture) both call it, so a batch is a loop of
``erik._erik_pipeline.erik_solve`` bit for bit. Data layout: ``erik._erik_base``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._clock import now
from ._erik_base import ST_HALF_TURN, ST_LITERAL, Chain, Lut, make_scratch
from ._erik_pipeline import erik_solve
from ._jit import njit, prange
from ._types import FloatArray, IntArray
from .hyperparameters import KernelParams


class Many(NamedTuple):
    """Inputs and outputs of ``erik_solve_many`` for ``count`` solves.

    Inputs: ``postures`` (P, n) [rad], ``targets`` (T, 4) unit (w, x, y, z); solve i
    takes posture ``i // T`` and target ``i % T`` when ``grid`` is 1 (every posture ×
    every target, count = P·T), posture i and target i otherwise (count = P = T).
    Outputs, one row per solve: ``angles`` (count, n) [rad], ``errors`` (count, 5)
    [combined, orientation, posture, literal orientation (no §3.9 half-turn), 1.0 when
    the half-turn was used], ``iterations`` and ``codes`` (count,) int64,
    ``seconds`` (count,) measured inside the kernel.
    """

    postures: FloatArray
    targets: FloatArray
    grid: int
    angles: FloatArray
    errors: FloatArray
    iterations: IntArray
    codes: IntArray
    seconds: FloatArray


@njit
def _solve_one(chain: Chain, lut: Lut, prm: KernelParams, io: Many, idx: int) -> None:
    """Solve ``idx`` of ``io`` with its own ``Scratch``; writes its row of the outputs."""
    n = io.angles.shape[1]
    nt = io.targets.shape[0]
    i = j = np.int64(idx)  # prange may hand an unsigned index; keep the division integral
    if io.grid == 1:
        i = j // nt
        j = j - i * nt
    t0 = now()
    s = make_scratch(n)
    s.posture[:] = io.postures[i]
    s.target[:] = io.targets[j]
    code = erik_solve(chain, lut, prm, s, False)
    io.seconds[idx] = now() - t0
    io.angles[idx] = s.best
    io.errors[idx, 0] = s.state[0]
    io.errors[idx, 1] = s.state[1]
    io.errors[idx, 2] = s.state[2]
    io.errors[idx, 3] = s.state[ST_LITERAL]
    io.errors[idx, 4] = s.state[ST_HALF_TURN]
    io.iterations[idx] = int(s.state[3])
    io.codes[idx] = code


@njit(parallel=True)
def erik_solve_many(chain: Chain, lut: Lut, prm: KernelParams, io: Many) -> None:
    """Every solve of ``io`` (``Many``), spread over numba's threads (prange)."""
    for idx in prange(io.angles.shape[0]):
        _solve_one(chain, lut, prm, io, idx)
