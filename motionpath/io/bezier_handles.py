"""The `handles:` of a path file's keyframes (bezier channels) -> `model.bezier.BezierHandles`.

Syntax (docs/path-format.md, "Bezier keys with handles"), per keyframe, per channel:

    handles:
      pan: vector                                   # a type for both sides
      tilt: {left: [-0.4, -2], right: [0.5, 2.5]}   # offsets (dt, dv) from the key: free
      slide: {type: aligned, right: [0.5, 40]}      # aligned: the left side mirrors it
      focus: {left: vector, right: [0.3, 0.1]}      # a type or an offset per side

dt is in the keyframe's time unit (seconds with `t:`, frames with `frame:`), dv in the
channel's unit. Every error is a `PathFileError` at its node.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from motionpath.errors import PathFileError
from motionpath.io.schema import check_keys, item_map, kind_of, number, require_map, suggest
from motionpath.io.yaml_source import YList, YMap
from motionpath.model.bezier import COMPUTED_TYPES, HANDLE_TYPES, BezierHandles

SIDES = ("left", "right")
HANDLE_KEYS = ("type", *SIDES)
NAN2 = (math.nan, math.nan)


def parse_key_handles(
    kf: YMap, i: int, keyed: list[str], interp_of: dict, frames_per_s: float | None
) -> dict[str, tuple[str | None, str | None, tuple, tuple]]:
    """Keyframe i's `handles:` -> per channel (left type, right type, left offset, right
    offset), a type None where the channel's default applies, offsets (dt s, dv) or NaN."""
    if "handles" not in kf:
        return {}
    m = require_map(kf["handles"], kf.at("handles"), f"keyframe {i} handles")
    seconds_per_unit = 1.0 / frames_per_s if "frame" in kf and frames_per_s else 1.0
    out = {}
    for ch, spec in m.items():
        where = f"keyframe {i} handles of {ch!r}"
        if ch not in keyed:
            raise PathFileError(
                f"keyframe {i} handles: {ch!r} is not keyed in this keyframe", m.key_locs[ch]
            )
        if interp_of[ch].type != "bezier":
            raise PathFileError(
                f"keyframe {i} handles: channel {ch!r} uses {interp_of[ch].type} interpolation; "
                "handles need `type: bezier`",
                m.key_locs[ch],
            )
        if isinstance(spec, str):
            kind = _type(spec, m.at(ch), where, needs_offset_ok=False)
            out[ch] = (kind, kind, NAN2, NAN2)
            continue
        spec = require_map(spec, m.at(ch), where)
        check_keys(spec, HANDLE_KEYS, where)
        both = _type(spec["type"], spec.at("type"), where, True) if "type" in spec else None
        types, offsets = [], []
        for side in SIDES:
            kind, offset = both, NAN2
            if side in spec:
                value = spec[side]
                if isinstance(value, str):
                    if both is not None:
                        raise PathFileError(
                            f"{where}: `{side}: {value}` and `type: {both}` both give the "
                            f"{side} handle's type; give one",
                            spec.at(side),
                        )
                    kind = _type(value, spec.at(side), f"{where} {side}", False)
                else:
                    offset = _offset(spec, side, where, seconds_per_unit)
                    if kind is None:
                        kind = "free"
                    elif kind in COMPUTED_TYPES:
                        raise PathFileError(
                            f"{where}: a {kind} handle is computed from the neighbouring keys; "
                            f"drop the {side} offset or use type free or aligned",
                            spec.at(side),
                        )
            types.append(kind)
            offsets.append(offset)
        for side, kind, offset in zip(SIDES, types, offsets, strict=True):
            if kind == "free" and math.isnan(offset[0]):
                raise PathFileError(
                    f"{where}: the {side} handle is free but has no offset; give "
                    f"`{side}: [dt, dv]`",
                    spec.loc,
                )
        if types == ["aligned", "aligned"] and all(math.isnan(o[0]) for o in offsets):
            raise PathFileError(
                f"{where}: aligned handles need an offset on at least one side, "
                "e.g. `right: [dt, dv]`",
                spec.loc,
            )
        out[ch] = (types[0], types[1], offsets[0], offsets[1])
    return out


def _type(value: Any, loc, where: str, needs_offset_ok: bool) -> str:
    if not isinstance(value, str) or value not in HANDLE_TYPES:
        raise PathFileError(
            f"{where}: unknown handle type {kind_of(value)}{suggest(value, HANDLE_TYPES)}", loc
        )
    if not needs_offset_ok and value in ("free", "aligned"):
        raise PathFileError(
            f"{where}: a {value} handle needs its position: write "
            f"`{{type: {value}, left: [dt, dv], right: [dt, dv]}}`",
            loc,
        )
    return value


def _offset(spec: YMap, side: str, where: str, seconds_per_unit: float) -> tuple[float, float]:
    """`left:`/`right:` as [dt, dv] -> (dt s, dv); left handles before the key, right after."""
    value = spec[side]
    if not (isinstance(value, YList) and len(value) == 2):
        raise PathFileError(
            f"{where}: the {side} handle must be a type or an offset [dt, dv] from the key, "
            f"got {kind_of(value)}",
            spec.at(side),
        )
    dt, dv = (number(item_map(value, j), j, f"{where} {side} {n}") for j, n in enumerate("tv"))
    if (side == "left" and dt > 0) or (side == "right" and dt < 0):
        sign = "<= 0 (before the key)" if side == "left" else ">= 0 (after the key)"
        raise PathFileError(
            f"{where}: the {side} handle's dt must be {sign}, got {dt:g}", value.item_locs[0]
        )
    if dt == 0 and dv != 0:
        raise PathFileError(
            f"{where}: the {side} handle has dt 0 but dv {dv:g}: a vertical handle means an "
            "infinite velocity; give it a time offset",
            value.item_locs[0],
        )
    return dt * seconds_per_unit, dv


def check_default_type(m: YMap, what: str, family: str) -> str:
    """An `interpolation:` mapping's `handles:` (bezier only): a computed type."""
    value = m["handles"]
    if family != "bezier":
        raise PathFileError(f"{what}: handles needs `type: bezier`, not {family}", m.at("handles"))
    if value not in COMPUTED_TYPES:
        raise PathFileError(
            f"{what}: the default handle type must be computed, one of "
            f"{', '.join(COMPUTED_TYPES)}; got {kind_of(value)} (free and aligned handles are "
            "given per keyframe)",
            m.at("handles"),
        )
    return value


def with_handles(channel, handle_rows: dict, closed: bool, root: YMap):
    """A bezier channel with its `BezierHandles` (the keyframes' `handles:` over the channel's
    default type); any other channel as it is."""
    if channel.interpolation.type != "bezier":
        return channel
    if closed:
        raise PathFileError(
            f"channel {channel.name!r}: bezier interpolation does not make closed paths (yet); "
            "use `closed: false` or another family",
            root.at("closed"),
        )
    default = channel.interpolation.handles
    count = channel.keys.time_s.size
    left_t, right_t = np.empty(count, dtype=object), np.empty(count, dtype=object)
    left, right = np.full((count, 2), np.nan), np.full((count, 2), np.nan)
    for j, kfi in enumerate(channel.keys.keyframe):
        lt, rt, lo, ro = handle_rows.get((channel.name, int(kfi)), (None, None, NAN2, NAN2))
        left_t[j], right_t[j] = lt or default, rt or default
        left[j], right[j] = lo, ro
    return dataclasses.replace(channel, handles=BezierHandles(left_t, right_t, left, right))
