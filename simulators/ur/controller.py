"""The simulated UR controller: RTDE (30004), dashboard (29999) and script (30003) servers.

One single-threaded loop (``selectors``) does everything, so it must run in its own process
(the ur_rtde client holds the GIL while it blocks). Each control cycle (500 Hz e-Series,
125 Hz CB3, paced against absolute deadlines in real time):

1. fire due faults (:mod:`.faults`; ``reset`` ends every client connection but keeps the
   listening sockets, so the client can reconnect, while the program runs on);
2. check the RTDE watchdog a running script set (the program stops when the command register
   went unwritten for 1 / min_frequency), then run one pass of the uploaded control script
   over the input registers (:mod:`.control_script`);
3. integrate the joint dynamics (:mod:`.robot`) over one period (a slowed cycle: its whole
   stretched period, so the arm keeps real time while packages come late);
4. send a data package to every started RTDE connection whose frequency is due.

Requests are answered as soon as they are read, one reply per request, and nothing is
sent on an RTDE connection before its start request. Input registers belong to the
connection whose input recipe claimed them first; another connection asking for them gets
``IN_USE``. Registers are released when the owner disconnects.
"""

from __future__ import annotations

import contextlib
import random
import re
import selectors
import socket
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from multiprocessing.connection import Connection

import numpy as np

from ..hand import parse_hand
from . import kinematics, rtde_wire
from .control_script import COMMAND_NAMES, HISTORY_LIMIT, MOTION_IDS, ControlScript
from .dashboard import GREETING, dashboard_reply
from .faults import FaultPlan, parse_faults
from .hand import ArmHand
from .recipes import input_type, output_type
from .robot import DEFAULT_Q_RAD, Robot

RTDE_PORT = 30004
DASHBOARD_PORT = 29999
SCRIPT_PORT = 30003
PORTS = (RTDE_PORT, DASHBOARD_PORT, SCRIPT_PORT)

RUNTIME_STOPPED = 1
RUNTIME_PLAYING = 2
PROGRAM_START_DELAY_S = 0.02  # a real controller compiles the script before it plays
OUTBUF_LIMIT_BYTES = 256 * 1024


class ControllerError(RuntimeError):
    """The simulated controller could not start (bad version, no free loopback address)."""


@dataclass(frozen=True)
class ControllerConfig:
    """Everything a controller process needs; picklable so it can cross a spawn boundary."""

    version: str = "5.11"
    faults: str = ""
    host: str | None = None
    initial_q: tuple[float, ...] = tuple(DEFAULT_Q_RAD)
    hand: str = "off"  # a hand moving the arm in teach mode (`motionpath_simulators.hand`)

    def version_tuple(self) -> tuple[int, int, int, int]:
        """"5.11" -> (5, 11, 0, 0); "3.15.7.106331" -> (3, 15, 7, 106331)."""
        parts = self.version.split(".")
        if not 2 <= len(parts) <= 4 or not all(p.isdigit() for p in parts):
            raise ControllerError(f"version {self.version!r} is not like '5.11' or '3.15.7'")
        numbers = [int(p) for p in parts] + [0] * (4 - len(parts))
        if numbers[0] not in (3, 5, 10):
            raise ControllerError(f"version {self.version!r}: major must be 3 (CB3), 5 or 10")
        return numbers[0], numbers[1], numbers[2], numbers[3]


def _check_loopback(host: str) -> None:
    try:
        first = socket.inet_aton(host)[0]
    except OSError:
        raise ControllerError(f"host {host!r} is not an IPv4 address") from None
    if first != 127:
        raise ControllerError(f"host {host!r} is not a loopback address (127.0.0.0/8)")


def bind_listeners(host: str | None) -> tuple[str, list[socket.socket]]:
    """Listen on the three UR ports of ``host`` (None: a free 127.0.0.N, N in 2..254)."""
    if host is not None:
        _check_loopback(host)
        candidates = [host]
    else:
        numbers = list(range(2, 255))
        random.shuffle(numbers)  # parallel simulators rarely race for the same address
        candidates = [f"127.0.0.{n}" for n in numbers]
    last_error: OSError | None = None
    for candidate in candidates:
        listeners: list[socket.socket] = []
        try:
            for port in PORTS:
                listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
                listeners.append(listener)
                listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                listener.bind((candidate, port))
                listener.listen(8)
                listener.setblocking(False)
            return candidate, listeners
        except OSError as error:
            last_error = error
            for listener in listeners:
                listener.close()
    raise ControllerError(f"cannot listen on ports {PORTS} of {candidates[:3]}...: {last_error}")


# --- sessions ----------------------------------------------------------------------------
@dataclass
class _OutputRecipe:
    names: list[str]
    types: list[str]
    frequency_hz: float
    every_cycles: int
    packer: struct.Struct


@dataclass
class _InputRecipe:
    names: list[str]
    types: list[str]


@dataclass
class _Session:
    """One accepted TCP connection (kind: "rtde", "dashboard" or "script")."""

    sock: socket.socket
    kind: str
    outbuf: bytearray = field(default_factory=bytearray)
    decoder: rtde_wire.StreamDecoder = field(default_factory=rtde_wire.StreamDecoder)
    text: str = ""
    started: bool = False
    output: _OutputRecipe | None = None
    inputs: dict[int, _InputRecipe] = field(default_factory=dict)
    next_input_id: int = 1
    packages_sent: int = 0
    packages_skipped: int = 0
    closed: bool = False


_PROGRAM = re.compile(r"^def\s+\w+\s*\(\s*\)\s*:\s*\n.*?^end[ \t]*(?:\n|$)", re.M | re.S)
_INT_OFFSET = re.compile(r"global\s+reg_offset_int\s*=\s*(\d+)")
_FLOAT_OFFSET = re.compile(r"global\s+reg_offset_float\s*=\s*(\d+)")


class Controller:
    """The simulated controller; ``bind()`` then ``run()`` in its own process."""

    #: receipt times (host monotonic clock, s) of each servoJ/servoL, when asked (``--stamps``)
    stamps: list[float] | None = None
    _input_rx_s = 0.0  # when the input package being handled arrived

    def __init__(self, config: ControllerConfig) -> None:
        self.config = config
        self.version = config.version_tuple()
        self.rate_hz = 125.0 if self.version[0] <= 3 else 500.0
        self.dt_s = 1.0 / self.rate_hz
        self.faults: FaultPlan = parse_faults(config.faults)
        self.robot = Robot(q=np.array(config.initial_q, dtype=float))
        hand = parse_hand(config.hand)
        self.robot.hand = None if hand is None else ArmHand(hand)
        self.host = ""
        self.script: ControlScript | None = None
        self.registers: dict[str, object] = {}
        self.owners: dict[str, _Session] = {}
        self.sessions: list[_Session] = []
        self.listeners: list[socket.socket] = []
        self.selector = selectors.SelectSelector()  # select() takes microsecond timeouts
        self.protective = False
        self.estop = False
        self.dropped = False
        self.resets = 0
        #: every program run (ControlScript), oldest first
        self.programs: list[ControlScript] = []
        #: (command name, speed, acceleration) of every moveJ/moveL; (name, deceleration) of
        #: every servoStop/speedStop/stopJ/stopL, as the script reads them from the registers
        self.moves: list[dict[str, object]] = []
        self.stops: list[dict[str, object]] = []
        self.silenced = False
        self.fired: list[str] = []
        self.errors: list[str] = []
        self.cycles = 0
        self.time_s = 0.0
        self.command_count = 0
        self.command_counts: dict[str, int] = {}
        self.commanded_q: list[list[float]] = []
        self.last_command: dict[str, object] | None = None
        self.first_motion_s: float | None = None
        self.script_uploads = 0
        self.script_commands: list[str] = []
        #: input register name -> when a data package last wrote it (monotonic s)
        self.updated_s: dict[str, float] = {}
        self.watchdog_fired_after_s: float | None = None
        self._program_start_at: float | None = None
        self._pending_script = ""
        self._start_s = 0.0
        self._stopping = False
        self._cache: dict[str, object] = {}
        self._getters = self._make_getters()

    # --- setup ---------------------------------------------------------------------------
    def bind(self) -> str:
        """Open the listening sockets; returns the loopback host they are bound to."""
        self.host, self.listeners = bind_listeners(self.config.host)
        for listener, port in zip(self.listeners, PORTS, strict=True):
            self.selector.register(listener, selectors.EVENT_READ, ("listen", port))
        return self.host

    def request_stop(self) -> None:
        """Make ``run`` return after the current cycle (signal handlers call this)."""
        self._stopping = True

    # --- main loop -----------------------------------------------------------------------
    def run(self, pipe: Connection | None = None) -> None:
        """Serve until ``request_stop``, a "stop" on ``pipe``, or the pipe's other end closes."""
        if pipe is not None:
            self.selector.register(pipe.fileno(), selectors.EVENT_READ, ("pipe", pipe))
        self._start_s = time.monotonic()
        deadline_s = self._start_s
        try:
            while not self._stopping:
                timeout_s = max(0.0, deadline_s - time.monotonic())
                for key, _ in self.selector.select(timeout_s):
                    self._on_readable(key)
                now_s = time.monotonic()
                if now_s < deadline_s:
                    continue
                self._cycle(now_s)
                deadline_s += self._period_s(now_s)
                if now_s - deadline_s > 10 * self.dt_s:  # fell far behind: do not burst
                    deadline_s = now_s + self.dt_s
        finally:
            self.close()

    def _period_s(self, now_s: float) -> float:
        plan = self.faults
        if not plan.slow:
            return self.dt_s
        if plan.slow_from is not None and not plan.slow_from.due(
            now_s, self._start_s, self.first_motion_s
        ):
            return self.dt_s
        return self.dt_s * plan.slow_factor + plan.slow_extra_ms / 1000.0

    def close(self) -> None:
        """Close every socket (idempotent): the listening ones first, so that a client whose
        connection ends cannot reconnect in between (its connect would land in the backlog of
        a listener about to close, and look like a reconnection before it is reset)."""
        for listener in self.listeners:
            with contextlib.suppress(KeyError, ValueError):
                self.selector.unregister(listener)
            listener.close()
        self.listeners = []
        for session in list(self.sessions):
            self._close_session(session)

    def _on_readable(self, key: selectors.SelectorKey) -> None:
        kind, extra = key.data
        if kind == "listen":
            self._accept(key.fileobj, extra)  # type: ignore[arg-type]
        elif kind == "pipe":
            self._on_pipe(extra)
        else:
            self._read_session(extra)

    def _accept(self, listener: socket.socket, port: int) -> None:
        try:
            sock, _ = listener.accept()
        except (BlockingIOError, OSError):
            return
        sock.setblocking(False)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        kind = {RTDE_PORT: "rtde", DASHBOARD_PORT: "dashboard", SCRIPT_PORT: "script"}[port]
        session = _Session(sock, kind)
        self.sessions.append(session)
        self.selector.register(sock, selectors.EVENT_READ, ("session", session))
        if kind == "dashboard":
            self._send(session, (GREETING + "\n").encode())

    def _close_session(self, session: _Session) -> None:
        if session.closed:
            return
        session.closed = True
        with contextlib.suppress(KeyError, ValueError):
            self.selector.unregister(session.sock)
        session.sock.close()
        self.sessions.remove(session)
        for name in [n for n, owner in self.owners.items() if owner is session]:
            del self.owners[name]

    def _read_session(self, session: _Session) -> None:
        try:
            data = session.sock.recv(65536)
        except BlockingIOError:
            return
        except OSError:
            data = b""
        if not data:
            self._close_session(session)
            return
        if self.silenced:
            return
        try:
            if session.kind == "rtde":
                for message in session.decoder.feed(data):
                    self._on_rtde(session, message)
            elif session.kind == "dashboard":
                self._on_dashboard_text(session, data.decode("utf-8", "replace"))
            else:
                self._on_script_text(session, data.decode("utf-8", "replace"))
        except rtde_wire.WireError as error:
            self.errors.append(f"rtde: {error}")
            self._close_session(session)

    def _send(self, session: _Session, data: bytes) -> None:
        if session.closed or self.silenced:
            return
        session.outbuf.extend(data)
        self._flush(session)

    def _flush(self, session: _Session) -> None:
        while session.outbuf and not session.closed:
            try:
                sent = session.sock.send(session.outbuf)
            except BlockingIOError:
                return
            except OSError:
                self._close_session(session)
                return
            del session.outbuf[:sent]

    # --- RTDE ----------------------------------------------------------------------------
    def _reply(self, session: _Session, kind: int, payload: bytes) -> None:
        self._send(session, rtde_wire.encode(kind, payload))

    def _on_rtde(self, session: _Session, message: rtde_wire.Message) -> None:
        kind, payload = message.kind, message.payload
        version3 = self.version[:3]
        if kind == rtde_wire.REQUEST_PROTOCOL_VERSION:
            (protocol,) = struct.unpack(">H", payload[:2]) if len(payload) >= 2 else (0,)
            self._reply(session, kind, bytes([1 if protocol in (1, 2) else 0]))
        elif kind == rtde_wire.GET_URCONTROL_VERSION:
            self._reply(session, kind, rtde_wire.encode_version(*self.version))
        elif kind == rtde_wire.CONTROL_PACKAGE_SETUP_OUTPUTS:
            frequency_hz, names = rtde_wire.parse_setup_outputs(payload)
            types = [output_type(name, version3) for name in names]
            if "NOT_FOUND" in types or not names:
                self._reply(session, kind, rtde_wire.encode_setup_reply(0, types))
                return
            frequency_hz = min(max(frequency_hz, 1.0), self.rate_hz)
            session.output = _OutputRecipe(
                names,
                types,
                frequency_hz,
                max(1, round(self.rate_hz / frequency_hz)),
                rtde_wire.recipe_struct(types),
            )
            self._reply(session, kind, rtde_wire.encode_setup_reply(1, types))
        elif kind == rtde_wire.CONTROL_PACKAGE_SETUP_INPUTS:
            self._setup_inputs(session, rtde_wire.split_names(payload))
        elif kind == rtde_wire.CONTROL_PACKAGE_START:
            session.started = True
            self._reply(session, kind, b"\x01")
        elif kind == rtde_wire.CONTROL_PACKAGE_PAUSE:
            session.started = False
            self._reply(session, kind, b"\x01")
        elif kind == rtde_wire.DATA_PACKAGE:
            self._on_input_package(session, payload)
        else:
            self.errors.append(f"rtde: unknown message type {kind!r}")

    def _setup_inputs(self, session: _Session, names: list[str]) -> None:
        types = [input_type(name, self.version[:3]) for name in names]
        for i, name in enumerate(names):
            owner = self.owners.get(name)
            if types[i] != "NOT_FOUND" and owner is not None and owner is not session:
                types[i] = "IN_USE"
        kind = rtde_wire.CONTROL_PACKAGE_SETUP_INPUTS
        if not names or "NOT_FOUND" in types or "IN_USE" in types:
            self._reply(session, kind, rtde_wire.encode_setup_reply(0, types))
            return
        recipe_id = session.next_input_id
        session.next_input_id += 1
        session.inputs[recipe_id] = _InputRecipe(names, types)
        for name in names:
            self.owners[name] = session
        self._reply(session, kind, rtde_wire.encode_setup_reply(recipe_id, types))

    def _on_input_package(self, session: _Session, payload: bytes) -> None:
        if not payload:
            raise rtde_wire.WireError("empty data package")
        recipe = session.inputs.get(payload[0])
        if recipe is None:
            self.errors.append(f"rtde: data package for unknown input recipe {payload[0]}")
            return
        _, values = rtde_wire.unpack_data(recipe.types, payload)
        written = dict(zip(recipe.names, values, strict=False))
        self.registers.update(written)
        now_s = time.monotonic()
        for name in written:
            self.updated_s[name] = now_s
        self._input_rx_s = now_s
        self._record_command(written)

    def _record_command(self, written: dict[str, object]) -> None:
        script = self.script
        if script is None or not script.running:
            return
        cmd = script.command_of(written)
        if not cmd:
            return
        name = COMMAND_NAMES.get(cmd, str(cmd))
        self.command_counts[name] = self.command_counts.get(name, 0) + 1
        values = [
            float(written.get(f"input_double_register_{script.float_offset + i}", 0.0))  # type: ignore[arg-type]
            for i in range(11)
            if f"input_double_register_{script.float_offset + i}" in written
        ]
        self.last_command = {"id": cmd, "name": name, "values": values}
        if cmd in (1, 2, 3, 4) and len(values) >= 8 and len(self.moves) < 1000:
            self.moves.append({"name": name, "speed": values[6], "acceleration": values[7]})
        if cmd in (15, 16, 33, 34) and values and len(self.stops) < 1000:
            self.stops.append({"name": name, "deceleration": values[0]})
        if cmd in (11, 24) and self.stamps is not None:  # servoJ, servoL: when it came
            self.stamps.append(self._input_rx_s)
        if cmd in MOTION_IDS:
            script.motion_commands += 1
            if script.watchdog_hz <= 0:
                script.unguarded_motion += 1
            self.command_count += 1
            if self.first_motion_s is None:
                self.first_motion_s = time.monotonic()
            if cmd in (1, 11) and len(self.commanded_q) < HISTORY_LIMIT:
                self.commanded_q.append(values[:6])

    # --- dashboard and script ports ------------------------------------------------------
    def _on_dashboard_text(self, session: _Session, text: str) -> None:
        session.text += text
        while "\n" in session.text:
            line, session.text = session.text.split("\n", 1)
            reply = dashboard_reply(line, self)
            if reply is None:
                self._send(session, b"Disconnected\n")
                self._close_session(session)
                return
            self._send(session, (reply + "\n").encode())

    @property
    def program_running(self) -> bool:
        return self.script is not None and self.script.running

    def stop_program(self, reason: str) -> None:
        """End the running program, if any (dashboard stop, faults)."""
        if self.script is not None:
            self.script.stop(reason)

    def _on_script_text(self, session: _Session, text: str) -> None:
        session.text += text
        while True:
            match = _PROGRAM.search(session.text)
            if match is None:
                break
            self._load_program(match.group(0))
            session.text = session.text[match.end() :]
        # Lines outside a program are one-shot script commands; keep a short record.
        if "def " not in session.text and "\n" in session.text:
            lines, _, session.text = session.text.rpartition("\n")
            self.script_commands.extend(line for line in lines.split("\n") if line.strip())
            del self.script_commands[:-50]

    def _load_program(self, program: str) -> None:
        self.script_uploads += 1
        if self.script is not None:
            self.script.stop("replaced by a new program")
        self._pending_script = program
        self._program_start_at = time.monotonic() + PROGRAM_START_DELAY_S

    def _start_program(self) -> None:
        program, self._pending_script = self._pending_script, ""
        self._program_start_at = None
        if self.protective or self.estop:  # a safety stop refuses to play programs
            self.errors.append("program not started: robot is safety stopped")
            return
        int_offset = _INT_OFFSET.search(program)
        float_offset = _FLOAT_OFFSET.search(program)
        self.script = ControlScript(
            self.robot,
            self.dt_s,
            int(int_offset.group(1)) if int_offset else 0,
            int(float_offset.group(1)) if float_offset else 0,
        )
        self.programs.append(self.script)

    # --- the control cycle ---------------------------------------------------------------
    def _cycle(self, now_s: float) -> None:
        self.cycles += 1
        self._fire_faults(now_s)
        if self._program_start_at is not None and now_s >= self._program_start_at:
            self._start_program()
        script = self.script
        if script is not None and script.running:
            self._check_watchdog(script, now_s)
            script.cycle(self.registers)
        # One period per cycle; a slowed cycle integrates its whole stretched period so the
        # arm still moves in real time while data packages come late.
        steps = min(max(1, round(self._period_s(now_s) / self.dt_s)), 500)
        for _ in range(steps):
            self.robot.step(self.dt_s)
        self.time_s += steps * self.dt_s
        self._cache = {}
        self._send_data()

    def _check_watchdog(self, script: ControlScript, now_s: float) -> None:
        """rtde_set_watchdog(variable, min_frequency, "stop") as the script calls it: the
        program stops when no data package has written the watched input register (the
        command register, input_int_register_0 + offset) for 1 / min_frequency. A package
        writing other registers, or another connection's, does not feed it."""
        if script.watchdog_hz <= 0:
            return
        # the package that set the watchdog wrote the register: its arrival is the start
        last_s = self.updated_s.get(f"input_int_register_{script.int_offset}", now_s)
        if now_s - last_s > 1.0 / script.watchdog_hz:
            self.watchdog_fired_after_s = now_s - last_s
            script.stop("RTDE watchdog timed out")

    def _fire_faults(self, now_s: float) -> None:
        plan = self.faults
        start, motion = self._start_s, self.first_motion_s

        def due(name: str) -> bool:
            when = getattr(plan, name)
            return name not in self.fired and when is not None and when.due(now_s, start, motion)

        if due("protective"):
            self.fired.append("protective")
            self.protective = True
            self._safety_stop("protective stop")
        if due("estop"):
            self.fired.append("estop")
            self.estop = True
            self._safety_stop("emergency stop")
        if due("program_stopped"):
            self.fired.append("program_stopped")
            if self.script is not None:
                self.script.stop("program stopped (fault)")
            self.robot.halt()
        if due("silence"):
            self.fired.append("silence")
            self.silenced = True
        if due("drop"):
            self.fired.append("drop")
            self.dropped = True
            self.close()
        if due("reset"):
            self.fired.append("reset")
            self.resets += 1
            self._reset_connections()

    def _reset_connections(self) -> None:
        """A link reset: every client connection ends (RTDE, dashboard, script), the listening
        sockets stay, so a client may reconnect at once. The program is not stopped: a real
        controller keeps running a program whose RTDE client went away (its RTDE watchdog, if
        armed, stops it once the watched input goes without an update for its period; inputs
        from a new connection feed it, as the watchdog watches the variable, not a
        connection). Register ownership ends with the connections."""
        for session in list(self.sessions):
            self._close_session(session)

    def _safety_stop(self, reason: str) -> None:
        if self.script is not None:
            self.script.stop(reason)
        self._program_start_at = None
        self.robot.halt()

    # --- outputs -------------------------------------------------------------------------
    def _send_data(self) -> None:
        for session in list(self.sessions):
            recipe = session.output
            if not session.started or recipe is None or self.cycles % recipe.every_cycles:
                continue
            if len(session.outbuf) > OUTBUF_LIMIT_BYTES:
                session.packages_skipped += 1
                continue
            flat: list[object] = [1]
            for name, type_name in zip(recipe.names, recipe.types, strict=True):
                value = self._value(name, type_name)
                if isinstance(value, (list, tuple)):
                    flat.extend(value)
                else:
                    flat.append(value)
            self._send(session, rtde_wire.encode(rtde_wire.DATA_PACKAGE, recipe.packer.pack(*flat)))
            session.packages_sent += 1

    @property
    def runtime_state(self) -> int:
        running = self.script is not None and self.script.running
        return RUNTIME_PLAYING if running else RUNTIME_STOPPED

    @property
    def robot_status_bits(self) -> int:
        power_on = 0 if self.estop else 1
        return power_on | (2 if self.runtime_state == RUNTIME_PLAYING else 0)

    @property
    def safety_status_bits(self) -> int:
        if self.estop:
            return (1 << 7) | (1 << 6)
        if self.protective:
            return 1 << 2
        return 1  # normal mode

    def _value(self, name: str, type_name: str) -> object:
        cached = self._cache.get(name)
        if cached is not None:
            return cached
        value = self._compute(name, type_name)
        self._cache[name] = value
        return value

    def _make_getters(self) -> dict[str, Callable[[], object]]:
        """Output variable name -> function of the current state (the rest read as zeros)."""
        robot = self.robot
        return {
            "timestamp": lambda: self.time_s,
            "actual_q": lambda: robot.q.tolist(),
            "actual_qd": lambda: robot.qd.tolist(),
            "actual_qdd": lambda: robot.qdd.tolist(),
            "target_q": lambda: robot.target_q.tolist(),
            "target_qd": lambda: robot.target_qd.tolist(),
            "target_qdd": lambda: robot.qdd.tolist(),
            "actual_TCP_pose": lambda: kinematics.forward_kinematics(robot.q).tolist(),
            "target_TCP_pose": lambda: kinematics.forward_kinematics(robot.target_q).tolist(),
            "actual_TCP_speed": lambda: (kinematics.jacobian(robot.q) @ robot.qd).tolist(),
            "target_TCP_speed": lambda: (
                kinematics.jacobian(robot.target_q) @ robot.target_qd
            ).tolist(),
            "runtime_state": lambda: self.runtime_state,
            "robot_status_bits": lambda: self.robot_status_bits,
            "safety_status_bits": lambda: self.safety_status_bits,
            "robot_mode": lambda: 3 if self.estop else 7,
            "safety_mode": lambda: 7 if self.estop else (3 if self.protective else 1),
            "safety_status": lambda: 7 if self.estop else (3 if self.protective else 1),
            "joint_mode": lambda: [253] * 6,
            "speed_scaling": lambda: 1.0,
            "target_speed_fraction": lambda: 1.0,
            "actual_main_voltage": lambda: 48.0,
            "actual_robot_voltage": lambda: 0.0 if self.estop else 48.0,
            "actual_joint_voltage": lambda: [0.0 if self.estop else 48.0] * 6,
            "joint_temperatures": lambda: [30.0] * 6,
            "actual_tool_accelerometer": lambda: [0.0, 0.0, -9.81],
            "actual_execution_time": lambda: 0.1,
            "output_int_register_0": lambda: self.script.status if self.script else 0,
            "output_int_register_2": lambda: self.script.async_register if self.script else 0,
        }

    def _compute(self, name: str, type_name: str) -> object:
        getter = self._getters.get(name)
        if getter is not None:
            return getter()
        if name.startswith("input_"):
            default = self.registers.get(name)
            if default is not None:
                return default
        length = rtde_wire.TYPE_LENGTHS[type_name]
        zero: object = False if type_name == "BOOL" else 0
        if type_name in ("DOUBLE", "VECTOR3D", "VECTOR6D"):
            zero = 0.0
        return zero if length == 1 else [zero] * length

    # --- snapshots over the pipe ---------------------------------------------------------
    def _on_pipe(self, pipe: Connection) -> None:
        try:
            request = pipe.recv()
        except (EOFError, OSError):  # the parent went away: do not outlive it
            self._stopping = True
            return
        command = request[0]
        if command == "snapshot":
            pipe.send(self.snapshot(history=bool(request[1]) if len(request) > 1 else False))
        elif command == "stop":
            self._stopping = True
            pipe.send("stopped")
        else:
            pipe.send({"error": f"unknown request {command!r}"})

    def snapshot(self, history: bool = False) -> dict[str, object]:
        """Plain-data view of the controller (see :meth:`SimUR.snapshot`)."""
        script = self.script
        robot = self.robot
        snap: dict[str, object] = {
            "host": self.host,
            "version": ".".join(str(v) for v in self.version),
            "rate_hz": self.rate_hz,
            "time_s": self.time_s,
            "cycles": self.cycles,
            "actual_q": robot.q.tolist(),
            "actual_qd": robot.qd.tolist(),
            "target_q": robot.target_q.tolist(),
            "actual_tcp_pose": kinematics.forward_kinematics(robot.q).tolist(),
            "mode": robot.mode,
            "runtime_state": self.runtime_state,
            "program_running": self.runtime_state == RUNTIME_PLAYING,
            "stop_reason": script.stop_reason if script else "",
            "watchdog_hz": script.watchdog_hz if script else 0.0,
            "watchdog_fired_after_s": self.watchdog_fired_after_s,
            "robot_status_bits": self.robot_status_bits,
            "safety_status_bits": self.safety_status_bits,
            "protective_stopped": self.protective,
            "emergency_stopped": self.estop,
            "dropped": self.dropped,
            "resets": self.resets,
            "programs": [
                {"running": p.running, "stop_reason": p.stop_reason, "watchdog_hz": p.watchdog_hz,
                 "watchdog_hz_set": list(p.watchdog_history), "motion_commands": p.motion_commands,
                 "unguarded_motion": p.unguarded_motion}
                for p in self.programs
            ],
            "moves": [dict(m) for m in self.moves],
            "stops": [dict(m) for m in self.stops],
            "peak_qd": dict(robot.peak_qd),
            "peak_qdd": dict(robot.peak_qdd),
            "peak_tcp": dict(robot.peak_tcp),
            "silenced": self.silenced,
            "faults_fired": list(self.fired),
            "command_count": self.command_count,
            "command_counts": dict(self.command_counts),
            "commanded_q_count": len(self.commanded_q),
            "last_command": self.last_command,
            "script_uploads": self.script_uploads,
            "unsupported_commands": dict(script.unsupported) if script else {},
            "register_owners": len(self.owners),
            "connections": [
                {
                    "kind": s.kind,
                    "started": s.started,
                    "output_frequency_hz": s.output.frequency_hz if s.output else None,
                    "output_names": len(s.output.names) if s.output else 0,
                    "input_recipes": len(s.inputs),
                    "packages_sent": s.packages_sent,
                }
                for s in self.sessions
            ],
            "errors": list(self.errors[-20:]),
        }
        if history:
            snap["commanded_q"] = [list(q) for q in self.commanded_q]
        return snap


def serve(config: ControllerConfig, pipe: Connection | None = None,
          on_ready: Callable[[str], None] | None = None) -> None:
    """Bind, report the host through ``on_ready``, then run until stopped."""
    controller = Controller(config)
    host = controller.bind()
    if on_ready is not None:
        on_ready(host)
    controller.run(pipe)


def parse_q(text: str) -> tuple[float, ...]:
    """"0,-1.57,1.57,-1.57,-1.57,0" -> six joint angles (rad)."""
    values = tuple(float(v) for v in text.split(","))
    if len(values) != 6:
        raise ValueError(f"initial q needs 6 comma-separated values, got {len(values)}")
    return values


__all__ = ["Controller", "ControllerConfig", "ControllerError", "PORTS", "parse_q", "serve"]
