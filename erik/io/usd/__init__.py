"""USD skeletons, posture libraries, joint animations and target tracks (docs/usd.md).

The only package of erik's io layer that imports ``pxr``. Modules:

- ``stage``: open, create and export stages; Gf quaternions and matrices.
- ``rig``: ``UsdRig``, ``JointAnimation`` and the rest-offset maths (docs/conventions.md §7).
- ``read`` / ``write``: skeletons, joint animations, posture libraries.
- ``source``: ``read_usd_source`` / ``UsdSource``: UsdSkel as Blender, Maya and Houdini
  write it (``skel``: float32 transforms and the chain; ``frames``: the skeleton's frame,
  the zero rule, the animation samples; ``attrs``: prims and attributes).
- ``write_source``: results written onto the user's own skeleton (``extras``: erik data).
- ``tracks``: target tracks (a prim with a time-sampled transform).
- ``validate``: OpenUSD's compliance checks.

Conventions (docs/usd.md has the full description):

- A skeleton is a ``UsdSkel.Skeleton`` under a ``UsdSkel.Root``. Joint k's local
  transform is ``R_k · QAA(a_k, θ_k)`` placed at translation ``t_k`` (the rest
  transform's), with ``a_k`` = ``erik:axes[k]`` in the joint's own rest frame. The
  erik data live in custom attributes in the ``erik:`` namespace: ``erik:axes``
  (double3[], n), ``erik:lowerLimits`` / ``erik:upperLimits`` (double[], n, [rad]),
  ``erik:endSegment`` (double3, the end-point's segment in its rest frame),
  ``erik:skeletonName`` (string) and ``erik:version`` (int).
- Rest rotations are mapped onto the paper's model as docs/conventions.md §7 prescribes:
  ``RA_k = M_k a_k``, ``σ_k = M_k t_{k+1}`` with ``M_k`` the cumulative rest rotation.
  erik writes its canonical form (identity rest rotations, so ``a_k = RA_k``).
- A posture library / joint animation is a ``UsdSkel.Animation`` bound to the skeleton
  (``skel:animationSource``); each time code of its ``rotations`` is one posture or
  frame; ``erik:sampleNames`` (string[], time order) names them.

Quaternions are (w, x, y, z) (``Gf.Quat*(real, imaginary)`` uses the same order);
angles are radians.
"""

from __future__ import annotations

try:
    import pxr  # noqa: F401
except ImportError as _exc:  # pragma: no cover - depends on the environment
    raise ImportError("erik.io.usd needs OpenUSD: pip install 'erik[usd]' (usd-core)") from _exc

from .read import read_joint_animation, read_library, read_rig, read_skeleton
from .rig import AXIS_TOL, JointAnimation, UsdRig, angle_near, joint_angle, local_rotations, model_axes_segments
from .skel import RIGID_TOL, choose_chain
from .source import UsdRestWarning, UsdSource, guess_axis, read_usd_source
from .stage import (
    FORMAT_VERSION,
    USD_SUFFIXES,
    check_usd_suffix,
    export_stage,
    new_stage,
    open_stage,
    parse_error,
    quat_from_gf,
    quat_to_gf,
    rest_matrix,
    tidy_matrix,
    valid_token,
)
from .tracks import read_targets_usd, write_targets_usd
from .validate import check_compliance
from .write import define_animation, define_skeleton, write_joint_animation, write_library, write_skeleton

__all__ = [
    "AXIS_TOL",
    "FORMAT_VERSION",
    "RIGID_TOL",
    "USD_SUFFIXES",
    "JointAnimation",
    "UsdRestWarning",
    "UsdRig",
    "UsdSource",
    "choose_chain",
    "guess_axis",
    "angle_near",
    "check_compliance",
    "check_usd_suffix",
    "define_animation",
    "define_skeleton",
    "export_stage",
    "joint_angle",
    "local_rotations",
    "model_axes_segments",
    "new_stage",
    "open_stage",
    "parse_error",
    "quat_from_gf",
    "quat_to_gf",
    "read_joint_animation",
    "read_library",
    "read_rig",
    "read_skeleton",
    "read_targets_usd",
    "read_usd_source",
    "rest_matrix",
    "tidy_matrix",
    "valid_token",
    "write_joint_animation",
    "write_library",
    "write_skeleton",
    "write_targets_usd",
]
