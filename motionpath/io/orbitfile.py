"""The `orbit:` part of a path file: an exact circle or arc for a channel group, as the keys of a
degree-2 NURBS (`motionpath.splines.nurbs.orbit_keys`, Piegl and Tiller's Algorithm A7.1).

    orbit:
      group: position          # or channels: [x, y, z]; default: the group `position`
      centre: [0, 0, 1.5]      # one number per channel, in their unit
      radius: 4
      normal: [0, 0, 1]        # 3 channels: the plane's normal (alias axis:), or plane: [x, y]
      start_deg: 0             # from the plane's first axis towards its second
      sweep_deg: 360           # negative: clockwise about the normal
      t: [0, 12]               # start and end (s); default: the first and last keyframe

Every error is a `PathFileError` at the node. Format: docs/path-format.md, "Orbits".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionpath.errors import PathFileError, SourceLocation
from motionpath.io.schema import (
    MAX_TIME_S,
    MIN_KEY_GAP_S,
    check_keys,
    item_map,
    kind_of,
    number,
    require_map,
    suggest,
)
from motionpath.io.yaml_source import YList, YMap
from motionpath.splines.nurbs import orbit_keys, plane_axes

ORBIT_KEYS = (
    "group",
    "channels",
    "centre",
    "radius",
    "normal",
    "axis",
    "plane",
    "start_deg",
    "sweep_deg",
    "t",
)


@dataclass(frozen=True, eq=False)
class Orbit:
    """An orbit's channels and the keys it makes for them: times (K,) s, control points
    (K, channels), weights (K,), knots (K+3,) s; `loc` is where `orbit:` is."""

    names: tuple[str, ...]
    time_s: np.ndarray
    control: np.ndarray
    weights: np.ndarray
    knots: np.ndarray
    sweep_deg: float
    loc: SourceLocation
    sweep_loc: SourceLocation


def _names(m: YMap, root: YMap, declared: list[str]) -> tuple[str, ...]:
    groups = root.get("groups")
    groups = groups if isinstance(groups, YMap) else YMap()
    if "group" in m and "channels" in m:
        raise PathFileError("orbit: give `group:` or `channels:`, not both", m.at("channels"))
    if "channels" in m:
        seq, where = m["channels"], m.at("channels")
    else:
        if "group" in m:
            name = m["group"]
            if name not in groups:
                known = suggest(name, list(groups)) if groups else "; the file defines no groups"
                raise PathFileError(f"orbit: {name!r} is not a group{known}", m.at("group"))
        elif "position" in groups:
            name = "position"
        elif len(groups) == 1:
            name = next(iter(groups))
        else:
            raise PathFileError(
                "orbit: name its channels with `group:` or `channels:` (the file has no group "
                "`position`)",
                m.loc,
            )
        seq, where = groups[name], groups.at(name)
    if not isinstance(seq, YList) or len(seq) not in (2, 3):
        raise PathFileError(
            f"an orbit moves 2 or 3 channels (a plane or space), got {kind_of(seq)}", where
        )
    names = []
    for i, n in enumerate(seq):
        loc = seq.item_locs[i]
        if n not in declared:
            raise PathFileError(f"orbit: unknown channel {n!r}{suggest(n, declared)}", loc)
        if n in names:
            raise PathFileError(f"orbit: channel {n!r} is named twice", loc)
        names.append(str(n))
    return tuple(names)


def _vector(m: YMap, key: str, width: int) -> np.ndarray:
    value = m[key]
    if not isinstance(value, YList) or len(value) != width:
        got = f"{len(value)} values" if isinstance(value, YList) else kind_of(value)
        raise PathFileError(
            f"orbit {key} must be a list of {width} numbers (one per channel), got {got}",
            m.at(key),
        )
    return np.array([number(item_map(value, i), i, f"orbit {key}") for i in range(width)])


def _plane(m: YMap, names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """The plane's orthonormal axes (x_axis, y_axis) in channel coordinates."""
    given = [k for k in ("normal", "axis", "plane") if k in m]
    if len(given) > 1:
        raise PathFileError(
            f"orbit: give one of `normal:`, `axis:` or `plane:`, not {' and '.join(given)}",
            m.at(given[1]),
        )
    width = len(names)
    if not given:
        return np.eye(width)[0], np.eye(width)[1]
    key = given[0]
    if key == "plane":
        seq = m["plane"]
        if not isinstance(seq, YList) or len(seq) != 2 or any(n not in names for n in seq):
            raise PathFileError(
                f"orbit plane must name two of its channels ({', '.join(names)}), e.g. "
                f"[{names[0]}, {names[1]}], got {kind_of(seq)}",
                m.at("plane"),
            )
        a, b = names.index(seq[0]), names.index(seq[1])
        if a == b:
            raise PathFileError("orbit plane names one channel twice", m.at("plane"))
        return np.eye(width)[a], np.eye(width)[b]
    if width != 3:
        raise PathFileError(
            f"orbit {key}: a normal needs 3 channels; an orbit of 2 lies in their plane",
            m.at(key),
        )
    normal = _vector(m, key, 3)
    if not np.linalg.norm(normal) > 0:
        raise PathFileError(f"orbit {key} must not be zero", m.at(key))
    return plane_axes(normal)


def parse_orbit(root: YMap, declared: list[str], key_times: list[float]) -> Orbit | None:
    """The file's `orbit:` (None without one); `key_times` are the keyframes' times (s)."""
    if "orbit" not in root:
        return None
    m = require_map(root["orbit"], root.at("orbit"), "`orbit`")
    check_keys(m, ORBIT_KEYS, "`orbit`")
    names = _names(m, root, declared)
    for key in ("centre", "radius", "sweep_deg"):
        if key not in m:
            raise PathFileError(f"orbit needs `{key}:`", m.loc)
    centre = _vector(m, "centre", len(names))
    radius = number(m, "radius", "orbit radius", positive=True)
    x_axis, y_axis = _plane(m, names)
    start = number(m, "start_deg", "orbit start_deg", lo=-3600, hi=3600) if "start_deg" in m else 0
    sweep = number(m, "sweep_deg", "orbit sweep_deg", lo=-360, hi=360)
    if sweep == 0:
        raise PathFileError("orbit sweep_deg must not be 0", m.at("sweep_deg"))
    if "t" in m:
        seq = m["t"]
        if not isinstance(seq, YList) or len(seq) != 2:
            raise PathFileError(
                f"orbit t must be [start, end] in seconds, got {kind_of(seq)}", m.at("t")
            )
        t0, t1 = (
            number(item_map(seq, i), i, "orbit time", lo=-MAX_TIME_S, hi=MAX_TIME_S) for i in (0, 1)
        )
        where_t = seq.item_locs[1]
    elif len(key_times) >= 2:
        t0, t1, where_t = key_times[0], key_times[-1], m.loc
    else:
        raise PathFileError(
            "orbit needs `t: [start, end]` (s) when the file has fewer than 2 keyframes", m.loc
        )
    if not t1 - t0 >= 16 * MIN_KEY_GAP_S:
        raise PathFileError(
            f"orbit t: the end {t1:g} s must be after the start {t0:g} s (by at least "
            f"{16 * MIN_KEY_GAP_S:g} s)",
            where_t,
        )
    if len(key_times) >= 2 and (t0 < key_times[0] or t1 > key_times[-1]):
        raise PathFileError(
            f"orbit t [{t0:g}, {t1:g}] s must lie within the keyframes' [{key_times[0]:g}, "
            f"{key_times[-1]:g}] s",
            m.at("t"),
        )
    time_s, control, weights, knots = orbit_keys(
        centre, radius, x_axis, y_axis, start, sweep, t0, t1
    )
    return Orbit(names, time_s, control, weights, knots, sweep, m.loc, m.at("sweep_deg"))
