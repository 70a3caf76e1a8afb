"""The handles of a Bezier channel's keys, as a path file gives them (no numerics here).

Handle types are Blender's graph-editor types (`DNA_curve_types.h`, enum `eBezTriple_Handle`):
`free` (HD_FREE), `auto` (HD_AUTO), `vector` (HD_VECT), `aligned` (HD_ALIGN) and
`auto-clamped` (HD_AUTO_ANIM). Their positions are computed by
`motionpath.splines.bezier_keys.handle_positions`, which follows Blender's own code.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionpath.model.record import ArrayRecord

#: The handle types, as a path file spells them.
HANDLE_TYPES = ("free", "aligned", "vector", "auto", "auto-clamped")
#: Types whose position Blender computes from the neighbouring keys (an offset is not given).
COMPUTED_TYPES = ("vector", "auto", "auto-clamped")
#: The handle type of a key whose file names none (Blender's default for new keys).
DEFAULT_HANDLE_TYPE = "auto-clamped"


@dataclass(frozen=True, eq=False)
class BezierHandles(ArrayRecord):
    """Per key (K,): the handle type on the left (before the key) and the right side, and the
    handle offsets from the key as (dt s, dv unit) rows (K, 2), NaN where the type computes
    it (or where an aligned handle takes the other side's length)."""

    left_type: np.ndarray
    right_type: np.ndarray
    left: np.ndarray
    right: np.ndarray

    @classmethod
    def uniform(cls, count: int, kind: str = DEFAULT_HANDLE_TYPE) -> BezierHandles:
        """`count` keys with computed handles of one type on both sides."""
        types = np.array([kind] * count, dtype=object)
        nan = np.full((count, 2), np.nan)
        return cls(types, types.copy(), nan, nan.copy())
