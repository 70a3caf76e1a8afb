"""Joint dynamics of the simulated UR5e: what the arm does with a command, cycle by cycle.

Modes (one at a time):

- ``idle``: brake every joint to rest at the joint acceleration limit, then hold.
- ``servo`` (servoJ/servoL): a speed- and acceleration-limited follower of the latest target.
  Per joint, the desired speed is ``sign(e) * min(|e| / tau, sqrt(2 a |e|), v_max)`` with
  ``e = target - q``; ``tau = lookahead_time_s * 300 / gain`` approximates UR's lookahead
  filter and proportional gain (at the defaults 0.1 s and 300 the arm lags a moving target
  by about 0.1 s), clamped to at least two cycles; the square-root term brakes in time.
- ``speed`` (speedJ): ramp to a joint speed at the given acceleration; after ``time_s``
  brake to rest.
- ``trajectory`` (moveJ/moveL): a trapezoidal speed profile along a joint-space line
  (moveJ, leading axis at the given rad/s and rad/s^2) or a Cartesian line with slerped
  orientation (moveL, m/s and m/s^2 along the path; IK every cycle).
- ``stopping`` (servoStop/speedStop/stopJ/stopL): brake to rest at the given deceleration.
- ``teach`` (teachMode, until endTeachMode): the arm goes where it is pushed: with a ``hand``
  (`hand.ArmHand`, ``--hand``) the joints follow the hand's script from where teach mode began;
  without one the arm stays put. endTeachMode holds where it is.

Peaks: ``peak_qd`` / ``peak_qdd`` hold, per mode, the largest joint speed (rad/s) and
acceleration (rad/s^2) any joint reached in that mode (``trajectory`` is moveJ/moveL,
``stopping`` servoStop/stopJ/stopL...), and ``peak_tcp`` moveL's largest TCP speed, turn rate
and their accelerations along its line and slerp, so a test can check that a move kept the
speed and acceleration it was given.

Limits (UR5e): every joint ``pi`` rad/s (the data sheet gives 180 deg/s for all six) and
40 rad/s^2 (the largest acceleration ur_rtde lets a caller ask for). Joint position limits
(+-2 pi) are not enforced.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from . import kinematics

JOINT_SPEED_LIMIT_RAD_S = np.full(6, np.pi)
JOINT_ACCEL_LIMIT_RAD_S2 = np.full(6, 40.0)
DEFAULT_Q_RAD = np.array([0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])


@dataclass(frozen=True)
class Trapezoid:
    """Trapezoidal (or triangular) speed profile over a distance: s(t) in [0, distance]."""

    distance: float
    speed: float
    accel: float
    accel_time_s: float
    cruise_time_s: float

    @classmethod
    def plan(cls, distance: float, speed: float, accel: float) -> Trapezoid:
        """Profile covering ``distance`` (>= 0) at most at ``speed`` with ``accel`` (> 0)."""
        speed = max(float(speed), 1e-9)
        accel = max(float(accel), 1e-9)
        if distance * accel < speed * speed:  # never reaches cruise speed: triangle
            accel_time_s = float(np.sqrt(distance / accel))
            return cls(distance, accel * accel_time_s, accel, accel_time_s, 0.0)
        cruise_time_s = (distance - speed * speed / accel) / speed
        return cls(distance, speed, accel, speed / accel, cruise_time_s)

    @property
    def duration_s(self) -> float:
        return 2.0 * self.accel_time_s + self.cruise_time_s

    def at(self, time_s: float) -> tuple[float, float]:
        """(s, ds/dt) at ``time_s`` from the start; clamped to the end."""
        t_acc, t_cruise = self.accel_time_s, self.cruise_time_s
        if time_s <= 0.0:
            return 0.0, 0.0
        if time_s < t_acc:
            return 0.5 * self.accel * time_s**2, self.accel * time_s
        s_acc = 0.5 * self.accel * t_acc**2
        if time_s < t_acc + t_cruise:
            return s_acc + self.speed * (time_s - t_acc), self.speed
        if time_s < self.duration_s:
            left_s = self.duration_s - time_s
            return self.distance - 0.5 * self.accel * left_s**2, self.accel * left_s
        return self.distance, 0.0


def _slerp(r0: np.ndarray, r1: np.ndarray, fraction: float) -> np.ndarray:
    """Rotation matrix a ``fraction`` of the way from ``r0`` to ``r1`` (both (3, 3))."""
    relative = kinematics.matrix_to_rotvec(r0.T @ r1)
    return r0 @ kinematics.rotvec_to_matrix(relative * fraction)


@dataclass
class _Move:
    """A running moveJ/moveL: start state, profile, and how to turn s into q."""

    profile: Trapezoid
    q_at: Callable[[float], np.ndarray]
    q_end: np.ndarray
    elapsed_s: float = 0.0
    #: moveL: TCP metres and radians of turn per unit of the profile's s (0, 0 for moveJ)
    tcp_per_s: tuple[float, float] = (0.0, 0.0)


@dataclass
class Robot:
    """State (6,) arrays in rad, rad/s, rad/s^2; ``step(dt_s)`` advances one control cycle."""

    q: np.ndarray = field(default_factory=lambda: DEFAULT_Q_RAD.copy())
    speed_limit_rad_s: np.ndarray = field(default_factory=lambda: JOINT_SPEED_LIMIT_RAD_S.copy())
    accel_limit_rad_s2: np.ndarray = field(default_factory=lambda: JOINT_ACCEL_LIMIT_RAD_S2.copy())

    def __post_init__(self) -> None:
        self.q = np.array(self.q, dtype=float)
        self.qd = np.zeros(6)
        self.qdd = np.zeros(6)
        self.target_q = self.q.copy()
        self.target_qd = np.zeros(6)
        self.mode = "idle"
        self._brake_rad_s2 = self.accel_limit_rad_s2.copy()
        self._servo_tau_s = 0.1
        self._speed_qd = np.zeros(6)
        self._speed_accel = 1.0
        self._speed_left_s = 0.0
        self._move: _Move | None = None
        #: what moves the arm in teach mode (an `hand.ArmHand`), None: nobody
        self.hand: object | None = None
        self._teach_origin = self.q.copy()
        self._teach_s = 0.0
        #: mode -> the largest |qd| (rad/s) / |qdd| (rad/s^2) of any joint in that mode
        self.peak_qd: dict[str, float] = {}
        self.peak_qdd: dict[str, float] = {}
        #: moveL: the largest TCP speed (m/s) and turn rate (rad/s) and their accelerations
        #: (m/s^2, rad/s^2) along the planned line and slerp
        self.peak_tcp: dict[str, float] = {}

    # --- commands -------------------------------------------------------------------------
    def servo(self, q_target: np.ndarray, lookahead_time_s: float, gain: float, dt_s: float):
        """Follow ``q_target`` (6,) rad from now on (servoJ; servoL after IK)."""
        self.mode = "servo"
        self._move = None
        self.target_q = np.array(q_target, dtype=float)
        tau_s = float(lookahead_time_s) * 300.0 / max(float(gain), 1.0)
        self._servo_tau_s = max(tau_s, 2.0 * dt_s)

    def speed(self, qd_target: np.ndarray, accel_rad_s2: float, time_s: float) -> None:
        """Ramp to joint speed ``qd_target`` (6,) rad/s; brake after ``time_s`` (<= 0: never)."""
        self.mode = "speed"
        self._move = None
        self._speed_qd = np.clip(qd_target, -self.speed_limit_rad_s, self.speed_limit_rad_s)
        self._speed_accel = max(float(accel_rad_s2), 1e-6)
        self._speed_left_s = float(time_s) if time_s > 0 else np.inf

    def move_joint(self, q_end: np.ndarray, speed_rad_s: float, accel_rad_s2: float) -> None:
        """moveJ: joint-space line to ``q_end`` (6,) with a trapezoid on the leading axis."""
        q_start = self.q.copy()
        delta = np.asarray(q_end, dtype=float) - q_start
        distance = float(np.max(np.abs(delta)))
        speed = min(float(speed_rad_s), float(np.min(self.speed_limit_rad_s)))
        accel = min(float(accel_rad_s2), float(np.min(self.accel_limit_rad_s2)))
        profile = Trapezoid.plan(distance, speed, accel)
        direction = delta / distance if distance > 0 else np.zeros(6)
        self._start_move(_Move(profile, lambda s: q_start + direction * s, q_start + delta))

    def move_linear(self, pose_end: np.ndarray, speed_m_s: float, accel_m_s2: float) -> None:
        """moveL: Cartesian line to ``pose_end`` (6,); IKError (before moving) if unreachable."""
        start = kinematics.forward_transform(self.q)
        q_end = kinematics.inverse_kinematics(pose_end, self.q)
        p0, r0 = start[:3, 3], start[:3, :3]
        p1, r1 = np.asarray(pose_end[:3], float), kinematics.rotvec_to_matrix(pose_end[3:])
        distance = float(np.linalg.norm(p1 - p0))
        angle = float(np.linalg.norm(kinematics.matrix_to_rotvec(r0.T @ r1)))
        linear = distance
        if distance < 1e-9:  # pure reorientation: speed and accel apply to the angle
            distance = angle
        profile = Trapezoid.plan(distance, speed_m_s, accel_m_s2)
        per_s = (linear / distance, angle / distance) if distance > 0 else (0.0, 0.0)
        seed = [self.q.copy()]

        def q_at(s: float) -> np.ndarray:
            fraction = s / profile.distance if profile.distance > 0 else 1.0
            pose = np.concatenate(
                [p0 + (p1 - p0) * fraction, kinematics.matrix_to_rotvec(_slerp(r0, r1, fraction))]
            )
            seed[0] = kinematics.inverse_kinematics(pose, seed[0], tolerance=1e-9)
            return seed[0]

        self._start_move(_Move(profile, q_at, q_end, tcp_per_s=per_s))

    def stop(self, decel_rad_s2: float | None = None) -> None:
        """Brake to rest at ``decel_rad_s2`` (default: the joint acceleration limit)."""
        self.mode = "stopping"
        self._move = None
        decel = self.accel_limit_rad_s2 if decel_rad_s2 is None else float(decel_rad_s2)
        self._brake_rad_s2 = np.minimum(np.maximum(decel, 1e-3), self.accel_limit_rad_s2)

    def teach(self) -> None:
        """teachMode: from now on the arm goes where the hand pushes it."""
        self.mode = "teach"
        self._move = None
        self._teach_origin = self.q.copy()
        self._teach_s = 0.0

    def end_teach(self) -> None:
        """endTeachMode: hold where the hand left it."""
        if self.mode == "teach":
            self.mode = "idle"
            self.qd = np.zeros(6)
            self.target_q = self.q.copy()
            self.target_qd = np.zeros(6)

    def halt(self) -> None:
        """Safety stop: brake at the acceleration limit and forget every command."""
        self.stop(None)

    @property
    def busy(self) -> bool:
        """True while a move or a stop is still running (a blocking command is not done)."""
        return self.mode in ("trajectory", "stopping")

    def _start_move(self, move: _Move) -> None:
        self.mode = "trajectory"
        self._move = move

    # --- integration ----------------------------------------------------------------------
    def step(self, dt_s: float) -> None:
        """Advance ``dt_s`` seconds."""
        qd_before = self.qd.copy()
        mode = self.mode
        if self.mode == "servo":
            self._step_servo(dt_s)
        elif self.mode == "speed":
            self._step_speed(dt_s)
        elif self.mode == "trajectory":
            self._step_move(dt_s)
        elif self.mode == "teach":
            self._step_teach(dt_s)
        else:
            self._step_brake(dt_s)
        self.qdd = (self.qd - qd_before) / dt_s
        speed, accel = float(np.max(np.abs(self.qd))), float(np.max(np.abs(self.qdd)))
        if speed > self.peak_qd.get(mode, 0.0):
            self.peak_qd[mode] = speed
        if accel > self.peak_qdd.get(mode, 0.0):
            self.peak_qdd[mode] = accel

    def _step_servo(self, dt_s: float) -> None:
        error = self.target_q - self.q
        magnitude = np.abs(error)
        desired = np.sign(error) * np.minimum.reduce(
            [
                magnitude / self._servo_tau_s,
                np.sqrt(2.0 * self.accel_limit_rad_s2 * magnitude),
                self.speed_limit_rad_s,
            ]
        )
        self._accelerate_towards(desired, self.accel_limit_rad_s2, dt_s)
        self.target_qd = desired

    def _step_teach(self, dt_s: float) -> None:
        self._teach_s += dt_s
        if self.hand is None:
            self.qd = np.zeros(6)
            return
        q_new = self.hand.q(self._teach_origin, self._teach_s)  # type: ignore[attr-defined]
        self.qd = (q_new - self.q) / dt_s
        self.q = q_new
        self.target_q = q_new.copy()
        self.target_qd = self.qd.copy()

    def _step_speed(self, dt_s: float) -> None:
        self._speed_left_s -= dt_s
        if self._speed_left_s <= 0.0:
            self.stop(self._speed_accel)
            self._step_brake(dt_s)
            return
        accel = np.minimum(self._speed_accel, self.accel_limit_rad_s2)
        self._accelerate_towards(self._speed_qd, accel, dt_s)
        self.target_qd = self._speed_qd.copy()
        self.target_q = self.q.copy()

    def _step_brake(self, dt_s: float) -> None:
        self._accelerate_towards(np.zeros(6), self._brake_rad_s2, dt_s)
        self.target_qd = np.zeros(6)
        if not np.any(self.qd):
            self.mode = "idle"
            self.target_q = self.q.copy()

    def _step_move(self, dt_s: float) -> None:
        move = self._move
        assert move is not None
        move.elapsed_s += dt_s
        if move.elapsed_s >= move.profile.duration_s:
            q_new = move.q_end.copy()
            self.qd = np.zeros(6)
            self.q = q_new
            self.target_q = q_new.copy()
            self.target_qd = np.zeros(6)
            self.mode = "idle"
            self._move = None
            return
        s, ds = move.profile.at(move.elapsed_s)
        if move.tcp_per_s != (0.0, 0.0):
            profile = move.profile
            accelerating = move.elapsed_s < profile.accel_time_s or (
                move.elapsed_s > profile.accel_time_s + profile.cruise_time_s
            )
            dds = profile.accel if accelerating else 0.0
            for key, value in (
                ("linear_speed", ds * move.tcp_per_s[0]),
                ("angular_speed", ds * move.tcp_per_s[1]),
                ("linear_acceleration", dds * move.tcp_per_s[0]),
                ("angular_acceleration", dds * move.tcp_per_s[1]),
            ):
                if value > self.peak_tcp.get(key, 0.0):
                    self.peak_tcp[key] = value
        q_new = move.q_at(s)
        self.qd = (q_new - self.q) / dt_s
        self.q = q_new
        self.target_q = q_new.copy()
        self.target_qd = self.qd.copy()

    def _accelerate_towards(self, qd_desired: np.ndarray, accel: np.ndarray, dt_s: float) -> None:
        change = np.clip(qd_desired - self.qd, -accel * dt_s, accel * dt_s)
        self.qd = np.clip(self.qd + change, -self.speed_limit_rad_s, self.speed_limit_rad_s)
        self.q = self.q + self.qd * dt_s
