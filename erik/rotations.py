"""Rotations, in one place: scalar kernels on tuples and array forms on numpy arrays.

Quaternions are (w, x, y, z), unit length, Hamilton product, active rotations
(docs/conventions.md §1). Everything in erik that multiplies, rotates or converts
quaternions uses this module: the ERIK and classic kernels, the USD and CSV borders, the
evaluation's target clouds and the Blender add-on's rig mapping.

- **Scalar kernels** (``qmul``, ``qrot``, ``qaa`` …, ``v*`` for 3-vectors) take and return
  tuples of floats. Tuples (not small arrays) keep the kernels free of allocations under
  numba and fast as plain Python; they are compiled with ``@njit``.
- **Array forms** (``quat_multiply``, ``quat_rotate``, ``quat_from_axis_angle`` …) take
  numpy arrays whose last axis holds the components, broadcast over the leading axes,
  and use the same arithmetic in the same order as the scalar kernels (so a product gives
  the same bits either way).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import njit
from ._types import ArrayLike, FloatArray
from .errors import ParameterError

#: A quaternion (w, x, y, z) or a 3-vector as a tuple of floats (the scalar kernels' type).
Quat = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]

EPS = 1e-12


@njit
def qmul(a: Quat, b: Quat) -> Quat:
    """Hamilton product a·b."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


@njit
def qconj(q: Quat) -> Quat:
    """Conjugate (= inverse for unit quaternions)."""
    return (q[0], -q[1], -q[2], -q[3])


@njit
def qnormalize(q: Quat) -> Quat:
    """q / |q|; the identity for a (near-)zero quaternion."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if n < EPS:
        return (1.0, 0.0, 0.0, 0.0)
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


@njit
def qaa(axis: Vec3, angle: float) -> Quat:
    """QAA(v, α): rotation of ``angle`` [rad] about ``axis`` (normalised here)."""
    n = math.sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2])
    if n < EPS:
        return (1.0, 0.0, 0.0, 0.0)
    s = math.sin(0.5 * angle) / n
    return (math.cos(0.5 * angle), axis[0] * s, axis[1] * s, axis[2] * s)


@njit
def qrot(q: Quat, v: Vec3) -> Vec3:
    """RotVQ(v, Q): vector v rotated by unit quaternion q."""
    w, x, y, z = q
    # t = 2 (q_v × v); v' = v + w t + q_v × t
    tx = 2.0 * (y * v[2] - z * v[1])
    ty = 2.0 * (z * v[0] - x * v[2])
    tz = 2.0 * (x * v[1] - y * v[0])
    return (
        v[0] + w * tx + (y * tz - z * ty),
        v[1] + w * ty + (z * tx - x * tz),
        v[2] + w * tz + (x * ty - y * tx),
    )


@njit
def qdot(a: Quat, b: Quat) -> float:
    """4-vector dot product a·b."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]


@njit
def qdist(a: Quat, b: Quat) -> float:
    """Z(τ, ω) = min(|τ − ω|, |τ + ω|) / √2, in [0, 1] (docs/conventions.md §2)."""
    d0 = (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2 + (a[3] - b[3]) ** 2
    d1 = (a[0] + b[0]) ** 2 + (a[1] + b[1]) ** 2 + (a[2] + b[2]) ** 2 + (a[3] + b[3]) ** 2
    return math.sqrt(min(d0, d1)) / math.sqrt(2.0)


@njit
def qfrom_two_vectors(u: Vec3, v: Vec3) -> Quat:
    """VDiffAsQ(u, v): shortest rotation taking direction u to direction v."""
    nu = vnorm(u)
    nv = vnorm(v)
    if nu < EPS or nv < EPS:
        return (1.0, 0.0, 0.0, 0.0)
    a = vscale(u, 1.0 / nu)
    b = vscale(v, 1.0 / nv)
    d = vdot(a, b)
    if d < -1.0 + 1e-12:
        axis = vcross(a, (1.0, 0.0, 0.0))
        if vnorm(axis) < 1e-6:
            axis = vcross(a, (0.0, 1.0, 0.0))
        return qaa(axis, math.pi)
    c = vcross(a, b)
    return qnormalize((1.0 + d, c[0], c[1], c[2]))


@njit
def twist_angle(q: Quat, axis: Vec3) -> float:
    """Angle [rad] in [−π, π] of the twist of q about unit ``axis`` (swing-twist decomposition)."""
    p = q[1] * axis[0] + q[2] * axis[1] + q[3] * axis[2]
    w = q[0]
    if w < 0.0:  # q and −q are the same rotation: keep the angle in [−π, π]
        w = -w
        p = -p
    return 2.0 * math.atan2(p, w)


@njit
def vdot(a: Vec3, b: Vec3) -> float:
    """Dot product a·b."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit
def vcross(a: Vec3, b: Vec3) -> Vec3:
    """Cross product a × b."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit
def vnorm(a: Vec3) -> float:
    """Euclidean length |a|."""
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@njit
def vscale(a: Vec3, s: float) -> Vec3:
    """a · s."""
    return (a[0] * s, a[1] * s, a[2] * s)


@njit
def vproj_plane(x: Vec3, n: Vec3) -> Vec3:
    """proj_x n: projection of x onto the plane whose (unit) normal is n (docs/conventions.md §5)."""
    d = vdot(x, n)
    return (x[0] - d * n[0], x[1] - d * n[1], x[2] - d * n[2])


@njit
def vec_angle(v1: Vec3, v2: Vec3, r: Vec3) -> float:
    """VecAngle(v1, v2, r): signed angle [rad] from v1 to v2, positive about r (atan2)."""
    c = vcross(v1, v2)
    s = vnorm(c)
    ang = math.atan2(s, vdot(v1, v2))
    if vdot(r, c) < 0.0:
        ang = -ang
    return ang


@njit
def wrap_pi(a: float) -> float:
    """Wrap an angle into (−π, π]."""
    two_pi = 2.0 * math.pi
    a = a - two_pi * math.floor((a + math.pi) / two_pi)
    if a <= -math.pi:
        a += two_pi
    return a


@njit
def qfrom_array(arr: FloatArray, k: int) -> Quat:
    """Row k of an (n, 4) array as a quaternion tuple."""
    return (arr[k, 0], arr[k, 1], arr[k, 2], arr[k, 3])


@njit
def vfrom_array(arr: FloatArray, k: int) -> Vec3:
    """Row k of an (n, 3) array as a vector tuple."""
    return (arr[k, 0], arr[k, 1], arr[k, 2])


@njit
def qstore(arr: FloatArray, k: int, q: Quat) -> None:
    """Write quaternion q into row k of an (n, 4) array."""
    arr[k, 0] = q[0]
    arr[k, 1] = q[1]
    arr[k, 2] = q[2]
    arr[k, 3] = q[3]


# --- composed rotations ------------------------------------------------------------


def ypr_quaternion(yaw: float, pitch: float, roll: float) -> FloatArray:
    """Yaw-pitch-roll composition QAA(Ŷ, yaw) · QAA(X̂, pitch) · QAA(Ẑ, roll), shape (4,).

    Angles [rad]; the paper's evaluation sweeps targets this way (§4).
    """
    q = qmul(qmul(qaa((0.0, 1.0, 0.0), yaw), qaa((1.0, 0.0, 0.0), pitch)), qaa((0.0, 0.0, 1.0), roll))
    return np.array(q)


# --- array forms (numpy; components on the last axis, leading axes broadcast) -----------


def _components(q: ArrayLike, width: int, what: str) -> FloatArray:
    a = np.asarray(q, dtype=np.float64)
    if a.ndim == 0 or a.shape[-1] != width:
        raise ParameterError(f"{what}: the last axis must hold {width} components, got shape {a.shape}")
    return a


def quat_multiply(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Hamilton product a·b of quaternions, shapes (..., 4) broadcast → (..., 4)."""
    p = _components(a, 4, "quaternion a")
    q = _components(b, 4, "quaternion b")
    w1, x1, y1, z1 = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    w2, x2, y2, z2 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ],
        axis=-1,
    )


def quat_conjugate(q: ArrayLike) -> FloatArray:
    """Conjugate (= inverse of a unit quaternion), shape (..., 4)."""
    a = _components(q, 4, "quaternion")
    out = -a
    out[..., 0] = a[..., 0]
    return out


def quat_normalize(q: ArrayLike) -> FloatArray:
    """q / |q| along the last axis, shape (..., 4); rows of (near-)zero length become the identity."""
    a = _components(q, 4, "quaternion")
    n = np.linalg.norm(a, axis=-1, keepdims=True)
    small = n < EPS
    out = np.where(small, 0.0, a / np.where(small, 1.0, n))
    out[..., 0] = np.where(small[..., 0], 1.0, out[..., 0])
    return out


def quat_from_axis_angle(axis: ArrayLike, angle_rad: ArrayLike, *, unit_axis: bool = False) -> FloatArray:
    """QAA(axis, angle): rotations of ``angle_rad`` (...,) about ``axis`` (..., 3) → (..., 4).

    The axis is normalised here; a (near-)zero axis gives the identity, as ``qaa`` does.
    With ``unit_axis`` the axes are taken as already unit and used as they are
    (``(cos θ/2, sin θ/2 · axis)``; no division that could move the last bit).
    """
    ax = _components(axis, 3, "axis")
    half = 0.5 * np.asarray(angle_rad, dtype=np.float64)
    if unit_axis:
        shape = np.broadcast_shapes(half.shape, ax.shape[:-1])
        unit = np.empty(shape + (4,))
        unit[..., 0] = np.cos(half)
        unit[..., 1:] = np.sin(half)[..., None] * ax
        return unit
    n = np.linalg.norm(ax, axis=-1)
    small = n < EPS
    s = np.where(small, 0.0, np.sin(half) / np.where(small, 1.0, n))
    c = np.where(small, 1.0, np.cos(half))
    shape = np.broadcast_shapes(c.shape, ax.shape[:-1])
    out = np.empty(shape + (4,))
    out[..., 0] = c
    out[..., 1:] = s[..., None] * ax
    return out


def quat_rotate(q: ArrayLike, v: ArrayLike) -> FloatArray:
    """Vectors v (..., 3) rotated by unit quaternions q (..., 4) → (..., 3) (``qrot``'s formula)."""
    a = _components(q, 4, "quaternion")
    b = _components(v, 3, "vector")
    w, x, y, z = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    tx = 2.0 * (y * b[..., 2] - z * b[..., 1])
    ty = 2.0 * (z * b[..., 0] - x * b[..., 2])
    tz = 2.0 * (x * b[..., 1] - y * b[..., 0])
    return np.stack(
        [
            b[..., 0] + w * tx + (y * tz - z * ty),
            b[..., 1] + w * ty + (z * tx - x * tz),
            b[..., 2] + w * tz + (x * ty - y * tx),
        ],
        axis=-1,
    )


def quat_from_matrix(m: ArrayLike) -> FloatArray:
    """Unit quaternion (w ≥ 0), shape (4,), of a rotation matrix (3×3, or a 4×4's upper-left 3×3).

    Scale is removed column by column first (Blender bones and objects, USD transforms may
    be scaled).

    Raises:
        ParameterError: a zero-length column (zero scale), or not a 3×3 / 4×4 matrix.
    """
    r = np.array(m, dtype=np.float64)
    if r.ndim != 2 or r.shape[0] < 3 or r.shape[1] < 3:
        raise ParameterError(f"a rotation matrix must be 3×3 or 4×4, got shape {r.shape}")
    r = r[:3, :3]
    norms = np.linalg.norm(r, axis=0)
    if np.any(norms < 1e-12):
        raise ParameterError("a rotation matrix has a zero-length column (zero scale)")
    r = r / norms
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2
        q = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif r[1, 1] > r[2, 2]:
        s = math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2
        q = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
    else:
        s = math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2
        q = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    out = np.array(q)
    out /= np.linalg.norm(out)
    return out if out[0] >= 0 else -out


def quat_to_matrix(q: ArrayLike) -> FloatArray:
    """Rotation matrices of unit quaternions (..., 4) → (..., 3, 3), columns = rotated axes."""
    a = _components(q, 4, "quaternion")
    w, x, y, z = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
        ],
        axis=-2,
    )


def quat_distance(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Z(τ, ω) = min(|τ − ω|, |τ + ω|) / √2 of (..., 4) quaternions → (...,), in [0, 1] (``qdist``)."""
    p = _components(a, 4, "quaternion a")
    q = _components(b, 4, "quaternion b")
    d0 = np.sum((p - q) ** 2, axis=-1)
    d1 = np.sum((p + q) ** 2, axis=-1)
    out: FloatArray = np.sqrt(np.minimum(d0, d1)) / math.sqrt(2.0)
    return out


def quat_to_rotvec(q: ArrayLike) -> FloatArray:
    """Rotation vectors (unit axis × angle [rad], angle in [0, π]) of unit quaternions (..., 4) → (..., 3).

    q and −q give the same vector (the sign with w ≥ 0 is used); near the identity
    (|(x, y, z)| < 1e-15) the vector is 2 (x, y, z).
    """
    a = _components(q, 4, "quaternion")
    a = np.where(a[..., :1] >= 0, a, -a)
    v = a[..., 1:]
    s = np.sqrt(np.sum(v * v, axis=-1))
    small = (s < 1e-15)[..., None]
    angle = 2.0 * np.arctan2(s, a[..., 0])
    out: FloatArray = np.where(small, 2.0 * v, angle[..., None] * v / np.where(small, 1.0, s[..., None]))
    return out


def quat_slerp(a: ArrayLike, b: ArrayLike, u: float) -> FloatArray:
    """Spherical interpolation of unit quaternions a → b (shape (4,)) at ``u`` in [0, 1] (shorter arc).

    Nearly equal ends (a·b > 0.9995) are interpolated linearly and renormalised.
    """
    qa = np.asarray(a, dtype=np.float64)
    qb = np.asarray(b, dtype=np.float64)
    d = float(np.dot(qa, qb))
    if d < 0:
        qb, d = -qb, -d
    if d > 0.9995:
        q = qa + u * (qb - qa)
        out: FloatArray = q / np.linalg.norm(q)
        return out
    th = math.acos(min(1.0, d))
    s = math.sin(th)
    res: FloatArray = (math.sin((1 - u) * th) * qa + math.sin(u * th) * qb) / s
    return res
