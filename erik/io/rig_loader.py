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

import os
import pathlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._types import ArrayLike, FloatArray
from ..errors import ErikError, FileFormatError
from ..rig_draft import RigDraft
from ..rig_model import Rig
from .formats import USD_READ_SUFFIXES, suffix_of
from .rig_file import RigFile, read_rig_file

PathLike = str | os.PathLike[str]

#: URDF robot descriptions.
URDF_SUFFIXES: tuple[str, ...] = (".urdf",)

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


def is_urdf(path: PathLike) -> bool:
    """Whether ``path`` names a URDF file."""
    return suffix_of(str(path)) in URDF_SUFFIXES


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
            skeleton table (``.json`` / ``.toml``, erik.io.skeleton_file).
        rig_file: A rig file (path or ``RigFile``) to complete the draft (``RigFile.apply``).
        root, tip: The chain's first and last joint (USD joint names; URDF link names);
            default: the rig file's ``root`` / ``tip``, else the reader's own choice.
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
    suffix = suffix_of(spec)
    given = root is not None or tip is not None
    root = root if root is not None else (rf.root if rf is not None else None)
    tip = tip if tip is not None else (rf.tip if rf is not None else None)
    if suffix in URDF_SUFFIXES:
        from .urdf import read_urdf  # lazy: erik.io.urdf only for URDF files

        src: Any = read_urdf(pathlib.Path(spec), root=root, tip=tip)
        return LoadedRig(complete_draft(src.draft, rf, spec), src)
    if suffix in USD_READ_SUFFIXES:
        from .usd import read_usd_source  # lazy: pxr only for USD files

        src = read_usd_source(pathlib.Path(spec), root=root, tip=tip)
        return LoadedRig(complete_draft(src.draft, rf, spec), src)
    from .skeleton_file import load_skeleton

    if given:
        raise ErikError(f"{spec}: --root / --tip choose a chain in a USD or URDF skeleton; {spec} is one chain already")
    rig = Rig.canonical(load_skeleton(spec), symmetric_endpoint=True)
    return LoadedRig(rf.apply(_draft_of(rig)) if rf is not None else rig, None)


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
    "LoadedRig",
    "complete_draft",
    "is_urdf",
    "load_rig",
    "resolve_symmetric_endpoint",
    "solver_targets",
]
