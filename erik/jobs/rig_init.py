"""``erik rig init``: a commented rig file for a skeleton, to finish by hand (docs/own-rig.md).

``run_rig_init`` reads what the skeleton file says about its chain
(``erik.io.rig_loader.read_draft``: a USD export, a URDF, a preset), writes the template
(``erik.io.rig_file.write_rig_template``) and returns what it found: which axes it took
from the file or guessed from the animation, which are blank, which limits are to be
set. cli/rig.py prints it.
"""

from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass

import numpy as np

from ..errors import ErikError
from ..io.rig_file import write_rig_template
from ..io.rig_loader import read_draft

#: The rig file ``erik rig init SKELETON`` writes when ``-o`` is not given: next to the
#: skeleton, ``<stem>.rig.toml``.
RIG_SUFFIX = ".rig.toml"


@dataclass(frozen=True)
class RigInitSummary:
    """What ``run_rig_init`` wrote.

    Attributes:
        skeleton: The skeleton file read.
        out: The rig file written.
        names: The chain's joints, root to tip.
        axes: ``(joint, how)`` of every axis filled in (how: ``RigDraft.axis_sources``).
        blank: Joints whose axis is left blank (to be filled in before ``--rig`` accepts the file).
        unset_limits: Joints whose limits were written as ±180° (to be set).
        notes: The reader's notes (a rest rule chosen, a range narrowed), one line each.
    """

    skeleton: pathlib.Path
    out: pathlib.Path
    names: tuple[str, ...]
    axes: tuple[tuple[str, str], ...]
    blank: tuple[str, ...]
    unset_limits: tuple[str, ...]
    notes: tuple[str, ...] = ()


def default_rig_path(skeleton: pathlib.Path) -> pathlib.Path:
    """``arm.usda`` → ``arm.rig.toml`` (next to it)."""
    return skeleton.with_name(skeleton.stem + RIG_SUFFIX)


def run_rig_init(
    skeleton: pathlib.Path,
    *,
    out: pathlib.Path | None = None,
    root: str | None = None,
    tip: str | None = None,
    force: bool = False,
) -> RigInitSummary:
    """Write the rig file template of ``skeleton``'s chain.

    Args:
        skeleton: A USD file, a URDF, a preset name or a skeleton table.
        out: The rig file (default ``default_rig_path``); an existing one is kept
            unless ``force`` (it may hold limits set by hand).
        root, tip: The chain (USD joint names, URDF link names).
    Raises:
        ErikError: ``out`` exists (and not ``force``), is not a ``.toml``, or the skeleton
            cannot be read.
    """
    target = default_rig_path(skeleton) if out is None else out
    if target.suffix.lower() != ".toml":
        raise ErikError(f"-o {target}: a rig file must end in .toml")
    if target.exists() and not force:
        raise ErikError(f"{target}: exists (it may hold limits set by hand); pass --force to overwrite it")
    if target.resolve() == skeleton.resolve():
        raise ErikError(f"-o {target}: is the skeleton itself")
    draft, src = read_draft(skeleton, root=root, tip=tip)
    urdf = type(src).__name__ == "UrdfSource"
    write_rig_template(
        target,
        draft,
        skeleton_path=skeleton,
        root=src.root if urdf else None,
        tip=src.tip if urdf else None,
    )
    known = [bool(np.all(np.isfinite(a))) for a in draft.local_axes]
    unset = tuple(
        nm
        for nm, lo, hi in zip(draft.names, draft.lower, draft.upper, strict=True)
        if not (math.isfinite(float(lo)) and math.isfinite(float(hi)))
    )
    return RigInitSummary(
        skeleton,
        target,
        draft.names,
        tuple((nm, how) for nm, how, k in zip(draft.names, draft.axis_sources, known, strict=True) if k),
        tuple(nm for nm, k in zip(draft.names, known, strict=True) if not k),
        unset,
        tuple(getattr(src, "notes", ()) or ())
        + _blind_note(draft, skeleton, not any(k is False for k in known) and not unset)
        + _zero_end_note(draft, skeleton),
    )


def _zero_end_note(draft: object, skeleton: pathlib.Path) -> tuple[str, ...]:
    """A note when the skeleton gives a zero end segment (a URDF whose tip link sits on
    the last joint's origin): the posture term cannot see the last joint's direction
    (docs/urdf.md, "The end-point is the tip link's frame")."""
    end = getattr(draft, "end_segment", None)
    if end is None or float(np.linalg.norm(end)) > 1e-12:
        return ()
    names = getattr(draft, "names", ("?",))
    return (
        f"{skeleton}: the tip sits on the origin of joint {names[-1]!r}, so the end segment is zero and the "
        "posture term cannot see that joint's direction; give the tool's length in the rig file "
        "(end_segment = [0.0, 0.0, 0.1] is 0.1 m along the tip's +Z)",
    )


def _blind_note(draft: object, skeleton: pathlib.Path, complete: bool) -> tuple[str, ...]:
    """``erik.io.rig_loader.posture_blind_message`` as a note, when the chain is complete
    enough to tell (every axis and limit known: a URDF)."""
    if not complete:
        return ()
    from ..io.rig_loader import complete_draft, posture_blind_message

    try:
        message = posture_blind_message(complete_draft(draft, None, str(skeleton)), str(skeleton))  # type: ignore[arg-type]
    except ErikError:
        return ()
    return () if message is None else (message,)
