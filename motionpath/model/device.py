"""The model of a device file: which driver, which port, how path channels map onto device axes.

Frozen dataclasses, no I/O: `motionpath.io.devicefile` reads a file into a `DeviceConfig`; the
drivers read their own `settings` and convert through the `AxisMap`s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

from motionpath.errors import PathFileError, SourceLocation
from motionpath.model.limits import Limits


class StopMode(str, Enum):
    """What a device is left doing when streaming ends or fails."""

    HOLD = "hold"  # keep holding the last commanded position (torque / servo loop on)
    TORQUE_OFF = "torque_off"  # release the axes (motors go limp)


@dataclass(frozen=True)
class AxisMap:
    """One path channel on one device axis.

    device = offset + scale * path_value, where `scale` (device units per path unit) already holds
    direction and gear ratio. `limits` are the device's own, in the channel's unit.
    """

    channel: str
    axis: int | str
    unit: str
    scale: float
    offset: float
    limits: Limits
    following_error: float | None = None

    def to_device(self, value: np.ndarray | float) -> np.ndarray | float:
        """Path units -> device units (float; the driver rounds)."""
        return self.offset + self.scale * value

    def from_device(self, raw: np.ndarray | float) -> np.ndarray | float:
        """Device units -> path units."""
        return (raw - self.offset) / self.scale


@dataclass(frozen=True)
class Approach:
    """The move from where the machine is to the first sample.

    `speed_fraction` of the velocity and acceleration limits; done when every axis is within
    `tolerance` (path units) of the first sample, else a DeviceError after `timeout_s`.
    """

    enabled: bool = True
    speed_fraction: float = 0.25
    tolerance: float = 1.0
    timeout_s: float = 5.0


@dataclass(frozen=True)
class Realtime:
    """Real-time options for the pacing loop (`motionpath.devices.realtime`): SCHED_FIFO at
    `priority`, memory locked, pinned to CPU index `cpu` (-1: the last); None: leave it be."""

    #: below the kernel's threaded interrupts (SCHED_FIFO 50): at 50 or above, a loop that
    #: busy-waits for a reply (the Dynamixel SDK's does) starves the interrupt thread that would
    #: deliver it (measured: no answer from the servos at 50, clean streams at 20)
    priority: int | None = 20
    lock_memory: bool = True
    cpu: int | None = -1


@dataclass(frozen=True, eq=False)
class DeviceConfig:
    """A whole device file. `settings` are the driver's own (validated by the driver, which can
    point at them with `setting_error`)."""

    driver: str
    port: str | None
    axes: tuple[AxisMap, ...]
    settings: dict[str, Any] = field(default_factory=dict)
    rate_hz: float | None = None
    spin_s: float | None = None  # pacer: spin (not sleep) this long before each deadline
    realtime: Realtime | None = None  # the pacing loop's real-time options (None: none)
    feedback_every: int = 1
    following_error: float | None = None
    max_comm_errors: int = 3
    #: more path samples skipped, or reads failed, than this fraction of them ends as a fault
    max_missed_fraction: float = 0.05
    on_fault: StopMode = StopMode.HOLD
    on_end: StopMode = StopMode.HOLD
    approach: Approach = Approach()
    name: str = ""
    source: str | None = None
    settings_locs: dict[str, SourceLocation] = field(default_factory=dict)
    #: where each key of the file is (`port`, `rate`, ...) and each axis (`axes.pan`), for errors
    #: found after reading (the axis map against a path, the driver's own checks)
    locs: dict[str, SourceLocation] = field(default_factory=dict)

    def error(self, key: str, message: str) -> PathFileError:
        """An error about the file's `key` (`rate`, `axes.pan`, ...) at its place."""
        return PathFileError(message, self.locs.get(key, self.locs.get("")))

    @property
    def channels(self) -> tuple[str, ...]:
        return tuple(a.channel for a in self.axes)

    def following_limit(self, i: int) -> float | None:
        """Following-error threshold of axis i (its own, else the file's), path units."""
        own = self.axes[i].following_error
        return own if own is not None else self.following_error

    def following_thresholds(self) -> np.ndarray:
        """Every axis's following-error threshold (axes,), inf where none is set."""
        limits = (self.following_limit(i) for i in range(len(self.axes)))
        return np.array([np.inf if f is None else f for f in limits], dtype=float)

    def setting_error(self, key: str, message: str) -> PathFileError:
        """An error about `settings.<key>`, located in the file when known."""
        return PathFileError(f"settings.{key}: {message}", self.settings_locs.get(key))

    def check_settings(self, known: tuple[str, ...]) -> None:
        """Refuse a setting the driver does not know, naming it and the known ones."""
        for key in self.settings:
            if key not in known:
                raise self.setting_error(key, f"unknown setting; known: {', '.join(known)}")
