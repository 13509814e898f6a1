"""Target sets: T named end-point orientations, or points to look at kept as points.

A ``TargetSet`` holds T named unit quaternions (w, x, y, z) and, for tracks over time,
their times [s] (docs/usd.md, "Target sets"). A set read from points to look at also
keeps the points themselves (``points``, optional ``up`` directions): the true look-at
(``erik.look_at.solve_look_at``, docs/motion.md) needs the skeleton and the solve to
turn a point into an orientation, so the points stay points until then (issue 14 item 4).
For the callers that take orientations only, ``wxyz`` still holds the old reading: the
direction from the chain's base (the origin), the roll changing least from the previous
target (the shortest rotation that carries the previous aim onto the new one). numpy
only: no file format here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._types import ArrayLike, FloatArray
from ..errors import TargetError
from ..rotations import Quat, Vec3, qfrom_two_vectors, qmul, qnormalize, qrot, quat_slerp

#: Default pointing axis of the end-point (the presets aim along +Y).
Y_AXIS = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True, eq=False)
class TargetSet:
    """T named targets: orientations, or points to look at (with their root-direction orientations).

    Attributes:
        names: Target names, length T (unique).
        wxyz: Unit quaternions (w, x, y, z), shape (T, 4). For points: the orientation
            aiming along the root → point direction (``look_at_orientations``), the old
            meaning, kept for callers that take orientations only.
        times_s: Time of each target [s], shape (T,), or None for an unordered set.
        source: Where the set came from (a path or a description).
        points: The points to look at, shape (T, 3) [skeleton length unit, skeleton's
            space], or None for an orientation set.
        up: Up directions, shape (T, 3) (unit, in the points' space), one per point, or
            None (roll free); only with ``points``.
    """

    names: tuple[str, ...]
    wxyz: FloatArray
    times_s: FloatArray | None = None
    source: str = ""
    points: FloatArray | None = None
    up: FloatArray | None = None

    def __post_init__(self) -> None:
        q = np.array(self.wxyz, dtype=np.float64)
        if q.ndim != 2 or q.shape[1] != 4:
            raise TargetError(f"{self.source or 'targets'}: expected shape (T, 4) of (w, x, y, z), got {q.shape}")
        bad = ~np.isfinite(q).all(axis=1)
        if bad.any():
            raise TargetError(f"{self.source or 'targets'}: target {int(np.argmax(bad))} is NaN or infinite")
        q /= np.linalg.norm(q, axis=1)[:, None]
        q.flags.writeable = False
        object.__setattr__(self, "wxyz", q)
        names = tuple(str(s) for s in self.names)
        if len(names) != len(q):
            raise TargetError(f"{self.source or 'targets'}: {len(q)} targets but {len(names)} names")
        dup = sorted({s for s in names if names.count(s) > 1})
        if dup:
            raise TargetError(f"{self.source or 'targets'}: target names repeat: {dup[:5]}")
        object.__setattr__(self, "names", names)
        if self.times_s is not None:
            t = np.array(self.times_s, dtype=np.float64).reshape(-1)
            if t.shape != (len(q),) or not np.all(np.isfinite(t)):
                raise TargetError(f"{self.source or 'targets'}: need {len(q)} finite times")
            if np.any(np.diff(t) <= 0):
                raise TargetError(f"{self.source or 'targets'}: times must increase strictly")
            t.flags.writeable = False
            object.__setattr__(self, "times_s", t)
        where = self.source or "targets"
        if self.points is not None:
            pts = np.array(self.points, dtype=np.float64)
            if pts.shape != (len(q), 3) or not np.isfinite(pts).all():
                raise TargetError(f"{where}: points must be {len(q)} finite (x, y, z) rows, got shape {pts.shape}")
            pts.flags.writeable = False
            object.__setattr__(self, "points", pts)
        if self.up is not None:
            if self.points is None:
                raise TargetError(f"{where}: up directions need points to look at")
            up = np.array(self.up, dtype=np.float64)
            if up.shape != (len(q), 3) or not np.isfinite(up).all():
                raise TargetError(f"{where}: up must be {len(q)} finite (x, y, z) rows, got shape {up.shape}")
            un = np.linalg.norm(up, axis=1)
            if (un < 1e-12).any():
                raise TargetError(f"{where}: up direction of target {int(np.argmax(un < 1e-12))} is zero")
            up = up / un[:, None]
            up.flags.writeable = False
            object.__setattr__(self, "up", up)

    @classmethod
    def from_points(
        cls,
        names: tuple[str, ...] | list[str],
        points: ArrayLike,
        times_s: ArrayLike | None = None,
        source: str = "",
        *,
        up: ArrayLike | None = None,
        aim: ArrayLike = Y_AXIS,
    ) -> TargetSet:
        """A set of points to look at, shape (T, 3), with optional up directions (T, 3).

        ``wxyz`` is filled with the root-direction orientations (``look_at_orientations``
        with ``aim``) for callers that take orientations only.
        """
        pts = np.asarray(points, dtype=np.float64)
        try:
            q = look_at_orientations(pts, aim=aim)
        except TargetError as exc:
            raise TargetError(f"{source or 'targets'}: {exc}") from None
        ups = None if up is None else np.asarray(up, dtype=np.float64)
        return cls(tuple(names), q, None if times_s is None else np.asarray(times_s), source, pts, ups)

    @property
    def kind(self) -> str:
        """``"points"`` (points to look at) or ``"orientations"``."""
        return "orientations" if self.points is None else "points"

    def point_at(self, t_s: float) -> FloatArray:
        """The point to look at, shape (3,), at time ``t_s`` [s]: linear between samples, held before/after."""
        if self.points is None:
            raise TargetError(f"{self.source or 'targets'}: holds orientations, not points to look at")
        return self._lerp(self.points, t_s)

    def up_at(self, t_s: float) -> FloatArray | None:
        """The up direction (unit, shape (3,)) at time ``t_s`` [s], or None when the set has none."""
        if self.up is None:
            return None
        u = self._lerp(self.up, t_s)
        out: FloatArray = u / np.linalg.norm(u)
        return out

    def _lerp(self, rows: FloatArray, t_s: float) -> FloatArray:
        if self.times_s is None:
            raise TargetError(f"{self.source or 'targets'}: has no times (a set, not a track)")
        t = self.times_s
        out: FloatArray = np.array([np.interp(t_s, t, rows[:, k]) for k in range(rows.shape[1])])
        return out

    def __len__(self) -> int:
        return len(self.names)

    def at(self, t_s: float) -> FloatArray:
        """Orientation (w, x, y, z), shape (4,), at time ``t_s`` [s]: slerp between samples, held before/after."""
        if self.times_s is None:
            raise TargetError(f"{self.source or 'targets'}: has no times (a set, not a track)")
        t = self.times_s
        if t_s <= t[0] or t_s >= t[-1]:
            end: FloatArray = self.wxyz[0 if t_s <= t[0] else -1].copy()
            return end
        i = int(np.searchsorted(t, t_s, side="right")) - 1
        u = (t_s - t[i]) / (t[i + 1] - t[i])
        return quat_slerp(self.wxyz[i], self.wxyz[i + 1], u)


#: The former name of ``erik.rotations.quat_slerp`` (kept for ``erik.io.targets.slerp``).
slerp = quat_slerp


def look_at_orientations(
    points: ArrayLike, base: ArrayLike = (0.0, 0.0, 0.0), aim: ArrayLike = Y_AXIS, initial: ArrayLike | None = None
) -> FloatArray:
    """Orientations whose ``aim`` axis points from ``base`` at each point, roll least-changing.

    Args:
        points: Points to look at, shape (T, 3) [skeleton length unit].
        base: The chain's base, shape (3,) (the root joint's position, the origin).
        aim: The end-point's pointing axis in its own frame, shape (3,) (+Y for presets).
        initial: Orientation (w, x, y, z) the first target's roll is measured from
            (default identity: the shortest rotation from ``aim`` to the first direction).
    Returns:
        Unit quaternions (w, x, y, z), shape (T, 4). Target i is the shortest rotation
        carrying target i-1's aim onto direction i, applied to target i-1 (so the roll
        about the aim changes as little as possible from one target to the next).
    Raises:
        TargetError: a point coincides with the base, or is not finite.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise TargetError(f"points to look at: expected shape (T, 3), got {p.shape}")
    d = p - np.asarray(base, dtype=np.float64)
    bad = ~np.isfinite(d).all(axis=1)
    if bad.any():
        raise TargetError(f"point {int(np.argmax(bad))} to look at is NaN or infinite")
    L = np.linalg.norm(d, axis=1)
    if np.any(L < 1e-12):
        raise TargetError(f"point {int(np.argmax(L < 1e-12))} to look at coincides with the chain's base")
    av = np.asarray(aim, dtype=np.float64) / np.linalg.norm(aim)
    a: Vec3 = (float(av[0]), float(av[1]), float(av[2]))
    q: Quat = (1.0, 0.0, 0.0, 0.0)
    if initial is not None:
        iv = np.asarray(initial, dtype=np.float64)
        q = (float(iv[0]), float(iv[1]), float(iv[2]), float(iv[3]))
    out = np.empty((len(d), 4))
    for i, di in enumerate(d / L[:, None]):
        cur = qrot(q, a)
        q = qnormalize(qmul(qfrom_two_vectors(cur, (di[0], di[1], di[2])), q))
        out[i] = q
    return out
