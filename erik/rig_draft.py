"""A chain as a source file describes it, before a rig file completes it (docs/own-rig.md).

UsdSkel stores no rotation axes, limits or bone length and URDF no end-point aim; the
readers return a ``RigDraft`` with those left blank, and ``RigDraft.complete`` gives the
``erik.rig_model.Rig`` once a rig file (``erik.io.rig_file``) or the file's own erik
attributes have filled them in.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._types import FloatArray
from .errors import SkeletonError
from .rig_model import Rig, RigFrame

#: How a draft's axis was found (``RigDraft.axis_sources``); "" = unknown (the rig file must give it).
AXIS_SOURCES = ("", "erik:axes", "urdf", "animation", "rig file", "blender")


@dataclass(frozen=True, eq=False)
class RigDraft:
    """What a source file (USD, URDF, an armature) says about a chain, before it is complete.

    UsdSkel stores no rotation axes, limits or bone length, URDF no end-point aim; a rig
    file (``erik.io.rig_file``) or the file's own erik attributes fill them in. Unknown
    entries are NaN (arrays) or None; ``complete`` refuses a blank one by the joint's name.

    Attributes:
        names: Joint names of the chain, root to tip, length n.
        rest_rotations: ``R_k`` (w, x, y, z), shape (n, 4), in the parent's rest frame.
        rest_translations: ``t_k``, shape (n, 3) [rig unit].
        local_axes: ``a_k`` in each joint's rest frame, shape (n, 3); NaN rows unknown.
        lower: Lower limits [rad], shape (n,); NaN unknown.
        upper: Upper limits [rad], shape (n,); NaN unknown.
        end_segment: ``e`` in the tip's rest frame, shape (3,), or None (unknown).
        aim_axis: The aim in the tip's rest frame, shape (3,), or None (from ``e``).
        symmetric_endpoint: Declared by the source, or None.
        zero_rule: ``ZERO_RULES`` entry: which transforms the rest rotations came from.
        name: Skeleton name.
        frame: The skeleton's space in the world.
        source: Where it was read, for messages (e.g. ``"arm.usda, prim /Arm/Skel"``).
        axis_sources: How each axis was found (``AXIS_SOURCES``), length n.
    """

    names: tuple[str, ...]
    rest_rotations: FloatArray
    rest_translations: FloatArray
    local_axes: FloatArray
    lower: FloatArray
    upper: FloatArray
    end_segment: FloatArray | None = None
    aim_axis: FloatArray | None = None
    symmetric_endpoint: bool | None = None
    zero_rule: str = "rest"
    name: str = "rig"
    frame: RigFrame = field(default_factory=RigFrame)
    source: str = ""
    axis_sources: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.names)
        object.__setattr__(self, "names", tuple(self.names))
        for f, shape in (("local_axes", (n, 3)), ("lower", (n,)), ("upper", (n,))):
            a = np.array(getattr(self, f), dtype=np.float64)
            if a.shape != shape:
                raise SkeletonError(f"rig draft {self.name!r}: {f} must have shape {shape}, got {a.shape}")
            a.flags.writeable = False
            object.__setattr__(self, f, a)
        src = tuple(self.axis_sources) or tuple("" if np.isnan(a).any() else "rig file" for a in self.local_axes)
        if len(src) != n:
            raise SkeletonError(f"rig draft {self.name!r}: axis_sources must have {n} entries")
        object.__setattr__(self, "axis_sources", src)

    @property
    def n_joints(self) -> int:
        return len(self.names)

    def missing(self) -> list[str]:
        """What ``complete`` would refuse, one readable item per gap (empty when complete)."""
        out = []
        for k, nm in enumerate(self.names):
            gaps = [
                w
                for w, bad in (
                    ("axis", np.isnan(self.local_axes[k]).any()),
                    ("min", np.isnan(self.lower[k])),
                    ("max", np.isnan(self.upper[k])),
                )
                if bad
            ]
            if gaps:
                out.append(f"joint {nm!r}: no {' / '.join(gaps)}")
        if self.end_segment is None:
            out.append("no end segment")
        return out

    def complete(self) -> Rig:
        """The ``Rig``; SkeletonError naming the source and every blank joint when something is unknown."""
        gaps = self.missing()
        if gaps:
            where = f"{self.source}: " if self.source else ""
            raise SkeletonError(f"{where}rig incomplete: {'; '.join(gaps)} (declare them in the rig file)")
        assert self.end_segment is not None
        return Rig(
            self.names,
            self.rest_rotations,
            self.rest_translations,
            self.local_axes,
            self.lower,
            self.upper,
            self.end_segment,
            aim_axis=self.aim_axis,
            symmetric_endpoint=self.symmetric_endpoint,
            zero_rule=self.zero_rule,
            name=self.name,
            frame=self.frame,
        )
