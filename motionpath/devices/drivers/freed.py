"""`freed`: camera pose out as FreeD D1 packets over UDP (virtual production tracking).

Each sample becomes one 29-byte D1 datagram to ``host:port`` (the device file's `port:`, e.g.
``127.0.0.1:40000``; default 127.0.0.1:40000). Device axes are the pose fields ``pan tilt roll``
(degrees), ``x y z`` (millimetres) and ``zoom focus`` (raw encoder counts); the axis map's
`scale`/`zero` convert a path channel into those units (e.g. a channel in metres: scale 1000).
Fields no channel maps to are sent as 0 (or `settings.fixed`).

Wire scaling (the FreeD spec): angles * 32768 per degree and positions * 64 per mm as 24-bit
signed big-endian; zoom/focus as 24-bit unsigned; checksum (0x40 - sum(bytes 0..27)) mod 256.
A value that does not fit 24 bits is an error, never wrapped.

Settings (all optional):

- ``camera_id``: 0..255 (default 1)
- ``rate_hz``: the most packets per second the receiver takes (default 60; Unreal's plugin
  about 100): the stream rate may not exceed it
- ``fixed``: {field: value} for unmapped fields, in the field's units (degrees, mm, counts)
- ``allow_remote``: true to send to a non-loopback address (default false: loopback only, so an
  example or a test can never spray packets onto a stage network)

There is no feedback: `read_positions` returns the last pose sent (set `feedback_every: 0`).
"""

from __future__ import annotations

import contextlib
import ipaddress
import socket

import numpy as np

from motionpath.devices.base import Capabilities, TransientDeviceError
from motionpath.devices.drivers.configured import ConfiguredDevice, is_number
from motionpath.errors import DeviceError
from motionpath.model.device import DeviceConfig, StopMode

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 40000
DEFAULT_RATE_HZ = 60.0
PACKET_BYTES = 29
MESSAGE_D1 = 0xD1
#: D1 fields in packet order.
FIELDS = ("pan", "tilt", "roll", "x", "y", "z", "zoom", "focus")
ANGLE_FIELDS = ("pan", "tilt", "roll")
POSITION_FIELDS = ("x", "y", "z")
LSB_PER_DEG = 32768.0
LSB_PER_MM = 64.0
_SIGNED_MAX = (1 << 23) - 1
_UNSIGNED_MAX = (1 << 24) - 1


def _field_units(name: str) -> str:
    if name in ANGLE_FIELDS:
        return "deg"
    if name in POSITION_FIELDS:
        return "mm"
    return "counts"


def field_to_raw(name: str, value: float) -> int:
    """One pose field in its units (deg, mm, counts) -> the 24-bit wire integer."""
    if name in ANGLE_FIELDS:
        raw, lo, hi = round(value * LSB_PER_DEG), -_SIGNED_MAX - 1, _SIGNED_MAX
    elif name in POSITION_FIELDS:
        raw, lo, hi = round(value * LSB_PER_MM), -_SIGNED_MAX - 1, _SIGNED_MAX
    else:
        raw, lo, hi = round(value), 0, _UNSIGNED_MAX
    if not lo <= raw <= hi:
        scale = {"deg": LSB_PER_DEG, "mm": LSB_PER_MM}.get(_field_units(name), 1.0)
        raise DeviceError(
            f"FreeD {name} = {value:g} {_field_units(name)} does not fit the packet's 24 bits "
            f"(range [{lo / scale:g}, {hi / scale:g}] {_field_units(name)})"
        )
    return raw


def checksum(body: bytes) -> int:
    """FreeD checksum of the first 28 bytes."""
    return (0x40 - sum(body)) % 256


def encode_d1(camera_id: int, pose: dict[str, float]) -> bytes:
    """A D1 packet (29 bytes) of `pose` {field: value in deg / mm / counts}; missing fields 0."""
    out = bytearray([MESSAGE_D1, camera_id & 0xFF])
    for name in FIELDS:
        raw = field_to_raw(name, float(pose.get(name, 0.0)))
        out += (raw & _UNSIGNED_MAX).to_bytes(3, "big")
    out += b"\x00\x00"  # spare
    out.append(checksum(bytes(out)))
    return bytes(out)


def parse_target(port: str | None) -> tuple[str, int]:
    """``host:port``, ``host`` or None -> (host, port)."""
    if not port:
        return DEFAULT_HOST, DEFAULT_PORT
    text = port.strip().rstrip("/")
    host, sep, number = text.rpartition(":")
    if not sep:
        return text, DEFAULT_PORT
    try:
        value = int(number)
    except ValueError:
        raise DeviceError(
            f"FreeD port {port!r}: expected HOST:PORT, e.g. 127.0.0.1:40000"
        ) from None
    if not 0 < value < 65536:
        raise DeviceError(f"FreeD port {port!r}: UDP port {value} is not in 1..65535")
    return (host.strip("[]") or DEFAULT_HOST), value


def is_loopback(host: str) -> bool:
    """True for 127.0.0.0/8, ::1 and `localhost`; no name lookup for anything else."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class FreedDevice(ConfiguredDevice):
    """See the module docstring. `packets_sent` counts datagrams."""

    SETTINGS = ("allow_remote", "camera_id", "rate_hz", "fixed")

    def __init__(self, config: DeviceConfig) -> None:
        super().__init__(config)
        s = config.settings
        self.host, self.port = parse_target(config.port)
        self.allow_remote = self.bool_setting("allow_remote", False)
        self.camera_id = self.whole_number_setting(
            "camera_id", 1, 0, 255, "must be a whole number 0..255"
        )
        rate = s.get("rate_hz", DEFAULT_RATE_HZ)
        if not (is_number(rate) and rate > 0):
            raise config.setting_error("rate_hz", "must be a positive number of Hz")
        self.rate_hz = float(rate)
        fixed = s.get("fixed", {}) or {}
        if not isinstance(fixed, dict) or set(fixed) - set(FIELDS):
            raise config.setting_error("fixed", f"a mapping of FreeD fields ({', '.join(FIELDS)})")
        self.fixed = {k: float(v) for k, v in fixed.items()}
        for a in config.axes:
            if a.axis not in FIELDS:
                raise DeviceError(
                    f"{config.source or 'device file'}: axis {a.channel!r} maps to {a.axis!r}, "
                    f"not a FreeD field (one of: {', '.join(FIELDS)})"
                )
        self._sock: socket.socket | None = None
        self._address: tuple = (self.host, self.port)
        self._last: np.ndarray | None = None
        self.packets_sent = 0

    @property
    def capabilities(self) -> Capabilities:
        return Capabilities(native_rate_hz=self.rate_hz, max_rate_hz=self.rate_hz, feedback=False)

    def teach_refusal(self) -> str:
        return "FreeD sends camera poses to a receiver and reads nothing back (no feedback)"

    def open(self) -> None:
        if not is_loopback(self.host) and not self.allow_remote:
            raise DeviceError(
                f"FreeD target {self.host}:{self.port} is not a loopback address; set "
                "`settings: {allow_remote: true}` in the device file to send to a real stage"
            )
        try:
            infos = socket.getaddrinfo(self.host, self.port, type=socket.SOCK_DGRAM)
            family, _, _, _, address = infos[0]
            sock = socket.socket(family, socket.SOCK_DGRAM)
        except OSError as exc:
            raise DeviceError(f"FreeD: cannot reach {self.host}:{self.port}: {exc}") from exc
        sock.setblocking(False)
        self._address = address
        self._sock = sock

    def pose_of(self, position: np.ndarray) -> dict[str, float]:
        """Path values (axes,) -> {field: value in deg / mm / counts}."""
        pose = dict(self.fixed)
        for a, value in zip(self.config.axes, self.to_device(position), strict=True):
            pose[str(a.axis)] = float(value)
        return pose

    def send(self, position: np.ndarray) -> None:
        if self._sock is None:
            raise DeviceError("FreeD device is not open")
        position = np.asarray(position, dtype=float)
        packet = encode_d1(self.camera_id, self.pose_of(position))
        try:
            self._sock.sendto(packet, self._address)
        except BlockingIOError:
            # the socket buffer is full: this pose is lost, the next one replaces it anyway
            raise TransientDeviceError("FreeD: send buffer full, packet dropped") from None
        except OSError as exc:
            raise DeviceError(f"FreeD: sending to {self.host}:{self.port} failed: {exc}") from exc
        self.packets_sent += 1
        self._last = position.copy()

    def read_positions(self) -> np.ndarray:
        """No measurements: the last pose sent (zeros before the first)."""
        if self._last is None:
            return np.zeros(len(self.config.axes))
        return self._last.copy()

    def stop(self, mode: StopMode) -> None:
        """Nothing moves: the receiver keeps the last pose."""

    def close(self) -> None:
        if self._sock is not None:
            with contextlib.suppress(OSError):
                self._sock.close()
            self._sock = None
