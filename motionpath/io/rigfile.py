"""Rig files (YAML) -> a validated `RigConfig`: several devices playing one move in lockstep.
Every error names file:line:col.

    name: slider-head-focus
    rate: 100                              # default rate of devices whose files set none
    devices:
      slider:                              # a device file, with some of its keys replaced
        file: ../devices/sim-grbl-slider.yaml
        only: [slide]                      # of the file's axes, send only these
      head: ../devices/sim-pan-tilt.yaml   # a device file as it is
      focus:                               # an inline device section (a device file's keys)
        driver: maestro
        port: sim:maestro
        axes: {focus: {axis: 0, unit: m, ...}}
    leave_out: [zoom]                      # path channels no device is to get, on purpose

Paths of device files are relative to the rig file. A channel may go to one device only; that
every channel of the path goes to one device or is left out is checked against the path
(`check_rig_channels`), at this file's lines. The format is documented in docs/devices.md.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path as FsPath
from typing import Any

from motionpath.errors import PathFileError, SourceLocation
from motionpath.io.devicefile import TOP_KEYS, device_from_data
from motionpath.io.schema import MAX_RATE_HZ, check_keys, kind_of, number, require_map
from motionpath.io.yaml_source import YList, YMap, parse_yaml, read_yaml_file
from motionpath.model.device import DeviceConfig
from motionpath.model.rig import RigConfig, RigMember

RIG_KEYS = ("name", "rate", "devices", "leave_out")
#: an entry naming a device file: the file, which of its axes, and any device-file key replaced
FILE_KEYS = ("file", "only", *(k for k in TOP_KEYS if k != "name"))


def load_rig_file(path: str | FsPath) -> RigConfig:
    """Load and validate a rig file (and the device files it names)."""
    return rig_from_data(read_yaml_file(path), str(path))


def parse_rig_file(text: str, file: str = "<string>") -> RigConfig:
    """Validate a rig file given as YAML text (device files relative to the working directory
    when `file` has no folder)."""
    return rig_from_data(parse_yaml(text, file), file)


def rig_from_data(root: Any, file: str) -> RigConfig:
    root = require_map(root, getattr(root, "loc", SourceLocation(file, 1, 1)), "a rig file")
    check_keys(root, RIG_KEYS, "the rig file")
    if "devices" not in root:
        raise PathFileError(
            "missing `devices:` (a mapping of device name -> device file or device section)",
            root.loc,
        )
    devices = require_map(root["devices"], root.at("devices"), "`devices`")
    if len(devices) < 1:
        raise PathFileError("`devices` is empty: name at least one device", root.at("devices"))
    rate = (
        number(root, "rate", "rate (Hz)", positive=True, hi=MAX_RATE_HZ) if "rate" in root else None
    )
    folder = FsPath(file).parent
    members: list[RigMember] = []
    sent_by: dict[str, tuple[str, SourceLocation]] = {}
    for name, entry in devices.items():
        if not isinstance(name, str) or not name.strip():
            raise PathFileError(f"device name {name!r} must be text", devices.key_locs[name])
        config = _member(name, entry, devices.at(name), folder, file)
        for axis in config.axes:
            where = config.locs.get(f"axes.{axis.channel}")
            here = where if where is not None and where.file == file else devices.key_locs[name]
            if axis.channel in sent_by:
                other, other_loc = sent_by[axis.channel]
                raise PathFileError(
                    f"device {name!r}: channel {axis.channel!r} is already sent to device "
                    f"{other!r} (line {other_loc.line}); a channel goes to one device (`only:` "
                    "picks a device file's axes)",
                    here,
                )
            sent_by[axis.channel] = (name, here)
        members.append(RigMember(name, config, devices.key_locs[name]))
    locs = {"": root.loc, **{str(k): root.key_locs[k] for k in root}}
    leave_out = _leave_out(root, locs)
    for channel in leave_out:
        if channel in sent_by:
            raise PathFileError(
                f"leave_out: channel {channel!r} is sent to device {sent_by[channel][0]!r} "
                f"(line {sent_by[channel][1].line}); leave it out or send it, not both",
                locs[f"leave_out.{channel}"],
            )
    rig_name = root.get("name", FsPath(file).stem)
    if not isinstance(rig_name, str):
        raise PathFileError(f"name must be text, got {kind_of(rig_name)}", root.at("name"))
    return RigConfig(tuple(members), leave_out, rate, rig_name, file, locs)


def _member(
    name: str, entry: Any, where: SourceLocation, folder: FsPath, file: str
) -> DeviceConfig:
    """The device config of one entry of `devices:` (named `name` in the log)."""
    if isinstance(entry, str):
        device_file = folder / entry
        data = _read_device_file(device_file, where)
        config = device_from_data(data, str(device_file))
    else:
        entry = require_map(entry, where, f"device {name!r}")
        if "file" in entry:
            check_keys(entry, FILE_KEYS, f"device {name!r} (a device file and keys it replaces)")
            if not isinstance(entry["file"], str) or not entry["file"].strip():
                raise PathFileError("file must be a device file's path", entry.at("file"))
            device_file = folder / entry["file"]
            data = _read_device_file(device_file, entry.at("file"))
            merged = _overlay(data, entry, ("file", "only"))
            if "only" in entry:
                merged = _only(merged, entry, str(device_file))
            config = device_from_data(merged, str(device_file))
        else:
            config = device_from_data(entry, file)
    return dataclasses.replace(config, name=name)


def _read_device_file(path: FsPath, where: SourceLocation) -> Any:
    if not path.is_file():
        raise PathFileError(f"device file {str(path)!r} not found", where)
    return read_yaml_file(path)


def _copy(m: YMap, items: dict) -> YMap:
    out = YMap(items)
    out.loc = m.loc
    out.key_locs = {k: m.key_locs[k] for k in items if k in m.key_locs}
    out.value_locs = {k: m.value_locs[k] for k in items if k in m.value_locs}
    return out


def _overlay(base: Any, entry: YMap, skip: tuple[str, ...]) -> YMap:
    """The device file's mapping with the entry's keys (but `skip`) in place of its own (of
    `settings:`, each setting given); each value keeps its own place (device or rig file)."""
    if not isinstance(base, YMap):
        return base  # device_from_data says what is wrong with it
    merged = _copy(base, dict(base))
    for key, value in entry.items():
        if key in skip:
            continue
        if key == "settings" and isinstance(value, YMap) and isinstance(base.get(key), YMap):
            value = _overlay(base[key], value, ())  # settings: replaced one by one
        merged[key] = value
        merged.key_locs[key] = entry.key_locs[key]
        merged.value_locs[key] = entry.at(key)
    return merged


def _only(merged: YMap, entry: YMap, device_file: str) -> YMap:
    """Keep only the axes `only:` names (a list of channels of the file's `axes`)."""
    picks = entry["only"]
    if not isinstance(picks, YList) or not picks:
        raise PathFileError("only must be a list of the device file's channels", entry.at("only"))
    axes = merged.get("axes")
    if not isinstance(axes, YMap):
        raise PathFileError(f"{device_file} has no `axes:` mapping to pick from", entry.at("only"))
    for i, channel in enumerate(picks):
        if channel not in axes:
            raise PathFileError(
                f"only: {channel!r} is not an axis of {device_file} (its axes: "
                f"{', '.join(map(str, axes))})",
                picks.item_locs[i],
            )
    merged["axes"] = _copy(axes, {k: v for k, v in axes.items() if k in picks})
    return merged


def _leave_out(root: YMap, locs: dict) -> tuple[str, ...]:
    if "leave_out" not in root:
        return ()
    items = root["leave_out"]
    if not isinstance(items, YList):
        raise PathFileError(
            f"leave_out must be a list of path channels, got {kind_of(items)}", root.at("leave_out")
        )
    out = []
    for i, channel in enumerate(items):
        if not isinstance(channel, str) or not channel:
            raise PathFileError(
                f"leave_out: {channel!r} must be a channel name", items.item_locs[i]
            )
        if channel in out:
            raise PathFileError(f"leave_out: {channel!r} is listed twice", items.item_locs[i])
        out.append(channel)
        locs[f"leave_out.{channel}"] = items.item_locs[i]
    return tuple(out)
