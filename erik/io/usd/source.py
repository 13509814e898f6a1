"""UsdSkel as Blender, Maya and Houdini write it: a ``UsdSource`` with the chain's ``RigDraft``.

docs/usd.md, "Files from Blender, Maya, Houdini". ``read_usd_source`` reads a Skeleton
prim (a SkelRoot is optional) with any number of extra joints, picks erik's chain
(``--root`` / ``--tip`` or the only unbranched one, ``skel.choose_chain``), takes the
rest pose by the zero rule below, the skeleton's frame in the world
(``frames.skeleton_frame``), the ``erik:`` attributes when present and otherwise guesses
each joint's axis from the animation (``guess_axis``). ``UsdSource.read_animation(rig)``
reads the bound animation as angles of the completed ``erik.rig_model.Rig``.

Zero rule (docs/usd.md, "Angle zero"): a file erik wrote carries ``erik:zeroRule`` or
(older files) ``erik:axes``; without ``erik:zeroRule`` such a file is read by
``restTransforms`` (erik writes the same pose into both, so no zero moves). A foreign
file is read by ``bindTransforms`` made parent-relative when they are authored (Blender
writes the first exported frame's pose into ``restTransforms``), else by
``restTransforms``. When both are authored and differ, the line is kept in
``UsdSource.notes`` and, unless the file declares ``erik:zeroRule``, warned as
``UsdRestWarning``. Quaternions (w, x, y, z), angles radians.
"""

from __future__ import annotations

import pathlib
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..._types import FloatArray
from ...errors import FileFormatError
from ...rig_draft import RigDraft
from ...rig_model import Rig
from ...rotations import quat_conjugate, quat_multiply, quat_normalize
from .attrs import find_animation, find_skeleton, float_array, get_attr, vec3
from .frames import anim_samples, local_rests, skeleton_frame
from .rig import JointAnimation
from .skel import choose_chain, joint_parents
from .stage import PathLike, open_stage

#: A stripped rotation below this angle [rad] says nothing about a joint's axis.
STILL_RAD = 1e-5
#: Every sample of a guessed axis lies within this of it (quaternion vector part, ≈ rad / 2).
GUESS_TOL = 2e-5
#: A time sample is a rotation about the joint's axis within this angle [deg] (float32 noise ≈ 1e-5°).
AXIS_TOL_DEG = 0.01


class UsdRestWarning(UserWarning):
    """A Skeleton's ``restTransforms`` and ``bindTransforms`` disagree (docs/usd.md, "Angle zero")."""


@dataclass(frozen=True, eq=False)
class UsdSource:
    """A USD Skeleton as found in the file, with the chain's draft (docs/usd.md).

    Attributes:
        path: The file.
        draft: The chain's ``RigDraft`` (blanks where the file says nothing).
        joint_names_all: Every joint of the Skeleton prim, length J.
        prim_path: The Skeleton prim.
        joint_tokens_all: Every joint's path, length J.
        chain: Index into the J joints of each chain joint, root first, length n.
        parents: Parent index of each of the J joints (−1 a root).
        rest_rot_all: Each joint's rest rotation by the zero rule, in its parent joint's
            frame, shape (J, 4).
        rest_trans_all: Each joint's rest translation by the zero rule, shape (J, 3).
        root_parent_rot: The rest rotation of the chain root's parent joint in the
            skeleton's space, shape (4,) (identity when the root has no parent).
        animation_path: The bound SkelAnimation prim ("" when none).
        notes: What the reader decided and warned about, one line each.
        erik_form: The file is erik's own form (``erik:axes`` over every joint, no
            ``erik:chain`` / ``erik:zeroRule``): results are written in that form, as before.
    """

    path: pathlib.Path
    draft: RigDraft
    joint_names_all: tuple[str, ...]
    prim_path: str
    joint_tokens_all: tuple[str, ...]
    chain: tuple[int, ...]
    parents: tuple[int, ...]
    rest_rot_all: FloatArray
    rest_trans_all: FloatArray
    root_parent_rot: FloatArray
    animation_path: str = ""
    notes: tuple[str, ...] = ()
    erik_form: bool = False

    @property
    def chain_tokens(self) -> tuple[str, ...]:
        """The chain's joint paths, root first."""
        return tuple(self.joint_tokens_all[k] for k in self.chain)

    def chain_samples(self) -> tuple[list[Any], FloatArray]:
        """``(time codes, local rotations (F, n, 4))`` of the chain, the root's in the skeleton's space."""
        p, stage = open_stage(self.path)
        prim = stage.GetPrimAtPath(self.prim_path)
        anim = find_animation(p, stage, prim)
        times, rots = anim_samples(p, anim, self.joint_tokens_all, self.chain, self.draft.names)
        # the chain root's parent joints stay at rest (docs/usd.md): its rotation in skeleton space
        rots[:, 0] = quat_multiply(self.root_parent_rot, rots[:, 0])
        return times, quat_normalize(rots)

    def read_animation(self, rig: Rig) -> JointAnimation:
        """The keyed poses of the bound SkelAnimation as angles of ``rig`` (the completed draft).

        Returns:
            JointAnimation: ``angles_rad`` (F, n) [rad] by ``Rig.angles_from_local``, one
            frame per time sample (joints outside the chain are ignored).
        Raises:
            FileFormatError: no bound animation, a joint missing from it, or a rotation
                that is not about the joint's axis — naming joint, time code and how far
                off [deg].
        """
        from .rig import UsdRig

        if tuple(rig.names) != self.draft.names:
            raise FileFormatError(
                self.path, f"prim {self.prim_path}", f"the rig's joints {list(rig.names)} are not the file's chain"
            )
        times, rots = self.chain_samples()
        theta, off = rig.angles_from_local(rots)
        off_deg = np.degrees(4.0 * np.arcsin(np.clip(off / 2.0, 0.0, 1.0)))  # |p − q| = 2 sin(φ/2), turn = 2φ
        bad = np.argwhere(off_deg > AXIS_TOL_DEG)
        if len(bad):
            f, k = (int(v) for v in bad[0])
            label = "default value" if times[f] is None else f"time code {times[f]:g}"
            axis = np.round(rig.local_axes[k], 4).tolist()
            raise FileFormatError(
                self.path,
                f"prim {self.animation_path}, attribute rotations, {label}, joint {rig.names[k]!r}",
                f"is not a rotation about the joint's axis {axis} (off by {off_deg[f, k]:.3g}°, tolerance "
                f"{AXIS_TOL_DEG:g}°); fix the axis in the rig file or key the joint about one axis",
            )
        p, stage = open_stage(self.path)
        aprim = stage.GetPrimAtPath(self.animation_path)
        names_v, where_n = get_attr(p, aprim, "erik:sampleNames", required=False)
        if names_v is None:
            names = ["default" if tc is None else f"frame_{tc:g}" for tc in times]
        else:
            names = [str(s) for s in names_v]
            if len(names) != len(times):
                raise FileFormatError(p, where_n, f"has {len(names)} names but rotations has {len(times)} time samples")
        tcps = float(stage.GetTimeCodesPerSecond())
        tcs = np.array([0.0 if tc is None else float(tc) for tc in times])
        # erik's own form is written back as before (its joints and rest transforms); any other onto the file
        urig = UsdRig.from_rig(rig, self.prim_path, self.chain_tokens, source=None if self.erik_form else self)
        return JointAnimation(rig.skeleton, tuple(rig.names), tcs, tcs / tcps, theta, tuple(names), tcps, urig)


def guess_axis(stripped: FloatArray) -> FloatArray | None:
    """A joint's axis from its stripped rotations ``R_k⁻¹ q_k`` (F, 4), or None when they do not share one.

    The axis is the principal direction of the rotations' vector parts (w ≥ 0); it must
    hold every sample within ``GUESS_TOL``. Its sign makes the largest component
    positive (a rotation about bone-local +X reads as +X), and a component below 1e-6 is
    cleared. None when no sample rotates more than ``STILL_RAD``.
    """
    q = np.where(stripped[:, :1] < 0, -stripped, stripped)
    v = q[:, 1:]
    moving = 2.0 * np.arctan2(np.linalg.norm(v, axis=1), q[:, 0]) > STILL_RAD
    if not moving.any():
        return None
    _, _, vt = np.linalg.svd(v[moving])
    a = vt[0] / np.linalg.norm(vt[0])
    if np.max(np.linalg.norm(v - np.outer(v @ a, a), axis=1)) > GUESS_TOL:
        return None
    a = a if a[np.argmax(np.abs(a))] > 0 else -a
    a[np.abs(a) < 1e-6] = 0.0
    out: FloatArray = a / np.linalg.norm(a)
    return out


def _zero_rule(p: pathlib.Path, prim: Any, has_erik: bool) -> str:
    zr, where = get_attr(p, prim, "erik:zeroRule", required=False)
    if zr is not None:
        if str(zr) not in ("rest", "bind"):
            raise FileFormatError(p, where, f"must be 'rest' or 'bind', got {str(zr)!r}")
        return str(zr)
    if has_erik:
        return "rest"  # erik's own files: the zero they were written with (docs/usd.md, "Angle zero")
    bind = prim.GetAttribute("bindTransforms")
    return "bind" if bind and bind.HasAuthoredValue() else "rest"


def read_usd_source(
    path: PathLike, *, root: str | None = None, tip: str | None = None, prim_path: str | None = None
) -> UsdSource:
    """Read a UsdSkel Skeleton as Blender, Maya or Houdini export it (docs/usd.md).

    Args:
        path: A ``.usda`` / ``.usdc`` / ``.usd`` / ``.usdz`` file.
        root: Joint name (``jointNames``, path or its last element) of the chain's root.
        tip: Joint name of the chain's tip.
        prim_path: The Skeleton prim (default: the file's only erik skeleton, else its only one).
    Returns:
        UsdSource whose ``draft`` has the chain's rest transforms (by the zero rule), the
        skeleton's frame, the erik attributes when present, axes guessed from the
        animation where a joint turns about one axis, and blanks elsewhere.
    Raises:
        FileFormatError: naming the file, prim, attribute and the fix.
    """
    p, stage = open_stage(path)
    skel = find_skeleton(p, stage, prim_path)
    prim = skel.GetPrim()
    spath = str(prim.GetPath())
    tokens_v, where_j = get_attr(p, prim, "joints")
    tokens = [str(t) for t in tokens_v]
    if not tokens:
        raise FileFormatError(p, where_j, "is empty (a chain needs at least one joint)")
    n_all = len(tokens)
    names_v, where_nm = get_attr(p, prim, "jointNames", required=False)
    names_all = (
        [str(s) for s in names_v] if names_v is not None and len(names_v) else [t.rsplit("/", 1)[-1] for t in tokens]
    )
    if len(names_all) != n_all:
        raise FileFormatError(p, where_nm, f"has {len(names_all)} entries, expected {n_all} (one per joint)")
    parents = joint_parents(p, tokens, where_j)
    erik_chain_v, where_c = get_attr(p, prim, "erik:chain", required=False)
    has_erik = prim.HasAttribute("erik:axes")
    if erik_chain_v is not None:
        erik_tokens = [str(t) for t in erik_chain_v]
        lost = [t for t in erik_tokens if t not in tokens]
        if lost:
            raise FileFormatError(p, where_c, f"names joints that are not in joints: {lost}")
    else:
        erik_tokens = list(tokens) if has_erik else []
    if root is None and tip is None and erik_tokens:
        chain = [tokens.index(t) for t in erik_tokens]
        for a, b in zip(chain[:-1], chain[1:], strict=False):
            if parents[b] != a:
                raise FileFormatError(
                    p,
                    f"{where_c if erik_chain_v is not None else where_j}",
                    f"{tokens[b]!r}: erik needs one chain, root first, each joint the child of the previous one",
                )
    else:
        chain = choose_chain(p, f"prim {spath}", names_all, tokens, parents, root, tip)
    n = len(chain)
    cnames = tuple(names_all[k] for k in chain)
    rule = _zero_rule(p, prim, has_erik)
    rest_rot_all, rest_trans_all, root_rot, root_trans, parent_rot, disagree = local_rests(
        p, prim, parents, chain, rule, names_all
    )
    notes: list[str] = []
    if disagree:
        k, deg = disagree
        other = "restTransforms" if rule == "bind" else "bindTransforms"
        line = (
            f"{p}: prim {spath}: restTransforms and bindTransforms disagree (joint {names_all[k]!r} by {deg:.3g}°); "
            f"angle zero is the {rule} pose (zero rule {rule!r}), {other} ignored "
            + (
                "(Blender writes the first exported frame into restTransforms)"
                if rule == "bind"
                else "(a file erik wrote keeps the zero it was written with)"
            )
        )
        notes.append(line)
        if not prim.HasAttribute("erik:zeroRule"):  # a declared rule (erik wrote the file) is no surprise
            warnings.warn(line, UsdRestWarning, stacklevel=2)
    rest_rot = np.array([rest_rot_all[k] for k in chain])
    rest_trans = np.array([rest_trans_all[k] for k in chain])
    rest_rot[0], rest_trans[0] = root_rot, root_trans
    frame, frame_note = skeleton_frame(p, stage, prim)
    if frame_note:
        notes.append(frame_note)
    # the erik attributes, by joint path (a chain chosen by --root/--tip may differ from erik:chain)
    axes = np.full((n, 3), np.nan)
    lower = np.full(n, np.nan)
    upper = np.full(n, np.nan)
    sources = [""] * n
    pos = {t: i for i, t in enumerate(erik_tokens)}
    ctok = [tokens[k] for k in chain]
    end: FloatArray | None = None
    aim: FloatArray | None = None
    if has_erik:
        m = len(erik_tokens)
        axes_v, where_a = get_attr(p, prim, "erik:axes")
        e_axes = float_array(p, axes_v, where_a, m, 3)
        for k, a in enumerate(e_axes):
            if np.linalg.norm(a) < 1e-9:
                raise FileFormatError(p, f"{where_a}[{k}]", "is a zero vector")
        lims = []
        for nm in ("erik:lowerLimits", "erik:upperLimits"):
            v, w = get_attr(p, prim, nm, required=False)
            lims.append(None if v is None else float_array(p, v, w, m))
        for i, t in enumerate(ctok):
            if t in pos:
                axes[i], sources[i] = e_axes[pos[t]], "erik:axes"
                if lims[0] is not None and lims[1] is not None:
                    lower[i], upper[i] = lims[0][pos[t]], lims[1][pos[t]]
        end_v, where_e = get_attr(p, prim, "erik:endSegment", required=False)
        if end_v is not None and erik_tokens and ctok[-1] == erik_tokens[-1]:
            end = vec3(p, end_v, where_e)
        aim_v, where_m = get_attr(p, prim, "erik:aimAxis", required=False)
        if aim_v is not None and erik_tokens and ctok[-1] == erik_tokens[-1]:
            aim = vec3(p, aim_v, where_m)
    anim = find_animation(p, stage, prim, required=False)
    apath = str(anim.GetPrim().GetPath()) if anim is not None else ""
    src = UsdSource(
        p,
        RigDraft(cnames, rest_rot, rest_trans, axes, lower, upper, name="draft"),
        tuple(names_all),
        spath,
        tuple(tokens),
        tuple(chain),
        tuple(parents),
        rest_rot_all,
        rest_trans_all,
        parent_rot,
        apath,
    )
    if anim is not None and any(not s for s in sources):
        _, rots = src.chain_samples()
        stripped = quat_normalize(quat_multiply(quat_conjugate(rest_rot)[None], rots))
        for i in range(n):
            if not sources[i]:
                guess = guess_axis(stripped[:, i])
                if guess is not None:
                    axes[i], sources[i] = guess, "animation"
    sym_v, _ = get_attr(p, prim, "erik:symmetricEndpoint", required=False)
    symmetric = bool(sym_v) if sym_v is not None else (True if has_erik else None)
    sk_name_v, _ = get_attr(p, prim, "erik:skeletonName", required=False)
    sk_name = str(sk_name_v) if sk_name_v else prim.GetParent().GetName() or prim.GetName()
    draft = RigDraft(
        cnames,
        rest_rot,
        rest_trans,
        axes,
        lower,
        upper,
        end_segment=end,
        aim_axis=aim,
        symmetric_endpoint=symmetric,
        zero_rule=rule,
        name=sk_name,
        frame=frame,
        source=f"{p}, prim {spath}",
        axis_sources=tuple(sources),
    )
    return UsdSource(
        p,
        draft,
        tuple(names_all),
        spath,
        tuple(tokens),
        tuple(chain),
        tuple(parents),
        rest_rot_all,
        rest_trans_all,
        parent_rot,
        apath,
        tuple(notes),
        has_erik and erik_chain_v is None and not prim.HasAttribute("erik:zeroRule") and chain == list(range(n_all)),
    )
