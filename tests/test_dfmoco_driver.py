"""The DFMoco driver and the stop-motion frame loop against the simulated DFMoco controller."""

from __future__ import annotations

import dataclasses
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from motionpath.devices.drivers.dfmoco import DfmocoDevice, ParseError, parse_hi
from motionpath.devices.frames import plan_frames
from motionpath.devices.log import read_log
from motionpath.errors import DeviceError
from motionpath.io.devicefile import load_device_file
from motionpath.io.pathfile import load_path
from motionpath_simulators.dfmoco import DfmocoSim
from tests.helpers import CLI, CONFIGS, DEVICES, REPO, main_cli

pytestmark = pytest.mark.timeout(60)

DEVICE_FILE = DEVICES / "sim-dfmoco-head.yaml"
PATH_TEXT = """\
name: eight frames
fps: 4
interpolation: {type: natural, ends: clamped}
channels:
  slide: {unit: mm, limits: {position: [0, 600]}}
  pan: {unit: deg, limits: {position: [-170, 170]}}
  tilt: {unit: deg, limits: {position: [-30, 30]}}
keyframes:
  - {frame: 0, slide: 0, pan: 0, tilt: 0}
  - {frame: 4, slide: 4, pan: 2, tilt: 1}
  - {frame: 7, slide: 8, pan: 3, tilt: -1}
"""
FRAMES = 8


@pytest.fixture
def files(tmp_path: Path) -> tuple[Path, Path]:
    path = tmp_path / "frames.yaml"
    path.write_text(PATH_TEXT)
    device = tmp_path / "dfmoco.yaml"
    device.write_text(
        DEVICE_FILE.read_text().replace(
            "pulse_rate: {slide: 5000, pan: 2000, tilt: 800}", "pulse_rate: 20000"
        )
    )
    return path, device


def run_frames_cli(path: Path, device: Path, port: str, log: Path, *extra: str, stdin=None):
    cmd = [*CLI, "stream", str(path), "--device", str(device),
           "--port", port, "--log", str(log), "--frames", "-q", *extra]  # fmt: skip
    return subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=40, input=stdin)


def expected_steps(path_file: Path, device_file: Path) -> np.ndarray:
    path = load_path(path_file)
    config = load_device_file(device_file)
    plan = plan_frames(path, config)
    return np.array([[round(a.to_device(v)) for a, v in zip(config.axes, row, strict=True)]
                     for row in plan.positions])  # fmt: skip


def test_handshake_parsing():
    assert parse_hi("hi 1 8 1.2.7") == (1, 8, (1, 2, 7))
    assert parse_hi("hi 2 8 2.0.0") == (2, 8, (2, 0, 0))  # the current sketch
    assert parse_hi("hi 1 4") == (1, 4, ())  # older sketches send no version
    with pytest.raises(DeviceError, match="unexpected answer"):
        parse_hi("hello")


def test_frame_plan_is_on_the_frame_grid(files):
    path_file, device_file = files
    path = load_path(path_file)
    plan = plan_frames(path, load_device_file(device_file))
    assert list(plan.frame) == list(range(FRAMES))
    np.testing.assert_allclose(plan.time_s, np.arange(FRAMES) / 4)
    np.testing.assert_allclose(plan.positions[-1], [8, 3, -1])


@pytest.mark.slow
@pytest.mark.parametrize("version", ["1.2.7", "2.0.0"])  # `hi 1 ...` and `hi 2 ...`
def test_every_frame_is_reached_then_signalled(files, tmp_path, version):
    path_file, device_file = files
    log, shots = tmp_path / "run.csv", tmp_path / "shots.txt"
    hook = f'echo "{{frame}} $MOTIONPATH_FRAME {{time}}" >> {shots}'
    with DfmocoSim(version=version) as sim:
        proc = run_frames_cli(path_file, device_file, sim.port, log, "--frame-hook", hook)
        stats = sim.stats()
    assert proc.returncode == 0, proc.stderr
    assert f"completed: {FRAMES} frames shot" in proc.stderr
    lines = shots.read_text().split("\n")[:-1]
    assert [line.split()[:2] for line in lines] == [[str(k), str(k)] for k in range(FRAMES)]
    assert float(lines[-1].split()[2]) == pytest.approx(7 / 4)
    steps = expected_steps(path_file, device_file)
    # motors 3 (slide), 1 (pan), 2 (tilt) ended on the last frame's steps; nothing else moved
    assert [stats["positions"][2], stats["positions"][0], stats["positions"][1]] == list(steps[-1])
    assert stats["positions"][3:] == [0] * 5 and not any(stats["moving"])
    assert stats["parse_errors"] == 0 and stats["pulse_rates"][:3] == [20000.0] * 3
    data = read_log(log)
    assert data.end == "completed" and data.meta["mode"] == "frames"
    _, cmd_frames, cmd = data.commanded
    _, meas_frames, meas = data.measured
    assert list(cmd_frames) == list(range(FRAMES)) == list(meas_frames)
    # measured at each frame = commanded, to a step (16000 steps/rev, 80 steps/mm)
    np.testing.assert_allclose(meas, cmd, atol=1 / 44)
    assert sum("shot" in e for e in data.events) == FRAMES


@pytest.mark.slow
def test_resume_from_a_frame(files, tmp_path):
    path_file, device_file = files
    log, shots = tmp_path / "run.csv", tmp_path / "shots.txt"
    with DfmocoSim() as sim:
        proc = run_frames_cli(path_file, device_file, sim.port, log, "--from-frame", "5",
                              "--frame-hook", f"echo {{frame}} >> {shots}")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert shots.read_text().split() == ["5", "6", "7"]
    _, cmd_frames, _ = read_log(log).commanded
    assert list(cmd_frames) == [5, 6, 7]
    bad = run_frames_cli(path_file, device_file, "/dev/null", log, "--from-frame", "8")
    assert bad.returncode == 2 and "frames 0..7" in bad.stderr


@pytest.mark.slow
def test_a_failing_hook_stops_and_names_the_frame_to_resume_from(files, tmp_path):
    path_file, device_file = files
    log = tmp_path / "run.csv"
    with DfmocoSim() as sim:
        proc = run_frames_cli(path_file, device_file, sim.port, log,
                              "--frame-hook", "test {frame} -lt 3")  # fmt: skip
    assert proc.returncode == 1
    assert "failed for frame 3" in proc.stderr
    data = read_log(log)
    assert data.end.startswith("fault: frame hook")
    assert any("resume with --from-frame 3" in e for e in data.events)
    assert sum(e.endswith("shot") for e in data.events) == 3


@pytest.mark.slow
def test_operator_pause_reads_enter_and_q_stops(files, tmp_path):
    path_file, device_file = files
    log = tmp_path / "run.csv"
    with DfmocoSim() as sim:
        proc = run_frames_cli(path_file, device_file, sim.port, log, stdin="\n\nq\n")
    assert proc.returncode == 1, proc.stderr
    assert "interrupted: 2 frames shot, next frame 2" in proc.stderr
    assert "frame 0 (t=0.000 s) in position" in proc.stderr
    data = read_log(log)
    assert data.end == "interrupted"
    assert any("resume with --from-frame 2" in e for e in data.events)


@pytest.mark.slow
def test_a_stalled_motor_is_detected(files, tmp_path):
    path_file, device_file = files
    log = tmp_path / "run.csv"
    with DfmocoSim(faults="stall=1@0.5") as sim:  # pan's motor freezes; keeps saying "moving"
        # the fault is due at 0.5 s of the simulator's clock: it is in effect before the stream
        # starts (nothing in the simulator's stats shows it before a move, so no wait on it)
        time.sleep(0.6)
        proc = run_frames_cli(path_file, device_file, sim.port, log, "--frame-hook", "true")
        stats = sim.stats()
    assert proc.returncode == 1
    assert "DFMoco motor 1 (pan) reports moving but has not moved for 2.5 s" in proc.stderr
    assert not any(stats["moving"])  # all stopped (`sa`)
    data = read_log(log)
    assert data.complete and "stalled" in data.end
    assert any("resume with --from-frame" in e for e in data.events)


@pytest.mark.slow
def test_disconnect_is_a_fault_with_a_complete_log(files, tmp_path):
    path_file, device_file = files
    log = tmp_path / "run.csv"
    # the link drops 3 s after the simulator starts: after the command has opened it even on a
    # loaded host (1-2 s to start), and mid-run (8 frames with a 0.4 s shot each: about 5.5 s)
    with DfmocoSim(faults="disconnect=3.0") as sim:
        proc = run_frames_cli(path_file, device_file, sim.port, log,
                              "--frame-hook", "sleep 0.4")  # fmt: skip
    assert proc.returncode == 1
    assert "serial link" in proc.stderr
    data = read_log(log)
    assert data.complete and data.end.startswith("fault:")
    _, frames, _ = data.commanded
    assert 0 < frames.size < FRAMES


@pytest.mark.slow
def test_parse_error_is_named_and_the_link_stays_usable(files):
    _, device_file = files
    with DfmocoSim() as sim:
        device = DfmocoDevice(dataclasses.replace(load_device_file(device_file), port=sim.port))
        device.open()
        try:
            assert device.version == (1, 2, 7) and device.device_axes == 8
            with pytest.raises(ParseError, match="'zz 1'"):
                device._request("zz 1", lambda s: False)
            reached = device.move_and_wait(np.array([2.0, 1.0, -1.0]))
            np.testing.assert_allclose(reached, [2.0, 1.0, -1.0], atol=1 / 44)
        finally:
            device.close()
        assert sim.stats()["parse_errors"] == 1


@pytest.mark.slow
def test_a_motor_the_controller_lacks_is_refused(files):
    _, device_file = files
    with DfmocoSim(axes=2) as sim:  # the device file uses motor 3
        device = DfmocoDevice(dataclasses.replace(load_device_file(device_file), port=sim.port))
        with pytest.raises(DeviceError, match="has 2 motors; the device file uses motor 3"):
            device.open()
        device.close()


def test_a_pulse_rate_faster_than_the_velocity_limits_is_refused_before_anything_moves(tmp_path):
    """Between frames the sketch moves each motor at its pulse rate: that speed must keep the
    path's velocity limits (pan 60 deg/s in the example): refused by the dry run too."""
    device = tmp_path / "fast.yaml"
    device.write_text(
        DEVICE_FILE.read_text().replace("pan: 2000, tilt: 800", "pan: 4000, tilt: 800")
    )
    args = ("stream", CONFIGS / "stop-motion-head.yaml", "--device", device, "--frames")
    status, _, err = main_cli(*args, "--dry-run")
    assert status == 1
    assert "pan: the device moves between frames at 90 deg/s, above the path velocity limit" in err
    status, _, err = main_cli(*args, "--dry-run", "--frame-hook", "false")
    assert status == 1 and "nothing was moved" in err
    status, _, err = main_cli("stream", CONFIGS / "stop-motion-head.yaml", "--device",
                              DEVICE_FILE, "--frames", "--dry-run")  # fmt: skip
    assert status == 0, err


LONG_MOVES = """\
name: five long slides
fps: 4
interpolation: {type: linear}
channels:
  slide: {unit: mm, limits: {position: [0, 600]}}
  pan: {unit: deg, limits: {position: [-170, 170]}}
  tilt: {unit: deg, limits: {position: [-30, 30]}}
keyframes:
  - {frame: 0, slide: 0, pan: 0, tilt: 0}
  - {frame: 5, slide: 20, pan: 0, tilt: 0}
"""


@pytest.mark.slow
def test_moves_longer_than_the_report_period_raise_no_false_stall(tmp_path):
    """The sketch reports positions once a second, and a USB-serial link delivers them unevenly:
    with the default stall timeout (3.5 s), moves of 320 steps at 200 steps/s are no stall."""
    path = tmp_path / "long.yaml"
    path.write_text(LONG_MOVES)
    device = tmp_path / "slow.yaml"
    text = DEVICE_FILE.read_text()
    text = text.replace("pulse_rate: {slide: 5000, pan: 2000, tilt: 800}", "pulse_rate: 200")
    device.write_text("\n".join(s for s in text.splitlines() if "stall_timeout_s" not in s))
    assert DfmocoDevice(load_device_file(device)).stall_timeout_s == 3.5  # the default
    log = tmp_path / "run.csv"
    with DfmocoSim(faults="jitter=0.25,seed=1") as sim:  # USB latency: lines 0..0.25 s late
        proc = run_frames_cli(path, device, sim.port, log, "--frame-hook", "true")
        stats = sim.stats()
    assert proc.returncode == 0, proc.stderr
    assert "completed: 6 frames shot" in proc.stderr
    assert stats["positions"][2] == 20 * 80  # motor 3, the slide, at 80 steps/mm


@pytest.mark.parametrize(
    "rate, clamped", [("25000", "20000"), ("{slide: 5000, pan: 50, tilt: 800}", "100")]
)
def test_a_pulse_rate_the_sketch_would_clamp_is_refused_by_check(tmp_path, rate, clamped):
    device = tmp_path / "clamped.yaml"
    device.write_text(DEVICE_FILE.read_text().replace("{slide: 5000, pan: 2000, tilt: 800}", rate))
    status, _, err = main_cli("check", device)
    assert status == 2
    assert "settings.pulse_rate" in err and "clamps its pulse rate to 100..20000" in err
    assert f"would move at {clamped} steps/s" in err


def test_a_stall_timeout_within_the_report_period_is_refused(tmp_path):
    device = tmp_path / "jumpy.yaml"
    device.write_text(DEVICE_FILE.read_text().replace("stall_timeout_s: 2.5", "stall_timeout_s: 1"))
    status, _, err = main_cli("check", device)
    assert status == 2 and "settings.stall_timeout_s" in err and "once a second" in err


def test_the_pulse_rate_echo_is_checked_at_open():
    device = DfmocoDevice(dataclasses.replace(load_device_file(DEVICE_FILE), port="unused"))
    device._open_port = lambda: None  # type: ignore[method-assign]
    device._handshake = lambda: setattr(device, "device_axes", 8)  # type: ignore[method-assign]
    echoes = {"pr 1 2000": "pr 1 2000", "pr 2 800": "pr 2 100", "pr 3 5000": "pr 3 5000"}
    device._request_retrying = lambda command, accept: echoes[command]  # type: ignore
    with pytest.raises(DeviceError, match=r"pulse rate to \['100'\].*not the 800 steps/s"):
        device.open()
    # the speeds between frames are the rates sent, over the steps per unit
    np.testing.assert_allclose(device.settle_speeds(), [5000 / 80, 2000 / 44.444, 800 / 44.444],
                               rtol=1e-4)  # fmt: skip
