"""URDF robots as erik rigs: the chain from a root link to a tip link (docs/urdf.md).

``read_urdf(path, root=LINK, tip=LINK)`` reads a URDF file (the standard library's XML
parser, see ``erik.io.urdf_xml`` for why) and returns a ``UrdfSource`` whose ``draft``
(``erik.rig_draft.RigDraft``) is complete for the file's own chain: URDF gives every axis,
limit and offset, only the end-point's aim is erik's convention.

The mapping (docs/urdf.md, docs/conventions.md §7):

- a **revolute** joint keeps its ``<limit lower upper>`` [rad] (required; a range of more
  than one turn is narrowed to one turn holding the URDF zero, with a note), a
  **continuous** joint spans a full turn [−π, π]; ``prismatic``, ``floating`` and
  ``planar`` joints, and joints that ``<mimic>`` another, are refused on the chain by name;
- joint k's rest rotation ``R_k`` and translation ``t_k`` are its ``<origin>`` in the
  previous moving joint's frame, with the **fixed** joints between them folded in
  (``T = T_fixed · … · T_origin``); its axis ``a_k`` is the URDF ``<axis>`` (in the joint's
  frame, unit);
- fixed joints **after** the last moving joint (a ``tool0`` or flange link) place the tip
  link ``(F, d)`` in the last joint's frame: ``R_{n-1} ← R_{n-1} · F`` and
  ``a_{n-1} ← F⁻¹ a_{n-1}`` make the last joint's rest frame the tip link's frame (the same
  chain: ``R · QAA(a, θ) · F = (R F) · QAA(F⁻¹ a, θ)``), and the end segment ``e = F⁻¹ d``
  ends at the tip link's origin — the **end-point is the tip link's frame**;
- the aim axis is **+Z of the tip link**: a ROS tool frame (``tool0``/flange, REP 103 and
  REP 199) points its tool out along +Z; a rig file may declare another, and a tool
  length as the end segment;
- angle zero is the URDF joint's zero (``zero_rule = "urdf"``); the skeleton's space is the
  root link's frame, metres, Z up (``RigFrame(up_axis="Z", meters_per_unit=1.0)``).

Quaternions (w, x, y, z), angles radians, lengths metres.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from .._types import FloatArray
from ..errors import FileFormatError
from ..rig_draft import RigDraft
from ..rig_model import RigFrame
from ..rotations import quat_conjugate, quat_multiply, quat_normalize, quat_rotate
from .formats import URDF_SUFFIXES as URDF_SUFFIXES
from .formats import is_urdf as is_urdf
from .urdf_xml import MOVING_TYPES, REFUSED_TYPES, UrdfJoint, UrdfTree, parse_urdf

__all__ = ["URDF_AIM_AXIS", "URDF_SUFFIXES", "UrdfSource", "is_urdf", "read_urdf"]

#: The aim axis of a URDF rig's end-point, in the tip link's frame: +Z (ROS tool frames, REP 103/199).
URDF_AIM_AXIS: tuple[float, float, float] = (0.0, 0.0, 1.0)
#: A range this far above one turn [rad] is π written with few digits (±3.1416): narrowed without a note.
_ROUNDED_PI = 1e-3


@dataclass(frozen=True, eq=False)
class UrdfSource:
    """A URDF file and the chain read from it.

    Attributes:
        path: The file.
        draft: The chain as a ``RigDraft``: URDF joint names, rest transforms from the
            origins (fixed joints folded in), axes and limits from the file, end segment to
            the tip link's origin, aim +Z of the tip link, ``zero_rule`` "urdf", Z up, metres.
        link_names: Every link of the file, in file order.
        joint_names: Every joint of the file (fixed ones too), in file order.
        root: The chain's root link (its frame is the skeleton's space).
        tip: The chain's tip link (its frame is the end-point).
        chain_links: The links from ``root`` to ``tip``.
        notes: What was adjusted on the way (a revolute range narrowed to one turn), one line each.
    """

    path: str
    draft: RigDraft
    link_names: tuple[str, ...]
    joint_names: tuple[str, ...]
    root: str
    tip: str
    chain_links: tuple[str, ...]
    notes: tuple[str, ...] = ()


def _quoted(names: list[str] | tuple[str, ...]) -> str:
    return ", ".join(repr(n) for n in names)


def _check_link(tree: UrdfTree, name: str, flag: str) -> None:
    if name in tree.link_names:
        return
    hint = ""
    if any(j.name == name for j in tree.joints):
        hint = f" ({name!r} is a joint; {flag} takes a link name)"
    raise FileFormatError(
        tree.path, "", f"{flag} {name}: no link of that name{hint}; links: {_quoted(tree.link_names)}"
    )


def _tree_root(tree: UrdfTree) -> str:
    children = {j.child for j in tree.joints}
    roots = [n for n in tree.link_names if n not in children]
    if len(roots) == 1:
        return roots[0]
    if not roots:
        raise FileFormatError(tree.path, "", "no root link: every link is some joint's child (the joints form a loop)")
    raise FileFormatError(
        tree.path, "", f"more than one root link ({_quoted(roots)}): a URDF is one tree; choose with --root LINK"
    )


def _path(tree: UrdfTree, root: str, tip: str) -> list[UrdfJoint]:
    """The joints from ``root`` down to ``tip``, in order."""
    up = tree.child_joint()
    out: list[UrdfJoint] = []
    link = tip
    while link != root:
        j = up.get(link)
        if j is None or len(out) > len(tree.joints):
            raise FileFormatError(tree.path, "", f"--tip {tip}: link {tip!r} is not below link {root!r} (--root)")
        out.append(j)
        link = j.parent
    return out[::-1]


def _default_tip(tree: UrdfTree, root: str) -> str:
    """The single leaf below ``root``, not counting leaves hung from the chain by fixed joints only."""
    below: dict[str, list[UrdfJoint]] = {}
    for j in tree.joints:
        below.setdefault(j.parent, []).append(j)
    leaves: list[tuple[str, frozenset[str]]] = []
    stack: list[tuple[str, frozenset[str]]] = [(root, frozenset())]
    while stack:
        link, moving = stack.pop()
        kids = below.get(link, [])
        if not kids:
            leaves.append((link, moving))
        for j in kids:
            stack.append((j.child, moving | {j.name} if j.type != "fixed" else moving))
    # A leaf whose moving joints are all on another leaf's path (a `base` or sensor frame) is no branch.
    tips = [n for n, m in leaves if not any(m < other for _, other in leaves)]
    if len(tips) == 1:
        return tips[0]
    order = {n: i for i, n in enumerate(tree.link_names)}
    tips.sort(key=lambda n: order[n])
    raise FileFormatError(
        tree.path,
        "",
        f"the robot's tree branches below link {root!r}: leaf links {_quoted(tips)}; "
        "choose the chain with --root LINK --tip LINK",
    )


def _limits(path: str, j: UrdfJoint, notes: list[str]) -> tuple[float, float]:
    where = j.where
    if j.type == "continuous":
        return -math.pi, math.pi
    if math.isnan(j.lower):
        raise FileFormatError(
            path,
            where,
            f"revolute joint {j.name!r} has no <limit lower=... upper=...> [rad]; "
            "add one (or make it continuous for a full turn)",
        )
    lo, hi = j.lower, j.upper
    if lo > hi:
        raise FileFormatError(path, where, f"joint {j.name!r}: <limit lower={lo:g}> is above upper={hi:g}")
    if hi - lo > 2.0 * math.pi:
        start = _turn_start(lo, hi)
        if hi - lo > 2.0 * math.pi + _ROUNDED_PI:
            deg = [f"{math.degrees(v):.1f}°" for v in (lo, hi, start, start + 2.0 * math.pi)]
            notes.append(
                f"{path}: joint {j.name!r}: range [{deg[0]}, {deg[1]}] is more than one turn; "
                f"erik uses the full turn [{deg[2]}, {deg[3]}]"
            )
        lo, hi = start, start + 2.0 * math.pi
    return lo, hi


def _turn_start(lo: float, hi: float) -> float:
    """The lower end [rad] of the one turn erik keeps of a range ``[lo, hi]`` wider than a turn.

    The turn about the range's middle, moved the least that makes it hold the URDF's zero
    (the link frames' pose) when the range holds it: [0, 6.5] keeps [0, 2π], not
    [0.108, 6.392]. Any turn inside the range reaches every orientation of the joint, so the
    choice only decides which angles are written out (docs/urdf.md, "Limits beyond one turn").
    """
    start = 0.5 * (lo + hi) - math.pi
    if lo <= 0.0 <= hi:
        start = min(max(start, -2.0 * math.pi), 0.0)
        start = min(max(start, lo), hi - 2.0 * math.pi)
    return start


def _compose(a: tuple[FloatArray, FloatArray], b: tuple[FloatArray, FloatArray]) -> tuple[FloatArray, FloatArray]:
    """``a ∘ b`` of rigid transforms (rotation (4,), translation (3,)): ``(R_a R_b, t_a + R_a t_b)``."""
    return quat_normalize(quat_multiply(a[0], b[0])), a[1] + quat_rotate(a[0], b[1])


def read_urdf(path: str | os.PathLike[str], *, root: str | None = None, tip: str | None = None) -> UrdfSource:
    """Read a URDF file's chain from link ``root`` to link ``tip`` as a rig draft.

    Args:
        path: A ``.urdf`` file (xacro expanded).
        root: The chain's root link (default: the tree's root link).
        tip: The chain's tip link (default: the single leaf below ``root``; leaves hung from
            the chain by fixed joints only, such as a ``base`` frame, do not count).
    Returns:
        ``UrdfSource``; its ``draft`` has n = the number of revolute/continuous joints on
        the chain, URDF joint names, ``R_k`` (n, 4), ``t_k`` (n, 3) [m], ``a_k`` (n, 3),
        limits (n,) [rad], the end segment (3,) [m] and aim +Z in the tip link's frame.
    Raises:
        FileFormatError: one line naming the file and the place: malformed XML (line,
            column), a refused joint type or a mimic joint on the chain (by name), a
            revolute joint without ``<limit>``, an unknown ``--root``/``--tip`` link, a tip
            not below the root, a branching tree without ``--tip`` (listing the leaf links),
            a chain without a moving joint.
        OSError: the file cannot be opened.
    """
    tree = parse_urdf(path)
    p = tree.path
    for flag, name in (("--root", root), ("--tip", tip)):
        if name is not None:
            _check_link(tree, name, flag)
    root_link = root if root is not None else _tree_root(tree)
    tip_link = tip if tip is not None else _default_tip(tree, root_link)
    joints = _path(tree, root_link, tip_link)
    notes: list[str] = []
    names: list[str] = []
    rots: list[FloatArray] = []
    trans: list[FloatArray] = []
    axes: list[FloatArray] = []
    lower: list[float] = []
    upper: list[float] = []
    identity = (np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3))
    pending = identity  # fixed joints since the last moving joint, in its frame
    for j in joints:
        if j.problems:
            raise FileFormatError(p, j.problems[0][0], j.problems[0][1])
        if j.type in REFUSED_TYPES:
            raise FileFormatError(
                p,
                j.where,
                f"joint {j.name!r} is {j.type}: erik's chain takes revolute, continuous and fixed joints only; "
                "choose a chain without it (--root/--tip)",
            )
        pending = _compose(pending, (np.asarray(j.origin_rotation), np.asarray(j.origin_translation)))
        if j.type not in MOVING_TYPES:
            continue
        if j.mimic:
            raise FileFormatError(
                p,
                j.where,
                f"joint {j.name!r} mimics joint {j.mimic!r}: erik moves every joint on its own; "
                "choose a chain without it (--root/--tip)",
            )
        lo, hi = _limits(p, j, notes)
        names.append(j.name)
        rots.append(np.array(pending[0]))
        trans.append(np.array(pending[1]))
        axes.append(np.array(j.axis, dtype=np.float64))
        lower.append(lo)
        upper.append(hi)
        pending = identity
    if not names:
        raise FileFormatError(
            p, "", f"no revolute or continuous joint between link {root_link!r} and link {tip_link!r} (--root/--tip)"
        )
    # Fixed joints after the last moving joint: the tip link (F, d) in its frame (module docstring).
    f_rot, d = pending
    f_inv = quat_conjugate(f_rot)
    rots[-1] = quat_normalize(quat_multiply(rots[-1], f_rot))
    axes[-1] = quat_rotate(f_inv, axes[-1])
    end = quat_rotate(f_inv, d)
    for v in (end, *axes, *trans):
        v[np.abs(v) < 1e-15] = 0.0
    n = len(names)
    draft = RigDraft(
        tuple(names),
        np.array(rots),
        np.array(trans),
        np.array(axes),
        np.array(lower),
        np.array(upper),
        end_segment=np.asarray(end, dtype=np.float64),
        aim_axis=np.array(URDF_AIM_AXIS),
        symmetric_endpoint=None,
        zero_rule="urdf",
        name=tree.robot_name,
        frame=RigFrame(up_axis="Z", meters_per_unit=1.0),
        source=f"{p}, chain {root_link} → {tip_link}",
        axis_sources=("urdf",) * n,
    )
    chain_links = (root_link, *(j.child for j in joints))
    return UrdfSource(
        p,
        draft,
        tree.link_names,
        tuple(j.name for j in tree.joints),
        root_link,
        tip_link,
        chain_links,
        tuple(notes),
    )
