"""Path files (YAML, format v1) -> a validated `Path`. Every error names file:line:col.

The format is documented in docs/path-format.md.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from pathlib import Path as FsPath
from typing import Any

import numpy as np

from motionpath.errors import InputError, PathFileError, SourceLocation
from motionpath.io.bezier_handles import parse_key_handles, with_handles
from motionpath.io.orbitfile import Orbit, parse_orbit
from motionpath.io.rigsection import declare as declare_rig
from motionpath.io.rotationfile import declare as declare_orientation
from motionpath.io.schema import (
    KEYFRAME_KEYS,
    MAX_RATE_HZ,
    MAX_SAMPLES,
    MAX_TIME_S,
    MIN_KEY_GAP_S,
    beta_number,
    check_keys,
    kind_of,
    located_unit,
    number,
    parse_interpolation,
    parse_limits,
    require_map,
    require_section,
    suggest,
    weight_number,
)
from motionpath.io.yaml_source import YList, YMap, parse_yaml, read_yaml_file
from motionpath.model.limits import Limits
from motionpath.model.path import (
    Channel,
    ChannelKeys,
    Frame,
    Interpolation,
    Path,
    nothing_to_time_by,
)
from motionpath.model.timing import (
    EASE_SHAPES,
    FASTEST_ENDS,
    KEYFRAMES,
    LOOP_EASE,
    TIMING_MODES,
    Ease,
    TimeLaw,
)
from motionpath.orientation.wrap import unwrap_keys
from motionpath.splines import FAMILIES
from motionpath.splines.nurbs import check_knot_vector
from motionpath.units import canonical, unit_factor

TOP_KEYS = (
    "name",
    "fps",
    "rate",
    "closed",
    "interpolation",
    "channels",
    "groups",
    "timing",
    "keyframes",
    "rotations",
    "look_at",
    "orbit",
    "frame",
    "space",
    "rig",
)


def load_path(path: str | FsPath) -> Path:
    """Load and validate a path file."""
    return path_from_data(read_yaml_file(path), str(path))


def parse_path(text: str, file: str = "<string>") -> Path:
    """Validate a path given as YAML text."""
    return path_from_data(parse_yaml(text, file), file)


def _channels(root: YMap, default: Interpolation) -> list[tuple[str, str, Limits, Interpolation]]:
    holds = "a mapping of channel name -> unit and limits"
    chans = require_section(root, "channels", holds, "name at least one channel")
    out = []
    for name, spec in chans.items():
        if not isinstance(name, str) or not name or name in KEYFRAME_KEYS:
            raise PathFileError(
                f"invalid channel name {name!r} (reserved or not text)", chans.key_locs[name]
            )
        what = f"channel {name!r}"
        if spec is None:  # `pan:` with nothing after it: no unit, no limits
            spec = YMap()
            spec.loc, spec.key_locs, spec.value_locs = chans.at(name), {}, {}
        spec = require_map(spec, chans.at(name), what)
        check_keys(spec, ("unit", "limits", "interpolation", "wrap"), what)
        unit = spec.get("unit", "")
        if not isinstance(unit, str):
            raise PathFileError(
                f"unit of {what} must be text, got {kind_of(unit)}", spec.at("unit")
            )
        unit = located_unit(spec, unit, what)
        limits = (
            parse_limits(spec["limits"], spec.at("limits"), name) if "limits" in spec else Limits()
        )
        interp = parse_interpolation(spec, default, f"interpolation of {what}", FAMILIES)
        out.append((name, unit, limits, interp, _wrap_period(spec, unit, what)))
    return out


def _refuse_ends_on_a_loop(root: YMap) -> None:
    """`ends:` says how an open curve starts and stops; a loop's is periodic through its seam,
    so an `ends:` there (which would be ignored) is refused at its line and column."""
    chans = root.get("channels")
    specs = list(chans.values()) if isinstance(chans, YMap) else []
    for owner in (root, *specs):
        m = owner.get("interpolation") if isinstance(owner, YMap) else None
        if isinstance(m, YMap) and "ends" in m:
            raise PathFileError(
                "closed path: `ends:` has no meaning on a loop (its curve is periodic through "
                f"the seam); to start and stop at rest, {LOOP_EASE}",
                m.at("ends"),
            )


def _wrap_period(spec: YMap, unit: str, what: str) -> float | None:
    """`wrap: true` (360 deg or 2 pi rad by the unit) or `wrap: PERIOD` in the channel's unit."""
    if "wrap" not in spec or spec["wrap"] is False:
        return None
    if spec["wrap"] is True:
        period = {"deg": 360.0, "rad": 2 * math.pi, "turn": 1.0, "rev": 1.0}.get(canonical(unit))
        if period is None:
            raise PathFileError(
                f"{what}: `wrap: true` needs unit deg or rad; for unit "
                f"{unit!r} give the period, e.g. `wrap: 360`",
                spec.at("wrap"),
            )
        return period
    return number(spec, "wrap", f"{what} wrap period", positive=True)


#: The keys of `timing:` besides `mode:` (all of them for mode arclength).
ARCLENGTH_KEYS = ("speed", "duration", "ease", "group")
#: Device-file keys: one of them in a path file is most likely a device file with a typo.
DEVICE_KEYS = ("driver", "port", "settings", "axes")


def _keyframe_time(kf: YMap, i: int, fps: float | None, where: SourceLocation) -> float:
    if ("t" in kf) == ("frame" in kf):
        raise PathFileError(f"keyframe {i} needs exactly one of `t:` (seconds) or `frame:`", where)
    if "t" in kf:
        time_s = number(kf, "t", f"keyframe {i} time")
        what = f"keyframe {i} time {time_s:g} s"
    else:
        if fps is None:
            raise PathFileError(
                f"keyframe {i} gives `frame:` but the file has no top-level `fps:`", kf.at("frame")
            )
        frame = number(kf, "frame", f"keyframe {i} frame")
        time_s = frame / fps
        what = f"keyframe {i}: frame {frame:g} at {fps:g} fps is at {time_s:g} s, which"
    if abs(time_s) > MAX_TIME_S:
        raise PathFileError(
            f"{what} is beyond +-{MAX_TIME_S:g} s ({MAX_TIME_S / 86400:.1f} days), the limit "
            "of keyframe times",
            kf.at("t" if "t" in kf else "frame"),
        )
    return time_s


def _check_top_keys(root: YMap) -> None:
    """Unknown top-level keys, with a "did you mean" (also for a device file's keys)."""
    for key in root:
        if key in TOP_KEYS:
            continue
        hint = suggest(key, TOP_KEYS)
        device_key = difflib.get_close_matches(str(key), DEVICE_KEYS, n=1)
        if key in DEVICE_KEYS:
            hint = f"; `{key}:` belongs in a device file, which needs `driver:`"
        elif "did you mean" not in hint and device_key:
            hint = (
                f"; did you mean {device_key[0]!r}? `{device_key[0]}:` belongs in a device file "
                "(one with `driver:` and `axes:`, no `keyframes:`)"
            )
        raise PathFileError(f"unknown key {key!r} in the path file{hint}", root.key_locs[key])


def path_from_data(root: Any, file: str) -> Path:
    """Validate parsed, located YAML data (see `motionpath.io.yaml_source`) into a `Path`."""
    root = require_map(root, getattr(root, "loc", SourceLocation(file, 1, 1)), "a path file")
    _check_top_keys(root)
    fps = number(root, "fps", "fps", positive=True, hi=MAX_RATE_HZ) if "fps" in root else None
    rate = (
        number(root, "rate", "rate (Hz)", positive=True, hi=MAX_RATE_HZ) if "rate" in root else None
    )
    closed = root.get("closed", False)
    if not isinstance(closed, bool):
        raise PathFileError(
            f"closed must be true or false, got {kind_of(closed)}", root.at("closed")
        )
    name = root.get("name", FsPath(file).stem)
    if not isinstance(name, str):
        raise PathFileError(f"name must be text, got {kind_of(name)}", root.at("name"))
    default = parse_interpolation(root, Interpolation(), "`interpolation`", FAMILIES)
    channels = _channels(root, default)
    if closed:
        _refuse_ends_on_a_loop(root)
    orientation = declare_orientation(root, channels)  # rotations, look-at: rotationfile.py
    world = declare_rig(root, channels, orientation.names)  # space: world: rigsection.py
    produced = set(orientation.produced) | {p.name for p in (world.produced if world else ())}
    channels = [c for c in channels if c[0] not in produced]
    names = [c[0] for c in channels]
    timing = _timing(root)

    if "keyframes" not in root and "orbit" not in root:
        raise PathFileError("missing `keyframes:` (a list of keyframes)", root.loc)
    kfs = root.get("keyframes", _empty_list(root))
    fewest = 0 if "orbit" in root else 2
    if not isinstance(kfs, YList) or len(kfs) < fewest:
        raise PathFileError(
            "`keyframes` must be a list of at least 2 keyframes", root.at("keyframes")
        )
    interp_of = {c[0]: c[3] for c in channels}
    times: list[float] = []
    labels: list[str | None] = []
    rows: dict[str, list[tuple]] = {n: [] for n in names}
    handle_rows: dict[tuple[str, int], tuple] = {}
    for i, kf in enumerate(kfs):
        where = kfs.item_locs[i]
        kf = require_map(kf, where, f"keyframe {i}")
        time_s = _keyframe_time(kf, i, fps, where)
        if times and not time_s > times[-1]:
            key = "t" if "t" in kf else "frame"
            raise PathFileError(
                f"keyframe {i}: time {time_s:g} s is not after keyframe {i - 1}'s {times[-1]:g} s",
                kf.at(key),
            )
        if times and time_s - times[-1] < MIN_KEY_GAP_S:
            raise PathFileError(
                f"keyframe {i}: time {time_s!r} s is only {time_s - times[-1]:.3g} s after "
                f"keyframe {i - 1}'s {times[-1]!r} s; keyframes must be at least "
                f"{MIN_KEY_GAP_S:g} s apart",
                kf.at("t" if "t" in kf else "frame"),
            )
        times.append(time_s)
        label = kf.get("label")
        labels.append(None if label is None else str(label))
        for key in kf:
            if key not in KEYFRAME_KEYS and key not in interp_of and key not in orientation.names:
                raise PathFileError(
                    f"keyframe {i}: {key!r} is not a channel or keyframe field"
                    f"{suggest(key, names + list(orientation.names) + list(KEYFRAME_KEYS))}",
                    kf.key_locs[key],
                )
        keyed = [n for n in names if n in kf]
        if not keyed and not orientation.keyed_in(kf):
            raise PathFileError(f"keyframe {i} keys no channel", where)
        tcb = {
            k: number(kf, k, f"keyframe {i} {k}", lo=-1.0, hi=1.0)
            for k in ("tension", "continuity", "bias")
            if k in kf
        }
        tangents = _tangents(kf, i, keyed, interp_of)
        for n, spec in parse_key_handles(kf, i, keyed, interp_of, fps).items():
            handle_rows[n, i] = spec  # bezier handles (io/bezier_handles.py)
        betas = _betas(kf, i, keyed, interp_of)
        weight = _weight(kf, i, keyed, interp_of)
        for n in keyed:
            value = number(kf, n, f"keyframe {i} value of {n!r}")
            v_in, v_out = tangents.get(n, (math.nan, math.nan))
            interp = interp_of[n]
            rows[n].append(
                (
                    time_s,
                    value,
                    tcb.get("tension", interp.tension),
                    tcb.get("continuity", interp.continuity),
                    tcb.get("bias", interp.bias),
                    v_in,
                    v_out,
                    i,
                    betas.get("beta1", interp.beta1),
                    betas.get("beta2", interp.beta2),
                    weight,
                )
            )
    orbit = parse_orbit(root, names, times)
    if orbit is not None:
        channels = _orbit_channels(root, channels, orbit, kfs, rows)
    built = []
    for ch_name, unit, limits, interp, wrap in channels:
        if orbit is not None and ch_name in orbit.names:
            continue
        if not rows[ch_name]:
            raise PathFileError(
                f"channel {ch_name!r} is never keyed", root["channels"].key_locs[ch_name]
            )
        cols = [np.array(c, dtype=float) for c in zip(*rows[ch_name], strict=True)]
        if wrap is not None:  # keys go the shorter way round: 350 -> 10 deg is +20 deg
            cols[1] = unwrap_keys(cols[1], wrap)
        keys = ChannelKeys(
            *cols[:7], keyframe=cols[7].astype(int), beta1=cols[8], beta2=cols[9], weight=cols[10]
        )
        _check_control_points(ch_name, interp, keys, closed, root)
        built.append(Channel(ch_name, unit, limits, interp, keys, wrap))
    built = [with_handles(c, handle_rows, closed, root) for c in built]
    if closed:
        _check_closed(built, kfs, len(times))
    rotations = orientation.build(kfs, times, closed)
    if orbit is not None:
        times, labels, built, rotations = _merge_orbit(
            times, labels, built, rotations, orbit, channels, closed
        )
    key_times = np.array(times)
    groups = _groups(root, built)
    produced_channels = (*orientation.produced.values(), *(world.produced if world else ()))
    _check_duration(root, timing, times, built, groups, rate, produced_channels)
    return Path(
        name=name,
        channels=tuple(built),
        keyframe_time_s=key_times,
        keyframe_labels=tuple(labels),
        closed=closed,
        groups=groups,
        fps=fps,
        rate_hz=rate,
        timing=timing,
        source=file,
        rotations=rotations,
        look_at=orientation.look_at,
        rig=world,
        locs=_locations(root),
        frame=_frame(root),
    )


#: The up axes a path's world frame may have (right-handed; docs/interop.md).
UP_AXES = ("z", "y")


def _frame(root: YMap) -> Frame | None:
    """`frame: {up: z|y, units: LENGTH}`: the world the path's position is in (for exchange
    with 3-D software), at the file's line on error."""
    if "frame" not in root:
        return None
    m = require_map(root["frame"], root.at("frame"), "`frame`")
    check_keys(m, ("up", "units"), "`frame`")
    up = m.get("up", "z")
    if up not in UP_AXES:
        raise PathFileError(f"frame up must be one of {', '.join(UP_AXES)}, got {up!r}", m.at("up"))
    units = m.get("units", "m")
    if not isinstance(units, str):
        raise PathFileError(f"frame units must be text, got {kind_of(units)}", m.at("units"))
    located_unit(m, units, "frame units", "units")
    try:
        unit_factor(units, "m")
    except InputError:
        raise PathFileError(
            f"frame units must be a length (m, mm, cm, in, ft), got {units!r}", m.at("units")
        ) from None
    return Frame(up, units)


def _locations(root: YMap) -> dict[str, SourceLocation]:
    """Where the file's top-level keys, its channels and its groups are ("" is the file)."""
    locs = {"": root.loc, **{str(k): root.key_locs[k] for k in root}}
    for section in ("channels", "groups", "timing"):
        m = root.get(section)
        if isinstance(m, YMap):
            locs.update({f"{section}.{k}": m.key_locs[k] for k in m})
    return locs


def _empty_list(root: YMap) -> YList:
    """An empty keyframe list (a file whose orbit makes every key) located at the file."""
    out = YList()
    out.loc, out.item_locs = root.loc, []
    return out


def _weight(kf: YMap, i: int, keyed: list[str], interp_of: dict) -> float:
    """A keyframe's NURBS `weight:` (1 when not given; refused when it keys no nurbs channel)."""
    if "weight" not in kf:
        return 1.0
    value = weight_number(kf, "weight", f"keyframe {i}")
    if not any(interp_of[n].type == "nurbs" for n in keyed):
        raise PathFileError(
            f"keyframe {i} weight: no channel keyed here uses nurbs interpolation "
            f"({', '.join(f'{n!r} is {interp_of[n].type}' for n in keyed) or 'none'})",
            kf.key_locs["weight"],
        )
    return value


def _orbit_channels(root: YMap, channels: list, orbit: Orbit, kfs: YList, rows: dict) -> list:
    """The channel declarations with the orbit's channels made degree-2 NURBS on its knots;
    refuses an orbit channel that a keyframe keys or that names its own interpolation."""
    chans = root["channels"]
    for name in orbit.names:
        spec = chans[name]
        for key in ("interpolation", "wrap"):
            if isinstance(spec, YMap) and key in spec:
                raise PathFileError(
                    f"channel {name!r} is moved by `orbit:` (line {orbit.loc.line}), which makes "
                    f"its curve: it takes no `{key}:`",
                    spec.key_locs[key],
                )
        if rows[name]:
            i = int(rows[name][0][7])
            raise PathFileError(
                f"keyframe {i}: channel {name!r} is moved by `orbit:` (line {orbit.loc.line}); "
                "a keyframe cannot key it",
                kfs[i].key_locs[name],
            )
    made = Interpolation(type="nurbs", degree=2, knots=tuple(orbit.knots.tolist()))
    return [(c[0], c[1], c[2], made, c[4]) if c[0] in orbit.names else c for c in channels]


def _merge_orbit(times, labels, built, rotations, orbit: Orbit, channels, closed: bool):
    """Keyframes and channels with the orbit's keys: its key times join the keyframe times (a
    time within MIN_KEY_GAP_S of a keyframe is that keyframe), every key's keyframe index is
    renumbered, and the orbit's channels get their keys."""
    merged = sorted(times)
    for t in orbit.time_s.tolist():
        near = [m for m in merged if abs(m - t) < MIN_KEY_GAP_S]
        if not near:
            merged.append(t)
            merged.sort()
    key_times = np.array(merged)

    def index(t: np.ndarray) -> np.ndarray:
        return np.argmin(np.abs(key_times[None, :] - np.asarray(t)[:, None]), axis=1)

    old = index(np.array(times)) if times else np.zeros(0, dtype=int)
    new_labels = [None] * len(merged)
    for i, lab in enumerate(labels):
        new_labels[int(old[i])] = lab
    out = []
    for c in built:
        k = dataclasses.replace(c.keys, keyframe=old[c.keys.keyframe])
        out.append(dataclasses.replace(c, keys=k))
    rot = []
    for g in rotations:
        rot.append(
            dataclasses.replace(g, keys=dataclasses.replace(g.keys, keyframe=old[g.keys.keyframe]))
        )
    at = index(orbit.time_s)
    count = orbit.time_s.size
    by_name = {c[0]: c for c in channels}
    for j, name in enumerate(orbit.names):
        _, unit, limits, interp, wrap = by_name[name]
        keys = ChannelKeys(
            time_s=key_times[at],
            values=orbit.control[:, j],
            tension=np.zeros(count),
            continuity=np.zeros(count),
            bias=np.zeros(count),
            velocity_in=np.full(count, np.nan),
            velocity_out=np.full(count, np.nan),
            keyframe=at,
            weight=orbit.weights,
        )
        out.append(Channel(name, unit, limits, interp, keys, wrap))
    order = {c[0]: i for i, c in enumerate(channels)}
    out.sort(key=lambda c: order[c.name])
    if closed and (
        abs(abs(orbit.sweep_deg) - 360) > 1e-9 or at[0] != 0 or at[-1] != len(merged) - 1
    ):
        raise PathFileError(
            "closed path: the orbit must go full circle (sweep_deg 360 or -360) over the whole "
            "path, from the first keyframe to the last",
            orbit.sweep_loc,
        )
    return merged, new_labels, out, tuple(rot)


def _betas(kf: YMap, i: int, keyed: list[str], interp_of: dict) -> dict[str, float]:
    """A keyframe's own beta-spline bias `beta1` and tension `beta2` (for its beta-spline
    channels; refused when it keys none)."""
    out = {}
    for key in ("beta1", "beta2"):
        if key in kf:
            out[key] = beta_number(kf, key, f"keyframe {i}")
            if not any(interp_of[n].type == "beta-spline" for n in keyed):
                raise PathFileError(
                    f"keyframe {i} {key}: no channel keyed here uses beta-spline interpolation "
                    f"({', '.join(f'{n!r} is {interp_of[n].type}' for n in keyed) or 'none'})",
                    kf.key_locs[key],
                )
    return out


def _check_control_points(
    name: str, interp: Interpolation, keys: ChannelKeys, closed: bool, root: YMap
) -> None:
    """A B-spline, beta-spline or NURBS channel has enough keys (control points) for its
    spans, and a NURBS's explicit knot vector fits its keys."""
    least = {
        "bspline": 4,
        "beta-spline": 4 if closed else 3,
        "nurbs": interp.degree + 1,
    }.get(interp.type)
    count = keys.time_s.size
    if interp.type == "nurbs" and not isinstance(interp.knots, str) and count >= least:
        try:
            check_knot_vector(interp.knots, keys.time_s, interp.degree)
        except InputError as exc:
            raise PathFileError(f"channel {name!r}: {exc}", _knots_loc(root, name)) from None
    if least is None or count >= least:
        return
    shape = "closed" if closed else "clamped"
    degree = "cubic" if interp.type != "nurbs" else f"degree-{interp.degree}"
    raise PathFileError(
        f"channel {name!r}: a {shape} {degree} {interp.type} needs at least {least} control points "
        f"(keyframes keying it{', the last closing the loop' if closed else ''}), got {count}",
        root["channels"].key_locs[name],
    )


def _knots_loc(root: YMap, name: str) -> SourceLocation:
    """Where a channel's knots are given: its own interpolation's, else the file's."""
    spec = root["channels"].get(name)
    for owner in (spec, root):
        interp = owner.get("interpolation") if isinstance(owner, YMap) else None
        if isinstance(interp, YMap) and "knots" in interp:
            return interp.at("knots")
    return root["channels"].key_locs[name]


def _tangents(kf: YMap, i: int, keyed: list[str], interp_of: dict) -> dict[str, tuple]:
    """Hermite velocities per channel: `tangent` sets both sides, in/out_tangent one each."""
    out: dict[str, list[float]] = {}
    for field, sides in (("tangent", (0, 1)), ("in_tangent", (0,)), ("out_tangent", (1,))):
        if field not in kf:
            continue
        m = require_map(kf[field], kf.at(field), f"keyframe {i} {field}")
        for ch in m:
            if ch not in keyed:
                raise PathFileError(
                    f"keyframe {i} {field}: {ch!r} is not keyed in this keyframe", m.key_locs[ch]
                )
            if interp_of[ch].type != "hermite":
                raise PathFileError(
                    f"keyframe {i} {field}: channel {ch!r} uses {interp_of[ch].type} interpolation;"
                    " tangents need `type: hermite`",
                    m.key_locs[ch],
                )
            value = number(m, ch, f"keyframe {i} {field} of {ch!r}")
            pair = out.setdefault(ch, [math.nan, math.nan])
            for side in sides:
                pair[side] = value
    return {k: tuple(v) for k, v in out.items()}


def _check_closed(channels: list[Channel], kfs: YList, count: int) -> None:
    for ch in channels:
        first, last = int(ch.keys.keyframe[0]), int(ch.keys.keyframe[-1])
        if first != 0 or last != count - 1:
            raise PathFileError(
                f"closed path: channel {ch.name!r} must be keyed in the first and the last "
                "keyframe (the last one closes the loop)",
                kfs.item_locs[last],
            )
        if ch.keys.time_s.size < 3:
            raise PathFileError(
                f"closed path: channel {ch.name!r} needs at least 3 keys (the last closes the "
                "loop)",
                kfs.item_locs[last],
            )


def _groups(root: YMap, channels: list[Channel]) -> dict[str, tuple[str, ...]]:
    if "groups" not in root:
        return {}
    gm = require_map(root["groups"], root.at("groups"), "`groups`")
    by_name = {c.name: c for c in channels}
    seen: dict[str, str] = {}
    out = {}
    for gname, members in gm.items():
        where = gm.at(gname)
        if not isinstance(members, YList) or not members:
            raise PathFileError(f"group {gname!r} must be a non-empty list of channel names", where)
        for j, m in enumerate(members):
            loc = members.item_locs[j]
            if m not in by_name:
                raise PathFileError(
                    f"group {gname!r}: unknown channel {m!r}{suggest(m, list(by_name))}", loc
                )
            if m in seen:
                raise PathFileError(f"channel {m!r} is in group {seen[m]!r} and {gname!r}", loc)
            seen[m] = gname
        first = by_name[members[0]]
        for j, m in enumerate(members[1:], start=1):
            ch = by_name[m]
            if not np.array_equal(ch.keys.keyframe, first.keys.keyframe):
                raise PathFileError(
                    f"group {gname!r}: {m!r} is keyed in other keyframes than {members[0]!r}; "
                    "the channels of one curve must be keyed together",
                    members.item_locs[j],
                )
            if (ch.interpolation.type, ch.interpolation.ends) != (
                first.interpolation.type,
                first.interpolation.ends,
            ):
                raise PathFileError(
                    f"group {gname!r}: {m!r} uses {ch.interpolation.type} interpolation but "
                    f"{members[0]!r} uses {first.interpolation.type}; one curve needs one "
                    "interpolation",
                    members.item_locs[j],
                )
            mine, theirs = ch.interpolation, first.interpolation
            if (mine.knots, mine.degree) != (theirs.knots, theirs.degree):
                if mine.degree != theirs.degree:
                    what = f"degree {mine.degree} but {members[0]!r} has degree {theirs.degree}"
                else:
                    what = f"knots {mine.knots} but {members[0]!r} has {theirs.knots}"
                raise PathFileError(
                    f"group {gname!r}: {m!r} has {what}; one curve needs one knot vector",
                    members.item_locs[j],
                )
        out[str(gname)] = tuple(members)
    return out


def _timing(root: YMap) -> TimeLaw:
    """The time law (see docs/timing.md)."""
    if "timing" not in root:
        return KEYFRAMES
    m = require_map(root["timing"], root.at("timing"), "`timing`")
    mode = m.get("mode", "keyframes")
    if mode not in TIMING_MODES:
        raise PathFileError(
            f"timing mode {mode!r} is not supported{suggest(mode, TIMING_MODES)}", m.at("mode")
        )
    if mode != "arclength":
        for key in m:
            if key == "mode" or (key == "ends" and mode == "fastest"):
                continue
            close = difflib.get_close_matches(str(key), ARCLENGTH_KEYS, n=1)
            if key in ARCLENGTH_KEYS:
                hint = f"; `{key}:` goes with `mode: arclength`"
            elif close:
                hint = f"; did you mean {close[0]!r}? It goes with `mode: arclength`"
            else:
                hint = suggest(key, ("mode",))
            raise PathFileError(
                f"unknown key {key!r} in `timing` (mode {mode}){hint}", m.key_locs[key]
            )
        if mode == "fastest":
            _check_rate_limits(root, m)
            return TimeLaw(mode, ends=_fastest_ends(m))
        return TimeLaw(mode)
    check_keys(m, ("mode", *ARCLENGTH_KEYS), "`timing` (mode arclength)")
    if ("speed" in m) == ("duration" in m):
        raise PathFileError(
            "timing mode arclength needs exactly one of `speed:` (unit/s along the group) or "
            "`duration:` (s)",
            m.loc,
        )
    out: dict[str, Any] = {}
    if "speed" in m:
        out["speed"] = number(m, "speed", "timing speed", positive=True)
    else:
        out["duration"] = number(m, "duration", "timing duration", positive=True, hi=MAX_TIME_S)
    ease = {"in": 0.0, "out": 0.0, "shape": "s-curve"}
    if "ease" in m:
        e = require_map(m["ease"], m.at("ease"), "timing `ease`")
        check_keys(e, ("in", "out", "shape"), "timing `ease`")
        for key in ("in", "out"):
            if key in e:
                ease[key] = number(e, key, f"ease {key} (s)", hi=MAX_TIME_S)
                if ease[key] < 0:
                    raise PathFileError(
                        f"ease {key} must not be negative (seconds), got {ease[key]:g}", e.at(key)
                    )
        if "shape" in e:
            if e["shape"] not in EASE_SHAPES:
                raise PathFileError(
                    f"ease shape {e['shape']!r} is not known{suggest(e['shape'], EASE_SHAPES)}",
                    e.at("shape"),
                )
            ease["shape"] = e["shape"]
        if "duration" in out and ease["in"] + ease["out"] > out["duration"]:
            raise PathFileError(
                f"the eases ({ease['in']:g} s + {ease['out']:g} s) are longer than the duration "
                f"{out['duration']:g} s",
                m.at("ease"),
            )
    return TimeLaw(
        "arclength",
        speed=out.get("speed"),
        duration_s=out.get("duration"),
        ease=Ease(ease["in"], ease["out"], ease["shape"]),
        group=_timing_group(root, m),
    )


def _fastest_ends(m: YMap) -> tuple[str, str]:
    """`ends:` of a fastest timing: one of FASTEST_ENDS for both ends, or {start: .., end: ..}."""
    if "ends" not in m:
        return ("rest", "rest")

    def one(value, where) -> str:
        if value not in FASTEST_ENDS:
            raise PathFileError(
                f"timing ends {value!r} is not known{suggest(str(value), FASTEST_ENDS)}: `rest` "
                "(the law starts and stops at rest) or `keyed` (it meets the end at the "
                "velocity keyframe timing has there)",
                where,
            )
        return str(value)

    if isinstance(m["ends"], YMap):
        e = m["ends"]
        check_keys(e, ("start", "end"), "timing `ends`")
        return one(e.get("start", "rest"), e.at("start")), one(e.get("end", "rest"), e.at("end"))
    both = one(m["ends"], m.at("ends"))
    return both, both


def _timing_group(root: YMap, m: YMap) -> str | None:
    """The group arc length is measured along: given, the only one, or `position`."""
    groups = root.get("groups")
    names = list(groups) if isinstance(groups, YMap) else []
    if "group" in m:
        g = m["group"]
        if g not in names:
            hint = suggest(g, names) if names else "; the file defines no `groups:`"
            raise PathFileError(f"timing group {g!r} is not a group{hint}", m.at("group"))
        return str(g)
    if len(names) == 1 or "position" in names:
        return None
    if not names:
        raise PathFileError(
            "timing mode arclength needs a channel group to measure along, e.g. "
            "`groups: {position: [x, y, z]}`",
            m.at("mode"),
        )
    raise PathFileError(
        f"several groups ({', '.join(map(str, names))}): name one with `group:`", m.at("mode")
    )


def _check_rate_limits(root: YMap, m: YMap) -> None:
    chans = root.get("channels")
    if isinstance(chans, YMap):
        for spec in chans.values():
            lim = spec.get("limits") if isinstance(spec, YMap) else None
            if isinstance(lim, YMap) and ("velocity" in lim or "acceleration" in lim):
                return
    raise PathFileError(
        "timing mode fastest needs a velocity or acceleration limit on at least one channel",
        m.at("mode"),
    )


def _check_duration(
    root: YMap,
    timing: TimeLaw,
    times: list[float],
    channels: list[Channel],
    groups: dict[str, tuple[str, ...]],
    rate: float | None,
    produced: tuple = (),
) -> None:
    """Refuse a path whose time law cannot move (arc length along a group that stays put or mixes
    units) or would take longer than `MAX_TIME_S`, or more than `MAX_SAMPLES` samples at the
    file's `rate:`, where that shows from the keys: the distance between them is a lower bound of
    the curve's length. (A rate from the command line is the library's to bound.)"""
    by_name = {c.name: c for c in channels}
    m = root.get("timing")
    span = times[-1] - times[0]
    at_least = False
    where = root.at("keyframes")
    if timing.mode == "arclength":
        gname = timing.group or ("position" if "position" in groups else next(iter(groups)))
        members = [by_name[n] for n in groups[gname]]
        units = {c.name: c.unit for c in members if c.unit}
        if len({canonical(u) for u in units.values()}) > 1:
            listed = ", ".join(f"{n}: {u}" for n, u in units.items())
            raise PathFileError(
                f"timing mode arclength measures along group {gname!r}, but its channels have "
                f"different units ({listed}); a length needs one unit",
                root["groups"].at(gname),
            )
        values = np.stack([c.keys.values for c in members], axis=1)
        steps = np.linalg.norm(np.diff(values, axis=0), axis=1)
        if not any(c.moves for c in members):
            raise PathFileError(
                f"timing mode arclength: group {gname!r} ({', '.join(groups[gname])}) does not "
                "move (every key at the same place), so there is no length to travel; use "
                "`mode: keyframes`",
                m.at("mode"),
            )
        if all(c.interpolation.type == "step" for c in members):
            raise PathFileError(
                f"timing mode arclength: group {gname!r} uses step interpolation, which jumps "
                "from key to key and has no length to travel along; use `mode: keyframes`",
                m.at("mode"),
            )
        if timing.duration_s is not None:
            span, where = timing.duration_s, m.at("duration")
        else:
            span, where, at_least = float(steps.sum()) / timing.speed, m.at("speed"), True
            if span > MAX_TIME_S:
                raise PathFileError(
                    f"timing speed {timing.speed:g}: the keys of group {gname!r} are "
                    f"{steps.sum():g} apart, so the move takes at least {span:.4g} s, beyond the "
                    f"{MAX_TIME_S:g} s a path may last",
                    where,
                )
    elif timing.mode == "fastest":  # each channel's travel at its velocity limit
        why = nothing_to_time_by(channels, bool(root.get("rotations")), produced)
        if why:
            raise PathFileError(
                f"timing mode fastest: {why}; limit a moving channel or use `mode: keyframes`",
                m.at("mode"),
            )
        span, at_least = 0.0, True
        for c in channels:
            if c.limits.velocity is None:
                continue
            travel = float(np.abs(np.diff(c.keys.values)).sum())
            least = travel / c.limits.velocity
            loc = root["channels"][c.name]["limits"].at("velocity")
            if least > MAX_TIME_S:
                raise PathFileError(
                    f"timing mode fastest: channel {c.name!r} travels {travel:g} "
                    f"{c.unit or 'units'} at up to {c.limits.velocity:g}/s, so the move takes at "
                    f"least {least:.4g} s, beyond the {MAX_TIME_S:g} s a path may last",
                    loc,
                )
            if least > span:
                span, where = least, loc
    if rate is None or span <= 0:
        return
    count = span * rate + 1
    if count > MAX_SAMPLES:
        least = "at least " if at_least else ""
        raise PathFileError(
            f"at rate {rate:g} Hz the path takes {least}{count:,.0f} samples ({least}"
            f"{span:.6g} s), more than the {MAX_SAMPLES:,} a path may take; lower the rate or "
            "shorten the path",
            root.at("rate"),
        )
