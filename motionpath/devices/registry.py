"""Drivers by name or URL, imported only when asked for (the python-can way).

Adding a driver is one entry in `DRIVERS`: name -> "module:Class". The class is constructed as
``Class(config: DeviceConfig)`` and subclasses `motionpath.devices.base.Device`. Its module imports
its vendor SDK lazily (inside `open`) and names the package to install when it is missing.
Drivers of other packages register through the entry-point group ``motionpath.drivers`` (name =
"module:Class", as here); ours win a clash of names.

Ports: a `sim:NAME` port is resolved here too (`resolve_port`), the way pyserial resolves
``loop://``: the simulator NAME is started for the run and the port becomes its address.

URLs: ``NAME``, ``NAME:PORT`` or ``NAME://HOST/PATH?key=value&...``, e.g.
``dynamixel:///dev/ttyUSB0?baud=1000000`` (port /dev/ttyUSB0, settings {"baud": 1000000}) or
``ur://192.168.0.10``.
"""

from __future__ import annotations

import difflib
import functools
import importlib
import sys
from typing import TYPE_CHECKING, Any
from urllib.parse import parse_qsl, urlsplit

if TYPE_CHECKING:
    import contextlib
    from collections.abc import Callable

    from motionpath.devices.base import Device
    from motionpath.model.device import DeviceConfig

ENTRY_POINT_GROUP = "motionpath.drivers"

#: name -> "module:Class". One line per driver.
DRIVERS: dict[str, str] = {
    "dfmoco": "motionpath.devices.drivers.dfmoco:DfmocoDevice",
    "dynamixel": "motionpath.devices.drivers.dynamixel:DynamixelDevice",
    "freed": "motionpath.devices.drivers.freed:FreedDevice",
    "grbl": "motionpath.devices.drivers.grbl:GrblDevice",
    "loopback": "motionpath.devices.drivers.loopback:LoopbackDevice",
    "maestro": "motionpath.devices.drivers.maestro:MaestroDevice",
    "ur": "motionpath.devices.drivers.ur:UrDevice",
}


def _registered() -> dict[str, str]:
    """Ours, plus those of other packages (entry points), ours first."""
    return dict(_scan(tuple(sys.path)))


@functools.lru_cache(maxsize=4)
def _scan(search_path: tuple[str, ...]) -> tuple[tuple[str, str], ...]:
    """The entry-point scan, once per import path (it reads every installed distribution)."""
    from importlib.metadata import entry_points

    found = {ep.name: ep.value for ep in entry_points(group=ENTRY_POINT_GROUP)}
    return tuple({**found, **DRIVERS}.items())


def known_drivers() -> tuple[str, ...]:
    return tuple(sorted(_registered()))


def parse_device_url(text: str) -> tuple[str, str | None, dict[str, Any]]:
    """(driver name, port or None, settings from the query) of a driver name or URL."""
    text = text.strip()
    if ":" not in text:
        return text, None, {}
    if "://" not in text:
        name, _, port = text.partition(":")
        return name, port or None, {}
    parts = urlsplit(text)
    if not parts.scheme:
        raise ValueError(f"device URL {text!r} has no driver name before '://'")
    port = (parts.netloc + parts.path) or None
    settings = {key: _number_or_text(value) for key, value in parse_qsl(parts.query)}
    return parts.scheme, port, settings


def _number_or_text(value: str) -> Any:
    for kind in (int, float):
        try:
            return kind(value)
        except ValueError:
            pass
    return value


def driver_class(name: str) -> type:
    """The driver class registered as `name`, importing its module now."""
    from motionpath.errors import DeviceError

    drivers = _registered()
    if name not in drivers:
        close = difflib.get_close_matches(name, known_drivers(), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise DeviceError(
            f"unknown driver {name!r}{hint} (known drivers: {', '.join(known_drivers())})"
        )
    module_name, _, class_name = drivers[name].partition(":")
    module = importlib.import_module(module_name)
    return getattr(module, class_name)


def create_device(config: DeviceConfig) -> Device:
    """A driver instance for `config` (not yet opened)."""
    return driver_class(config.driver)(config)


def resolve_port(
    config: DeviceConfig,
    stack: contextlib.ExitStack,
    faults: str | None = None,
    notify: Callable[[str], None] | None = None,
    options: list[str] | None = None,
) -> DeviceConfig:
    """`config` with a `sim:NAME` port replaced by the address of simulator NAME (`sim:` alone:
    the driver's own), started on `stack` for as long as it is open, with `faults` injected
    and the simulator's own `options` (e.g. ["--hand", "on"]); any other config as it is.
    `notify` is told where the simulator runs."""
    import dataclasses

    from motionpath.devices.simulators import (
        TAKES_BAUD,
        TAKES_IDS,
        simulator_args,
        start_simulator,
    )

    port = config.port or ""
    if not port.startswith("sim:"):
        return config
    name = port.split(":", 1)[1] or config.driver
    ids = ",".join(str(a.axis) for a in config.axes) if name in TAKES_IDS else None
    extra = []
    if name in TAKES_BAUD and "baud" in config.settings:  # the simulated bus at the file's baud
        extra = ["--baud", str(int(config.settings["baud"]))]
    args = simulator_args(ids, faults, extra + list(options or []))
    _, address = stack.enter_context(start_simulator(name, args))
    if notify is not None:
        notify(f"started simulator {name} on {address}")
    return dataclasses.replace(config, port=address)
