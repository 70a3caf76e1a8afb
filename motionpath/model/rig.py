"""The model of a rig file: several devices playing one move, each with its own axis map.

Frozen dataclasses, no I/O: `motionpath.io.rigfile` reads a rig file into a `RigConfig`;
`motionpath.devices.rig` streams a path to it on one clock.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from motionpath.errors import PathFileError, SourceLocation
from motionpath.model.device import DeviceConfig


@dataclass(frozen=True, eq=False)
class RigMember:
    """One device of a rig: its name in the rig file and its device file (or inline section)."""

    name: str
    config: DeviceConfig
    loc: SourceLocation | None = None  # the rig file's entry for it


@dataclass(frozen=True, eq=False)
class RigConfig:
    """A whole rig file: the devices in file order, the channels left out on purpose, and the
    rig's default rate for devices whose files set none."""

    members: tuple[RigMember, ...]
    leave_out: tuple[str, ...] = ()
    rate_hz: float | None = None
    name: str = ""
    source: str | None = None
    #: where each key of the file is (`devices`, `leave_out`, `leave_out.<channel>`, ...)
    locs: dict[str, SourceLocation] = field(default_factory=dict)

    def error(self, key: str, message: str) -> PathFileError:
        return PathFileError(message, self.locs.get(key, self.locs.get("")))

    @property
    def channels(self) -> tuple[str, ...]:
        """Every channel the rig sends, device by device in file order."""
        return tuple(c for m in self.members for c in m.config.channels)

    def member(self, name: str) -> RigMember:
        for m in self.members:
            if m.name == name:
                return m
        raise KeyError(name)
