"""The solving engine: panel settings → ERIK skeleton, solver, posture, target → pose.

All solving goes through the ``erik`` core; this module only gathers Blender's data
(via ``rig``) and writes the answer back to the pose bones. Frames in sequence (Bake's
range, Live's stepper) are ``motion``'s: ``erik.sequence`` is the one loop. Angles [rad],
quaternions (w, x, y, z).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import bpy
import numpy as np

import erik
from erik import registry, rotations
from erik._types import ArrayLike, FloatArray
from erik.errors import ErikError, SkeletonError
from erik.interface import IKSolver

from . import rig, rigmap

# posture / target / solver caches live for the whole session, keyed by content
_SOLVERS: dict[tuple[Any, ...], tuple[rigmap.RigMap, IKSolver]] = {}
_LIBRARIES: dict[str, tuple[int, Any]] = {}
_CHECKED: dict[tuple[Any, ...], str] = {}  # chain state (rig.spec_signature) → its problem, "" when it maps


@dataclass
class Setup:
    """Everything one solve needs, resolved from the panel settings."""

    arm: Any  # the armature object (bpy.types.Object)
    names: list[str]
    rig_map: rigmap.RigMap
    solver: IKSolver
    target: Any  # the target object (bpy.types.Object)


@dataclass
class FrameProblem:
    """One frame's solver input."""

    target_wxyz: FloatArray  # τ for the solver (chain frame), (4,)
    posture_rad: FloatArray  # Ψ, (n,) [rad]
    has_action: bool


def hyperparameters(s: Any) -> erik.Hyperparameters:
    """The panel's hyperparameters as an ``erik.Hyperparameters``."""
    return erik.Hyperparameters(
        orientation_weight=float(s.orientation_weight),
        posture_weight=float(s.posture_weight),
        threshold=float(s.threshold),
        error_aggravation=float(s.error_aggravation),
        max_iterations=int(s.max_iterations),
        symmetric_endpoint=bool(s.symmetric_endpoint),
        avoid_edges=bool(s.avoid_edges),
        nonconv_offset_trick=bool(s.nonconv_tricks),
        nonconv_ccd_trick=bool(s.nonconv_tricks),
    )


def setup(settings: Any) -> Setup:
    """Resolve armature, chain, rig map and (cached) solver from the panel settings.

    The chain is read from the bones on every call; the rig map and solver are reused
    only when every input of ``rigmap.build_rig_map`` is the same (``rig.spec_signature``:
    rest matrices, tails, locks, chosen axis, limits, inherit rotation, parenting), and
    the symmetric end-point, solver and hyperparameters are too; anything else builds
    (and so checks) the chain again.

    Raises:
        ErikError: with a message saying what to change in the panel.
    """
    arm = settings.armature
    names = rig.chain_bone_names(arm, settings.root_bone, settings.tip_bone)
    specs = rig.bone_specs(arm, names)
    hp = hyperparameters(settings)
    symmetric = bool(settings.symmetric_endpoint)
    key = (arm.name, rig.spec_signature(specs), symmetric, settings.solver, tuple(sorted(hp.as_dict().items())))
    cached = _SOLVERS.get(key)
    if cached is None:
        rm = build_rig_map(arm, specs, symmetric)
        solver = registry.get(settings.solver, rm.skeleton, hp)
        cached = (rm, solver)
        if len(_SOLVERS) > 16:
            _SOLVERS.clear()
        _SOLVERS[key] = cached
    _check_target(settings)
    return Setup(arm, names, cached[0], cached[1], settings.target)


def build_rig_map(arm: Any, specs: list[rigmap.BoneSpec], symmetric: bool) -> rigmap.RigMap:
    """The chain's rig (``rigmap.build_rig_map``), named after the armature and its end bones."""
    return rigmap.build_rig_map(
        specs, name=f"{arm.name}:{specs[0].name}-{specs[-1].name}", symmetric_endpoint=symmetric
    )


def _check_target(settings: Any) -> None:
    if settings.target is None:
        raise SkeletonError("choose a target object in the ERIK panel")
    if settings.target == settings.armature:
        raise SkeletonError("the target must be another object than the armature")


def chain_problem(settings: Any) -> str:
    """Why the panel's chain cannot be mapped (the message of its error), or "".

    Reads the chain and its bones; the rig map is built (every chain check) once per
    chain state (``rig.spec_signature``), so a ``poll()`` may call it on every redraw.
    """
    try:
        names = rig.chain_bone_names(settings.armature, settings.root_bone, settings.tip_bone)
        specs = rig.bone_specs(settings.armature, names)
    except (ErikError, ValueError) as exc:
        return str(exc)
    key = (settings.armature.name, rig.spec_signature(specs))
    if key not in _CHECKED:  # build_rig_map reads nothing but the specs
        if len(_CHECKED) > 64:
            _CHECKED.clear()
        try:
            build_rig_map(settings.armature, specs, False)
            _CHECKED[key] = ""
        except (ErikError, ValueError) as exc:
            _CHECKED[key] = str(exc)
    return _CHECKED[key]


def setup_problem(settings: Any) -> str:
    """Why ``setup`` would fail (the message of its error), or "" when it can run.

    Cheap enough for an operator's ``poll()``: the chain's checks (``chain_problem``) and
    the target's; builds no solver.
    """
    problem = chain_problem(settings)
    if problem:
        return problem
    try:
        _check_target(settings)
    except (ErikError, ValueError) as exc:
        return str(exc)
    return ""


def library_postures(path: str) -> tuple[erik.Skeleton, list[str], FloatArray]:
    """``(skeleton, names, postures (P, n) [rad])`` of a USD posture library, cached by mtime."""
    from erik.io import usd  # OpenUSD loads only when a library is used

    full = os.path.abspath(bpy.path.abspath(path))
    if not path:
        raise ErikError("choose a USD posture library file in the ERIK panel")
    stamp = os.stat(full).st_mtime_ns
    hit = _LIBRARIES.get(full)
    if hit is None or hit[0] != stamp:
        hit = (stamp, usd.read_library(full))
        _LIBRARIES[full] = hit
    return hit[1]


def forget_library(path: str) -> None:
    """Drop a cached posture library (a file the add-on has just rewritten)."""
    _LIBRARIES.pop(os.path.abspath(bpy.path.abspath(path)), None)


def _library_posture(settings: Any, names: list[str]) -> FloatArray:
    skeleton, post_names, postures = library_postures(settings.library_path)
    if settings.library_posture not in post_names:
        shown = ", ".join(post_names[:8]) + (" …" if len(post_names) > 8 else "")
        raise ErikError(f"posture {settings.library_posture!r} is not in {settings.library_path} (has {shown})")
    row = postures[post_names.index(settings.library_posture)]
    lib_names = list(skeleton.names)
    if set(lib_names) == set(names):
        return np.array([row[lib_names.index(n)] for n in names])
    joints = [rigmap.usd_joint_name(n) for n in names]  # a library the add-on exported (USD joint names)
    if set(lib_names) == set(joints):
        return np.array([row[lib_names.index(n)] for n in joints])
    if len(lib_names) == len(names):
        return np.array(row)  # same length, different names: taken in chain order
    raise SkeletonError(
        f"posture library {settings.library_path} has {len(lib_names)} joints, the chain has {len(names)} bones"
    )


def frame_problem(settings: Any, su: Setup, depsgraph: bpy.types.Depsgraph | None, frame: float) -> FrameProblem:
    """Target τ and posture Ψ of one frame (docs/conventions.md §7 conversion of the target)."""
    arm_eval = su.arm.evaluated_get(depsgraph) if depsgraph is not None else su.arm
    tgt_eval = su.target.evaluated_get(depsgraph) if depsgraph is not None else su.target
    arm_q = rig.object_rotation(arm_eval)
    base_q = rig.base_rotation(arm_eval, su.names[0])
    if settings.target_mode == "AIM":
        # the tip bone's +Y points from the chain's root head toward the target's origin
        root_world = np.array(arm_eval.matrix_world @ arm_eval.pose.bones[su.names[0]].head)
        d = np.array(tgt_eval.matrix_world.translation) - root_world
        if np.linalg.norm(d) < 1e-9:
            raise ErikError("the target sits on the chain's root: cannot aim at it")
        world = np.array(rotations.qfrom_two_vectors((0.0, 1.0, 0.0), (float(d[0]), float(d[1]), float(d[2]))))
    else:
        world = rig.object_rotation(tgt_eval)
    tau = su.rig_map.solver_target(world, arm_q, base_q)
    has_action = False
    if settings.posture_source == "ACTION":
        basis, has_action = rig.keyed_basis(su.arm, su.names, frame)
        posture = su.rig_map.angles_from_basis(basis)
    elif settings.posture_source == "LIBRARY":
        posture = _library_posture(settings, su.names)
    else:
        posture = np.zeros(len(su.names))
    return FrameProblem(tau, posture, has_action)


def solve(su: Setup, problem: FrameProblem, previous: FloatArray | None = None) -> erik.Result:
    """One solve through the core; returns ``erik.Result`` (angles inside the limits)."""
    prev = previous if previous is not None and len(previous) == len(su.names) else None
    return su.solver.solve(problem.target_wxyz, problem.posture_rad, prev)


def apply(su: Setup, angles_rad: ArrayLike) -> None:
    """Write joint angles (n,) [rad] to the pose bones."""
    rig.write_basis(su.arm, su.names, su.rig_map.basis_from_angles(angles_rad))
