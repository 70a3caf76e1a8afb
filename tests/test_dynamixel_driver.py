"""The Dynamixel driver with the real dynamixel_sdk against the simulated bus over a real pty.

Every driver operation, `motionpath stream` end to end in a subprocess, and each injected fault
(drop, crc, overload, vanish, slow) ending in the documented safe state with a complete log.
Every blocking step is bounded: SDK reads time out after ~34 ms, subprocesses have timeouts,
polling loops have deadlines.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from motionpath.devices.base import TransientDeviceError
from motionpath.devices.drivers.dynamixel import (
    SCAN_BAUDS,
    DynamixelDevice,
    scan_time_s,
    signed32,
)
from motionpath.devices.log import StreamLog, read_log
from motionpath.devices.streamer import Streamer, plan_stream
from motionpath.errors import DeviceError
from motionpath.io.devicefile import parse_device_file
from motionpath.io.pathfile import parse_path
from motionpath.model.device import StopMode
from motionpath_simulators.dynamixel import start_bus
from motionpath_simulators.dynamixel.servo import WATCHDOG_TRIPPED
from tests.helpers import CLI, REPO, main_cli, run_cli, wait_until

DEVICE = """\
name: test-head
driver: dynamixel
port: sim:dynamixel
settings: {baud: 1000000, model: 1020, operating_mode: extended_position, return_delay_us: 0,
           watchdog_ms: 100, profile_velocity: 0, profile_acceleration: 0}
rate: 100
feedback_every: 1
following_error: 15
max_comm_errors: 3
on_fault: torque_off
on_end: hold
approach: {speed_fraction: 0.5, tolerance: 0.5, timeout_s: 3}
axes:
  pan: {axis: 1, unit: deg, ticks_per_rev: 4096, zero: 2048,
        limits: {position: [-250, 250], velocity: 200, acceleration: 800}}
  tilt: {axis: 2, unit: deg, ticks_per_rev: 4096, zero: 2048, direction: -1,
         limits: {position: [-45, 45], velocity: 120, acceleration: 600}}
"""

SHORT_PATH = """\
name: short sweep
interpolation: {type: natural, ends: clamped}
channels:
  pan: {unit: deg, limits: {position: [-90, 90], velocity: 60, acceleration: 120}}
  tilt: {unit: deg, limits: {position: [-30, 30], velocity: 30, acceleration: 80}}
keyframes:
  - {t: 0.0, pan: 0, tilt: 0}
  - {t: 1.5, pan: -15, tilt: 6}
  - {t: 3.0, pan: 10, tilt: -4}
"""


def config_for(port: str, text: str = DEVICE, **changes):
    cfg = parse_device_file(text, "dev.yaml")
    settings = {**cfg.settings, **changes.pop("settings", {})}
    return dataclasses.replace(cfg, port=port, settings=settings, **changes)


@pytest.fixture
def bus():
    with start_bus(ids=(1, 2)) as b:
        yield b


# ----- driver operations ------------------------------------------------------------------------


@pytest.mark.slow
def test_open_configures_every_servo(bus) -> None:
    bus.set(1, "return_delay_time", 250)
    dev = DynamixelDevice(config_for(bus.port, settings={"profile_velocity": 100}))
    dev.open()
    try:
        snap = bus.snapshot()
        for i in (1, 2):
            assert snap[i]["operating_mode"] == 4
            assert snap[i]["torque_enable"] == 1
            assert snap[i]["return_delay_time"] == 0
            assert snap[i]["bus_watchdog"] == 5  # 100 ms in 20 ms units
            assert snap[i]["goal_position"] == snap[i]["present_position"]  # holds, no jump
        assert snap[1]["profile_velocity"] == 100
        assert dev.model_numbers == {1: 1020, 2: 1020} and dev.fast_sync_read
    finally:
        dev.stop(StopMode.HOLD)
        dev.close()
    assert bus.snapshot()[1]["bus_watchdog"] == 0 and bus.snapshot()[1]["torque_enable"] == 1


@pytest.mark.slow
def test_missing_id_is_named(bus) -> None:
    text = DEVICE.replace("axes:\n", "axes:\n  roll: {axis: 7, unit: deg}\n")
    dev = DynamixelDevice(config_for(bus.port, text))
    with pytest.raises(DeviceError, match=r"no answer from servo id 7 .*answering .*: 1, 2"):
        dev.open()
    dev.close()


@pytest.mark.slow
def test_wrong_model_is_refused(bus) -> None:
    dev = DynamixelDevice(config_for(bus.port, settings={"model": 1060}))
    with pytest.raises(DeviceError, match=r"servo 1 .* is model 1020 \(XM430-W350\).* 1060"):
        dev.open()
    dev.close()


@pytest.mark.slow
@pytest.mark.parametrize("fast", [True, False])
def test_sync_write_and_sync_read_with_signs_and_direction(bus, fast) -> None:
    text = DEVICE.replace("zero: 2048,\n        limits", "zero: 0,\n        limits")
    dev = DynamixelDevice(config_for(bus.port, text, settings={"fast_sync_read": fast}))
    dev.open()
    try:
        assert dev.fast_sync_read is fast
        target = np.array([-200.0, 20.0])  # pan below tick 0: negative ticks
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline:  # feed the watchdog while the servos move
            dev.send(target)
            try:
                pos = dev.read_positions()
            except TransientDeviceError:  # a reply held up past its timeout by a busy host
                continue
            if np.allclose(pos, target, atol=0.1):
                break
            time.sleep(0.01)
        np.testing.assert_allclose(pos, target, atol=0.1)
        snap = bus.snapshot()
        assert snap[1]["goal_position"] == round(-200 * 4096 / 360) < 0
        assert snap[2]["goal_position"] == round(2048 - 20 * 4096 / 360)
        assert dev.last_velocities.shape == (2,)
    finally:
        dev.stop(StopMode.TORQUE_OFF)
        dev.close()
    assert all(s["torque_enable"] == 0 for s in bus.snapshot().values())


def test_signed32() -> None:
    assert signed32(0xFFFF_FFFF) == -1 and signed32(5) == 5 and signed32(0x8000_0000) == -(2**31)


@pytest.mark.slow
def test_missing_sdk_names_the_package(monkeypatch, bus) -> None:
    monkeypatch.setitem(sys.modules, "dynamixel_sdk", None)
    dev = DynamixelDevice(config_for(bus.port))
    with pytest.raises(DeviceError, match="pip install dynamixel-sdk") as err:
        dev.open()
    assert isinstance(err.value.__cause__, ImportError)


def test_port_that_does_not_exist_is_a_device_error() -> None:
    dev = DynamixelDevice(config_for("/dev/nonexistent-tty"))
    with pytest.raises(DeviceError, match="nonexistent-tty") as err:
        dev.open()
    assert err.value.__cause__ is not None


# ----- streaming and faults -----------------------------------------------------------------------


def stream_short(port: str, log_file: Path, device: Callable = DynamixelDevice, **changes):
    path = parse_path(SHORT_PATH, "short.yaml")
    cfg = config_for(port, **changes)
    plan = plan_stream(path, cfg)
    log = StreamLog(log_file, plan.channels, plan.units, plan.rate_hz, "sim")
    dev = device(cfg)
    streamer = Streamer(dev, cfg, plan, log=log)
    return streamer, plan


@pytest.mark.slow
def test_stream_to_the_simulated_bus(bus, tmp_path) -> None:
    bus.set(1, "position_ticks", 2048 + 100)  # pan starts off at ~8.8 deg: an approach move
    streamer, plan = stream_short(bus.port, tmp_path / "ok.csv")
    result = streamer.run()
    assert result.outcome == "completed" and result.path_samples_sent + result.stats.skipped >= (
        plan.time_s.size
    )
    data = read_log(tmp_path / "ok.csv")
    assert data.end == "completed"
    assert len(data.commanded[0]) == result.stats.sent
    assert len(data.measured[0]) == result.stats.reads
    snap = bus.snapshot()
    expected = np.round(2048 + np.array([1, -1]) * plan.positions[-1] * 4096 / 360)
    assert [snap[1]["goal_position"], snap[2]["goal_position"]] == list(expected)
    assert snap[1]["torque_enable"] == 1  # on_end: hold


def all_torque_off(snap: dict) -> bool:
    return all(s["torque_enable"] == 0 for s in snap.values())


def _fault_run(tmp_path, faults: str, ids=(1, 2), settled: Callable[[dict], bool] = all_torque_off,
               **changes):  # fmt: skip
    """Stream SHORT_PATH into `faults`; once the bus is `settled` (the safe state the test then
    checks: on_fault's torque off, or the servos' own watchdog), its snapshot."""
    with start_bus(ids=ids, faults=faults) as b:
        streamer, _ = stream_short(b.port, tmp_path / "fault.csv", **changes)
        with pytest.raises(DeviceError) as err:
            streamer.run()
        wait_until(
            lambda: not b.alive() or settled(b.snapshot()),
            2.0,
            interval_s=0.02,
            message=f"the bus in its safe state ({settled.__name__})",
        )
        snap = b.snapshot() if b.alive() else {}
    data = read_log(tmp_path / "fault.csv")
    assert data.complete and data.end.startswith("fault:")
    assert len(data.commanded[0]) == streamer.stats.sent
    return err.value, snap, data


@pytest.mark.slow
def test_fault_drop_trips_after_too_many_lost_replies(tmp_path) -> None:
    # after each loss the reads pause LATE_REPLY_S, so fewer reads are tried: 2 in a row here
    # (the losses as a fraction are accepted here: the streak decides, not max_missed_fraction)
    err, snap, data = _fault_run(tmp_path, "drop=0.4,seed=1", max_comm_errors=2,
                                 max_missed_fraction=1.0)
    assert "failed in a row" in str(err) and isinstance(err.__cause__, TimeoutError)
    assert all(s["torque_enable"] == 0 for s in snap.values())  # on_fault: torque_off
    assert any("communication error" in e for e in data.events)


@pytest.mark.slow
def test_fault_rare_drops_are_tolerated_and_counted(tmp_path) -> None:
    with start_bus(ids=(1, 2), faults="drop=0.05,seed=1") as b:
        # a lossy bus accepted in the device file: 5% of reads lost is 5 in 100, the default
        streamer, plan = stream_short(b.port, tmp_path / "rare.csv", max_missed_fraction=0.3)
        result = streamer.run()
    assert result.outcome == "completed" and result.stats.comm_errors > 0
    data = read_log(tmp_path / "rare.csv")
    assert data.end == "completed" and data.commanded[1][-1] == plan.time_s.size - 1


@pytest.mark.slow
def test_fault_crc_trips_after_too_many_corrupt_replies(tmp_path) -> None:
    err, snap, _ = _fault_run(tmp_path, "crc=0.4,seed=1", max_missed_fraction=1.0)
    assert "failed in a row" in str(err) and "corrupt reply" in str(err)
    assert all(s["torque_enable"] == 0 for s in snap.values())


@pytest.mark.slow
def test_fault_overload_stops_at_once_and_names_it(tmp_path) -> None:
    err, snap, data = _fault_run(tmp_path, "overload=2@0.8s")
    assert "servo 2 reports a hardware error: overload (0x20)" in str(err)
    assert snap[2]["hardware_error_status"] == 0x20
    assert all(s["torque_enable"] == 0 for s in snap.values())
    assert data.end.startswith("fault: servo 2 reports a hardware error")


@pytest.mark.slow
def test_fault_vanish_is_port_gone_and_the_watchdog_stops_the_servos(tmp_path) -> None:
    def watchdog_stopped(snap: dict) -> bool:
        return all(s["bus_watchdog"] == 0xFF and s["velocity_ticks_s"] == 0 for s in snap.values())

    err, snap, _ = _fault_run(tmp_path, "vanish=1.0", settled=watchdog_stopped)
    assert "port gone" in str(err)
    # nothing can be written any more: the servos' own bus watchdog has stopped them
    assert all(s["bus_watchdog"] == 0xFF for s in snap.values())
    assert all(s["velocity_ticks_s"] == 0 for s in snap.values())


@pytest.mark.slow
def test_fault_slow_servo_past_the_timeout_trips(tmp_path) -> None:
    # every reply of servo 1 comes long after the SDK's ~34 ms timeout: it never answers
    err, snap, _ = _fault_run(tmp_path, "slow=1:200")
    assert "no answer from servo id 1" in str(err)
    assert all(s["torque_enable"] == 0 for s in snap.values())


@pytest.mark.slow
def test_slow_servo_within_the_timeout_costs_deadlines_not_safety(tmp_path) -> None:
    # blocking reads (plain sync read): servo 1 answers after 15 ms, over the 10 ms period
    with start_bus(ids=(1, 2), faults="slow=1:15") as b:
        streamer, plan = stream_short(
            b.port, tmp_path / "default.csv", settings={"fast_sync_read": False}
        )
        with pytest.raises(DeviceError, match="deadlines were missed"):
            streamer.run()  # by default, skipping more than 5% of the move is a fault
        streamer, plan = stream_short(
            b.port, tmp_path / "slow.csv", settings={"fast_sync_read": False},
            max_missed_fraction=0.7,  # every other sample: 15 ms reads at a 10 ms period
        )  # fmt: skip
        result = streamer.run()
    assert result.outcome == "completed"
    assert result.stats.missed_deadlines > 0 and result.stats.skipped > 0
    data = read_log(tmp_path / "slow.csv")
    t_cmd = data.commanded[0]
    assert data.end == "completed" and np.all(np.diff(t_cmd) > 0.5 / plan.rate_hz)  # no bursts
    # whatever was skipped, the path's last sample was sent
    assert data.commanded[1][-1] == plan.time_s.size - 1


@pytest.mark.slow
def test_slow_replies_cost_pipelined_reads_not_deadlines(tmp_path) -> None:
    # the fast sync read is pipelined: sent after the goals, its reply (15 ms late: servo 1
    # answers first for all) collected while waiting; reads due meanwhile are left out
    with start_bus(ids=(1, 2), faults="slow=1:15") as b:
        streamer, plan = stream_short(b.port, tmp_path / "slow.csv")
        result = streamer.run()
    stats = result.stats
    assert result.outcome == "completed"
    assert stats.reads_left_out > 0 and min(stats.read_s) >= 0.014
    assert stats.skipped <= stats.sent // 100  # blocking reads skip about half the samples here
    data = read_log(tmp_path / "slow.csv")
    _, meas_sample, meas = data.measured
    on_path = meas_sample >= 0
    assert on_path.sum() >= stats.sent // 3  # about one read per 2 cycles (15 ms / 10 ms)
    # each measurement is logged with the sample it was requested after
    assert np.all(np.diff(meas_sample[on_path]) >= 1)


@pytest.mark.slow
def test_a_reply_after_its_timeout_is_never_taken_for_a_later_read(tmp_path) -> None:
    # every reply comes 50 ms late, after the SDK's ~34 ms packet timeout: none of them may be
    # taken as the reply to the next read (it would be a stale measurement, compared with the
    # wrong command); the reads fail, and the stream faults after max_comm_errors
    with start_bus(ids=(1, 2), faults="slow=1:50") as b:
        streamer, _ = stream_short(b.port, tmp_path / "late.csv")
        with pytest.raises(DeviceError, match="no reply"):
            streamer.run()
    assert streamer.stats.reads == 0
    assert read_log(tmp_path / "late.csv").end.startswith("fault:")


@pytest.mark.slow
def test_after_a_lost_reply_reads_pause_then_resume(tmp_path) -> None:
    # rare lost replies are tolerated: after each, reads pause for LATE_REPLY_S (left out, not
    # failed) and then go on; no streak of failures builds up
    with start_bus(ids=(1, 2), faults="drop=0.03,seed=5") as b:
        streamer, plan = stream_short(b.port, tmp_path / "drop.csv")
        result = streamer.run()
    stats = result.stats
    assert result.outcome == "completed" and 0 < stats.comm_errors
    assert stats.reads_left_out >= stats.comm_errors  # each loss pauses the reads
    assert stats.reads > stats.sent // 3


@pytest.mark.slow
def test_blocking_reads_after_a_lost_reply_keep_the_bus_watchdog_fed(tmp_path) -> None:
    # blocking sync reads with the 100 ms bus watchdog: waiting for a lost reply's late arrival
    # must never leave the bus quiet long enough for the servos to trip it and stop following
    with start_bus(ids=(1, 2), faults="drop=0.05,seed=1") as b:
        streamer, _ = stream_short(
            b.port, tmp_path / "blocking.csv", settings={"fast_sync_read": False},
            max_missed_fraction=0.6,  # each lost reply's wait costs deadlines: accepted here
            max_comm_errors=6,  # and each wait is ramped back from: a longer stream, more drops
        )  # fmt: skip
        result = streamer.run()
        snap = b.snapshot()
    assert result.outcome == "completed" and result.stats.comm_errors > 0
    assert all(s["bus_watchdog"] != WATCHDOG_TRIPPED for s in snap.values())


@pytest.mark.slow
def test_a_reply_arriving_in_parts_across_the_next_goals_is_kept(tmp_path) -> None:
    # each reply reaches the port in two halves 15 ms apart (a USB-serial adapter's chunks): the
    # goals sent in between must not flush the first half (the SDK clears input before every
    # packet it sends), or every pipelined read is lost and the stream faults
    with start_bus(ids=(1, 2), faults="split=15") as b:
        streamer, plan = stream_short(b.port, tmp_path / "split.csv")
        result = streamer.run()
    stats = result.stats
    assert result.outcome == "completed" and stats.comm_errors == 0
    assert stats.reads_left_out > 0 and min(stats.read_s) >= 0.014
    assert stats.reads >= stats.sent // 3


# ----- the command line -------------------------------------------------------------------------


@pytest.mark.slow
def test_cli_stream_end_to_end_starts_the_simulator(tmp_path) -> None:
    out = tmp_path / "run.csv"
    proc = run_cli(
        "stream",
        "configs/pan-tilt-head.yaml",
        "--device",
        "configs/devices/sim-pan-tilt.yaml",
        "--log",
        str(out),
    )
    events = [line for line in out.read_text().splitlines() if line.startswith("#")]
    assert proc.returncode == 0, proc.stderr + "\n".join(events[-30:])  # the log says why
    assert "completed" in proc.stderr and "started simulator dynamixel" in proc.stderr
    data = read_log(out)
    assert data.end == "completed" and data.channels == ("pan", "tilt")
    sent = data.commanded[1]
    assert sent.max() == 700 * 2  # 7 s at 200 Hz: the last path sample
    assert proc.stdout == ""  # status line only on a terminal


@pytest.mark.slow
def test_cli_stream_fault_exits_non_zero_with_a_clear_message(tmp_path) -> None:
    path = tmp_path / "short.yaml"
    path.write_text(SHORT_PATH)
    out = tmp_path / "fault.csv"
    proc = run_cli(
        "stream",
        str(path),
        "--device",
        "configs/devices/sim-pan-tilt.yaml",
        "--faults",
        "overload=1@0.5s",
        "--log",
        str(out),
    )
    assert proc.returncode == 1
    assert "servo 1 reports a hardware error: overload" in proc.stderr
    assert read_log(out).end.startswith("fault: servo 1")


@pytest.mark.slow
def test_cli_stream_sigint_decelerates_to_rest(tmp_path) -> None:
    out = tmp_path / "int.csv"
    proc = subprocess.Popen(
        [*CLI, "stream", "configs/pan-tilt-head.yaml", "--device",
         "configs/devices/sim-pan-tilt.yaml", "--log", str(out)],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        wait_until(
            lambda: out.exists() and out.read_text().count(",cmd,") > 300,
            30,
            interval_s=0.01,
            message="300 commands in the log",
        )
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)
    assert proc.returncode == 1, stderr
    data = read_log(out)
    assert data.end == "interrupted"
    t, samples, values = data.commanded
    # the planned grid (wall times jitter on a loaded machine): path rows at sample / rate,
    # the stopping trajectory one period apart after the last path sample
    path_rows = np.flatnonzero(samples >= 0)
    last_path = int(path_rows[-1])
    first = max(0, last_path - 20)
    grid = samples[first : last_path + 1] / 200.0
    n_stop = values.shape[0] - last_path - 1
    grid = np.concatenate([grid, grid[-1] + np.arange(1, n_stop + 1) / 200.0])
    values = values[first:]
    dt = np.diff(grid)
    v = np.diff(values, axis=0) / dt[:, None]
    a = np.diff(v, axis=0) / (0.5 * (dt[1:] + dt[:-1]))[:, None]
    assert np.abs(a[:, 0]).max() <= 120 * 1.01 and np.abs(a[:, 1]).max() <= 80 * 1.01
    assert values.shape[0] > 25  # a real deceleration, not a freeze
    np.testing.assert_allclose(v[-1], 0, atol=1e-9)
    assert samples[samples >= 0].max() < 1400


@pytest.mark.slow
def test_cli_devices_and_sim(tmp_path) -> None:
    proc = run_cli("devices", "--json", timeout=30)
    assert proc.returncode == 0 and proc.stdout.strip().startswith("[")
    sim = subprocess.Popen(
        [*CLI, "sim", "dynamixel", "--ids", "1,2,3"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        port = sim.stdout.readline().strip()  # bounded: the sim prints within START_TIMEOUT_S
        assert port.startswith("/dev/pts/")
        dev = DynamixelDevice(config_for(port))
        dev.open()
        dev.close()
        sim.send_signal(signal.SIGTERM)
        assert sim.wait(10) == 0
    finally:
        if sim.poll() is None:
            sim.kill()
            sim.wait(5)
    wait_until(lambda: not Path(port).exists(), 5.0, interval_s=0.01, message="no leaked pty")
    bad = run_cli("sim", "nosuch", timeout=30)
    assert bad.returncode == 2 and "known: " in bad.stderr and "dynamixel" in bad.stderr


# ----- bus watchdog trips -----------------------------------------------------------------------


class StallingDynamixel(DynamixelDevice):
    """The host stalls once, for `stall_s`, before its `stall_at`-th send (the process held up
    by the OS or a virtual machine's host); `before_send(n)` runs before every send."""

    stall_at = 100
    stall_s = 0.0
    before_send: Callable[[int], None] | None = None

    def __init__(self, config) -> None:
        super().__init__(config)
        self.sends = 0

    def send(self, position) -> None:
        self.sends += 1
        if self.before_send is not None:
            self.before_send(self.sends)
        if self.sends == self.stall_at:
            time.sleep(self.stall_s)
        super().send(position)


@pytest.mark.slow
def test_a_host_stall_past_the_bus_watchdog_is_named_and_stops_safely(tmp_path) -> None:
    # a 150 ms stall with the 100 ms watchdog: the servos trip and refuse every goal after it
    # (a sync write has no reply to say so); the next send finds it out
    class Stalling(StallingDynamixel):
        stall_s = 0.15

    with start_bus(ids=(1, 2)) as b:
        # the 15 samples the stall skips are 5% of the path: more are accepted on a loaded host
        streamer, _ = stream_short(b.port, tmp_path / "stall.csv", device=Stalling,
                                   on_fault=StopMode.HOLD, max_missed_fraction=0.5)  # fmt: skip
        with pytest.raises(DeviceError) as err:
            streamer.run()
        snap = b.snapshot()
    found = re.search(r"bus watchdog tripped on ids 1, 2 after the host stalled (\d+) ms", str(err))
    assert found, str(err.value)
    assert 150 <= int(found[1]) < 400
    assert "blocked" not in str(err.value) and "skipped" not in str(err.value)
    for s in snap.values():  # on_fault hold: the trip cleared, held where each stopped
        assert s["bus_watchdog"] == 0 and s["torque_enable"] == 1
        assert abs(s["goal_position"] - s["present_position"]) <= 1
    data = read_log(tmp_path / "stall.csv")
    assert data.end.startswith("fault: bus watchdog tripped on ids 1, 2 after the host stalled")


@pytest.mark.slow
def test_a_trip_without_a_host_stall_is_told_from_a_blocked_axis(tmp_path) -> None:
    # servo 2's watchdog trips though the host keeps sending (a loose cable, noise): it stops
    # following; the driver asks it why before the streamer would call it blocked or overloaded
    with start_bus(ids=(1, 2)) as b:
        class Tripping(StallingDynamixel):
            def before_send(self, n: int) -> None:
                if n == 80:
                    b.set(2, "bus_watchdog", WATCHDOG_TRIPPED)

        streamer, _ = stream_short(b.port, tmp_path / "trip.csv", device=Tripping,
                                   following_error=2.0, max_missed_fraction=0.5)  # fmt: skip
        with pytest.raises(DeviceError) as err:
            streamer.run()
    text = str(err.value)
    assert text.startswith("bus watchdog tripped on id 2 although the host was never quiet"), text
    assert "blocked" not in text


def test_keepalive_follows_the_bus_watchdog() -> None:
    dev = DynamixelDevice(config_for("/dev/null"))
    assert dev.keepalive_s == pytest.approx(0.1 / 3)
    off = DynamixelDevice(config_for("/dev/null", settings={"watchdog_ms": 0}))
    assert off.keepalive_s is None


@pytest.mark.slow
def test_holding_still_with_the_keepalive_keeps_the_watchdog_fed(bus) -> None:
    # frame mode holds a frame while its hook runs: resending the held position every
    # keepalive_s keeps the servos following; a hold without it trips them, and says so
    dev = DynamixelDevice(config_for(bus.port))
    dev.open()
    try:
        held = np.array([5.0, -3.0])
        dev.send(held)
        end = time.monotonic() + 0.4  # four watchdog periods
        while time.monotonic() < end:
            time.sleep(dev.keepalive_s)
            dev.send(held)
        assert all(s["bus_watchdog"] == 5 for s in bus.snapshot().values())
        dev.send(np.array([10.0, 0.0]))  # the next frame is taken
        wait_until(lambda: abs(bus.snapshot()[1]["goal_position"] - (2048 + 10 * 4096 / 360)) < 1,
                   2.0, message="the next frame's goal")  # fmt: skip
        time.sleep(0.3)  # a hook without the keepalive
        with pytest.raises(DeviceError, match=r"bus watchdog tripped on ids 1, 2 after the host "
                                              r"stalled 3\d\d ms"):  # fmt: skip
            dev.send(held)
    finally:
        dev.stop(StopMode.HOLD)
        dev.close()
    assert all(s["bus_watchdog"] == 0 for s in bus.snapshot().values())


FRAMES_PATH = """\
name: four frames
fps: 4
interpolation: {type: natural, ends: clamped}
channels:
  pan: {unit: deg, limits: {position: [-90, 90], velocity: 60, acceleration: 120}}
  tilt: {unit: deg, limits: {position: [-30, 30], velocity: 30, acceleration: 80}}
keyframes:
  - {frame: 0, pan: 0, tilt: 0}
  - {frame: 4, pan: 8, tilt: 2}
"""


@pytest.mark.slow
def test_cli_frames_with_a_slow_hook_and_the_bus_watchdog(tmp_path) -> None:
    # each frame's hook takes 0.3 s, three times the example's 100 ms watchdog: the frame runner
    # resends the held frame every keepalive_s, so every frame is reached and shot
    path = tmp_path / "frames.yaml"
    path.write_text(FRAMES_PATH)
    out = tmp_path / "frames.csv"
    proc = run_cli("stream", path, "--device", "configs/devices/sim-pan-tilt.yaml", "--frames",
                   "--frame-hook", "sleep 0.3", "--log", out, timeout=60)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    data = read_log(out)
    assert data.end == "completed"
    assert sum("shot" in e for e in data.events) == 5


# ----- USB latency timer ------------------------------------------------------------------------


def fake_sysfs(tmp_path: Path, port: str, value: str = "16\n") -> Path:
    """A sysfs tree with the latency timer of an FTDI adapter behind `port`."""
    name = os.path.basename(os.path.realpath(port))
    timer = tmp_path / "sys" / "bus" / "usb-serial" / "devices" / name / "latency_timer"
    timer.parent.mkdir(parents=True)
    timer.write_text(value)
    return timer


def open_with_sysfs(port: str, root: Path, **settings) -> DynamixelDevice:
    dev = DynamixelDevice(config_for(port, settings=settings))
    dev.sysfs_root = root
    dev.open()
    dev.stop(StopMode.HOLD)
    dev.close()
    return dev


@pytest.mark.slow
def test_a_slow_usb_latency_timer_is_warned_about_with_the_fix(bus, tmp_path, caplog) -> None:
    timer = fake_sysfs(tmp_path, bus.port)
    events: list[str] = []
    dev = DynamixelDevice(config_for(bus.port))
    dev.sysfs_root = tmp_path / "sys"
    dev.prepare_stream(200.0, events.append)
    with caplog.at_level(logging.WARNING, "motionpath.devices.dynamixel"):
        dev.open()
    dev.stop(StopMode.HOLD)
    dev.close()
    assert dev.latency_timer_ms == 16 and timer.read_text() == "16\n"  # only asked to warn
    (warning,) = [r.getMessage() for r in caplog.records]
    assert "latency timer is 16 ms" in warning and f"echo 1 | sudo tee {timer}" in warning
    assert "low_latency" in warning and "set_latency_timer: true" in warning
    assert any("latency timer is 16 ms" in e for e in events)  # and in the stream log


@pytest.mark.slow
def test_set_latency_timer_sets_it_to_1_ms(bus, tmp_path, caplog) -> None:
    timer = fake_sysfs(tmp_path, bus.port)
    with caplog.at_level(logging.WARNING, "motionpath.devices.dynamixel"):
        dev = open_with_sysfs(bus.port, tmp_path / "sys", set_latency_timer=True)
    assert timer.read_text() == "1" and dev.latency_timer_ms == 1
    assert not caplog.records


@pytest.mark.slow
def test_a_latency_timer_that_cannot_be_set_is_warned_about(bus, tmp_path, caplog,
                                                            monkeypatch) -> None:  # fmt: skip
    fake_sysfs(tmp_path, bus.port)

    def refuse(path, text):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(DynamixelDevice, "_write_text", staticmethod(refuse))
    with caplog.at_level(logging.WARNING, "motionpath.devices.dynamixel"):
        dev = open_with_sysfs(bus.port, tmp_path / "sys", set_latency_timer=True)
    assert dev.latency_timer_ms == 16
    (warning,) = [r.getMessage() for r in caplog.records]
    assert "could not set it" in warning and "Permission denied" in warning
    assert "echo 1 | sudo tee" in warning


@pytest.mark.slow
def test_a_port_without_a_latency_timer_is_left_alone(bus, tmp_path, caplog) -> None:
    (tmp_path / "sys").mkdir()
    with caplog.at_level(logging.WARNING, "motionpath.devices.dynamixel"):
        dev = open_with_sysfs(bus.port, tmp_path / "sys")
    assert dev.latency_timer_ms is None and not caplog.records


def test_set_latency_timer_is_a_strict_boolean() -> None:
    with pytest.raises(Exception, match="set_latency_timer: true or false"):
        DynamixelDevice(config_for("/dev/null", settings={"set_latency_timer": "yes"}))


# ----- wrong baud rate or protocol, and the scan --------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("bus_kind", [{"baud": 57600}, {"protocol": 1}])
def test_no_answer_names_baud_and_protocol_and_the_scan(bus_kind) -> None:
    with start_bus(ids=(1, 2), **bus_kind) as b:
        dev = DynamixelDevice(config_for(b.port))
        with pytest.raises(DeviceError) as err:
            dev.open()
        dev.close()
    text = str(err.value)
    assert text.startswith("no answer from servo id 1, 2 ")
    assert "baud rate other than 1000000" in text and "Protocol 1.0" in text
    assert f"motionpath devices --scan {b.port}" in text


@pytest.mark.slow
def test_scan_finds_servos_at_another_baud_rate() -> None:
    with start_bus(ids=(1, 2), baud=57600) as b:
        status, out, err = main_cli("devices", "--scan", b.port, "--baud", "1000000,57600",
                                    "--protocol", "2")  # fmt: skip
        missed = main_cli("devices", "--scan", b.port, "--baud", "1000000", "--protocol", "2")
    assert status == 0, err
    rows = [line.split() for line in out.splitlines()[1:]]
    assert rows == [["1", "1020", "XM430-W350", "57600", "2.0"],
                    ["2", "1020", "XM430-W350", "57600", "2.0"]]  # fmt: skip
    assert "1000000 baud, Protocol 2.0: nothing" in err and "{baud: 57600}" in err
    assert missed[0] == 1 and "nothing answered" in missed[2]


@pytest.mark.slow
def test_scan_finds_protocol_1_servos_at_every_usual_baud_in_bounded_time() -> None:
    with start_bus(ids=(3,), baud=115200, protocol=1) as b:
        started = time.monotonic()
        status, out, err = main_cli("devices", "--scan", b.port, "--ids", "0-4", "--json")
        took_s = time.monotonic() - started
    assert status == 0, err
    import json

    assert json.loads(out) == [
        {"id": 3, "model_number": 1020, "model": "XM430-W350", "baud": 115200, "protocol": 1.0}
    ]
    bound_s = scan_time_s(SCAN_BAUDS, (2.0, 1.0), range(5))
    assert f"about {bound_s:.0f} s" in err and took_s < bound_s + 5
    assert len(re.findall(r"baud, Protocol [12]\.0", err)) == 2 * len(SCAN_BAUDS)
    assert "speaking Protocol 1.0" in err
