"""Every solver reports the literal orientation error and the half-turn flag (issue 14 item 3).

Checked with maths written here: Ω_EE from Rodrigues matrices of the joint rotations,
Z(τ, ω) = min(|τ − ω|, |τ + ω|)/√2, and the half-turned end-point QAA(Ω·aim, π)·Ω.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import erik
from erik import registry


def _matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    a = axis / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def _quat(m: np.ndarray) -> np.ndarray:
    w = math.sqrt(max(0.0, 1 + m[0, 0] + m[1, 1] + m[2, 2])) / 2
    if w > 1e-6:
        f = 4 * w
        return np.array([w, (m[2, 1] - m[1, 2]) / f, (m[0, 2] - m[2, 0]) / f, (m[1, 0] - m[0, 1]) / f])
    i = int(np.argmax(np.diag(m)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = math.sqrt(max(0.0, 1 + m[i, i] - m[j, j] - m[k, k])) * 2
    q = np.zeros(4)
    q[0] = (m[k, j] - m[j, k]) / s
    q[1 + i] = s / 4
    q[1 + j] = (m[j, i] + m[i, j]) / s
    q[1 + k] = (m[k, i] + m[i, k]) / s
    return q


def _z(a: np.ndarray, b: np.ndarray) -> float:
    return min(np.linalg.norm(a - b), np.linalg.norm(a + b)) / math.sqrt(2)


def _expected(sk: erik.Skeleton, angles: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    """(literal Z, Z of the half-turned end-point)."""
    r = np.eye(3)
    for k in range(sk.n_joints):
        r = r @ _matrix(sk.axes[k], angles[k])
    om = _quat(r)
    aim = sk.segments[-1] / np.linalg.norm(sk.segments[-1])
    half = _quat(_matrix(r @ aim, math.pi) @ r)
    return _z(target, om), _z(target, half)


@pytest.mark.parametrize("name", ["erik", "dls400", "ccd", "fabrik"])
@pytest.mark.parametrize("symmetric", [True, False])
def test_literal_error_and_half_turn_of_every_solver(name, symmetric):
    sk = erik.preset("C")
    solver = registry.get(name, sk, erik.Hyperparameters(symmetric_endpoint=symmetric))
    rng = np.random.default_rng(3)
    postures = rng.uniform(sk.lower, sk.upper, (4, sk.n_joints))
    targets = rng.normal(size=(5, 4))
    targets /= np.linalg.norm(targets, axis=1, keepdims=True)
    b = solver.solve_batch(postures, targets)
    for i in range(len(postures)):
        for j in range(len(targets)):
            lit, half = _expected(sk, b.angles[i, j], targets[j])
            assert b.literal_orientation_error[i, j] == pytest.approx(lit, abs=1e-9)
            if symmetric and abs(half - lit) > 1e-9:  # a tie may go either way
                assert bool(b.half_turn_used[i, j]) == (half < lit)
                assert b.orientation_error[i, j] == pytest.approx(min(lit, half), abs=1e-9)
            if not symmetric:
                assert not b.half_turn_used[i, j]
                assert b.orientation_error[i, j] == pytest.approx(lit, abs=1e-9)
    one = solver.solve(targets[0], postures[0])
    lit, _ = _expected(sk, one.angles, targets[0])
    assert one.literal_orientation_error == pytest.approx(lit, abs=1e-9)
