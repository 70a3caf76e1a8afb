"""`motionpath record`: a move taught by hand, recorded.

Fast: the recorder on a fake clock (deadlines, measured times, dropped reads, a fault, the
stop), the refusal of every device that cannot be moved by hand and measured, and the
simulators' hands (a Dynamixel servo with its torque off, a UR arm in teach mode) in process.
Slow: the real drivers against the simulators (torque back on where the hand left each servo,
without a jump; UR teach mode), and the whole round trip: a take recorded from the simulated
pan/tilt head, fitted, streamed back, the measured positions following the fit within the
device's following-error limit."""

from __future__ import annotations

import dataclasses
import re
import signal
import subprocess
import time

import numpy as np
import pytest

from motionpath.devices.base import TransientTimeoutError
from motionpath.devices.drivers.loopback import LoopbackDevice
from motionpath.devices.pacing import ManualClock
from motionpath.devices.record import Recorder, record_take
from motionpath.errors import DeviceError
from motionpath.io.devicefile import load_device_file, parse_device_file
from motionpath.io.takefile import read_take, write_take
from motionpath.model.device import StopMode
from tests.helpers import CLI, DEVICES, REPO, main_cli, run_cli, wait_until

HEAD = DEVICES / "sim-pan-tilt.yaml"

LOOP = """\
name: hand-test
driver: loopback
rate: 100
max_comm_errors: 2
on_fault: hold
on_end: hold
axes:
  pan: {axis: 0, unit: deg, limits: {position: [-90, 90]}}
  tilt: {axis: 1, unit: deg}
"""


class HandDevice(LoopbackDevice):
    """A teachable fake: while taught, it is where `hand(t)` puts it on the injected clock;
    reads listed in `failing` (by count) time out."""

    teach_mode = "by hand (test)"

    def __init__(self, config, clock, failing=(), read_s=0.001):
        super().__init__(config)
        self.clock = None  # the recorder paces on the injected clock
        self._clock = clock
        self.failing = set(failing)
        self.read_s = read_s
        self.reads = 0
        self.calls: list[str] = []

    @staticmethod
    def hand(t: float) -> np.ndarray:
        return np.array([30 * np.sin(t), -10 * t])

    def begin_teach(self) -> None:
        self.calls.append("begin")

    def end_teach(self):
        self.calls.append("end")
        return self.hand(self._clock.time_s)

    def stop(self, mode: StopMode) -> None:
        self.calls.append(f"stop {mode.value}")
        super().stop(mode)

    def read_positions(self):
        self.reads += 1
        self._clock.advance(self.read_s)
        if self.reads in self.failing:
            raise TransientTimeoutError("no reply (test)")
        return self.hand(self._clock.time_s - self.read_s / 2)


def recorder(**kwargs):
    config = parse_device_file(LOOP, "loop.yaml")
    clock = ManualClock(start_s=10.0)
    failing = kwargs.pop("failing", ())
    device = HandDevice(config, clock, failing)
    return Recorder(device, config, kwargs.pop("rate_hz", 100.0), clock=clock, **kwargs), device


def test_samples_on_the_deadlines_with_their_measured_times():
    rec, device = recorder(duration_s=1.0)
    done = rec.run()
    take = done.take
    assert done.outcome == "completed" and take.size == 101
    assert take.time_s[0] == 0.0 and take.time_s[-1] == pytest.approx(1.0, abs=2e-3)
    assert np.allclose(np.diff(take.time_s), 0.01, atol=1e-4)
    # each sample's time is when it was measured (the middle of its read): tilt = -10 t on the
    # clock, so clock time minus take time is the same for every sample
    clock_time = -take.values[:, 1] / 10
    assert np.ptp(clock_time - take.time_s) < 1e-5
    assert np.allclose(take.values[:, 0], 30 * np.sin(clock_time))
    assert device.calls == ["begin", "end", "stop hold"]
    assert take.channels == ("pan", "tilt") and take.units == ("deg", "deg")
    assert done.held is not None and done.teach_mode == "by hand (test)"


def test_a_failed_read_is_a_dropped_sample_and_too_many_in_a_row_a_fault():
    rec, device = recorder(duration_s=0.5, failing={10, 30, 31})
    done = rec.run()
    assert done.failed_reads == 3 and done.take.size == 51 - 3
    gaps = np.diff(done.take.time_s)
    assert np.count_nonzero(gaps > 0.015) == 2  # one gap of one, one of two samples
    rec, device = recorder(duration_s=0.5, failing={20, 21, 22})
    with pytest.raises(DeviceError, match="3 reads failed in a row") as raised:
        rec.run()
    assert raised.value.take.size == 19  # what was recorded before the fault goes with it
    assert device.calls == ["begin", "end", "stop hold"]  # on_fault hold: held where it is


def test_start_and_stop_when_asked():
    clock_reads = []
    rec, device = recorder(start=lambda: len(clock_reads) > 20 or bool(clock_reads.append(1)),
                           should_stop=lambda: device.reads > 60)  # fmt: skip
    done = rec.run()
    assert done.outcome == "stopped"
    assert done.take.size == 61 - 21 and done.take.time_s[0] == 0.0
    rec, device = recorder()
    rec.request_stop()
    assert rec.run().outcome == "no samples"


def test_a_recording_rate_the_driver_cannot_read_is_refused():
    with pytest.raises(Exception, match="reads at up to"):
        recorder(rate_hz=5e6)


@pytest.mark.parametrize(
    ("device", "reason"),
    [
        ("sim-grbl-slider.yaml", "GRBL reports the steps it has counted"),
        ("sim-maestro-head.yaml", "a Maestro reports the pulse widths it drives"),
        ("sim-dfmoco-head.yaml", "DFMoco reports the steps it has counted"),
        ("freed-loopback.yaml", "reads nothing back (no feedback)"),
    ],
)
def test_a_device_that_cannot_be_moved_by_hand_and_measured_is_refused(device, reason, tmp_path):
    out = tmp_path / "take.csv"
    status, _, err = main_cli("record", "--device", DEVICES / device, "-o", out, "--duration", 1)
    assert status == 2, err
    first = err.splitlines()[0]
    assert re.match(rf"{re.escape(str(DEVICES / device))}:\d+:\d+: cannot record a move by hand",
                    first), first  # fmt: skip
    assert reason in first and "Dynamixel servos (torque off) and UR arms (teach mode)" in first
    assert not out.exists()


def test_the_take_file_round_trips(tmp_path):
    rec, _ = recorder(duration_s=0.3)
    take = rec.run().take
    f = tmp_path / "take.csv"
    with open(f, "w") as out:
        write_take(out, take)
    back = read_take(str(f))
    assert back.channels == take.channels and back.units == take.units
    assert np.allclose(back.time_s, take.time_s, atol=1e-9)
    assert np.allclose(back.values, take.values, rtol=1e-11)
    assert back.rate_hz == 100 and back.meta["teach"] == "by hand (test)"


# ----- the simulators' hands, in process --------------------------------------------------------


def test_a_servo_with_its_torque_off_follows_the_hand_and_holds_when_it_comes_back_on():
    from motionpath_simulators.dynamixel.hand import Hand, parse_hand
    from motionpath_simulators.dynamixel.servo import Servo

    spec = parse_hand("noise=0,tremor=0,glitch=0")
    servo = Servo(1, hand=Hand(spec, 0, 1))
    now = 0.0
    servo.step(0.001, now)
    assert servo.position_ticks == 2048  # at power-up the hand is not on it
    servo.write(64, b"\x01", now)
    servo.write(64, b"\x00", now)  # released: the hand takes it
    for _ in range(2000):  # 2 s: the first move (-35 deg over 1.4 s after 0.5 s)
        now += 0.001
        servo.step(0.001, now)
    assert servo.position_ticks == pytest.approx(2048 - 35 * 4096 / 360, abs=2)
    assert servo.get("present_position") == round(servo.position_ticks)
    servo.write(116, int(servo.get("present_position")).to_bytes(4, "little", signed=True), now)
    servo.write(64, b"\x01", now)  # torque on: it drives, the hand lets go
    held = servo.position_ticks
    for _ in range(1000):
        now += 0.001
        servo.step(0.001, now)
    assert servo.position_ticks == pytest.approx(held, abs=1)


def test_the_hand_adds_noise_and_glitches_to_readings_not_to_the_shaft():
    from motionpath_simulators.dynamixel.hand import Hand, parse_hand
    from motionpath_simulators.dynamixel.servo import Servo

    servo = Servo(1, hand=Hand(parse_hand("noise=2,tremor=0,glitch=50,seed=1"), 0, 1))
    servo.write(64, b"\x01", 0.0)
    servo.write(64, b"\x00", 0.0)
    now, readings, shaft = 0.0, [], []
    for _ in range(400):  # the hand holds still for its first 0.5 s
        now += 0.001
        servo.step(0.001, now)
        readings.append(servo.get("present_position"))
        shaft.append(servo.position_ticks)
    assert np.ptp(shaft) == 0
    off = np.abs(np.array(readings) - 2048)
    assert 1.0 < np.std(off[off < 20]) < 3.5  # the noise
    assert np.count_nonzero(off >= 60) > 0  # the glitches


def test_hand_specs_and_their_errors():
    from motionpath_simulators.hand import HandSpecError, parse_hand

    assert parse_hand("off") is None
    assert parse_hand("on") == parse_hand("")
    assert parse_hand("noise=0.1, seed=3").seed == 3
    for bad in ("noise", "wobble=1", "speed=0", "noise=x"):
        with pytest.raises(HandSpecError):
            parse_hand(bad)


def test_a_ur_arm_in_teach_mode_goes_where_the_hand_pushes_it():
    from motionpath_simulators.hand import parse_hand
    from motionpath_simulators.ur.control_script import COMMAND_NAMES, ControlScript
    from motionpath_simulators.ur.hand import ArmHand
    from motionpath_simulators.ur.robot import Robot

    robot = Robot()
    robot.hand = ArmHand(parse_hand("noise=0,tremor=0"))
    script = ControlScript(robot, 0.002)
    start = robot.q.copy()
    assert COMMAND_NAMES[18] == "teachMode" and COMMAND_NAMES[19] == "endTeachMode"
    script.cycle({"input_int_register_0": 18})
    assert robot.mode == "teach" and script.status == 2 and not script.unsupported
    script.cycle({"input_int_register_0": 0})
    for _ in range(1000):  # 2 s
        robot.step(0.002)
    assert np.degrees(robot.q[0] - start[0]) == pytest.approx(-35, abs=0.5)
    script.cycle({"input_int_register_0": 19})
    held = robot.q.copy()
    for _ in range(500):
        robot.step(0.002)
    assert robot.mode == "idle" and np.allclose(robot.q, held)


# ----- the real drivers against the simulators --------------------------------------------------


@pytest.mark.slow
def test_a_dynamixel_head_is_recorded_with_its_torque_off_and_held_where_the_hand_left_it():
    from motionpath_simulators.dynamixel import start_bus

    with start_bus(ids=(1, 2), hand="glitch=0,seed=2", return_delay_2us=0) as bus:
        config = dataclasses.replace(load_device_file(HEAD), port=bus.port)
        seen = []

        def watch() -> bool:
            if len(seen) == 0 or len(seen) == 150:  # at the start and 1.5 s in
                seen.append(bus.snapshot())
            else:
                seen.append(None)
            return False

        done = record_take(config, duration_s=2.5, should_stop=watch)
        after = bus.snapshot()
    take = done.take
    assert done.outcome == "completed" and take.size >= 200
    assert seen[0][1]["torque_enable"] == 0 and seen[150][2]["torque_enable"] == 0
    # the hand's first moves: pan -35 deg from 1.9 to 2.2 s after the release, tilt +12 from 1.7
    # to 2.2 s (tilt's direction is -1 in the device file: the servo turned the other way)
    at = int(np.argmin(np.abs(take.time_s - 2.05)))
    assert take.values[at, 0] == pytest.approx(-35, abs=1.5)
    assert take.values[at, 1] == pytest.approx(-12, abs=1.5)
    for dxl_id in (1, 2):
        s = after[dxl_id]
        assert s["torque_enable"] == 1
        assert abs(s["goal_position"] - s["position_ticks"]) <= 2  # no jump when it came on
    assert np.allclose(done.held, take.values[-1], atol=0.5)


@pytest.mark.slow
def test_record_on_the_command_line_writes_the_take_and_stops_on_sigint(tmp_path):
    out = tmp_path / "take.csv"
    proc = subprocess.Popen(
        [*CLI, "record", "--device", HEAD, "-o", out, "--rate", "50"],
        cwd=REPO, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    try:
        err = []
        wait_until(lambda: proc.poll() is not None or _started(proc, err), 20,
                   message="the recording to start")  # fmt: skip
        time.sleep(1.5)
        proc.send_signal(signal.SIGINT)
        _, rest = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    text = "".join(err) + rest
    assert proc.returncode == 0, text
    assert re.search(r"stopped: \d+ samples of pan, tilt over [\d.]+ s at 50 Hz", text), text
    take = read_take(str(out))
    assert take.size >= 50 and take.rate_hz == 50 and take.meta["teach"] == "torque off"


def _started(proc, err) -> bool:
    import os
    import select

    if select.select([proc.stderr], [], [], 0)[0]:
        err.append(os.read(proc.stderr.fileno(), 4096).decode())
    return "started simulator" in "".join(err)


@pytest.mark.slow
def test_a_ur_arm_is_recorded_in_teach_mode(tmp_path):
    out = tmp_path / "arm.csv"
    proc = run_cli("record", "--device", DEVICES / "sim-ur5e.yaml", "--port", "sim:ur", "-o", out,
                   "--duration", "8.5", "--hand", "noise=0.5,seed=1", timeout=120)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "teach mode" in proc.stderr
    take = read_take(str(out))
    assert take.channels == ("j1", "j2", "j3", "j4", "j5", "j6") and take.units[0] == "deg"
    assert np.ptp(take.values[:, 0]) > 10  # the hand moved the base
    # (samples are timed by the host's clock as they are read: a loaded host's late reads of a
    # moving arm are a few tenths of a degree off; the tolerance is a real one for an arm)
    fitted = main_cli("fit", out, "-o", tmp_path / "arm.yaml", "--tolerance", "0.5",
                      "--device", DEVICES / "sim-ur5e.yaml")  # fmt: skip
    assert fitted[0] == 0, fitted[1] + fitted[2]


@pytest.mark.slow
def test_a_recorded_take_is_fitted_and_streamed_back_within_the_following_error(tmp_path):
    """Done: record the simulated pan/tilt head moved by a hand (noise, tremor, glitches, timing
    jitter), fit it within the tolerance with few keys, stream the fit back with the same device
    file, and the measured positions follow the fit within the following-error limit."""
    from motionpath.curves.build import build_curves
    from motionpath.devices.log import read_log
    from motionpath.io.pathfile import load_path

    take_file, move, log = tmp_path / "take.csv", tmp_path / "move.yaml", tmp_path / "run.csv"
    rec = run_cli("record", "--device", HEAD, "-o", take_file, "--duration", "8",
                  "--hand", "glitch=1,seed=4", timeout=60)  # fmt: skip
    assert rec.returncode == 0, rec.stderr
    take = read_take(str(take_file))
    assert take.size > 600 and take.rate_hz == 100
    status, report, err = main_cli("fit", take_file, "-o", move, "--tolerance", "0.5",
                                   "--device", HEAD, "--json")  # fmt: skip
    assert status == 0, err
    import json

    doc = json.loads(report)
    assert all(c["max_error"] <= 0.5 for c in doc["channels"])
    assert doc["keys_per_s"] < 0.05 * doc["take_rate_hz"]  # 20 times fewer keys than samples
    stream = run_cli("stream", move, "--device", HEAD, "--log", log, timeout=60)
    assert stream.returncode == 0, stream.stderr
    data = read_log(log)
    assert data.end == "completed"
    # what was sent is the fit, sampled at the device's rate (200 Hz) ...
    curves = build_curves(load_path(move))
    lo, hi = curves.interval
    _, sample, cmd = data.commanded
    on = sample >= 0
    assert on.sum() > 0.5 * (hi - lo) * 200
    assert np.allclose(cmd[on], curves.evaluate(np.minimum(lo + sample[on] / 200.0, hi)),
                       atol=1e-6)  # fmt: skip
    # ... and the positions measured after each sample follow the fit within the device's
    # following-error limit
    _, sample, measured = data.measured
    on = sample >= 0
    error = measured[on] - curves.evaluate(np.minimum(lo + sample[on] / 200.0, hi))
    limit = load_device_file(HEAD).following_error
    assert on.sum() > 100 and np.max(np.abs(error)) <= limit, np.max(np.abs(error))


@pytest.mark.slow
def test_on_a_terminal_enter_starts_and_enter_stops(tmp_path):
    import os

    out = tmp_path / "take.csv"
    master, slave = os.openpty()
    proc = subprocess.Popen([*CLI, "record", "--device", HEAD, "-o", out], cwd=REPO,
                            stdin=slave, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    os.close(slave)
    try:
        err = []
        wait_until(lambda: proc.poll() is not None or _said(proc, err, "Enter starts"), 20,
                   message=lambda: f"the prompt; so far {''.join(err)!r}")  # fmt: skip
        time.sleep(0.3)
        os.write(master, b"\n")  # start
        wait_until(lambda: _said(proc, err, "recording: Enter"), 10, message="the start")
        time.sleep(1.0)
        os.write(master, b"\n")  # stop
        _, rest = proc.communicate(timeout=20)
    finally:
        os.close(master)
        if proc.poll() is None:
            proc.kill()
    text = "".join(err) + rest
    assert proc.returncode == 0, text
    assert "move it by hand; Enter starts recording, Ctrl-C quits" in text
    take = read_take(str(out))
    assert 0.8 < take.duration_s < 3.0, take.duration_s


def _said(proc, err, words: str) -> bool:
    _started(proc, err)
    return words in "".join(err)


@pytest.mark.slow
def test_a_fault_while_recording_keeps_what_was_recorded(tmp_path):
    out = tmp_path / "take.csv"
    proc = run_cli("record", "--device", HEAD, "-o", out, "--duration", "5",
                   "--faults", "vanish=1.5", timeout=60)  # fmt: skip
    assert proc.returncode == 1, proc.stderr
    assert "recorded before the fault are in" in proc.stderr
    assert "port gone or unusable" in proc.stderr
    take = read_take(str(out))
    assert take.size > 50 and take.duration_s < 2.0
