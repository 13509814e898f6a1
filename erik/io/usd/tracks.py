"""Target tracks stored in USD: a prim with a time-sampled transform (docs/usd.md, Target sets).

``erik:targetMode`` on the prim says how to read it: ``"orientation"`` (default, the
prim's world rotation at each time code is the target) or ``"lookAt"`` (its world
position is a point to look at from the chain's base).

Frames (docs/usd.md, "Frames"): a track is read in the world of the skeleton it is used
with. ``up_axis`` is that skeleton's up axis (``RigFrame.up_axis``; "Y" for erik's own
skeletons and the presets, the default): a track authored with the other up axis is
turned onto it — Z-up to Y-up by QAA(X̂, −π/2) (+Z ↦ +Y), Y-up to Z-up by QAA(X̂, +π/2)
— and nothing else is converted. A Z-up track used with a Z-up skeleton (both from one
Blender scene) is therefore taken as authored, exactly like the same orientations in a
CSV. ``up_axis=None`` reads the track as authored.
"""

from __future__ import annotations

import pathlib
from collections.abc import Sequence
from typing import Any

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, Vt

from ..._types import ArrayLike
from ...errors import ErikError, FileFormatError, TargetError
from ...rig_model import up_axis_turn
from ...rotations import Vec3, qmul, qnormalize, qrot
from ..target_set import Y_AXIS, TargetSet
from .stage import PathLike, export_stage, new_stage, open_stage, quat_from_gf, quat_to_gf

MODES = ("orientation", "lookAt")
UP_AXES = ("Y", "Z")


def _candidates(stage: Any) -> list[Any]:
    xf = [p for p in stage.Traverse() if p.IsA(UsdGeom.Xformable)]
    marked = [p for p in xf if p.HasAttribute("erik:targetMode")]
    if marked:
        return marked
    return [p for p in xf if UsdGeom.Xformable(p).GetTimeSamples()]


def _target_prim(p: pathlib.Path, stage: Any, prim_path: str | None) -> Any:
    if prim_path is not None:
        prim = stage.GetPrimAtPath(str(prim_path))
        if not prim or not prim.IsA(UsdGeom.Xformable):
            raise FileFormatError(p, f"prim {prim_path}", "missing or not an Xformable prim")
        return prim
    cands = _candidates(stage)
    if not cands:
        raise FileFormatError(p, "", "no prim with erik:targetMode or a time-sampled transform")
    if len(cands) > 1:
        where = ", ".join(str(c.GetPath()) for c in cands[:5])
        raise FileFormatError(p, "", f"several candidate target prims ({where}); choose one")
    return cands[0]


def read_targets_usd(
    path: PathLike, aim: ArrayLike = Y_AXIS, prim_path: str | None = None, up_axis: str | None = "Y"
) -> TargetSet:
    """Read the target track of a USD file: one target per time code of the prim's transform.

    Args:
        path: A ``.usda`` / ``.usdc`` / ``.usd`` file.
        aim: End-point pointing axis, shape (3,), for ``lookAt`` mode.
        prim_path: The target prim; default the prim carrying ``erik:targetMode``, else
            the only prim with a time-sampled transform.
        up_axis: The up axis of the skeleton the track is for ("Y" or "Z";
            ``rig.frame.up_axis``): a track of the other up axis is turned onto it; None
            reads it as authored (module docstring).
    Returns:
        TargetSet with ``times_s`` = time code / timeCodesPerSecond.
    """
    if up_axis not in (*UP_AXES, None):
        raise ErikError(f"read_targets_usd: up_axis must be 'Y', 'Z' or None, got {up_axis!r}")
    p, stage = open_stage(path)
    prim = _target_prim(p, stage, prim_path)
    where = f"prim {prim.GetPath()}"
    mode_attr = prim.GetAttribute("erik:targetMode")
    mode = str(mode_attr.Get()) if mode_attr and mode_attr.HasAuthoredValue() else "orientation"
    if mode not in MODES:
        raise FileFormatError(p, f"{where}, attribute erik:targetMode", f"unknown mode {mode!r}; use one of {MODES}")
    xf = UsdGeom.Xformable(prim)
    times = list(xf.GetTimeSamples())
    if not times:
        raise FileFormatError(p, where, "its transform has no time samples (one target per time code)")
    cache = UsdGeom.XformCache()
    track_up = "Z" if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z else "Y"
    turn = None if up_axis is None else up_axis_turn(track_up, up_axis)
    rots, pts = [], []
    for tc in times:
        cache.SetTime(Usd.TimeCode(tc))
        m = cache.GetLocalToWorldTransform(prim)
        vals = [[m[i][j] for j in range(4)] for i in range(4)]
        if not np.all(np.isfinite(vals)):
            raise FileFormatError(p, f"{where}, time code {tc:g}", "transform is not finite")
        t = m.ExtractTranslation()
        pt: Vec3 = (t[0], t[1], t[2])
        try:
            q = quat_from_gf(Gf.Transform(m).GetRotation().GetQuat())
        except Exception:  # noqa: BLE001 - Gf raises plain errors for degenerate matrices
            raise FileFormatError(p, f"{where}, time code {tc:g}", "transform has no rotation (zero scale?)") from None
        if turn is not None:
            q = qmul(turn, q)
            pt = qrot(turn, pt)
        rots.append(qnormalize(q))
        pts.append(pt)
    names_attr = prim.GetAttribute("erik:targetNames")
    if names_attr and names_attr.HasAuthoredValue():
        names = [str(s) for s in names_attr.Get()]
        if len(names) != len(times):
            raise FileFormatError(
                p, f"{where}, attribute erik:targetNames", f"has {len(names)} names for {len(times)} time codes"
            )
    else:
        names = [f"{prim.GetName()}_{tc:g}" for tc in times]
    tcps = float(stage.GetTimeCodesPerSecond())
    if mode == "lookAt":  # points stay points until the solve (docs/motion.md, true look-at)
        try:
            return TargetSet.from_points(tuple(names), np.array(pts), np.array(times) / tcps, str(p), aim=aim)
        except TargetError as exc:
            raise FileFormatError(p, where, str(exc)) from None
    return TargetSet(tuple(names), np.array(rots), np.array(times) / tcps, str(p))


def write_targets_usd(
    path: PathLike,
    times_s: ArrayLike,
    *,
    points: ArrayLike | None = None,
    orientations: ArrayLike | None = None,
    names: Sequence[Any] | None = None,
    time_codes_per_second: float = 24.0,
    meters_per_unit: float = 1.0,
    marker_radius: float = 0.02,
) -> pathlib.Path:
    """Write a target track: an Xform ``/Targets/Target`` animated over time.

    Give ``points`` (shape (T, 3): a look-at target, ``erik:targetMode = "lookAt"``) or
    ``orientations`` (shape (T, 4), (w, x, y, z): ``"orientation"``). ``times_s`` (T,)
    [s] are written as time codes ``t · time_codes_per_second``.
    """
    if (points is None) == (orientations is None):
        raise ErikError("write_targets_usd: give exactly one of points or orientations")
    t = np.asarray(times_s, dtype=np.float64).reshape(-1)
    vals = np.asarray(points if points is not None else orientations, dtype=np.float64)
    width = 3 if points is not None else 4
    if vals.shape != (len(t), width) or not np.all(np.isfinite(vals)) or not np.all(np.isfinite(t)):
        raise ErikError(f"write_targets_usd: need {len(t)} finite rows of {width} values and finite times")
    if np.any(np.diff(t) <= 0):
        raise ErikError("write_targets_usd: times must increase strictly")
    stage = new_stage(meters_per_unit, "erik target track (docs/usd.md, Target sets)")
    root = UsdGeom.Xform.Define(stage, "/Targets")
    stage.SetDefaultPrim(root.GetPrim())
    xf = UsdGeom.Xform.Define(stage, "/Targets/Target")
    prim = xf.GetPrim()
    mode = "lookAt" if points is not None else "orientation"
    prim.CreateAttribute("erik:targetMode", Sdf.ValueTypeNames.Token, custom=True).Set(mode)
    if names is not None:
        labels = [str(s) for s in names]
        if len(labels) != len(t):
            raise ErikError(f"write_targets_usd: {len(labels)} names for {len(t)} targets")
        prim.CreateAttribute("erik:targetNames", Sdf.ValueTypeNames.StringArray, custom=True).Set(
            Vt.StringArray(labels)
        )
    tcs = t * float(time_codes_per_second)
    if points is not None:
        op = xf.AddTranslateOp()
        for tc, v in zip(tcs, vals, strict=False):
            op.Set(Gf.Vec3d(*map(float, v)), Usd.TimeCode(float(tc)))
    else:
        op = xf.AddOrientOp(UsdGeom.XformOp.PrecisionDouble)
        for tc, v in zip(tcs, vals, strict=False):
            # v / |v|: rows are finite (checked above) but not necessarily unit
            op.Set(quat_to_gf(v / np.linalg.norm(v)), Usd.TimeCode(float(tc)))
    marker = UsdGeom.Sphere.Define(stage, "/Targets/Target/Marker")
    marker.CreateRadiusAttr(float(marker_radius))
    r = float(marker_radius)
    marker.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(-r, -r, -r), Gf.Vec3f(r, r, r)]))
    stage.SetTimeCodesPerSecond(float(time_codes_per_second))
    stage.SetFramesPerSecond(float(time_codes_per_second))
    stage.SetStartTimeCode(float(tcs[0]))
    stage.SetEndTimeCode(float(tcs[-1]))
    return export_stage(stage, path)
