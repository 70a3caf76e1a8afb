"""Stop-motion frame by frame: move to each frame's position, wait until still, signal the frame.

    plan = plan_frames(path, config)                  # the pre-flight, at the path's fps
    result = FrameRunner(device, config, plan, hook=shell_hook("gphoto2 ..."), log=log).run()

Frame k is at ``t = start + k / fps`` (fps from the path file), k = 0 .. floor(duration * fps).
For each frame from `from_frame` on: the device moves there and reports it has stopped
(`move_and_wait`, e.g. DFMoco's ``ms``; for other devices: `send` then positions read until
within the approach tolerance), then the hook runs: a shell command (exit status 0 = shot) or a
pause for the operator (Enter: next frame; q: stop). A failed hook or move stops the run; the
log says which frames were shot, and ``--from-frame N`` resumes at the first frame not shot.
`request_stop()` (a stop signal, through `motionpath.devices.lifecycle.stop_on_signals`)
finishes nothing more: the moving motors decelerate to a stop and the result is "interrupted".
"""

from __future__ import annotations

import os
import select
import subprocess
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import IO

import numpy as np

from motionpath.checks.device_limits import AxisLimits, check_trajectory
from motionpath.checks.preflight import preflight
from motionpath.curves.build import PathCurves
from motionpath.devices.base import Device
from motionpath.devices.lifecycle import DeviceRun, PlanRunner
from motionpath.devices.log import StreamLog
from motionpath.devices.pacing import Clock, MonotonicClock
from motionpath.devices.safety import check_position, plan_move
from motionpath.devices.streamer import StreamPlan
from motionpath.errors import DeviceError, InputError, LimitExceededError
from motionpath.model.device import DeviceConfig
from motionpath.model.path import Path
from motionpath.model.timing import TimeLaw

#: the rate of the moves between frames on a device that does not make them itself (Hz), when
#: its device file sets none
MOVE_RATE_HZ = 100.0

#: hook(frame, time_s) -> None; raises DeviceError to stop the run. `should_stop` is polled by
#: hooks that wait (the operator pause).
FrameHook = Callable[[int, float], None]


@dataclass(frozen=True, eq=False)
class FramePlan:
    """Frames of the device's channels: frame (F,) numbers, time_s (F,), positions (F, C)."""

    channels: tuple[str, ...]
    units: tuple[str, ...]
    fps: float
    frame: np.ndarray
    time_s: np.ndarray
    positions: np.ndarray
    limits: list[AxisLimits]
    device: DeviceConfig | None = None  # the device file as the pre-flight saw it (path units)


@dataclass
class FrameResult:
    """How a frame run ended: "completed" or "interrupted"; `next_frame` is the first not shot."""

    outcome: str
    frames_shot: int
    next_frame: int


def plan_frames(
    path: Path, config: DeviceConfig, law: TimeLaw | None = None, curves: PathCurves | None = None
) -> FramePlan:
    """The path at its frame rate (`fps:`), through the pre-flight at that rate like a stream
    (raises LimitExceededError before any motion)."""
    report = preflight(path, config, law=law, curves=curves, frames=True)
    plan = StreamPlan.from_preflight(report)
    fps = report.rate_hz
    t0, t1 = report.timed.interval  # under the time law (a retimed path lasts as long as it lasts)
    count = int(np.floor((t1 - t0) * fps + 1e-9)) + 1
    # the pre-flight's samples end on the last keyframe even off the frame grid; frames stay on it
    time_s = t0 + np.arange(count) / fps
    positions = plan.positions[:count].copy()  # rows before an off-grid end are on the grid
    return FramePlan(plan.channels, plan.units, float(fps), np.arange(count), time_s, positions,
                     plan.limits, report.device)  # fmt: skip


def shell_hook(command: str, timeout_s: float | None = None) -> FrameHook:
    """Run `command` in a shell after each frame is in position: ``{frame}`` and ``{time}`` are
    replaced, MOTIONPATH_FRAME / MOTIONPATH_TIME_S are set. A non-zero exit stops the run."""

    def hook(frame: int, time_s: float) -> None:
        env = {**os.environ, "MOTIONPATH_FRAME": str(frame), "MOTIONPATH_TIME_S": f"{time_s:.6f}"}
        text = command.replace("{frame}", str(frame)).replace("{time}", f"{time_s:.6f}")
        try:
            done = subprocess.run(text, shell=True, env=env, timeout=timeout_s, check=False)
        except subprocess.TimeoutExpired:
            raise DeviceError(
                f"frame hook for frame {frame} did not finish within {timeout_s:g} s"
            ) from None
        if done.returncode != 0:
            raise DeviceError(
                f"frame hook {text!r} failed for frame {frame} (exit status {done.returncode})"
            )

    return hook


def operator_hook(
    should_stop: Callable[[], bool], stream_in: IO[str] | None = None, out: IO[str] | None = None
) -> FrameHook:
    """Pause after each frame until the operator presses Enter (q + Enter, or EOF, stops)."""
    stream_in = stream_in or sys.stdin
    out = out or sys.stderr

    def hook(frame: int, time_s: float) -> None:
        out.write(f"frame {frame} (t={time_s:.3f} s) in position: shoot, then Enter (q: stop) ")
        out.flush()
        while not should_stop():
            ready, _, _ = select.select([stream_in], [], [], 0.1)
            if ready:
                answer = stream_in.readline()
                if not answer or answer.strip().lower() in ("q", "quit"):
                    raise _OperatorStop()
                return

    return hook


class _OperatorStop(Exception):
    """The operator asked to stop at a frame prompt."""


#: what the operator hook raises on "q" (a rig's frame runner stops on it too)
OperatorStop = _OperatorStop


def check_settle_speeds(device: Device, limits: list[AxisLimits]) -> None:
    """Refuse a device that moves itself between frames faster than the velocity limits."""
    speeds = device.settle_speeds() if device.settles_itself else None
    if speeds is None:
        return
    for c, lim in enumerate(limits):
        if lim.velocity is not None and speeds[c] > lim.velocity * (1 + 1e-9):
            raise LimitExceededError(
                f"{lim.channel}: the device moves between frames at {speeds[c]:.4g} "
                f"{lim.unit}/s, above the {lim.velocity_source} velocity limit "
                f"{lim.velocity:g} {lim.unit}/s: lower its pulse rate (settings.pulse_rate) to "
                "fit; nothing was moved"
            )


class FrameRunner(PlanRunner):
    """Runs a `FramePlan` on an (unopened) device; see the module docstring."""

    def __init__(
        self,
        device: Device,
        config: DeviceConfig,
        plan: FramePlan,
        hook: FrameHook | None = None,
        from_frame: int = 0,
        on_frame: Callable[[int, int], None] | None = None,
        log: StreamLog | None = None,
        clock: Clock | None = None,
    ) -> None:
        super().__init__(device, config, plan, clock or MonotonicClock(), log)
        last = int(plan.frame[-1])
        if not 0 <= from_frame <= last:
            raise InputError(f"--from-frame {from_frame}: the path has frames 0..{last}")
        self.hook = hook
        self.from_frame = from_frame
        self.on_frame = on_frame
        self._life = DeviceRun(device, config, self.clock, log)
        self._next = from_frame
        self.shot = 0
        self._at: np.ndarray | None = None  # where the machine is (last measured or sent)

    def _now(self) -> float:
        return self.clock.now() - self._life.t_start

    def run(self) -> FrameResult:
        opened = (f"device open; frames {self.from_frame}..{int(self.plan.frame[-1])} at "
                  f"{self.plan.fps:g} fps")  # fmt: skip
        outcome = self._life.run(self._frames, opened, on_fault=self._fault_event)
        return FrameResult(outcome, self.shot, self._next)

    def _fault_event(self) -> None:
        k = self._next
        self._life.event(f"fault at frame {k}; frames before it are shot: resume with "
                         f"--from-frame {k}")  # fmt: skip

    def _frames(self) -> str:
        plan = self.plan
        self._check_start()
        while self._next < plan.frame.size and not self._stop_requested:
            k = self._next
            target = plan.positions[k]
            check_position(target, plan.limits)
            if self.log is not None:
                self.log.command(self._now(), k, target)
            measured = self._move(target)
            if self.log is not None:
                self.log.measure(self._now(), k, measured)
            if self._stop_requested:
                break
            if self.hook is not None:
                try:
                    self._run_hook(k, target)
                except _OperatorStop:
                    self._stop_requested = True
                    break
            self._life.event(f"frame {k} shot")
            self.shot += 1
            self._next = k + 1
            if self.on_frame is not None:
                self.on_frame(self._next, plan.frame.size)
        if self._next >= plan.frame.size:
            return "completed"
        self._life.event(f"stopped before frame {self._next}: resume with --from-frame "
                         f"{self._next}")  # fmt: skip
        return "interrupted"

    def _check_start(self) -> None:
        """Before the first move: the machine inside its position limits, and a device that
        moves itself between frames no faster than the velocity limits."""
        limits = self.plan.limits
        if self.device.capabilities.feedback:
            self._at = np.asarray(self.device.read_positions(), dtype=float)
            for c, lim in enumerate(limits):
                if lim.position is not None and not (
                    lim.position[0] - 1e-9 <= self._at[c] <= lim.position[1] + 1e-9
                ):
                    raise LimitExceededError(
                        f"{lim.channel} is at {self._at[c]:g} {lim.unit}, outside its "
                        f"{lim.position_source} limits [{lim.position[0]:g}, "
                        f"{lim.position[1]:g}]; move it inside first; nothing was moved"
                    )
        check_settle_speeds(self.device, limits)

    def _move(self, target: np.ndarray) -> np.ndarray:
        if self.device.settles_itself:
            self._at = np.asarray(
                self.device.move_and_wait(target, lambda: self._stop_requested), dtype=float
            )
            return self._at
        # any other device: a move within every limit (as a stream's approach), then wait
        cfg = self.config.approach
        start = self._at if self._at is not None else target
        rate = min(self.config.rate_hz or MOVE_RATE_HZ, self.device.capabilities.max_rate_hz)
        if np.max(np.abs(target - start)) > 1e-12:
            rows = plan_move(start, target, self.plan.limits, rate, cfg.speed_fraction)
            check_trajectory("frame move", np.arange(rows.shape[0]) / rate, rows, self.plan.limits)
            t0 = self.clock.now()
            for i, row in enumerate(rows[1:], start=1):
                wait = t0 + i / rate - self.clock.now()
                if wait > 0:
                    self.clock.sleep(wait)
                self.device.send(row)
                if self._stop_requested:
                    break  # the machine holds the last sent sample
        else:
            self.device.send(target)
        started = self.clock.now()
        while True:
            measured = np.asarray(self.device.read_positions(), dtype=float)
            self._at = measured
            if np.all(np.abs(measured - target) <= cfg.tolerance) or self._stop_requested:
                return measured
            if self.clock.now() - started > cfg.timeout_s:
                raise DeviceError(
                    f"frame not reached within {cfg.timeout_s:g} s (at {measured}, target {target})"
                )
            self._hold(target, 0.02)

    def _hold(self, target: np.ndarray, duration_s: float) -> None:
        """Wait `duration_s`, resending `target` as often as the device's keepalive asks."""
        every = self.device.keepalive_s
        end = self.clock.now() + duration_s
        while True:
            left = end - self.clock.now()
            if left <= 0:
                return
            step = min(left, every) if every else left
            self.clock.sleep(step)
            if every:
                self.device.send(target)

    def _run_hook(self, frame: int, target: np.ndarray) -> None:
        """The frame's hook (a shell command, the operator's Enter) in a thread, while this one
        keeps the held position alive on a device with a keepalive (a bus watchdog)."""
        every = self.device.keepalive_s
        if not every:
            self.hook(frame, float(self.plan.time_s[frame]))
            return
        failure: list[BaseException] = []

        def call() -> None:
            try:
                self.hook(frame, float(self.plan.time_s[frame]))
            except BaseException as exc:  # re-raised in this thread
                failure.append(exc)

        worker = threading.Thread(target=call, name=f"frame-hook-{frame}", daemon=True)
        worker.start()
        while worker.is_alive():
            worker.join(every)
            if worker.is_alive():
                self.device.send(target)
        if failure:
            raise failure[0]
