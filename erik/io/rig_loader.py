"""One entry point from a skeleton file (and an optional rig file) to a complete ``Rig`` (docs/own-rig.md).

``load_rig`` dispatches on the suffix: a URDF (``erik.io.urdf.read_urdf``), a USD file
(``erik.io.usd.read_usd_source``: erik's own annotated files and foreign exports alike),
or a preset name / skeleton table (``erik.io.skeleton_file.load_skeleton``, erik's own form).
A source whose draft is complete (erik's own USD, a preset) needs no rig file; a foreign
USD export or a URDF needs one for what it does not store (axes, limits, end segment), and
the refusal says how to make it. The rules of the symmetric end-point and of target
spaces that the jobs apply to a loaded rig live here too.
"""

from __future__ import annotations

import dataclasses
import math
import os
import pathlib
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._types import ArrayLike, FloatArray
from ..errors import ErikError, FileFormatError
from ..rig_draft import RigDraft
from ..rig_model import Rig, up_axis_turn
from ..rotations import quat_multiply
from .formats import CSV_SUFFIXES, URDF_SUFFIXES, USD_READ_SUFFIXES, is_urdf, suffix_of
from .rig_file import RigFile, read_rig_file
from .target_set import TargetSet

PathLike = str | os.PathLike[str]

#: ``--target-space`` choices: "skeleton" (the default: the tip's orientation in the
#: skeleton's space) and "world" (the tip's orientation in the scene).
TARGET_SPACES = ("skeleton", "world")

#: How many gaps a refusal lists before "…".
_GAPS_SHOWN = 3


@dataclass(frozen=True, eq=False)
class LoadedRig:
    """A complete rig and the source it was read from.

    Attributes:
        rig: The complete ``Rig``.
        source: The reader's source (``erik.io.usd.UsdSource`` for USD, ``erik.io.urdf.UrdfSource``
            for a URDF) to read animations from and write results onto, or None (a preset or
            a skeleton table: erik's own form).
    """

    rig: Rig
    source: Any = None

    @property
    def kind(self) -> str:
        """ "urdf", "usd" or "preset" (a preset name or a skeleton table: no source)."""
        if self.source is None:
            return "preset"
        return "urdf" if self.rig.zero_rule == "urdf" else "usd"


def complete_draft(draft: RigDraft, rig_file: RigFile | None, skeleton: PathLike) -> Rig:
    """``rig_file.apply(draft)``, or the draft itself when complete; else refused with the fix.

    Raises:
        ErikError: the draft has blanks and no rig file is given: one line naming the
            skeleton file, the first gaps and ``erik rig init``.
    """
    if rig_file is not None:
        return rig_file.apply(draft)
    gaps = draft.missing()
    if not gaps:
        return draft.complete()
    shown = "; ".join(gaps[:_GAPS_SHOWN]) + ("; …" if len(gaps) > _GAPS_SHOWN else "")
    raise FileFormatError(
        skeleton,
        "",
        f"the skeleton does not say everything erik needs ({shown}): run `erik rig init {skeleton}` "
        "and pass --rig RIG.toml",
    )


def _draft_of(rig: Rig) -> RigDraft:
    return RigDraft(
        rig.names,
        rig.rest_rotations,
        rig.rest_translations,
        rig.local_axes,
        rig.lower,
        rig.upper,
        rig.end_segment,
        aim_axis=rig.aim_axis,
        symmetric_endpoint=rig.symmetric_endpoint,
        zero_rule=rig.zero_rule,
        name=rig.name,
        frame=rig.frame,
        source=rig.name,
    )


def read_draft(skeleton_path: PathLike, *, root: str | None = None, tip: str | None = None) -> tuple[RigDraft, Any]:
    """What a skeleton file says about its chain: ``(draft, source)``, nothing completed yet.

    Args:
        skeleton_path: A ``.urdf`` (``erik.io.urdf.read_urdf``), a USD file
            (``erik.io.usd.read_usd_source``), a preset name or a skeleton table (erik's
            own form, ``Rig.canonical`` with the symmetric end-point declared on, source None).
        root, tip: The chain's first and last joint (USD joint names; URDF link names).
    Raises:
        ErikError: the reader's refusals; a chain choice on a preset or a table.
    """
    spec = str(skeleton_path)
    suffix = suffix_of(spec)
    if suffix in URDF_SUFFIXES:
        from .urdf import read_urdf  # lazy: erik.io.urdf only for URDF files

        src: Any = read_urdf(pathlib.Path(spec), root=root, tip=tip)
        return src.draft, src
    if suffix in USD_READ_SUFFIXES:
        from .usd import read_usd_source  # lazy: pxr only for USD files

        src = read_usd_source(pathlib.Path(spec), root=root, tip=tip)
        return src.draft, src
    from .skeleton_file import SKELETON_TABLE_SUFFIXES, load_skeleton

    if suffix and suffix not in SKELETON_TABLE_SUFFIXES:
        kinds = ", ".join(SKELETON_TABLE_SUFFIXES + USD_READ_SUFFIXES + URDF_SUFFIXES)
        raise FileFormatError(pathlib.Path(spec), "", f"unknown skeleton file type {suffix!r}; use {kinds}")
    if root is not None or tip is not None:
        raise ErikError(f"{spec}: --root / --tip choose a chain in a USD or URDF skeleton; {spec} is one chain already")
    return _draft_of(Rig.canonical(load_skeleton(spec), symmetric_endpoint=True)), None


def load_rig(
    skeleton_path: PathLike,
    *,
    rig_file: PathLike | RigFile | None = None,
    root: str | None = None,
    tip: str | None = None,
) -> LoadedRig:
    """The complete rig of a skeleton file, completed by a rig file where needed.

    Args:
        skeleton_path: A ``.urdf``, a USD file, a preset name (``A`` … ``G``) or a
            skeleton table (``.json`` / ``.toml``, erik.io.skeleton_file): ``read_draft``.
        rig_file: A rig file (path or ``RigFile``) to complete the draft (``RigFile.apply``).
        root, tip: The chain's first and last joint (USD joint names; URDF link names);
            default: the rig file's ``root`` / ``tip`` (USD and URDF only), else the reader's.
    Returns:
        LoadedRig: presets and skeleton tables in erik's own form (``Rig.canonical``,
        the symmetric end-point declared on, as in the paper's evaluation).
    Raises:
        ErikError: the draft has blanks and no rig file is given (the message says to run
            ``erik rig init``), a rig file that does not fit (``RigFile.apply``), a chain
            choice on a preset.
    """
    rf = read_rig_file(rig_file) if rig_file is not None and not isinstance(rig_file, RigFile) else rig_file
    spec = str(skeleton_path)
    if rf is not None and suffix_of(spec) in URDF_SUFFIXES + USD_READ_SUFFIXES:
        root = root if root is not None else rf.root
        tip = tip if tip is not None else rf.tip
    if rf is not None and rf.zero_rule == "bind" and suffix_of(spec) in USD_READ_SUFFIXES:
        # the rig file was made with the bind pose as zero: the reader's note that
        # restTransforms disagree with bindTransforms (a Blender export) is known already
        with warnings.catch_warnings():
            from .usd import UsdRestWarning  # lazy: pxr only for USD files

            warnings.simplefilter("ignore", UsdRestWarning)
            draft, src = read_draft(spec, root=root, tip=tip)
    else:
        draft, src = read_draft(spec, root=root, tip=tip)
    loaded = LoadedRig(complete_draft(draft, rf, spec), src)
    warn_if_posture_blind(loaded.rig, spec)
    if rf is not None:
        for message in wider_limits_messages(draft, loaded.rig, str(rf.path), spec):
            warnings.warn(message, RigLimitsWarning, stacklevel=2)
    return loaded


class PostureBlindWarning(UserWarning):
    """The rig's posture term counts no joint: the solver cannot see the posture's shape."""


class RigLimitsWarning(UserWarning):
    """A rig file gives a joint limits beyond the ones its skeleton file states."""


def wider_limits_messages(draft: RigDraft, rig: Rig, rig_path: str, spec: str) -> list[str]:
    """One line per joint whose rig-file limits go past the skeleton file's own (a URDF's
    ``<limit>``): erik solves, writes and streams within the rig file's, so a typo or an
    old value there would reach the robot. A joint the skeleton gives a full turn (a
    ``continuous`` joint) can be written over any turn, and is not reported."""
    from ..joint_model import FULL_TURN_TOL

    out = []
    for k, nm in enumerate(draft.names):
        lo, hi = float(draft.lower[k]), float(draft.upper[k])
        if not (math.isfinite(lo) and math.isfinite(hi)) or hi - lo >= 2.0 * math.pi - FULL_TURN_TOL:
            continue
        rlo, rhi = float(rig.lower[k]), float(rig.upper[k])
        if rlo < lo - 1e-9 or rhi > hi + 1e-9:
            out.append(
                f"{rig_path}: joint {nm!r}: limits [{math.degrees(rlo):.1f}°, {math.degrees(rhi):.1f}°] go past "
                f"{spec}'s [{math.degrees(lo):.1f}°, {math.degrees(hi):.1f}°]; erik solves, writes and streams "
                "within the rig file's (narrow them unless the robot allows more)"
            )
    return out


def posture_blind_message(rig: Rig, spec: str) -> str | None:
    """The line saying that the posture term (Algorithm 6) counts no joint of ``rig`` —
    every joint a twister, or every bend on a zero-length segment with no twister after
    it: then any orientation solution scores posture 0, and a warp's shape is not kept
    (docs/conventions.md §2, docs/urdf.md) — or None when it counts some."""
    from ..error_function import counted_joints

    if rig.n_joints > 1 and not counted_joints(rig.skeleton).any():
        return (
            f"{spec}: the posture term counts no joint of this chain (twisters and zero-length "
            "segments only), so the solver cannot keep the posture's shape: posture errors read 0"
        )
    return None


def warn_if_posture_blind(rig: Rig, spec: str) -> None:
    """``posture_blind_message`` as a ``PostureBlindWarning``, when there is one."""
    message = posture_blind_message(rig, spec)
    if message is not None:
        warnings.warn(message, PostureBlindWarning, stacklevel=3)


@dataclass(frozen=True, eq=False)
class Library:
    """Postures (a library) or keyframes read for a rig (``load_library``).

    Attributes:
        loaded: The rig and its source.
        names: One name per posture / keyframe, length P.
        angles_rad: Joint angles of ``loaded.rig`` [rad], shape (P, n).
        times_s: Keyframe times [s], shape (P,), or None (a library without times).
        usd_rig: The ``erik.io.usd.UsdRig`` a USD library was read with (to write results
            back onto the user's rig), or None.
    """

    loaded: LoadedRig
    names: tuple[str, ...]
    angles_rad: FloatArray
    times_s: FloatArray | None = None
    usd_rig: Any = None

    @property
    def rig(self) -> Rig:
        return self.loaded.rig

    def usd_rig_for_output(self) -> Any:
        """The ``erik.io.usd.UsdRig`` to write USD results onto (needs OpenUSD).

        A USD library's own (the user's rig: prim paths, joints, rest transforms); a USD
        skeleton's of a CSV library; else one made of the rig (a URDF's rest transforms).
        """
        if self.usd_rig is not None:
            return self.usd_rig
        from .usd import UsdRig  # lazy: pxr only for USD output

        src = self.loaded.source
        if src is not None and hasattr(src, "chain_tokens"):
            return UsdRig.from_rig(self.rig, src.prim_path, src.chain_tokens, source=src)
        return UsdRig.from_rig(self.rig)


def _csv_columns(path: str, rig: Rig, names: tuple[str, ...], angles: FloatArray) -> FloatArray:
    """Columns of a robot CSV brought into ``rig``'s joint order, shape (F, n); a mismatch refused."""
    missing = [nm for nm in rig.names if nm not in names]
    extra = [nm for nm in names if nm not in rig.names]
    if missing or extra:
        raise FileFormatError(
            path,
            "header",
            f"joint columns must be the chain's joints {', '.join(rig.names)}"
            + (f"; missing {', '.join(missing)}" if missing else "")
            + (f"; not in the chain: {', '.join(extra)}" if extra else ""),
        )
    return np.asarray(angles, dtype=np.float64)[:, [names.index(nm) for nm in rig.names]]


def load_library(
    library: PathLike,
    *,
    skeleton: PathLike | None = None,
    rig_file: PathLike | RigFile | None = None,
    root: str | None = None,
    tip: str | None = None,
    timed: bool = False,
) -> Library:
    """A posture library (or, ``timed``, keyframes) and the rig it is for.

    Args:
        library: A USD file (its own skeleton and animation: ``UsdSource.read_animation``)
            or a CSV with ``skeleton`` (a posture CSV, ``erik.io.posture_csv``; ``timed``: a
            robot CSV with ``time_s``, ``erik.io.robot_csv``) in the chain's joint names.
        skeleton: The skeleton of a CSV library (a URDF, a USD file, a preset); refused
            with a USD library, which holds its own.
        rig_file, root, tip: as ``load_rig``.
        timed: Keyframes: times are needed (a USD animation's time codes, a CSV's ``time_s``).
    Raises:
        ErikError: one line naming the file and the fix.
    """
    from .posture_csv import check_library_path

    lib = str(library)
    check_library_path(lib, skeleton)
    suffix = suffix_of(lib)
    if suffix in URDF_SUFFIXES:
        raise ErikError(f"{lib}: a URDF holds no postures; give a posture CSV as the library and --skeleton {lib}")
    if suffix in CSV_SUFFIXES:
        assert skeleton is not None
        loaded = load_rig(skeleton, rig_file=rig_file, root=root, tip=tip)
        rig = loaded.rig
        if timed:
            from .robot_csv import check_robot_csv_zero, read_robot_csv

            # keyframes recorded against another zero would move every joint by the
            # difference: refused (docs/urdf.md, "Robot CSV: the zero it was written against")
            check_robot_csv_zero(lib, rig)
            cols, times, angles = read_robot_csv(lib)
            keys = _csv_columns(lib, rig, tuple(cols), angles)
            return Library(loaded, tuple(f"key_{i:04d}" for i in range(len(keys))), keys, times)
        from .posture_csv import read_posture_csv

        names, postures = read_posture_csv(lib, rig.names)
        return Library(loaded, tuple(names), postures)
    if suffix not in USD_READ_SUFFIXES:
        raise ErikError(f"{lib}: unknown library type {suffix or '(none)'!r}; give a USD file or a CSV (--skeleton)")
    if skeleton is not None:
        raise ErikError(f"--skeleton {skeleton}: is for a CSV library; {lib} holds its own skeleton")
    loaded = load_rig(lib, rig_file=rig_file, root=root, tip=tip)
    anim = loaded.source.read_animation(loaded.rig)
    return Library(loaded, tuple(anim.names), np.array(anim.angles_rad), np.array(anim.times_s), anim.rig)


def resolve_symmetric_endpoint(rig: Rig, flag: bool | None = None) -> bool:
    """Whether the solve treats the end-point as symmetric (paper §3.9), docs/own-rig.md "Symmetry".

    One precedence: the CLI flag or an explicit hyperparameter (``flag``) > the rig's
    declaration (``Rig.symmetric_endpoint``) > off. erik's own files and the presets
    declare it on (as in the paper's evaluation); a Blender export or a URDF is off
    unless its rig file declares it.
    """
    if flag is not None:
        return bool(flag)
    if rig.symmetric_endpoint is not None:
        return bool(rig.symmetric_endpoint)
    return False


def look_at_aim(rig: Rig) -> FloatArray:
    """The aim, in the tip's rest frame, that points to look at become orientations with, shape (3,).

    ``Rig.aim_axis`` (declared, or along the end segment); for a rig whose tip rests
    unrotated (erik's own form, ``M_{n-1}`` = identity) the solver's own aim
    (``erik.error_function.aim_axis``), as before rig files existed.
    """
    from ..error_function import aim_axis

    m = np.asarray(rig.cumulative_rest[-1])
    if abs(abs(float(m[0])) - 1.0) < 1e-15:
        return aim_axis(rig.skeleton)
    assert rig.aim_axis is not None
    return np.array(rig.aim_axis)


def read_targets_for(path: PathLike, rig: Rig) -> TargetSet:
    """A target set for ``rig`` (``erik.io.targets.read_targets``): points aimed with ``look_at_aim``,
    a USD track turned onto the skeleton's up axis (``RigFrame.up_axis``, docs/usd.md "Frames")."""
    from .targets import read_targets

    if suffix_of(str(path)) in USD_READ_SUFFIXES:
        from .usd.tracks import read_targets_usd  # lazy: pxr only for USD files

        return read_targets_usd(pathlib.Path(path), aim=look_at_aim(rig), up_axis=rig.frame.up_axis)
    targets = read_targets(pathlib.Path(path), aim=look_at_aim(rig))
    turn = up_axis_turn("Y", rig.frame.up_axis)
    if turn is not None and suffix_of(str(path)) in CSV_SUFFIXES:
        from .targets_csv import csv_target_kind

        if csv_target_kind(pathlib.Path(path)) == "ypr":
            # yaw/pitch/roll are about a Y-up world's axes (yaw about up): turned onto the
            # skeleton's up axis as a USD track of the other up axis is (docs/own-rig.md "Frames")
            return dataclasses.replace(targets, wxyz=quat_multiply(turn, targets.wxyz))
    return targets


def solver_targets(rig: Rig, tip_wxyz: ArrayLike, target_space: str = "skeleton") -> FloatArray:
    """The solver's targets of tip orientations, shape (T, 4) (w, x, y, z).

    Args:
        rig: The rig the targets are for.
        tip_wxyz: The tip bone's (tip link's) orientations, shape (T, 4): in the
            skeleton's space (``target_space="skeleton"``) or in the world (``"world"``,
            first ``RigFrame.world_to_skeleton``).
    Returns:
        ``Rig.solver_target`` of them (docs/conventions.md §7): ``τ = τ_tip · M_{n-1}⁻¹``;
        for erik's own form (identity rest rotations) the targets as given.
    """
    if target_space not in TARGET_SPACES:
        raise ErikError(f"--target-space must be {' or '.join(TARGET_SPACES)}, got {target_space!r}")
    q = np.asarray(tip_wxyz, dtype=np.float64)
    if target_space == "world":
        q = rig.frame.world_to_skeleton(q)
    return rig.solver_target(q)


__all__ = [
    "TARGET_SPACES",
    "URDF_SUFFIXES",
    "Library",
    "PostureBlindWarning",
    "RigLimitsWarning",
    "LoadedRig",
    "complete_draft",
    "is_urdf",
    "load_library",
    "look_at_aim",
    "posture_blind_message",
    "wider_limits_messages",
    "load_rig",
    "read_draft",
    "read_targets_for",
    "resolve_symmetric_endpoint",
    "warn_if_posture_blind",
    "solver_targets",
]
