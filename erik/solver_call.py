"""The compiled call of one ``erik.Solver.solve``: the lean path of issue 12 item 5.

``Solver.solve`` makes one call into compiled code per solve, and what numba charges for
crossing into it is mostly *unboxing* (``benchmarks/call_entry.py``, empty compiled
bodies given the very argument types, 2026-12-15): the ``Dispatcher`` resolving the
type of every argument on every call ≈ 1.9 µs; the named bundles (``Chain``, ``Lut``,
``KernelParams``, ``Scratch``: 26 arrays, each a meminfo to make) unboxed field by field
≈ 3.3 µs even without dispatch; one StructRef and four arrays through the compiled
entry point ≈ 0.5 µs (no argument at all: 0.04 µs). So:

* the bundles of one Solver live in one ``Bundle`` — a numba StructRef when compiled
  (unboxed as a single pointer), a plain named tuple as Python;
* ``make_call`` compiles ``solve_call`` for one explicit signature (target, posture and
  previous float64 1-D of any stride, ``out`` contiguous) and hands out its entry point,
  which the Solver calls directly (no dispatch); ``cache=True`` holds, so a fresh
  process loads it from disk (``tests/test_jit_cache.py``);
* ``solve_call`` does in compiled code what cost microseconds as numpy calls: the
  target's unit-length check and its normalisation (the very operations of
  ``erik.inputs.unit_rows``, so a batch sees the same bits), the length checks, the
  copies into the scratch frames, the solve (``erik_solve``, finiteness checks
  included) and the copy of the solution into the caller's fresh array (cheaper than
  boxing an array numba allocated: ≈ 0.3 µs);
* it calls ``erik_solve`` with ``has_prev`` as a constant in each branch, so numba
  compiles it for ``Literal[bool]`` — the False one is the specialisation the batch
  kernel runs (``erik._erik_batch``), without the continuity branches: ≈ 0.8 µs less
  per paper-mode call than passing the run-time bool on.

A call it cannot take (wrong length, a target off unit length or not finite) comes
back with ``REFUSED``, a non-finite posture or previous with ``CODE_BAD_POSTURE`` /
``CODE_BAD_PREVIOUS``: the Solver then runs its full validation, which raises the
error message (or, in the narrow band where the two tolerances differ, solves).
The Solver's own tests (type, dtype, ``ndim``) come first: numba's entry point checks
neither dtype nor dimensions.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple, cast

from ._erik_base import ST_HALF_TURN, ST_LITERAL, Chain, Lut, Scratch
from ._erik_pipeline import erik_solve
from ._jit import JIT_ENABLED, njit
from ._types import FloatArray
from .hyperparameters import KernelParams

#: ``solve_call`` could not take these arrays (the Solver validates them in full).
REFUSED = -9

#: The fast path's unit-length tolerance: a little inside ``erik.inputs.check_target``'s
#: 1e-3, so that whatever it accepts the full check accepts too (its norm is summed
#: differently and may differ in the last bit); a target in between takes the full path.
FAST_TOLERANCE = 0.999e-3

#: What ``solve_call`` returns: (code, combined, orientation, posture, iterations,
#: literal orientation, half-turn used).
CallOutput = tuple[int, float, float, float, int, float, bool]


class Bundle(NamedTuple):
    """The named bundles of one Solver, as ``solve_call`` reads them (plain Python)."""

    chain: Chain
    lut: Lut
    prm: KernelParams
    s: Scratch


@njit
def solve_call(
    box: Bundle,
    target: FloatArray,
    posture: FloatArray,
    previous: FloatArray,
    has_prev: bool,
    checked: bool,
    out: FloatArray,
) -> CallOutput:
    """One solve from the caller's arrays (float64, 1-D, any stride, never written).

    Args:
        box: the Solver's ``Bundle``.
        target: τ (4,) (w, x, y, z); when ``checked`` already validated and normalised,
            else checked here (within ``FAST_TOLERANCE`` of unit length, finite) and
            normalised as ``erik.inputs.unit_rows`` does.
        posture: Ψ (n,) [rad]; previous: (n,) [rad], read only when ``has_prev``.
        out: (n,) float64 contiguous, receives the solution Θ [rad] (``s.best``).
    Returns:
        ``(code, combined, orientation, posture error, iterations, literal orientation
        error, half-turn used)`` (``erik._erik_base.literal_orientation``): the ``CODE_*``
        status of ``erik_solve``, or ``REFUSED`` / a negative ``CODE_BAD_*`` (nothing
        solved, ``out`` not written).
    """
    s = box.s
    n = s.posture.shape[0]
    if target.shape[0] != 4 or posture.shape[0] != n or (has_prev and previous.shape[0] != n) or out.shape[0] != n:
        return REFUSED, 0.0, 0.0, 0.0, 0, 0.0, False
    tg = s.target
    if checked:
        for i in range(4):
            tg[i] = target[i]
    else:
        w, x, y, z = target[0], target[1], target[2], target[3]
        nn = math.sqrt(((w * w + x * x) + y * y) + z * z)  # erik.inputs.unit_rows, term by term
        if not abs(nn - 1.0) <= FAST_TOLERANCE:  # also refuses NaN and infinity
            return REFUSED, 0.0, 0.0, 0.0, 0, 0.0, False
        tg[0] = w / nn
        tg[1] = x / nn
        tg[2] = y / nn
        tg[3] = z / nn
    for k in range(n):
        s.posture[k] = posture[k]
    # has_prev as a constant: numba compiles erik_solve once per value (Literal[bool]),
    # the False one the very specialisation the batch kernel runs (erik._erik_batch),
    # without the continuity branches (≈ 0.8 µs a paper-mode call, benchmarks/call_entry.py)
    if has_prev:
        for k in range(n):
            s.previous[k] = previous[k]
        code = erik_solve(box.chain, box.lut, box.prm, s, True)
    else:
        code = erik_solve(box.chain, box.lut, box.prm, s, False)
    if code < 0:
        return code, 0.0, 0.0, 0.0, 0, 0.0, False
    for k in range(n):
        out[k] = s.best[k]
    st = s.state
    return code, st[0], st[1], st[2], int(st[3]), st[ST_LITERAL], st[ST_HALF_TURN] != 0.0


if JIT_ENABLED:
    from numba.core import types as _nbtypes
    from numba.experimental import structref as _structref

    @_structref.register
    class _BundleType(_nbtypes.StructRef):
        """numba type of the compiled ``Bundle`` (fields typed from the values given)."""

        def preprocess_fields(self, fields: object) -> tuple[tuple[str, object], ...]:
            return tuple((name, _nbtypes.unliteral(typ)) for name, typ in fields)  # type: ignore[attr-defined]

    class _CompiledBundle(_structref.StructRefProxy):
        """Python handle of a compiled ``Bundle``: one pointer to unbox per call."""

    _structref.define_proxy(_CompiledBundle, _BundleType, list(Bundle._fields))

    @njit
    def _new_bundle(chain: Chain, lut: Lut, prm: KernelParams, s: Scratch) -> object:
        return _CompiledBundle(chain, lut, prm, s)


def make_call(chain: Chain, lut: Lut, prm: KernelParams, s: Scratch) -> tuple[Bundle, Callable[..., CallOutput]]:
    """The bundle and the callable of ``solve_call`` for one Solver.

    Compiled: a StructRef bundle and the compiled entry point of ``solve_call`` for one
    explicit signature (target, posture and previous float64 1-D of any stride, ``out``
    contiguous), called without numba's per-call type dispatch; ``Dispatcher.compile``
    loads it from the on-disk cache when it is there. Plain Python: a ``Bundle`` and
    ``solve_call`` itself.
    """
    if not JIT_ENABLED:
        return Bundle(chain, lut, prm, s), solve_call
    box = cast(Bundle, _new_bundle(chain, lut, prm, s))  # same fields, read the same way
    return box, cast(Callable[..., CallOutput], cast(Any, solve_call).compile(entry_signature(box)))


def entry_signature(box: object) -> tuple[object, ...]:
    """numba argument types of ``solve_call``'s entry point for ``box`` (a compiled ``Bundle``)."""
    from numba import typeof
    from numba.core import types

    strided = types.Array(types.float64, 1, "A")
    return (typeof(box), strided, strided, strided, types.boolean, types.boolean, types.Array(types.float64, 1, "C"))
