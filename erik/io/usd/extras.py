"""Per-frame and constant ``erik:`` data on an Animation prim (docs/usd.md).

Shared by the writer of erik's own form (``write``) and the writer onto a user's
skeleton (``write_source``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from pxr import Sdf, Usd

from ..._types import FloatArray
from ...errors import ErikError
from .stage import quat_to_gf


def plain(v: Any) -> Any:
    """``v`` with numpy scalars (and the items of lists / arrays) as Python bool, int, float."""
    if isinstance(v, (np.bool_, bool)):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    if isinstance(v, (list, tuple, np.ndarray)):
        return [plain(x) for x in v]
    return v


def value_type(v: Any) -> Any:
    """The ``Sdf.ValueTypeNames`` entry that stores ``v``."""
    T = Sdf.ValueTypeNames
    if isinstance(v, (bool, np.bool_)):
        return T.Bool
    if isinstance(v, (int, np.integer)):
        return T.Int
    if isinstance(v, (float, np.floating)):
        return T.Double
    if isinstance(v, str):
        return T.String
    if isinstance(v, (list, tuple, np.ndarray)):
        first = v[0] if len(v) else ""
        if isinstance(first, str):
            return T.StringArray
        if isinstance(first, (int, np.integer)) and not isinstance(first, (bool, np.bool_)):
            return T.IntArray
        return T.DoubleArray
    raise ErikError(f"cannot store a value of type {type(v).__name__} in USD")


def write_extras(
    prim: Any,
    time_codes: FloatArray,
    frame_data: Mapping[str, Any] | None,
    stage_data: Mapping[str, Any] | None,
) -> None:
    """``frame_data`` as time-sampled and ``stage_data`` as constant custom attributes of ``prim``.

    Args:
        time_codes: Shape (F,).
        frame_data: ``{"erik:attrName": values (F,)}`` (an array (F, 4) is written as quatd (w, x, y, z)).
        stage_data: ``{"erik:attrName": value}``.
    """
    F = len(time_codes)
    for key, values in (frame_data or {}).items():
        if len(values) != F:
            raise ErikError(f"frame_data[{key!r}]: {len(values)} values for {F} frames")
        if isinstance(values, np.ndarray) and values.ndim == 2 and values.shape[1] == 4:
            attr = prim.CreateAttribute(key, Sdf.ValueTypeNames.Quatd, custom=True)
            for t, v in zip(time_codes, values, strict=False):
                attr.Set(quat_to_gf(v), Usd.TimeCode(float(t)))
            continue
        items = list(values)
        attr = prim.CreateAttribute(key, value_type(items[0]), custom=True)
        for t, v in zip(time_codes, items, strict=False):
            attr.Set(plain(v), Usd.TimeCode(float(t)))
    for key, value in (stage_data or {}).items():
        prim.CreateAttribute(key, value_type(value), custom=True).Set(plain(value))
