"""`motionpath check DEVICE.yaml`: a device file validated as `stream` would, without opening it."""

from __future__ import annotations

import json
from typing import Any


def is_device_file(root: Any) -> bool:
    """A YAML mapping with a `driver` and no `keyframes` is a device file."""
    return isinstance(root, dict) and "driver" in root and "keyframes" not in root


def check_device_file(file: str, root: Any, as_json: bool) -> int:
    """Validate the file (`root`: its parsed YAML) and let its driver check its settings and
    axis map (nothing is opened, no port touched); print what it says. Exit 0; errors raise
    InputError (exit 2)."""
    from motionpath.devices.session import check_device
    from motionpath.io.devicefile import device_from_data

    config = device_from_data(root, file)
    check_device(config)  # what `stream` checks before it opens anything
    axes = [
        {
            "channel": a.channel,
            "axis": a.axis,
            "unit": a.unit,
            "limits": {
                k: list(v) if isinstance(v, tuple) else v
                for k, v in a.limits.by_kind().items()
                if v is not None
            },
        }
        for a in config.axes
    ]
    if as_json:
        doc = {
            "ok": True,
            "file": file,
            "kind": "device",
            "name": config.name,
            "driver": config.driver,
            "port": config.port,
            "rate_hz": config.rate_hz,
            "settings": config.settings,
            "axes": axes,
        }
        print(json.dumps(doc, indent=2, default=str))
        return 0
    rate = f"{config.rate_hz:g} Hz" if config.rate_hz else "the driver's default rate"
    every = config.feedback_every
    feedback = (
        "no feedback"
        if not every
        else "feedback every " + ("cycle" if every == 1 else f"{every} cycles")
    )
    lines = [
        f"{file}: device file OK: {config.name or '(unnamed)'}, driver {config.driver} on "
        f"{config.port or '(no port)'}, {rate}, {feedback}, "
        f"on fault {config.on_fault.value}, on end {config.on_end.value}",
    ]
    for a in axes:
        lim = ", ".join(f"{k} {v}" for k, v in a["limits"].items()) or "no limits of its own"
        lines.append(f"  {a['channel']} -> axis {a['axis']} ({a['unit']}): {lim}")
    print("\n".join(lines))
    return 0
