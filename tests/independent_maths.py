"""Quaternion and forward-kinematics maths for the tests, written apart from erik.

The tests judge erik's solvers with these (numpy only, nothing imported from erik):
Hamilton products, ``QAA(axis, θ) = (cos θ/2, sin θ/2 · axis)``, rotation of a vector,
and the chain of docs/conventions.md §1: ``Ω_k = Ω_{k-1} · QAA(RA_k, θ_k)``,
``ρ_{k+1} = ρ_k + Ω_k σ_k``. Quaternions are (w, x, y, z).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def qmul(a: Any, b: Any) -> np.ndarray:
    """The Hamilton product a · b, shape (4,)."""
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


def qaa(axis: Any, angle: float) -> np.ndarray:
    """QAA(axis, angle) [rad] of any non-zero axis, shape (4,)."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])


def rot(q: Any, v: Any) -> np.ndarray:
    """v (3,) rotated by the unit quaternion q: its rotation matrix written out."""
    w, x, y, z = q
    m = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    return m @ np.asarray(v, float)


def rotate(q: Any, v: Any) -> np.ndarray:
    """v (3,) rotated by the unit quaternion q as the product q · (0, v) · q*."""
    return qmul(qmul(q, np.r_[0.0, v]), np.asarray(q) * np.array([1, -1, -1, -1]))[1:]


def fk(sk: Any, th: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(Ω_{N-1} (4,), joint positions ρ_0 … ρ_N (n + 1, 3))`` of a skeleton's axes and segments."""
    q = np.array([1.0, 0, 0, 0])
    pts = [np.zeros(3)]
    for k in range(sk.n_joints):
        a = np.asarray(sk.axes[k]) / np.linalg.norm(sk.axes[k])
        q = qmul(q, np.r_[math.cos(th[k] / 2), math.sin(th[k] / 2) * a])
        pts.append(pts[-1] + rotate(q, sk.segments[k]))
    return q, np.array(pts)


def end_orientation(sk: Any, angles: Any) -> np.ndarray:
    """Ω_{N-1} = Π_k QAA(RA_k, θ_k), shape (4,)."""
    q = np.array([1.0, 0.0, 0.0, 0.0])
    for k in range(sk.n_joints):
        q = qmul(q, qaa(sk.axes[k], angles[k]))
    return q
