"""The streamer with an injected fake clock and the in-memory loopback device: no real sleeping.

Covers pacing on absolute deadlines, late cycles (skip, no bursts), the safety gate, the approach
move, Ctrl-C deceleration within limits, fault stops and log completeness, plus a property test:
whatever the path, nothing outside the limits is ever sent.
"""

from __future__ import annotations

import dataclasses
import gc
import io

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from motionpath.devices.base import TransientTimeoutError
from motionpath.devices.drivers.loopback import LoopbackDevice
from motionpath.devices.log import StreamLog, read_log
from motionpath.devices.pacing import IDLE_GUARD_S, IDLE_STEP_S, ManualClock, Pacer
from motionpath.devices.safety import plan_stop, unit_trapezoid
from motionpath.devices.streamer import (
    DEFAULT_SPIN_S,
    DEVICE_CLOCK_SPIN_S,
    Streamer,
    plan_stream,
)
from motionpath.errors import DeviceError, LimitExceededError
from motionpath.io.devicefile import parse_device_file
from motionpath.io.pathfile import parse_path
from motionpath.model.device import StopMode

RATE_HZ = 100.0
PERIOD_S = 1.0 / RATE_HZ

PATH = """\
name: test sweep
interpolation: {type: natural, ends: clamped}
channels:
  pan: {unit: deg, limits: {position: [-90, 90], velocity: 60, acceleration: 120}}
  tilt: {unit: deg, limits: {position: [-30, 30], velocity: 30, acceleration: 80}}
keyframes:
  - {t: 0.0, pan: 0, tilt: 0}
  - {t: 2.0, pan: -40, tilt: 10}
  - {t: 4.0, pan: 20, tilt: -5}
"""

DEVICE = """\
driver: loopback
rate: 100
feedback_every: 1
following_error: 5
on_fault: torque_off
on_end: hold
approach: {speed_fraction: 0.5, tolerance: 0.01, timeout_s: 1}
axes:
  pan: {axis: 1, unit: deg, ticks_per_rev: 4096, zero: 2048,
        limits: {position: [-170, 170], velocity: 200, acceleration: 800}}
  tilt: {axis: 2, unit: deg, ticks_per_rev: 4096, zero: 2048, direction: -1,
         limits: {position: [-45, 45], velocity: 120, acceleration: 600}}
"""


def make(path_text: str = PATH, device_text: str = DEVICE, **settings):
    path = parse_path(path_text, "path.yaml")
    config = parse_device_file(device_text, "dev.yaml")
    if settings:
        config = dataclasses.replace(config, settings={**config.settings, **settings})
    plan = plan_stream(path, config)
    return path, config, plan


class SlowDevice(LoopbackDevice):
    """A loopback whose sends take `delays[k]` seconds of the fake clock (k = send number)."""

    def __init__(self, config, clock: ManualClock, delays: dict[int, float]) -> None:
        super().__init__(config)
        self.clock = clock
        self.delays = delays
        self.send_times: list[float] = []

    def send(self, position) -> None:
        self.send_times.append(self.clock.time_s)
        self.clock.advance(self.delays.get(len(self.sent), 0.0))
        super().send(position)


class StallingDevice(SlowDevice):
    """A SlowDevice after whose send number k the whole process stops running for `stalls[k]`
    seconds, starting 1 ms before the next deadline (while the pacer spins)."""

    def __init__(self, config, clock, delays, stalls: dict[int, float]) -> None:
        super().__init__(config, clock, delays)
        self.stalls = stalls

    def send(self, position) -> None:
        k = len(self.sent)
        super().send(position)
        if k in self.stalls:
            stall_s = self.stalls[k]
            at_s = self.clock.time_s + PERIOD_S - 0.001
            self.clock.call_at(at_s, lambda: self.clock.advance(stall_s))


class PipelinedDevice(LoopbackDevice):
    """A loopback whose reads are pipelined: a reply is ready `reply_s` of fake time after its
    request; `lost` request numbers never get one and time out after `timeout_s`."""

    pipelined_feedback = True

    def __init__(self, config, clock: ManualClock, reply_s: float, lost=(), timeout_s=0.034):
        super().__init__(config)
        self.clock = clock
        self.reply_s, self.lost, self.timeout_s = reply_s, set(lost), timeout_s
        self.requests: list[tuple[float, int]] = []  # (time, sends so far)
        self._out: tuple[float, np.ndarray, bool] | None = None

    def request_positions(self) -> None:
        assert self._out is None, "a second read while one is out"
        lost = len(self.requests) in self.lost
        self.requests.append((self.clock.time_s, len(self.sent)))
        self._out = (self.clock.time_s, super().read_positions(), lost)

    def poll_positions(self):
        t_request, meas, lost = self._out
        waited = self.clock.time_s - t_request
        if lost and waited > self.timeout_s:
            self._out = None
            raise TransientTimeoutError("no reply")
        if lost or waited < self.reply_s:
            return None
        self._out = None
        return meas


def fd(values: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    v = np.diff(values, axis=0) / dt
    return v, np.diff(v, axis=0) / dt


# ----- pacing ---------------------------------------------------------------------------------


def test_pacer_sleeps_then_spins_to_the_exact_deadline() -> None:
    clock = ManualClock(tick_s=1e-6, spins=True)
    pacer = Pacer(clock, spin_s=0.0005)
    start = clock.time_s
    woke = pacer.wait_until(0.010)
    assert 0 <= woke - (pacer.t0 + 0.010) < 2e-6
    assert clock.sleeps == 1  # one sleep, then spinning on now()
    spun_reads = (clock.time_s - start - (0.010 - 0.0005)) / clock.tick_s
    assert spun_reads > 400  # 0.5 ms of 1 us reads
    assert pacer.due_index(np.arange(10) * 0.01, 3, pacer.t0 + 0.0551) == 5


def test_a_virtual_clock_sleeps_to_the_deadline_without_spinning() -> None:
    clock = ManualClock(tick_s=1e-6)  # a dry run's clock: its sleeps land on time
    pacer = Pacer(clock, spin_s=0.0005)
    reads = []
    now = clock.now
    clock.now = lambda: reads.append(1) or now()
    woke = pacer.wait_until(0.010)
    assert 0 <= woke - (pacer.t0 + 0.010) < 2e-6
    assert clock.sleeps == 1 and len(reads) <= 2


def test_pacer_tells_a_stall_of_the_process_from_its_own_idle_work() -> None:
    clock = ManualClock(tick_s=1e-6, spins=True)
    pacer = Pacer(clock, spin_s=0.002)
    # the process does not run from 9.5 to 12.5 ms: between two clock reads of the spin
    clock.call_at(pacer.t0 + 0.0095, lambda: clock.advance(0.003))
    woke = pacer.wait_until(0.010)
    assert woke - (pacer.t0 + 0.010) == pytest.approx(0.0025, abs=1e-5)
    assert pacer.woke_from_stall
    assert pacer.stall_count == 1 and pacer.stall_max_s == pytest.approx(0.003, abs=1e-5)
    assert pacer.last_stall[0] == pytest.approx(pacer.t0 + 0.0095, abs=1e-5)
    # idle work (collecting a reply) that runs past the deadline is the loop's own, not a stall
    slow = [True]

    def idle() -> None:
        if slow and clock.time_s > pacer.t0 + 0.0195:
            slow.clear()
            clock.advance(0.003)

    woke = pacer.wait_until(0.020, idle)
    assert woke - (pacer.t0 + 0.020) > 0.002
    assert not pacer.woke_from_stall and pacer.stall_count == 1
    assert pacer.longest_idle_s == pytest.approx(0.003, abs=1e-5) and pacer.overslept_s < 1e-5
    # a stall that ends before the deadline is counted but makes nothing late
    clock.call_at(pacer.t0 + 0.0285, lambda: clock.advance(0.0005))
    woke = pacer.wait_until(0.030)
    assert woke - (pacer.t0 + 0.030) < 2e-6 and not pacer.woke_from_stall
    assert pacer.stall_count == 2 and pacer.stall_total_s == pytest.approx(0.0035, abs=1e-5)


def test_a_pending_reply_is_taken_in_while_the_pacer_sleeps_not_at_its_wake() -> None:
    """A reply due 3 ms into a 10 ms wait with a 0.05 ms spin (as under SCHED_FIFO): the idle
    work runs every IDLE_STEP_S of the sleep while it is pending, so the reply is in within a
    step of its arrival; then one sleep to the spin; with nothing pending, one sleep."""
    clock = ManualClock(tick_s=1e-6, spins=True)
    pacer = Pacer(clock, spin_s=0.00005)
    arrives = pacer.t0 + 0.003
    taken = []

    def idle() -> bool:
        if not taken and clock.time_s >= arrives:
            taken.append(clock.time_s)
        return not taken

    woke = pacer.wait_until(0.010, idle)
    assert 0 <= woke - (pacer.t0 + 0.010) < 2e-6
    assert taken and 0 <= taken[0] - arrives <= IDLE_STEP_S + 1e-5
    sleeps = clock.sleeps
    pacer.wait_until(0.020, idle)
    assert clock.sleeps == sleeps + 1


def test_no_idle_work_begins_within_the_guard_before_a_deadline() -> None:
    """Taking in a reply costs time: the spin does none within IDLE_GUARD_S of the deadline,
    so a reply that comes then cannot make the send late (it is taken in after the send)."""
    clock = ManualClock(tick_s=1e-6, spins=True)
    pacer = Pacer(clock, spin_s=0.002)
    deadline = pacer.t0 + 0.010
    calls = []

    def idle() -> bool:
        calls.append(clock.time_s)
        if clock.time_s >= deadline - 0.0001:  # the reply comes 0.1 ms before the deadline
            clock.advance(0.0001)  # and would take 0.1 ms to take in
        return True

    woke = pacer.wait_until(0.010, idle)
    assert 0 <= woke - deadline < 2e-6
    assert max(calls) <= deadline - IDLE_GUARD_S and len(calls) > 100


def test_spin_comes_from_the_argument_else_the_device_file_else_the_default() -> None:
    _, config, plan = make()
    assert Streamer(LoopbackDevice(config), config, plan).pacer.spin_s == DEFAULT_SPIN_S
    spun = dataclasses.replace(config, spin_s=0.004)
    assert Streamer(LoopbackDevice(spun), spun, plan).pacer.spin_s == 0.004
    assert Streamer(LoopbackDevice(spun), spun, plan, spin_s=0.0).pacer.spin_s == 0.0
    # a device with its own (precise) clock: the pacer spins less
    timed = LoopbackDevice(config)
    timed.clock = ManualClock()
    assert Streamer(timed, config, plan).pacer.spin_s == DEVICE_CLOCK_SPIN_S < DEFAULT_SPIN_S
    assert Streamer(timed, spun, plan).pacer.spin_s == 0.004


def test_every_sample_goes_out_on_its_absolute_deadline() -> None:
    _, config, plan = make()
    clock = ManualClock()
    device = SlowDevice(config, clock, {})
    result = Streamer(device, config, plan, clock=clock).run()
    assert result.outcome == "completed" and result.path_samples_sent == plan.time_s.size
    st_ = result.stats
    assert st_.late == 0 and st_.skipped == 0 and st_.missed_deadlines == 0
    assert float(st_.period_error_s().max()) < 1e-5
    # the last path sample leaves exactly duration after the first: no drift
    times = np.array(device.send_times[-plan.time_s.size :])
    assert times[-1] - times[0] == pytest.approx(plan.offsets_s[-1], abs=1e-5)
    np.testing.assert_allclose(np.array(device.sent[-plan.time_s.size :]), plan.positions)
    assert device.stopped_with is StopMode.HOLD and not device.is_open


def test_a_late_cycle_rejoins_the_path_without_a_burst_or_a_jump() -> None:
    _, config, plan = make()
    clock = ManualClock()
    # send 40 takes 3.5 periods: the next wake-up is past the deadlines of two more samples,
    # which are neither sent in a rush nor skipped over: the path is held and ramped back into;
    # send 90 (in the ramp) takes 1.6: the next one goes 0.6 late
    device = SlowDevice(config, clock, {40: 3.5 * PERIOD_S, 90: 1.6 * PERIOD_S})
    result = Streamer(device, config, plan, clock=clock).run()
    st_ = result.stats
    assert st_.skipped == 2 and st_.rejoins == 1 and st_.rejoin_behind_s > 0
    assert st_.late == 1
    assert st_.missed_deadlines == st_.late + st_.skipped
    assert result.outcome == "completed"
    # the goals in force at each period (held through the slow sends) keep the limits, from
    # the stall on, as finite differences at the period
    sent = np.array(device.sent)
    slots = np.floor((np.array(device.send_times) - device.send_times[0]) / PERIOD_S + 0.25)
    held = sent[np.searchsorted(slots, np.arange(slots[-1] + 1), side="right") - 1]
    stalled = int(slots[40])  # the first slot after send 40 held it: the stall itself
    for nu, kind in ((1, "velocity"), (2, "acceleration")):
        d = np.abs(np.diff(held[stalled + 3 :], nu, axis=0)) / PERIOD_S**nu
        for c, lim in enumerate(plan.limits):
            bound = getattr(lim, kind)
            assert bound is None or d[:, c].max() <= bound * (1 + 1e-9), (kind, c)
    t = np.array(device.send_times)
    t0 = t[0]
    slots = np.floor((t - t0) / PERIOD_S + 0.25).astype(int)
    assert np.all(np.diff(t) > 0)
    assert len(np.unique(slots)) == len(slots)  # never two sends in one period slot
    # after the hiccup, sends are back on the original grid (absolute deadlines)
    phase = ((t[-20:] - t0) / PERIOD_S) % 1.0
    assert np.all((phase < 1e-3) | (phase > 1 - 1e-3))


def test_missed_deadlines_are_told_apart_by_cause_and_logged() -> None:
    _, config, plan = make()
    clock = ManualClock(spins=True)
    # after send 60 the process stalls for 3.5 periods from 1 ms before the next deadline: three
    # deadlines pass while it is not running; send 90 itself takes 1.6 periods (the device's
    # slowness, not a stall): the next sample goes 0.6 periods late
    device = StallingDevice(config, clock, {90: 1.6 * PERIOD_S}, stalls={60: 3.5 * PERIOD_S})
    out = io.StringIO()
    log = StreamLog(out, plan.channels, plan.units, plan.rate_hz)
    result = Streamer(device, config, plan, clock=clock, log=log).run()
    st_ = result.stats
    assert (st_.skipped, st_.late) == (3, 1)
    assert st_.missed_in_stalls == 3 and st_.missed_by_stream == 1 and st_.missed_after_work == 1
    assert st_.missed_after_own_work == 0  # the slow send alone ran past the deadline
    assert st_.stalls == 1 and st_.stall_max_s == pytest.approx(3.5 * PERIOD_S, abs=1e-4)
    summary = st_.summary()
    assert summary["missed_in_stalls"] == 3
    assert summary["stall_max_ms"] == pytest.approx(35, abs=0.1)
    events = [line for line in out.getvalue().splitlines() if "stall:" in line]
    assert len(events) == 1
    assert "did not run for 35.00 ms" in events[0] and "3 deadlines missed" in events[0]
    slow = [line for line in out.getvalue().splitlines() if "slow cycle:" in line]
    assert len(slow) == 1 and "its send 16.00 ms; sent late" in slow[0]
    assert "(the device's send and read 16.00 ms of it, past the deadline alone)" in slow[0]


class SlowReadDevice(LoopbackDevice):
    """A loopback whose position reads take `read_s` of the fake clock."""

    def __init__(self, config, clock: ManualClock, read_s: float) -> None:
        super().__init__(config)
        self.clock, self.read_s = clock, read_s

    def read_positions(self):
        self.clock.advance(self.read_s)
        return super().read_positions()


def test_without_an_approach_the_paths_deadlines_start_after_the_first_read() -> None:
    """Approach off: the read that makes sure the machine is at the first sample takes 0.8
    periods; the path's first deadline comes after it, so no sample goes late (it did: the
    deadlines began before that read)."""
    _, config, plan = make()
    config = dataclasses.replace(config, approach=dataclasses.replace(config.approach,
                                                                      enabled=False))  # fmt: skip
    clock = ManualClock(spins=True)
    device = SlowReadDevice(config, clock, 0.8 * PERIOD_S)
    device.open()
    device.send(plan.positions[0])  # at the first sample, as the approach's being off asks
    st_ = Streamer(device, config, plan, clock=clock).run().stats
    assert st_.missed_deadlines == 0 and st_.sent == plan.time_s.size


def test_a_slow_cycle_of_our_own_work_is_told_from_the_devices() -> None:
    """A status callback (our side of the cycle) that takes 1.7 periods once: the next sample
    goes late, and the log and the counts put it on our work, not on the device."""
    _, config, plan = make()
    clock = ManualClock(spins=True)
    calls = []

    def slow_status(_status) -> None:
        calls.append(1)
        if len(calls) == 3:
            clock.advance(1.7 * PERIOD_S)

    out = io.StringIO()
    log = StreamLog(out, plan.channels, plan.units, plan.rate_hz)
    device = LoopbackDevice(config)
    streamer = Streamer(device, config, plan, clock=clock, log=log, on_status=slow_status)
    st_ = streamer.run().stats
    assert st_.missed_after_work == 1 and st_.missed_after_own_work == 1
    slow = [line for line in out.getvalue().splitlines() if "slow cycle:" in line]
    assert len(slow) == 1 and "our own work 17.0" in slow[0]


class OversleepingClock(ManualClock):
    """A fake clock whose sleep number `late_sleep` returns `extra_s` late."""

    def __init__(self, late_sleep: int, extra_s: float) -> None:
        super().__init__()
        self.late_sleep, self.extra_s = late_sleep, extra_s

    def sleep(self, duration_s: float) -> None:
        extra = self.extra_s if self.sleeps == self.late_sleep else 0.0
        super().sleep(duration_s + extra)


def test_a_sleep_that_returns_late_is_logged_as_a_late_wake() -> None:
    _, config, plan = make()
    clock = OversleepingClock(late_sleep=50, extra_s=0.009)  # 9 ms late: past the 2 ms spin
    out = io.StringIO()
    log = StreamLog(out, plan.channels, plan.units, plan.rate_hz)
    result = Streamer(LoopbackDevice(config), config, plan, clock=clock, log=log).run()
    st_ = result.stats
    assert st_.missed_deadlines == 1 and st_.late == 1
    assert st_.missed_in_stalls == 0 and st_.missed_after_work == 0 and st_.stalls == 0
    events = [line for line in out.getvalue().splitlines() if "late wake:" in line]
    assert len(events) == 1 and "returned 9.00 ms late" in events[0]


def test_jitter_does_not_accumulate_into_drift() -> None:
    _, config, plan = make()
    clock = ManualClock()
    rng = np.random.default_rng(1)
    delays = {k: float(d) for k, d in enumerate(rng.uniform(0, 0.4 * PERIOD_S, 2000))}
    device = SlowDevice(config, clock, delays)
    result = Streamer(device, config, plan, clock=clock).run()
    assert result.stats.late == 0 and result.stats.skipped == 0
    times = np.array(device.send_times[-plan.time_s.size :])
    assert times[-1] - times[0] == pytest.approx(plan.offsets_s[-1], abs=1e-5)


# ----- the safety gate ------------------------------------------------------------------------


def test_gate_refuses_a_path_over_the_device_velocity_limit_and_says_where() -> None:
    with pytest.raises(LimitExceededError) as err:
        make(device_text=DEVICE.replace("velocity: 200", "velocity: 40"))
    msg = str(err.value)
    assert "pan velocity +43.2" in msg and "device limit 40 deg/s" in msg and "t=2.95" in msg
    assert "nothing was moved" in msg


def test_gate_refuses_a_path_over_its_own_limits_between_samples() -> None:
    tight = PATH.replace("velocity: 60", "velocity: 30")
    with pytest.raises(LimitExceededError, match="pan velocity .* path limit 30"):
        make(tight)


def test_gate_refuses_positions_outside_the_device_range() -> None:
    wide = PATH.replace("position: [-30, 30]", "position: [-60, 60]").replace(
        "tilt: 10}", "tilt: 50}"
    )
    wide = wide.replace("velocity: 30", "velocity: 300").replace(
        "acceleration: 80", "acceleration: 800"
    )
    with pytest.raises(LimitExceededError, match=r"tilt position \+.* device limit \[-45, 45\]"):
        make(wide)


def test_gate_refuses_a_path_that_starts_in_motion() -> None:
    natural = PATH.replace("ends: clamped", "ends: natural")
    # a velocity step from rest: refused whatever the rate
    with pytest.raises(LimitExceededError, match="pan velocity step .* path limit is 120"):
        make(natural)


def test_a_refused_path_never_opens_the_device() -> None:
    _, config, _ = make()
    device = LoopbackDevice(config)
    with pytest.raises(LimitExceededError):
        make(PATH.replace("velocity: 60", "velocity: 1"))
    assert not device.is_open and device.sent == []


# ----- approach -------------------------------------------------------------------------------


def test_approach_moves_from_where_the_machine_is_within_reduced_limits() -> None:
    _, config, plan = make(start={"pan": 60.0, "tilt": -20.0})
    clock = ManualClock()
    device = LoopbackDevice(config)
    log_path = None
    result = Streamer(device, config, plan, clock=clock).run()
    sent = np.array(device.sent)
    n_approach = len(sent) - plan.time_s.size
    assert n_approach > 10 and result.path_samples_sent == plan.time_s.size
    approach = np.vstack([[60.0, -20.0], sent[:n_approach]])
    np.testing.assert_allclose(approach[-1], plan.positions[0], atol=1e-9)
    v, a = fd(approach, PERIOD_S)
    # speed_fraction 0.5 of the combined limits: pan 60 deg/s, 120 deg/s^2; tilt 30, 80
    assert np.all(np.abs(v) <= 0.5 * np.array([60, 30]) * (1 + 1e-6))
    assert np.all(np.abs(a) <= 0.5 * np.array([120, 80]) * (1 + 1e-6) + 1e-9)
    assert log_path is None


def test_approach_refuses_a_machine_outside_its_limits() -> None:
    _, config, plan = make(start={"pan": 120.0})
    device = LoopbackDevice(config)
    with pytest.raises(LimitExceededError, match="pan is at 120 deg, outside its path limits"):
        Streamer(device, config, plan, clock=ManualClock()).run()
    assert device.sent == [] and device.stopped_with is StopMode.TORQUE_OFF


def test_approach_times_out_when_the_machine_does_not_get_there() -> None:
    _, config, plan = make(start={"pan": 10.0}, lag_samples=1000)
    config = dataclasses.replace(config, following_error=None)
    device = LoopbackDevice(config)
    with pytest.raises(DeviceError, match="approach: pan did not reach 0 deg within 1 s"):
        Streamer(device, config, plan, clock=ManualClock()).run()


def test_unit_trapezoid_respects_its_limits() -> None:
    for v_max, a_max in [(0.5, 0.2), (10.0, 1.0), (0.01, 100.0)]:
        s = unit_trapezoid(v_max, a_max, 200.0)
        v, a = fd(np.vstack([[0.0], s[:, None], [1.0]]), 1 / 200.0)
        assert s[0] == 0 and s[-1] == 1 and np.all(np.diff(s) >= 0)
        assert np.abs(v).max() <= v_max * (1 + 1e-9)
        assert np.abs(a).max() <= a_max * (1 + 1e-9)


# ----- stops ----------------------------------------------------------------------------------


def test_ctrl_c_decelerates_to_rest_within_the_acceleration_limits(tmp_path) -> None:
    _, config, plan = make()
    clock = ManualClock()
    device = LoopbackDevice(config)
    log = StreamLog(tmp_path / "run.csv", plan.channels, plan.units, plan.rate_hz, "loopback")
    streamer = Streamer(device, config, plan, clock=clock, log=log)
    clock.call_at(0.8, streamer.request_stop)  # mid-move: pan is going at ~40 deg/s
    result = streamer.run()
    assert result.outcome == "interrupted"
    assert 0 < result.path_samples_sent < plan.time_s.size
    sent = np.array(device.sent)
    v, a = fd(sent, PERIOD_S)
    assert np.abs(v[result.path_samples_sent - 2]).max() > 10  # it was moving when stopped
    assert np.all(np.abs(a[:, 0]) <= 120 * (1 + 1e-6)) and np.all(np.abs(a[:, 1]) <= 80 * 1.000001)
    np.testing.assert_allclose(v[-1], 0.0, atol=1e-9)  # at rest, not frozen mid-move
    assert len(sent) > result.path_samples_sent + 5  # a real deceleration, not a freeze
    assert device.stopped_with is StopMode.HOLD
    data = read_log(tmp_path / "run.csv")
    assert data.end == "interrupted"
    assert any("stop requested" in e for e in data.events)
    np.testing.assert_allclose(data.commanded[2], sent)


def test_plan_stop_from_speed_reaches_rest_at_the_limit() -> None:
    from motionpath.checks.device_limits import AxisLimits

    lims = [AxisLimits("a", "deg", (-100, 100), 50, 100), AxisLimits("b", "deg", None, 50, None)]
    rows = plan_stop(np.array([0.0, 5.0]), np.array([40.0, 10.0]), lims, 100.0)
    seq = np.vstack([[-0.4, 4.9], [0.0, 5.0], rows])
    v, a = fd(seq, 0.01)
    assert np.abs(a[:, 0]).max() <= 100 * (1 + 1e-9)
    assert rows[-1, 0] == pytest.approx(40**2 / (2 * 100), abs=0.5)
    assert np.all(rows[:, 1] == 5.0)  # no acceleration limit: stops at once


def test_device_fault_stops_at_once_with_the_configured_state_and_logs_it(tmp_path) -> None:
    _, config, plan = make(fail_after_sends=50, fail_kind="hardware")
    device = LoopbackDevice(config)
    log = StreamLog(tmp_path / "f.csv", plan.channels, plan.units, plan.rate_hz, "loopback")
    with pytest.raises(DeviceError, match="hardware error"):
        Streamer(device, config, plan, clock=ManualClock(), log=log).run()
    assert len(device.sent) == 50
    assert device.stopped_with is StopMode.TORQUE_OFF and not device.is_open
    data = read_log(tmp_path / "f.csv")
    assert data.end.startswith("fault: loopback: hardware error")
    np.testing.assert_allclose(data.commanded[2], np.array(device.sent))


def test_transient_errors_are_tolerated_until_too_many_in_a_row() -> None:
    _, config, plan = make(fail_after_sends=30, fail_kind="timeout")
    device = LoopbackDevice(config)
    streamer = Streamer(device, config, plan, clock=ManualClock())
    with pytest.raises(DeviceError, match="3 device transactions failed in a row") as err:
        streamer.run()
    assert isinstance(err.value.__cause__, TimeoutError)
    assert streamer.stats.comm_errors == 3 and len(device.sent) == 30


def test_following_error_trips_the_stream() -> None:
    _, config, plan = make(lag_samples=40)
    device = LoopbackDevice(config)
    no_approach = dataclasses.replace(config.approach, enabled=False)
    config = dataclasses.replace(config, approach=no_approach)
    with pytest.raises(DeviceError, match="following error on pan"):
        Streamer(device, config, plan, clock=ManualClock()).run()
    assert device.stopped_with is StopMode.TORQUE_OFF
    assert 0 < len(device.sent) < plan.time_s.size


def test_one_following_error_in_the_log_the_summary_and_the_trip(tmp_path) -> None:
    """The log's `err` rows are measured minus the goal commanded one cycle before each read,
    and the summary's per-channel maxima are theirs, each in its channel's unit."""
    _, config, plan = make()  # the loopback is where it was sent: the error is one cycle's move
    device = LoopbackDevice(config)
    log = StreamLog(tmp_path / "l.csv", plan.channels, plan.units, plan.rate_hz, "loop")
    result = Streamer(device, config, plan, clock=ManualClock(), log=log).run()
    data = read_log(tmp_path / "l.csv")
    err_t, _, err = data.errors
    assert len(err_t) > 100
    # each err row follows its meas row; the goal one cycle before is the command two rows up
    rows = np.flatnonzero(data.kind == "err")
    assert np.all(data.kind[rows - 1] == "meas") and np.all(data.kind[rows - 2] == "cmd")
    before = rows - 3
    while np.any(data.kind[before] != "cmd"):  # past any other meas/err rows
        before = np.where(data.kind[before] != "cmd", before - 1, before)
    # (the first read is against where the approach left the machine, the path's start)
    np.testing.assert_allclose(err[0], data.values[rows[0] - 1] - plan.positions[0], atol=1e-8)
    np.testing.assert_allclose(
        err[1:], data.values[rows[1:] - 1] - data.values[before[1:]], atol=1e-8
    )
    top = result.stats.following_max
    assert top["pan"] == pytest.approx(np.abs(err[:, 0]).max(), rel=1e-8) and top["pan"] > 0
    text = result.stats.following_text({"pan": "deg", "tilt": "deg"})
    assert text.startswith(f"max following error pan {top['pan']:.4g} deg, tilt ")


def test_log_holds_every_command_and_measurement(tmp_path) -> None:
    _, config, plan = make(start={"pan": 5.0})
    config = dataclasses.replace(config, feedback_every=3)
    device = LoopbackDevice(config)
    log = StreamLog(
        tmp_path / "l.csv", plan.channels, plan.units, plan.rate_hz, "loop", meta={"path": "p"}
    )
    streamer = Streamer(device, config, plan, clock=ManualClock(), log=log)
    result = streamer.run()
    data = read_log(tmp_path / "l.csv")
    assert data.complete and data.end == "completed"
    assert data.channels == ("pan", "tilt") and data.units == ("deg", "deg")
    assert data.meta["rate_hz"] == "100" and data.meta["path"] == "p"
    t_cmd, s_cmd, v_cmd = data.commanded
    assert len(t_cmd) == result.stats.sent == len(device.sent)
    assert len(data.measured[0]) == result.stats.reads
    np.testing.assert_allclose(v_cmd, np.array(device.sent), rtol=1e-9, atol=1e-9)
    assert list(s_cmd[s_cmd >= 0]) == list(range(plan.time_s.size))
    assert np.all(np.diff(data.time_s) >= 0)
    assert "approach done" in " ".join(data.events)


def test_log_cut_short_by_a_crash_is_still_readable(tmp_path) -> None:
    f = tmp_path / "cut.csv"
    log = StreamLog(f, ("pan",), ("deg",), 100.0, "x")
    log.command(0.0, 0, np.array([1.5]))
    log.command(0.01, 1, np.array([1.6]))
    text = f.read_text()  # flushed as it goes: the rows are on disk before close
    assert text.count(",cmd,") == 2
    f.write_text(text + "0.02,cm")
    data = read_log(f)
    assert not data.complete and data.values.shape == (2, 1)


def test_dry_run_through_the_cli(tmp_path) -> None:
    from motionpath_cli.main import main

    path = tmp_path / "p.yaml"
    dev = tmp_path / "d.yaml"
    path.write_text(PATH)
    dev.write_text(DEVICE.replace("driver: loopback", "driver: dynamixel\nport: /dev/nonexistent"))
    out = tmp_path / "dry.csv"
    assert main(["stream", str(path), "--device", str(dev), "--dry-run", "--log", str(out)]) == 0
    data = read_log(out)
    assert data.end == "completed" and len(data.commanded[0]) >= 301
    fast = tmp_path / "fast.yaml"
    fast.write_text(PATH.replace("velocity: 60", "velocity: 1"))
    assert main(["stream", str(fast), "--device", str(dev), "--dry-run"]) == 1


# ----- property: nothing outside the limits is ever sent -----------------------------------------

POS_LIMITS = np.array([[-90.0, 90.0], [-30.0, 30.0]])
VEL_LIMITS = np.array([60.0, 30.0])
ACC_LIMITS = np.array([120.0, 80.0])


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    first=st.tuples(st.floats(-80, 80), st.floats(-25, 25)),
    steps=st.lists(st.tuples(st.floats(-1.3, 1.3), st.floats(-1.3, 1.3)), min_size=1, max_size=3),
    gaps=st.lists(st.floats(0.5, 3.0), min_size=3, max_size=3),
    start=st.tuples(st.floats(-90, 90), st.floats(-30, 30)),
    stop_at=st.one_of(st.none(), st.floats(0.0, 8.0)),
    ends=st.sampled_from(["clamped", "clamped", "clamped", "natural"]),
)
@pytest.mark.slow  # over half a second: the slow run
def test_no_sample_outside_the_limits_is_ever_sent(first, steps, gaps, start, stop_at, ends):
    # steps are in units of a move that averages about half the velocity limit over its gap
    keys = [(0.0, *first)]
    for (dp, dq), gap in zip(steps, gaps, strict=False):
        t, p, q = keys[-1]
        keys.append((t + gap, p + dp * 35 * gap, q + dq * 18 * gap))
    kfs = "\n".join(f"  - {{t: {t:.6f}, pan: {p:.6f}, tilt: {q:.6f}}}" for t, p, q in keys)
    text = PATH.split("keyframes:")[0].replace("ends: clamped", f"ends: {ends}")
    text += "keyframes:\n" + kfs + "\n"
    try:
        _, config, plan = make(text, start={"pan": start[0], "tilt": start[1]})
    except LimitExceededError:
        return  # refused before anything could move
    # a clock read costs 50 us of fake time: the pacer's 2 ms spin before each deadline takes 40
    # turns, not 2000 (what this test checks is the values sent, not how closely it wakes up)
    clock = ManualClock(tick_s=5e-5)
    device = LoopbackDevice(config)
    streamer = Streamer(device, config, plan, clock=clock)
    if stop_at is not None:
        clock.call_at(stop_at, streamer.request_stop)
    gc.freeze()  # the stream collects garbage once: over what this example made, not the session
    streamer.run()
    sent = np.vstack([start, *device.sent])
    assert np.all(sent >= POS_LIMITS[:, 0] - 1e-9) and np.all(sent <= POS_LIMITS[:, 1] + 1e-9)
    v, a = fd(sent, PERIOD_S)
    assert np.all(np.abs(v) <= VEL_LIMITS * (1 + 1e-6) + 1e-9)
    assert np.all(np.abs(a) <= ACC_LIMITS * (1 + 1e-6) + 1e-6)


def _documented_streams() -> list[tuple[str, str]]:
    """(path, device) of each `motionpath stream PATH --device DEVICE` a device file shows."""
    import re

    from tests.helpers import DEVICES, REPO

    pairs = []
    for dev in sorted(DEVICES.glob("*.yaml")):
        text = dev.read_text()
        for m in re.finditer(r"motionpath stream (\S+\.yaml) --device (\S+\.yaml)", text):
            pairs.append((str(REPO / m[1]), str(REPO / m[2])))
    return pairs


@pytest.mark.parametrize(("path", "device"), _documented_streams())
def test_documented_example_streams_dry_run(path, device) -> None:
    from motionpath_cli.main import main

    assert main(["stream", path, "--device", device, "--dry-run", "-q"]) == 0


def test_pipelined_reads_never_delay_the_sends() -> None:
    _, config, plan = make()
    clock = ManualClock(spins=True)
    # replies take 1.5 periods: every other due read is left out, no send is late
    device = PipelinedDevice(config, clock, reply_s=1.5 * PERIOD_S, lost={5})
    log_rows = []
    streamer = Streamer(device, config, plan, clock=clock)
    streamer._log_meas = lambda meas, sample: log_rows.append((clock.time_s, sample, meas))
    result = streamer.run()
    st = result.stats
    assert result.outcome == "completed" and st.late == 0 and st.skipped == 0
    assert max(st.lateness_s) < 1e-4
    assert st.reads_left_out > 0 and st.comm_errors == 1  # the lost reply timed out
    path_reads = [r for r in log_rows if r[1] >= 0]
    # about one read per two cycles; each logged with the sample sent right before its request
    assert len(path_reads) >= plan.time_s.size // 2 - 20
    for _, sample, meas in path_reads:
        assert np.allclose(meas, plan.positions[sample], atol=1e-9)
    assert np.all(np.diff([r[1] for r in path_reads]) >= 2)  # one read out at a time


def test_pipelined_reads_still_trip_on_a_following_error() -> None:
    _, config, plan = make()
    clock = ManualClock()

    class StuckPan(PipelinedDevice):
        def poll_positions(self):
            meas = super().poll_positions()
            return None if meas is None else np.array([0.0, meas[1]])  # pan never moves

    streamer = Streamer(StuckPan(config, clock, reply_s=0.5 * PERIOD_S), config, plan, clock=clock)
    with pytest.raises(DeviceError, match="following error on pan"):
        streamer.run()


def test_the_garbage_collector_is_off_while_streaming_and_back_on_after() -> None:
    import gc

    _, config, plan = make()
    clock = ManualClock()
    seen = []
    streamer = Streamer(LoopbackDevice(config), config, plan, clock=clock)
    clock.call_at(1.0, lambda: seen.append(gc.isenabled()))
    assert gc.isenabled()
    streamer.run()
    assert seen == [False] and gc.isenabled() and gc.get_freeze_count() == 0
