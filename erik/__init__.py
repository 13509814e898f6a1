"""erik: expressive inverse kinematics (ERIK, Ribeiro & Paiva 2019) and classic IK solvers.

``import erik`` needs numpy only (numba, when present, compiles the kernels).
"""

import sys as _sys

from . import motion_filter as motion_filter
from . import registry as registry
from ._version import __version__ as __version__
from .error_function import ErrorTerms as ErrorTerms
from .error_function import score as score
from .errors import CalibrationError as CalibrationError
from .errors import ErikError as ErikError
from .errors import FileFormatError as FileFormatError
from .errors import HardwareError as HardwareError
from .errors import ParameterError as ParameterError
from .errors import SkeletonError as SkeletonError
from .errors import SolverError as SolverError
from .errors import TargetError as TargetError
from .hyperparameters import Hyperparameters as Hyperparameters
from .interface import IKSolver as IKSolver
from .kinematics import Pose as Pose
from .kinematics import forward_kinematics as forward_kinematics
from .look_at import LookAtResult as LookAtResult
from .look_at import solve_look_at as solve_look_at
from .presets import PRESET_NAMES as PRESET_NAMES
from .presets import preset as preset
from .result import BatchResult as BatchResult
from .result import Result as Result
from .rig_draft import RigDraft as RigDraft
from .rig_model import Rig as Rig
from .rig_model import RigFrame as RigFrame
from .sequence import Stepper as Stepper
from .sequence import solve_sequence as solve_sequence
from .sequence_types import FilterSpec as FilterSpec
from .sequence_types import FrameResult as FrameResult
from .sequence_types import LookAtSpec as LookAtSpec
from .sequence_types import SequenceResult as SequenceResult
from .skeleton import Joint as Joint
from .skeleton import Skeleton as Skeleton
from .solver import Solver as Solver

# Older module names, aliased once: ``erik.solvers`` is ``erik.registry`` and
# ``erik.filter`` (which shadowed a builtin) is ``erik.motion_filter``.
solvers = registry
_sys.modules[__name__ + ".solvers"] = registry
_sys.modules[__name__ + ".filter"] = motion_filter


def __getattr__(name: str) -> object:
    # ``erik.filter`` as an attribute too, without a module-level name that shadows a builtin
    if name == "filter":
        return motion_filter
    raise AttributeError(f"module 'erik' has no attribute {name!r}")


__all__ = [
    "BatchResult",
    "CalibrationError",
    "ErikError",
    "ErrorTerms",
    "FileFormatError",
    "FilterSpec",
    "FrameResult",
    "HardwareError",
    "Hyperparameters",
    "IKSolver",
    "Joint",
    "LookAtResult",
    "LookAtSpec",
    "ParameterError",
    "PRESET_NAMES",
    "Pose",
    "Result",
    "Rig",
    "RigDraft",
    "RigFrame",
    "SequenceResult",
    "Skeleton",
    "SkeletonError",
    "Solver",
    "SolverError",
    "Stepper",
    "TargetError",
    "forward_kinematics",
    "motion_filter",
    "preset",
    "registry",
    "score",
    "solve_look_at",
    "solve_sequence",
    "solvers",
]
