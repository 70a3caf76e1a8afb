"""The register protocol of ur_rtde's uploaded control script (``rtde_control.script``).

Each controller cycle the script reads ``cmd = input_int_register_0`` (plus the register
offset injected into the script) and answers through ``output_int_register_0``:

- realtime commands (servoJ 11, servoL 24, speedJ 9, speedL 10, and the other ids the
  script lists as realtime) are applied every cycle; the status stays 1 (ready);
- any other command runs once (the script notes it is executing) and the status becomes 2
  (done) when it has finished; blocking ones (synchronous moveJ/moveL, servoStop,
  speedStop, stopJ/stopL) only when the arm has come to rest. The client then writes
  cmd 0 and the status returns to 1;
- 255 stops the script (runtime_state STOPPED), without setting the status.

Command ids (``include/ur_rtde/rtde.h``): 1 moveJ, 2 moveJ_IK, 3 moveL, 4 moveL_FK,
9 speedJ, 10 speedL, 11 servoJ, 15 speedStop, 16 servoStop, 18 teachMode, 19 endTeachMode,
24 servoL, 33 stopL, 34 stopJ, 35 setWatchdog, 99 watchdog, 255 stopScript. Others are
acknowledged and counted as unsupported. ``setWatchdog`` (35) arms the controller's RTDE
watchdog on the command register (``rtde_set_watchdog(..., "stop")``, checked by the
controller each cycle, removed with the program); ``kickWatchdog`` sends no command: the
client writes cmd 0 (its type 99 is replaced by NO_CMD in ``RTDE::send``), which feeds the
watchdog like any write of the register.
Arguments come from the input registers exactly as the script reads them: q or pose in
double registers 0..5, speed 6, acceleration 7, servo time 8, lookahead 9, gain 10; ``async``
in int register 1; stop decelerations in double register 0.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from . import kinematics
from .robot import Robot

COMMAND_NAMES: dict[int, str] = {
    1: "moveJ",
    2: "moveJ_IK",
    3: "moveL",
    4: "moveL_FK",
    9: "speedJ",
    10: "speedL",
    11: "servoJ",
    15: "speedStop",
    16: "servoStop",
    18: "teachMode",
    19: "endTeachMode",
    24: "servoL",
    33: "stopL",
    34: "stopJ",
    35: "setWatchdog",
    99: "watchdog",
    255: "stopScript",
}
#: Ids the script processes every cycle without the done handshake (its list).
REALTIME_IDS = frozenset({6, 9, 10, 11, 24, 25, 26, 27, 38, 58, 66, 67, 68, 69, 70, 71})
MOTION_IDS = frozenset({1, 2, 3, 4, 9, 10, 11, 12, 24})
STATUS_READY = 1
STATUS_DONE = 2
HISTORY_LIMIT = 200_000


class ControlScript:
    """One run of the uploaded script, driving ``robot``; ``cycle`` once per control cycle."""

    def __init__(self, robot: Robot, dt_s: float, int_offset: int = 0, float_offset: int = 0):
        self.robot = robot
        self.dt_s = dt_s
        self.int_offset = int_offset
        self.float_offset = float_offset
        self.running = True
        self.stop_reason = ""
        self.status = STATUS_READY
        self.async_register = 0
        self.watchdog_hz = 0.0
        self.watchdog_history: list[float] = []  # every setWatchdog rate, in order
        self.motion_commands = 0  # motion command packages received while running
        self.unguarded_motion = 0  # of those, received with no watchdog armed
        self.unsupported: dict[int, int] = {}
        self._executing = False
        self._blocking = False
        self._async_running = False
        self._async_op_id = 0
        self._async_count = 0
        self._servo_pose: tuple[float, ...] | None = None
        self._write_async(-1)

    # --- registers -------------------------------------------------------------------------
    def _int(self, regs: Mapping[str, object], index: int) -> int:
        return int(regs.get(f"input_int_register_{index + self.int_offset}", 0))  # type: ignore[arg-type]

    def _float(self, regs: Mapping[str, object], index: int) -> float:
        key = f"input_double_register_{index + self.float_offset}"
        return float(regs.get(key, 0.0))  # type: ignore[arg-type]

    def _vector(self, regs: Mapping[str, object], first: int = 0) -> np.ndarray:
        return np.array([self._float(regs, first + i) for i in range(6)])

    def command_of(self, written: Mapping[str, object]) -> int | None:
        """The command id a just-received input package carries, if it writes int register 0."""
        value = written.get(f"input_int_register_{self.int_offset}")
        return None if value is None else int(value)  # type: ignore[arg-type]

    def _write_async(self, value: int) -> None:
        """output_int_register_2 exactly as the script's write_async_progress_register."""
        self._async_count = (self._async_count + 1) % 128
        if value == 0:
            self._async_op_id = (self._async_op_id + 1) % 128
        register = self._async_count * 65536 + self._async_op_id * 16777216
        if value >= 0:
            register += min(value, 32767) + 32768
        self.async_register = register

    # --- lifecycle -------------------------------------------------------------------------
    def stop(self, reason: str) -> None:
        """End the script (stopScript, a safety stop, a watchdog...): the arm brakes to rest."""
        if self.running:
            self.running = False
            self.stop_reason = reason
            self.robot.halt()

    def cycle(self, regs: Mapping[str, object]) -> None:
        """One pass of the script's main loop over the current input registers."""
        if not self.running:
            return
        if self._async_running and not self.robot.busy:
            self._async_running = False
            self._write_async(-1)
        if self._blocking:
            if self.robot.busy:
                return
            self._blocking = False
            self.status = STATUS_DONE
            return
        cmd = self._int(regs, 0)
        if cmd in REALTIME_IDS:
            self._process(cmd, regs)
            if self.running:
                self.status = STATUS_READY
        elif cmd == 0:
            self._executing = False
            self.status = STATUS_READY
        else:
            if not self._executing:
                self._process(cmd, regs)
                if self.running and not self._blocking:
                    self.status = STATUS_DONE
            self._executing = True

    # --- commands --------------------------------------------------------------------------
    def _process(self, cmd: int, regs: Mapping[str, object]) -> None:
        robot = self.robot
        try:
            if cmd in (1, 2, 3, 4):
                self._move(cmd, regs)
            elif cmd == 9:
                robot.speed(self._vector(regs), self._float(regs, 6), self._float(regs, 7))
            elif cmd == 10:
                qd = np.linalg.pinv(kinematics.jacobian(robot.q)) @ self._vector(regs)
                robot.speed(qd, self._float(regs, 6), self._float(regs, 7))
            elif cmd in (11, 24):
                self._servo(cmd, regs)
            elif cmd in (15, 16, 33, 34):
                robot.stop(self._float(regs, 0))
                self._servo_pose = None
                self._blocking = cmd in (15, 16) or self._int(regs, 1) == 0
            elif cmd == 18:
                robot.teach()
                self._servo_pose = None
            elif cmd == 19:
                robot.end_teach()
            elif cmd == 35:
                self.watchdog_hz = self._float(regs, 0)
                self.watchdog_history.append(self.watchdog_hz)
            elif cmd == 255:
                self.stop("stopScript")
            elif cmd not in REALTIME_IDS:
                self.unsupported[cmd] = self.unsupported.get(cmd, 0) + 1
        except kinematics.IKError as error:
            # get_inverse_kin failing is a runtime error that ends a real script.
            self.stop(f"{COMMAND_NAMES.get(cmd, cmd)}: {error}")

    def _move(self, cmd: int, regs: Mapping[str, object]) -> None:
        robot = self.robot
        target = self._vector(regs)
        speed, accel = self._float(regs, 6), self._float(regs, 7)
        if cmd == 2:
            target = kinematics.inverse_kinematics(target, robot.q)
        if cmd == 4:
            target = kinematics.forward_kinematics(target)
        if cmd in (1, 2):
            robot.move_joint(target, speed, accel)
        else:
            robot.move_linear(target, speed, accel)
        self._servo_pose = None
        if self._int(regs, 1) == 1:
            self._async_running = True
            self._write_async(0)
        else:
            self._blocking = True

    def _servo(self, cmd: int, regs: Mapping[str, object]) -> None:
        robot = self.robot
        target = self._vector(regs)
        if cmd == 24:
            pose = tuple(target)
            if pose == self._servo_pose and robot.mode == "servo":
                return
            seed = robot.target_q if robot.mode == "servo" else robot.q
            target = kinematics.inverse_kinematics(target, seed)
            self._servo_pose = pose
        robot.servo(target, self._float(regs, 9), self._float(regs, 10), self.dt_s)
