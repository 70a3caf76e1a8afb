"""Device files (YAML) -> a validated `DeviceConfig`. Every error names file:line:col.

A device file says which driver talks to the machine, on which port, with which settings, and how
each path channel maps onto a device axis (unit conversion, device limits). The format is
documented in docs/devices.md; examples are in configs/devices/.
"""

from __future__ import annotations

import math
from pathlib import Path as FsPath
from typing import Any

from motionpath.errors import PathFileError, SourceLocation
from motionpath.io.schema import (
    MAX_RATE_HZ,
    check_keys,
    kind_of,
    located_unit,
    number,
    parse_limits,
    require_map,
    require_section,
    suggest,
)
from motionpath.io.yaml_source import YList, YMap, parse_yaml, read_yaml_file
from motionpath.model.device import Approach, AxisMap, DeviceConfig, Realtime, StopMode
from motionpath.model.limits import Limits
from motionpath.units import canonical

TOP_KEYS = (
    "name", "driver", "port", "settings", "rate", "spin_ms", "feedback_every", "following_error",
    "max_comm_errors", "max_missed_fraction", "on_fault", "on_end", "approach", "axes",
    "realtime",
)  # fmt: skip
REALTIME_KEYS = ("priority", "lock_memory", "cpu")
AXIS_KEYS = (
    "axis", "unit", "ticks_per_rev", "scale", "zero", "direction", "gear_ratio", "limits",
    "following_error"
)  # fmt: skip
APPROACH_KEYS = ("enabled", "speed_fraction", "tolerance", "timeout_s")
#: Units a `ticks_per_rev` conversion understands: path units per revolution.
UNITS_PER_REV = {"deg": 360.0, "rad": 2.0 * math.pi, "rev": 1.0, "turn": 1.0}
STOP_MODES = tuple(m.value for m in StopMode)
#: The conversion of an axis is at most this many device units per path unit (and at least its
#: inverse): beyond, device values overflow or a path unit is lost in float64 rounding.
MAX_SCALE = 1e9
#: Counts (feedback_every, max_comm_errors) are at most this.
MAX_COUNT = 1_000_000


def load_device_file(path: str | FsPath) -> DeviceConfig:
    """Load and validate a device file."""
    return device_from_data(read_yaml_file(path), str(path))


def parse_device_file(text: str, file: str = "<string>") -> DeviceConfig:
    """Validate a device file given as YAML text."""
    return device_from_data(parse_yaml(text, file), file)


def device_from_data(root: Any, file: str) -> DeviceConfig:
    """Validate parsed, located YAML data into a `DeviceConfig`."""
    from motionpath.devices.registry import known_drivers, parse_device_url

    root = require_map(root, getattr(root, "loc", SourceLocation(file, 1, 1)), "a device file")
    check_keys(root, TOP_KEYS, "the device file")
    if "driver" not in root:
        raise PathFileError(
            f"missing `driver:` (one of: {', '.join(known_drivers())}, or a URL)", root.loc
        )
    driver_text = _text(root, "driver", "driver")
    try:
        driver, url_port, url_settings = parse_device_url(driver_text)
    except ValueError as exc:
        raise PathFileError(str(exc), root.at("driver")) from None
    if driver not in known_drivers():
        raise PathFileError(
            f"unknown driver {driver!r}{suggest(driver, known_drivers())}", root.at("driver")
        )
    port = url_port
    settings: dict[str, Any] = dict(url_settings)
    settings_locs = {k: root.at("driver") for k in url_settings}
    if "port" in root:
        port = _text(root, "port", "port")
        if "://" in port:
            try:
                scheme, port, more = parse_device_url(port)
            except ValueError as exc:
                raise PathFileError(str(exc), root.at("port")) from None
            if scheme != driver:
                raise PathFileError(
                    f"port URL is for driver {scheme!r} but the driver is {driver!r}",
                    root.at("port"),
                )
            for key, value in more.items():
                _once(settings, settings_locs, key, value, root.at("port"), "the port URL")
                settings[key], settings_locs[key] = value, root.at("port")
        if url_port is not None and port != url_port:
            raise PathFileError(
                f"port {port!r} contradicts the driver URL's port {url_port!r} (line "
                f"{root.at('driver').line}); give the port once",
                root.at("port"),
            )
    if "settings" in root:
        m = require_map(root["settings"], root.at("settings"), "`settings`")
        for key, value in m.items():
            _once(settings, settings_locs, str(key), _plain(value), m.key_locs[key], "`settings`")
            settings[str(key)] = _plain(value)
            settings_locs[str(key)] = m.at(key)
    rate = (
        number(root, "rate", "rate (Hz)", positive=True, hi=MAX_RATE_HZ) if "rate" in root else None
    )
    spin_s = (
        1e-3 * number(root, "spin_ms", "spin_ms", lo=0.0, hi=1000.0) if "spin_ms" in root else None
    )
    feedback_every = _count(root, "feedback_every", 1, minimum=0)
    max_comm = _count(root, "max_comm_errors", 3, minimum=1)
    max_missed = (
        number(root, "max_missed_fraction", "max_missed_fraction", lo=0.0, hi=1.0)
        if "max_missed_fraction" in root
        else DeviceConfig.max_missed_fraction
    )
    following = (
        number(root, "following_error", "following_error", positive=True)
        if "following_error" in root
        else None
    )
    on_fault = _stop_mode(root, "on_fault", StopMode.HOLD)
    on_end = _stop_mode(root, "on_end", StopMode.HOLD)
    approach = _approach(root)
    axes = _axes(root)
    name = root.get("name", FsPath(file).stem)
    if not isinstance(name, str):
        raise PathFileError(f"name must be text, got {kind_of(name)}", root.at("name"))
    return DeviceConfig(
        driver=driver,
        port=port,
        axes=axes,
        settings=settings,
        rate_hz=rate,
        spin_s=spin_s,
        realtime=_realtime(root),
        feedback_every=feedback_every,
        following_error=following,
        max_comm_errors=max_comm,
        max_missed_fraction=max_missed,
        on_fault=on_fault,
        on_end=on_end,
        approach=approach,
        name=name,
        source=file,
        settings_locs=settings_locs,
        locs=_locations(root),
    )


def _once(
    settings: dict, locs: dict, key: str, value: Any, where: SourceLocation, here: str
) -> None:
    """Refuse a setting given twice (driver URL, port URL, `settings:`) with two values."""
    if key in settings and settings[key] != value:
        raise PathFileError(
            f"setting {key!r} is {value!r} in {here} but {settings[key]!r} at line "
            f"{locs[key].line}; give it once",
            where,
        )


def _text(m: YMap, key: str, what: str) -> str:
    value = m[key]
    if not isinstance(value, str) or not value.strip():
        raise PathFileError(f"{what} must be text, got {kind_of(value)}", m.at(key))
    return value.strip()


def _plain(value: Any) -> Any:
    """Located YAML values -> plain dicts and lists."""
    if isinstance(value, YMap):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, YList):
        return [_plain(v) for v in value]
    return value


def _count(m: YMap, key: str, default: int, minimum: int) -> int:
    if key not in m:
        return default
    value = m[key]
    if isinstance(value, bool) or not isinstance(value, int) or not minimum <= value <= MAX_COUNT:
        raise PathFileError(
            f"{key} must be a whole number from {minimum} to {MAX_COUNT:,}, got {kind_of(value)}",
            m.at(key),
        )
    return value


def _stop_mode(m: YMap, key: str, default: StopMode) -> StopMode:
    if key not in m:
        return default
    value = m[key]
    if value not in STOP_MODES:
        raise PathFileError(f"{key}: unknown mode {value!r}{suggest(value, STOP_MODES)}", m.at(key))
    return StopMode(value)


def _realtime(root: YMap) -> Realtime | None:
    """`realtime: true` (every option at its default), false, or a mapping of the options."""
    if "realtime" not in root:
        return None
    value = root["realtime"]
    if isinstance(value, bool):
        return Realtime() if value else None
    m = require_map(value, root.at("realtime"), "`realtime`")
    check_keys(m, REALTIME_KEYS, "`realtime`")
    out: dict[str, Any] = {}
    if "priority" in m:
        out["priority"] = _count(m, "priority", 50, minimum=0) or None
        if out["priority"] is not None and out["priority"] > 99:
            raise PathFileError(
                "realtime.priority must be 1..99 (0: no SCHED_FIFO)", m.at("priority")
            )
    if "lock_memory" in m:
        if not isinstance(m["lock_memory"], bool):
            raise PathFileError("realtime.lock_memory must be true or false", m.at("lock_memory"))
        out["lock_memory"] = m["lock_memory"]
    if "cpu" in m:
        cpu = m["cpu"]
        if cpu is not None and (isinstance(cpu, bool) or not isinstance(cpu, int)):
            raise PathFileError(
                "realtime.cpu must be a CPU index (-1: the last), or null: not pinned", m.at("cpu")
            )
        out["cpu"] = cpu
    return Realtime(**out)


def _approach(root: YMap) -> Approach:
    if "approach" not in root:
        return Approach()
    value = root["approach"]
    if isinstance(value, bool):
        return Approach(enabled=value)
    m = require_map(value, root.at("approach"), "`approach`")
    check_keys(m, APPROACH_KEYS, "`approach`")
    out: dict[str, Any] = {}
    if "enabled" in m:
        if not isinstance(m["enabled"], bool):
            raise PathFileError("approach.enabled must be true or false", m.at("enabled"))
        out["enabled"] = m["enabled"]
    if "speed_fraction" in m:
        out["speed_fraction"] = number(
            m, "speed_fraction", "approach.speed_fraction", lo=1e-6, hi=1.0
        )
    if "tolerance" in m:
        out["tolerance"] = number(m, "tolerance", "approach.tolerance", positive=True)
    if "timeout_s" in m:
        out["timeout_s"] = number(m, "timeout_s", "approach.timeout_s", positive=True)
    return Approach(**out)


def _locations(root: YMap) -> dict:
    """Where the file's top-level keys and its axes are ("" is the file itself)."""
    locs = {"": root.loc, **{str(k): root.key_locs[k] for k in root}}
    axes = root.get("axes")
    if isinstance(axes, YMap):
        locs.update({f"axes.{k}": axes.key_locs[k] for k in axes})
    return locs


def _axes(root: YMap) -> tuple[AxisMap, ...]:
    holds = "a mapping of path channel -> device axis and conversion"
    axes_map = require_section(root, "axes", holds, "map at least one path channel")
    out: list[AxisMap] = []
    seen: dict[Any, str] = {}
    for channel, spec in axes_map.items():
        if not isinstance(channel, str) or not channel:
            raise PathFileError(
                f"axis key {channel!r} must be a path channel name", axes_map.key_locs[channel]
            )
        what = f"axis {channel!r}"
        spec = require_map(spec, axes_map.at(channel), what)
        check_keys(spec, AXIS_KEYS, what)
        if "axis" not in spec:
            raise PathFileError(
                f"{what} needs `axis:` (the device's axis: servo id, motor number, ...)", spec.loc
            )
        axis = spec["axis"]
        if isinstance(axis, bool) or not isinstance(axis, (int, str)):
            raise PathFileError(
                f"{what}: axis must be a number or a name, got {kind_of(axis)}", spec.at("axis")
            )
        if axis in seen:
            raise PathFileError(
                f"{what}: device axis {axis!r} is already used by channel {seen[axis]!r}",
                spec.at("axis"),
            )
        seen[axis] = channel
        unit = spec.get("unit", "")
        if not isinstance(unit, str):
            raise PathFileError(f"{what}: unit must be text, got {kind_of(unit)}", spec.at("unit"))
        unit = located_unit(spec, unit, what)
        scale = _scale(spec, what, unit)
        offset = number(spec, "zero", f"{what} zero") if "zero" in spec else 0.0
        limits = (
            parse_limits(spec["limits"], spec.at("limits"), channel, "axis")
            if "limits" in spec
            else Limits()
        )
        following = (
            number(spec, "following_error", f"{what} following_error", positive=True)
            if "following_error" in spec
            else None
        )
        out.append(AxisMap(channel, axis, unit, scale, offset, limits, following))
    return tuple(out)


def _scale(spec: YMap, what: str, unit: str) -> float:
    if "ticks_per_rev" in spec and "scale" in spec:
        raise PathFileError(
            f"{what}: give either `ticks_per_rev` (with a unit) or `scale`, not both",
            spec.key_locs["scale"],
        )
    if "ticks_per_rev" in spec:
        if canonical(unit) not in UNITS_PER_REV:
            raise PathFileError(
                f"{what}: ticks_per_rev needs an angular unit (one of: "
                f"{', '.join(UNITS_PER_REV)}), got unit {unit!r}",
                spec.at("unit") if "unit" in spec else spec.key_locs["ticks_per_rev"],
            )
        tpr = number(spec, "ticks_per_rev", f"{what} ticks_per_rev", positive=True)
        base = tpr / UNITS_PER_REV[canonical(unit)]
    elif "scale" in spec:
        base = number(spec, "scale", f"{what} scale (device units per path unit)")
        if base == 0:
            raise PathFileError(f"{what}: scale must not be 0", spec.at("scale"))
    else:
        base = 1.0
    direction = 1.0
    if "direction" in spec:
        direction = spec["direction"]
        if direction not in (1, -1) or isinstance(direction, bool):
            raise PathFileError(
                f"{what}: direction must be 1 or -1, got {kind_of(direction)}", spec.at("direction")
            )
    gear = (
        number(spec, "gear_ratio", f"{what} gear_ratio", positive=True)
        if "gear_ratio" in spec
        else 1.0
    )
    scale = float(base * gear * direction)
    if not 1 / MAX_SCALE <= abs(scale) <= MAX_SCALE:
        given = [k for k in ("ticks_per_rev", "scale", "gear_ratio") if k in spec]
        # point at the factor furthest from 1: the one most likely wrong
        factors = {k: abs(base) if k != "gear_ratio" else gear for k in given}
        worst = max(given, key=lambda k: abs(math.log(factors[k])))
        raise PathFileError(
            f"{what}: the conversion is {abs(scale):g} device units per path unit "
            f"({', '.join(given)}); it must be within [{1 / MAX_SCALE:g}, {MAX_SCALE:g}], beyond "
            "which device values overflow or lose their precision",
            spec.at(worst),
        )
    return scale
