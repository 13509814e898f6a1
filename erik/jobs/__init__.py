"""Jobs: whole tasks behind the CLI's commands, returning summary values (never CLI text).

- ``erik.jobs.warp``: ``erik warp``, a posture library × a target set (docs/warp.md).
- ``erik.jobs.animate``: ``erik animate``, keyframes along a target track, then the
  motion filter (docs/warp.md).
- ``erik.jobs.demo``: ``erik demo``, a posture sweep × an orientation cloud.
- ``erik.jobs.rig_init``: ``erik rig init``, a rig file template for a skeleton (docs/own-rig.md).
- ``erik.jobs.outputs``: output checks and writers shared by warp and animate.

Importing this package needs numpy only; the jobs import OpenUSD when they read or
write USD. The solving steps alone are ``erik.jobs.warp.warp`` and
``erik.jobs.animate.animate`` (not re-exported here: their names are the modules').
"""

from .animate import DEFAULT_FILTER as DEFAULT_FILTER
from .animate import DEFAULT_RATE_HZ as DEFAULT_RATE_HZ
from .animate import AnimatePlan as AnimatePlan
from .animate import AnimateRun as AnimateRun
from .animate import AnimateSummary as AnimateSummary
from .animate import filter_params as filter_params
from .animate import frame_times as frame_times
from .animate import interpolate_postures as interpolate_postures
from .animate import run_animate as run_animate
from .demo import DemoSummary as DemoSummary
from .demo import Stats as Stats
from .demo import run_demo as run_demo
from .rig_init import RigInitSummary as RigInitSummary
from .rig_init import run_rig_init as run_rig_init
from .warp import DEFAULT_FPS as DEFAULT_FPS
from .warp import Progress as Progress
from .warp import WarpPlan as WarpPlan
from .warp import WarpRun as WarpRun
from .warp import WarpSummary as WarpSummary
from .warp import run_warp as run_warp
from .warp import select_postures as select_postures
from .warp import use_threads as use_threads

__all__ = [
    "DEFAULT_FILTER",
    "DEFAULT_FPS",
    "DEFAULT_RATE_HZ",
    "AnimatePlan",
    "AnimateRun",
    "AnimateSummary",
    "DemoSummary",
    "Progress",
    "RigInitSummary",
    "Stats",
    "WarpPlan",
    "WarpRun",
    "WarpSummary",
    "filter_params",
    "frame_times",
    "interpolate_postures",
    "run_animate",
    "run_demo",
    "run_rig_init",
    "select_postures",
    "use_threads",
]
