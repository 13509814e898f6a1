"""The add-on's session state: what Live, the operators and the panel share.

One ``STATE`` per Blender session. The modules that change it (``live``, ``ops``,
``engine`` while Bake / Export step through frames) and the one that shows it (``ui``)
all import it from here; this module imports none of them, so the dependency goes one
way. No ``bpy`` here.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any


class Rate:
    """Solves per second over a sliding window (shown in the panel)."""

    def __init__(self, window_s: float = 2.0) -> None:
        self.window_s = window_s
        self.stamps: list[float] = []
        self.last_ms = math.nan

    def add(self, seconds: float) -> None:
        """Count one solve that took ``seconds`` [s]."""
        now = time.perf_counter()
        self.stamps.append(now)
        self.last_ms = seconds * 1e3
        while self.stamps and now - self.stamps[0] > self.window_s:
            self.stamps.pop(0)

    def per_second(self) -> float:
        """Solves per second [1/s] over the window (0 with fewer than two solves)."""
        if len(self.stamps) < 2:
            return 0.0
        span = self.stamps[-1] - self.stamps[0]
        return (len(self.stamps) - 1) / span if span > 0 else 0.0


class SessionState:
    """Live solving's memory between two updates.

    Attributes:
        suspended: > 0 while Bake / Export step through frames (Live does not solve then).
        busy: True during a Live update (our own pose write must not start another).
        last_input: Key of the last Live solve's input (τ, Ψ), or None.
        previous: Last solution (n,) [rad] (Live's or Solve Now's), Solve Now's warm start, or None.
        last_result: The last Live ``erik.Result`` (the solution, before the filter), or None.
        stepper: Live's ``erik.sequence.Stepper`` (solver + filter state), or None: the next
            Live update starts a new take (docs/blender.md, "Live, Bake and the filter report").
        last_frame: The scene frame Live last stepped, or None.
        last_frame_result: The last Live ``erik.sequence.FrameResult``, or None.
        last_converged: Whether the pose shown meets the threshold honestly (Live:
            ``motion.shown_converged``; Solve Now: ``motion.honest_converged``).
        bake: The last Bake's ``motion.BakeSummary`` (the panel shows it), or None.
        message: One line for the panel.
        rate: Live solves per second.
        solves: Live solves since the last reset.
    """

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.suspended = 0
        self.busy = False
        self.last_input: tuple[Any, ...] | None = None
        self.previous: Any = None
        self.last_result: Any = None
        self.stepper: Any = None
        self.last_frame: int | None = None
        self.last_frame_result: Any = None
        self.last_converged = False
        self.bake: Any = None
        self.message = ""
        self.rate = Rate()
        self.solves = 0


STATE = SessionState()


def new_take() -> None:
    """Forget Live's stepper: the next Live update starts a new take (a cold solve, the
    filter at rest at its solution), as a Bake starting at that frame would."""
    STATE.stepper = None
    STATE.last_frame = None
    STATE.last_input = None


@contextmanager
def live_suspended() -> Iterator[None]:
    """Keep Live from solving while the block steps the scene through frames."""
    STATE.suspended += 1
    try:
        yield
    finally:
        STATE.suspended -= 1
