"""Shared plumbing for the serial-port simulators: pty pair, select loop, process handle, faults.

A simulated device is a :class:`PtyDevice` (pure state machine: bytes in, bytes out, time
advanced by :meth:`PtyDevice.poll`). :func:`serve_pty` runs one on the master side of a pty in the
current process; :class:`SimProcess` runs one in its own process (``spawn``) and talks to it over a
pipe (``stats``, ``stop``). The pty is created in raw mode and the simulator keeps its slave fd
open, so a client can close and reopen the port without the master reading EIO.

The master runs in pty packet mode (TIOCPKT): when the client flushes its input queue (pyserial
does so on ``open()``) the device gets :meth:`PtyDevice.on_input_flush`, which the GRBL simulator
uses as "port opened" (an Arduino resets when the port opens).

Fault spec grammar (shared by all serial simulators)::

    spec   := "" | item ("," item)*
    item   := key "=" value
    value  := number ["s"]           e.g. alarm=1.5s, dropbytes=0.05, seed=3
            | int "@" number ["s"]   e.g. stall=2@1.5s  (motor/channel 2 at 1.5 s)

Whitespace around items is ignored; an unknown key or a malformed value raises ``ValueError``
naming the item. Times are seconds since the simulator started.
"""

from __future__ import annotations

import contextlib
import fcntl
import multiprocessing
import os
import select
import signal
import struct
import sys
import termios
import time
import tty
from collections.abc import Callable
from typing import Any

_TIOCPKT_FLUSHREAD = 0x01
_MAX_OUTPUT_BYTES = 65536


# ----------------------------------------------------------------------------- fault specs


def parse_seconds(text: str) -> float:
    """Parse ``"1.5"`` or ``"1.5s"`` as seconds (non-negative)."""
    value = float(text[:-1] if text.endswith("s") else text)
    if value < 0:
        raise ValueError(f"negative time {text!r}")
    return value


def parse_probability(text: str) -> float:
    """Parse a probability in [0, 1]."""
    value = float(text)
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"probability {text!r} is not in [0, 1]")
    return value


def parse_index_at_time(text: str) -> tuple[int, float]:
    """Parse ``"M@T"`` (e.g. ``"2@1.5s"``) as (index, time_s)."""
    index_text, sep, time_text = text.partition("@")
    if not sep:
        raise ValueError(f"expected INDEX@TIME, got {text!r}")
    return int(index_text), parse_seconds(time_text)


def parse_fault_spec(spec: str, schema: dict[str, Callable[[str], Any]]) -> dict[str, Any]:
    """Parse ``"key=value,..."`` with one converter per allowed key; returns {key: value}."""
    faults: dict[str, Any] = {}
    for raw_item in (spec or "").split(","):
        item = raw_item.strip()
        if not item:
            continue
        key, sep, value_text = item.partition("=")
        key = key.strip()
        if not sep:
            raise ValueError(f"fault {item!r}: expected key=value")
        if key not in schema:
            known = ", ".join(sorted(schema))
            raise ValueError(f"fault {item!r}: unknown key {key!r} (known: {known})")
        try:
            faults[key] = schema[key](value_text.strip())
        except ValueError as error:
            raise ValueError(f"fault {item!r}: {error}") from error
    return faults


# ----------------------------------------------------------------------------- device base


class PtyDevice:
    """Base class of a simulated serial device: a state machine fed bytes and time.

    Subclasses override :meth:`on_data`, :meth:`poll` and :meth:`stats`; they queue replies with
    :meth:`send` and ask the loop to close the pty by setting ``disconnect_requested``.
    """

    #: receipt times (host monotonic clock, s) of the motion commands, when asked for them
    #: (``--stamps FILE``); a subclass calls :meth:`stamp` on each one it takes
    stamps: list[float] | None = None
    #: when the bytes now being handled were read from the pty (set before ``on_data``)
    rx_time_s: float = 0.0

    def __init__(self) -> None:
        self._output = bytearray()
        self.disconnect_requested = False
        self.start_time_s = time.monotonic()

    def stamp(self) -> None:
        """Record that a motion command arrived (at the read that brought its bytes)."""
        if self.stamps is not None:
            self.stamps.append(self.rx_time_s)

    def send(self, data: bytes) -> None:
        """Queue bytes for the client (dropping the oldest beyond 64 KiB if nobody reads)."""
        self._output += data
        if len(self._output) > _MAX_OUTPUT_BYTES:
            del self._output[: len(self._output) - _MAX_OUTPUT_BYTES]

    def take_output(self) -> bytes:
        data = bytes(self._output)
        self._output.clear()
        return data

    def unsend(self, data: bytes) -> None:
        """Put back bytes the pty did not accept (they go out first next time)."""
        self._output[:0] = data

    def on_data(self, data: bytes, now_s: float) -> None:
        """Bytes written by the client."""

    def on_input_flush(self, now_s: float) -> None:
        """The client flushed its input queue (pyserial does this when opening the port)."""

    def poll(self, now_s: float) -> float:
        """Advance simulated time to ``now_s``; return seconds until the next poll is needed."""
        return 0.1

    def stats(self) -> dict[str, Any]:
        return {}


# ----------------------------------------------------------------------------- pty loop


class Pty:
    """A raw pty pair in packet mode; ``path`` is the slave device for the client."""

    def __init__(self) -> None:
        self.master_fd, self.slave_fd = os.openpty()
        tty.setraw(self.slave_fd)
        fcntl.ioctl(self.master_fd, termios.TIOCPKT, struct.pack("i", 1))
        os.set_blocking(self.master_fd, False)
        self.path = os.ttyname(self.slave_fd)
        self.closed = False

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            for fd in (self.master_fd, self.slave_fd):
                with contextlib.suppress(OSError):
                    os.close(fd)


def serve_pty(
    device: PtyDevice,
    pty_pair: Pty,
    control: Any = None,
    should_stop: Callable[[], bool] = lambda: False,
) -> None:
    """Run ``device`` on ``pty_pair`` until ``should_stop()``, a ``"stop"`` or EOF on ``control``.

    ``control`` is an optional multiprocessing connection answering ``"stats"`` requests.
    """
    while not should_stop():
        now_s = time.monotonic()
        timeout_s = max(0.0, min(device.poll(now_s), 0.05))
        if device.disconnect_requested and not pty_pair.closed:
            pty_pair.close()
        read_fds: list[int] = []
        write_fds: list[int] = []
        pending = device.take_output()
        if not pty_pair.closed:
            read_fds.append(pty_pair.master_fd)
            if pending:
                written = _write_some(pty_pair.master_fd, pending)
                if written < len(pending):
                    write_fds.append(pty_pair.master_fd)
                pending = pending[written:]
        if pending and not pty_pair.closed:
            device.unsend(pending)
        if control is not None:
            read_fds.append(control.fileno())
        try:
            readable, _, _ = select.select(read_fds, write_fds, [], timeout_s)
        except InterruptedError:
            continue
        now_s = time.monotonic()
        if not pty_pair.closed and pty_pair.master_fd in readable:
            _read_master(device, pty_pair, now_s)
        if control is not None and control.fileno() in readable:
            try:
                request = control.recv()
            except (EOFError, OSError):
                return
            if request == "stop":
                return
            if request == "stats":
                device.poll(time.monotonic())
                control.send(device.stats())


def _write_some(fd: int, data: bytes) -> int:
    try:
        return os.write(fd, data)
    except (BlockingIOError, InterruptedError):
        return 0
    except OSError:
        return len(data)  # pty gone; discard


def _read_master(device: PtyDevice, pty_pair: Pty, now_s: float) -> None:
    try:
        packet = os.read(pty_pair.master_fd, 4097)
    except (BlockingIOError, InterruptedError):
        return
    except OSError:
        return
    if not packet:
        return
    if packet[0] == 0:
        if len(packet) > 1:
            device.rx_time_s = now_s
            device.on_data(packet[1:], now_s)
    elif packet[0] & _TIOCPKT_FLUSHREAD:
        device.on_input_flush(now_s)


# ----------------------------------------------------------------------------- processes


def _write_initial_output(device: PtyDevice, pty_pair: Pty) -> None:
    """Put the power-up output (e.g. a banner) in the pty before anyone can open it, so a
    client's open-time input flush reliably discards it."""
    pending = device.take_output()
    written = _write_some(pty_pair.master_fd, pending)
    if written < len(pending):
        device.unsend(pending[written:])


def _child_main(factory: Callable[..., PtyDevice], kwargs: dict[str, Any], conn: Any) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops us through the pipe
    try:
        device = factory(**kwargs)
    except Exception as error:  # report construction errors (bad fault spec) to the parent
        conn.send(("error", f"{type(error).__name__}: {error}"))
        return
    pty_pair = Pty()
    _write_initial_output(device, pty_pair)
    conn.send(("ready", pty_pair.path))
    try:
        serve_pty(device, pty_pair, control=conn)
    finally:
        pty_pair.close()


def stop_child(process: Any, conn: Any, timeout_s: float = 3.0) -> None:
    """Stop a simulator's process: ask on its pipe, then terminate, then kill; close the pipe."""
    with contextlib.suppress(OSError, BrokenPipeError):
        conn.send("stop")
    process.join(timeout_s)
    if process.is_alive():
        process.terminate()
        process.join(timeout_s)
    if process.is_alive():
        process.kill()
        process.join(timeout_s)
    with contextlib.suppress(OSError):
        conn.close()


class SimProcess:
    """Parent-side handle of a :class:`PtyDevice` running in its own process.

    ``factory(**kwargs)`` must be picklable (a module-level class). Use as a context manager or
    call :meth:`start` / :meth:`stop`; ``port`` is the pty path for pyserial.
    """

    def __init__(self, factory: Callable[..., PtyDevice], **kwargs: Any) -> None:
        self._factory = factory
        self._kwargs = kwargs
        self._process: Any = None
        self._conn: Any = None
        self.port: str = ""

    def start(self, timeout_s: float = 10.0) -> str:
        """Start the process; return the pty path. Raises ValueError for a bad configuration."""
        context = multiprocessing.get_context("spawn")
        parent_conn, child_conn = context.Pipe()
        self._process = context.Process(
            target=_child_main, args=(self._factory, self._kwargs, child_conn), daemon=True
        )
        self._process.start()
        child_conn.close()
        self._conn = parent_conn
        if not parent_conn.poll(timeout_s):
            self.stop()
            raise TimeoutError(f"simulator did not start within {timeout_s} s")
        try:
            kind, value = parent_conn.recv()
        except EOFError:
            self.stop()
            raise RuntimeError("simulator process exited during start-up") from None
        if kind == "error":
            self.stop()
            raise ValueError(value)
        self.port = value
        return value

    @property
    def address(self) -> str:
        return self.port

    def stats(self, timeout_s: float = 5.0) -> dict[str, Any]:
        """The device's counters (see each simulator's ``stats`` docstring)."""
        self._conn.send("stats")
        if not self._conn.poll(timeout_s):
            raise TimeoutError(f"no stats within {timeout_s} s")
        return self._conn.recv()

    def stop(self, timeout_s: float = 3.0) -> None:
        """Stop the process (pipe request, then terminate, then kill) and close the pipe."""
        if self._process is None:
            return
        stop_child(self._process, self._conn, timeout_s)
        self._process = None

    def __enter__(self) -> SimProcess:
        if self._process is None:
            self.start()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.stop()


# ----------------------------------------------------------------------------- CLI


def run_cli(device_factory: Callable[..., PtyDevice], prog: str, argv: list[str] | None) -> int:
    """``python -m motionpath_simulators.<name> [--faults SPEC]``: print the pty path, serve until
    a signal."""
    import argparse

    parser = argparse.ArgumentParser(prog=prog, description=(device_factory.__doc__ or "").strip())
    parser.add_argument("--faults", default="", help="fault spec, e.g. 'dropbytes=0.01,seed=1'")
    parser.add_argument("--stamps", metavar="FILE", default=None,
                        help="at exit, write the receipt time of every motion command to FILE "
                        "(one per line, seconds on the host's monotonic clock)")
    args = parser.parse_args(argv)
    try:
        device = device_factory(faults=args.faults)
    except ValueError as error:
        print(f"{prog}: {error}", file=sys.stderr)
        return 2
    if args.stamps:
        device.stamps = []
    stop_requested: list[bool] = []

    def _on_signal(signum: int, frame: object) -> None:
        stop_requested.append(True)

    signal.signal(signal.SIGINT, _on_signal)
    signal.signal(signal.SIGTERM, _on_signal)
    pty_pair = Pty()
    _write_initial_output(device, pty_pair)
    print(pty_pair.path, flush=True)
    try:
        serve_pty(device, pty_pair, should_stop=lambda: bool(stop_requested))
    finally:
        pty_pair.close()
        if args.stamps:
            write_stamps(args.stamps, device.stamps or [])
    return 0


def write_stamps(path: str, stamps: list[float]) -> None:
    """Receipt times, one per line (``# motion command receipt times`` first)."""
    with open(path, "w", encoding="utf-8") as f:
        f.write("# motion command receipt times, s on the host's monotonic clock\n")
        f.writelines(f"{t:.9f}\n" for t in stamps)
