"""A stream says "completed" only when the move was the one planned, on the fake clock:
no approach means the machine must already be at the first sample; every axis must reach the
last one; too many skipped samples or failed reads end as a fault; a log that cannot be written
stops the machine decelerated, keeping what was written."""

from __future__ import annotations

import dataclasses
import io

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from motionpath.devices.drivers.loopback import LoopbackDevice
from motionpath.devices.log import StreamLog
from motionpath.devices.pacing import ManualClock
from motionpath.devices.streamer import Streamer
from motionpath.errors import DeviceError, LimitExceededError
from motionpath.model.device import Approach, StopMode
from tests.test_streamer import PERIOD_S, StallingDevice, make


def test_without_an_approach_the_machine_must_be_at_the_first_sample():
    path, config, plan = make(start={"pan": 30.0, "tilt": 0.0})
    config = dataclasses.replace(config, approach=Approach(enabled=False, tolerance=0.5))
    device = LoopbackDevice(config)
    with pytest.raises(LimitExceededError, match="approach is off but pan is at 30 deg"):
        Streamer(device, config, plan, clock=ManualClock()).run()
    assert device.sent == []  # not one sample: the first would have been a 30 degree jump

    path, config, plan = make(start={"pan": 0.2, "tilt": 0.0})
    config = dataclasses.replace(config, approach=Approach(enabled=False, tolerance=0.5))
    result = Streamer(LoopbackDevice(config), config, plan, clock=ManualClock()).run()
    assert result.outcome == "completed"


class ShortOfTheEnd(LoopbackDevice):
    """Never gets past `stuck_at` (C,), e.g. 2 degrees short of the end (a tripped watchdog)."""

    stuck_at = np.array([np.inf, np.inf])

    def read_positions(self):
        return np.minimum(super().read_positions(), self.stuck_at)


def test_completed_only_when_every_axis_reached_the_last_sample():
    path, config, plan = make()
    config = dataclasses.replace(config, following_error=None)
    device = ShortOfTheEnd(config)
    device.stuck_at = np.array([plan.positions[-1, 0] - 2.0, np.inf])
    with pytest.raises(DeviceError, match="pan did not reach the last sample"):
        Streamer(device, config, plan, clock=ManualClock()).run()
    assert device.stopped_with == StopMode(config.on_fault)


def test_too_many_skipped_samples_end_as_a_fault():
    path, config, plan = make()
    config = dataclasses.replace(config, max_missed_fraction=0.05)
    clock = ManualClock()
    n = plan.time_s.size
    # one stall of 10% of the path's duration, a third of the way in
    stalls = {len(plan.time_s) // 3 + 30: 0.1 * n * PERIOD_S}
    device = StallingDevice(config, clock, {}, stalls)
    with pytest.raises(DeviceError, match=r"deadlines were missed .* max_missed_fraction 0.05"):
        Streamer(device, config, plan, clock=clock).run()

    config = dataclasses.replace(config, max_missed_fraction=0.5)  # allowed: completes, counted
    clock = ManualClock()
    device = StallingDevice(config, clock, {}, stalls)
    result = Streamer(device, config, plan, clock=clock).run()
    assert result.outcome == "completed" and result.stats.skipped >= 0.09 * n


class FullDisk(io.StringIO):
    """A log target that takes `room` characters, then fails like a full disk."""

    def __init__(self, room: int) -> None:
        super().__init__()
        self.room = room

    def write(self, text: str) -> int:
        if self.tell() + len(text) > self.room:
            raise OSError(28, "No space left on device")
        return super().write(text)


def test_a_failing_log_stops_decelerated_and_keeps_what_was_written():
    path, config, plan = make()
    target = FullDisk(room=6000)
    log = StreamLog(target, plan.channels, plan.units, plan.rate_hz, device="loopback")
    device = LoopbackDevice(config)
    result = Streamer(device, config, plan, clock=ManualClock(), log=log).run()
    assert result.outcome == "interrupted"
    assert "the log could not be written" in result.reason and "No space left" in result.reason
    assert device.stopped_with == StopMode(config.on_end)  # a controlled stop, not a fault
    written = target.getvalue()
    assert 5000 < len(written) <= 6000 and "# end:" not in written
    # it came to rest within the limits: the last commands repeat the last position
    sent = np.array(device.sent)
    assert np.allclose(sent[-1], sent[-2], atol=1e-6)
    assert len(sent) < plan.time_s.size


FRAME_DEVICE = """\
driver: loopback
rate: 50
approach: {speed_fraction: 0.5, tolerance: 0.01, timeout_s: 2}
axes:
  slide: {axis: 1, unit: mm}
  pan: {axis: 2, unit: deg}
  tilt: {axis: 3, unit: deg}
"""


def test_frame_moves_keep_the_limits_from_where_the_machine_is():
    """--from-frame 20 starts from wherever the machine is (0 here): that move, and every move
    between frames, goes at most at the approach fraction of the limits, never as one step."""
    from motionpath.devices.frames import FrameRunner, plan_frames
    from motionpath.io.devicefile import parse_device_file
    from motionpath.io.pathfile import load_path
    from tests.helpers import CONFIGS

    path = load_path(CONFIGS / "stop-motion-head.yaml")
    config = parse_device_file(FRAME_DEVICE, "frames.yaml")
    plan = plan_frames(path, config)
    device = LoopbackDevice(config)
    result = FrameRunner(device, config, plan, from_frame=20, clock=ManualClock()).run()
    assert result.outcome == "completed" and result.frames_shot == plan.frame.size - 20
    sent = np.array(device.sent)
    assert np.allclose(sent[-1], plan.positions[-1])
    step = np.abs(np.diff(np.vstack([np.zeros(3), sent]), axis=0)) * config.rate_hz
    for c, lim in enumerate(plan.limits):
        assert step[:, c].max() <= 0.5 * lim.velocity * (1 + 1e-9), lim.channel
    assert len(sent) > 50  # frame 20 is 100+ mm and 40 deg away: a move, not a jump


def test_device_ranges_known_before_opening_are_device_limits(tmp_path):
    """A Maestro's pulse range bounds where its servos can go: a path beyond it is refused
    before anything opens, as a device limit, by check --device and by the (dry) stream."""
    from tests.helpers import CONFIGS, DEVICES, main_cli

    device = tmp_path / "maestro.yaml"
    device.write_text(
        (DEVICES / "sim-maestro-head.yaml").read_text()
        .replace("pulse_range_us: [992, 2000]", "pulse_range_us: [1400, 1600]")
    )  # fmt: skip
    path = CONFIGS / "pan-tilt-head.yaml"
    status, out, _ = main_cli("check", path, "--device", device)
    assert status == 1
    sentence = next(line.strip() for line in out.splitlines() if "exceeds" in line or
                    "is outside" in line)  # fmt: skip
    assert sentence.startswith("pan position") and "the device limit [-18, 18] deg" in sentence
    status, _, err = main_cli("stream", path, "--device", device, "--dry-run")
    assert status == 1 and sentence in err


def test_a_device_that_moves_when_opened_is_checked_before_opening(tmp_path):
    """The Maestro switches servos on at `settings.start`: it must be inside the limits."""
    from tests.helpers import CONFIGS, DEVICES, main_cli

    device = tmp_path / "maestro.yaml"
    device.write_text(
        (DEVICES / "sim-maestro-head.yaml").read_text()
        .replace("start: {pan: 0, tilt: 0}", "start: {pan: 80, tilt: 0}")
    )  # fmt: skip
    status, _, err = main_cli("stream", CONFIGS / "pan-tilt-head.yaml", "--device", device,
                              "--dry-run")  # fmt: skip
    assert status == 0, err  # 80 deg is inside the device's [-88, 88]
    device.write_text(device.read_text().replace("start: {pan: 80,", "start: {pan: 89,"))
    status, _, err = main_cli("stream", CONFIGS / "pan-tilt-head.yaml", "--device", device,
                              "--dry-run")  # fmt: skip
    assert status == 1
    assert (
        "pan: opening the device drives it to 89 deg (settings.start), outside its device "
        "limits [-88, 88] deg; nothing was moved" in err
    )


@pytest.mark.parametrize("text", ['"false"', "false", "0", '"0"'])
def test_freed_allow_remote_false_in_any_spelling_stays_on_loopback(text):
    """`bool("false")` is True: a quoted false once turned remote sending on. Booleans are read
    strictly; a remote address is refused unless allow_remote is really true."""
    from motionpath.devices.registry import create_device
    from motionpath.errors import MotionPathError
    from motionpath.io.devicefile import parse_device_file

    text = text.replace('"0"', "'0'")
    config = parse_device_file(
        "driver: freed\nport: 192.0.2.10:40000\n"
        f"settings: {{allow_remote: {text}}}\naxes: {{pan: {{axis: pan, unit: deg}}}}\n",
        "f.yaml",
    )
    try:
        device = create_device(config)
    except MotionPathError as exc:  # a quoted '0' is no boolean: refused with its line
        assert "true or false" in str(exc)
        return
    assert device.allow_remote is False


def test_the_url_query_false_is_false():
    from motionpath.devices.registry import create_device
    from motionpath.io.devicefile import parse_device_file

    config = parse_device_file(
        "driver: freed://127.0.0.1:40000?allow_remote=false\naxes: {pan: {axis: pan}}\n", "u.yaml"
    )
    assert create_device(config).allow_remote is False


def test_a_servo_range_is_a_device_limit_before_anything_opens(tmp_path):
    """A Dynamixel in position mode reaches 0..4095 ticks (+-180 deg about its zero): a path
    beyond it is refused by the pre-flight as a device limit, not found mid-stream."""
    from tests.helpers import DEVICES, main_cli

    path = tmp_path / "wide.yaml"
    path.write_text(
        "name: wide\nchannels: {pan: {unit: deg}, tilt: {unit: deg}}\n"
        "keyframes:\n  - {t: 0, pan: 0, tilt: 0}\n  - {t: 4, pan: 200, tilt: 0}\n"
        "  - {t: 8, pan: 0, tilt: 0}\n"
    )
    device = tmp_path / "dev.yaml"
    device.write_text(
        (DEVICES / "sim-pan-tilt.yaml").read_text()
        .replace("operating_mode: extended_position", "operating_mode: position")
        .replace("limits: {position: [-170, 170], ", "limits: {")  # the servo's range alone
    )  # fmt: skip
    status, out, _ = main_cli("check", path, "--device", device)
    assert status == 1 and "pan position +200 deg is outside the device limit" in out


def _goals_in_force(device) -> tuple[np.ndarray, np.ndarray]:
    """The goal the device holds at each period slot (the last one it received), (S, C), and
    the slot numbers in which it received one."""
    sent = np.array(device.sent)
    slots = np.floor((np.array(device.send_times) - device.send_times[0]) / PERIOD_S + 0.25)
    held = sent[np.searchsorted(slots, np.arange(slots[-1] + 1), side="right") - 1]
    return held, slots.astype(int)


@settings(max_examples=8, deadline=None)
# a stall during the first ramp's slow start (the held goal is between samples 102 and 103)
@example(stalls=[(102, 3.0), (120, 3.0)])
@given(
    stalls=st.lists(
        st.tuples(st.integers(80, 480), st.floats(2.5, 40.0)),
        min_size=1,
        max_size=3,
        unique_by=lambda s: s[0] // 40,
    )
)
def test_after_any_stall_the_goals_sent_keep_the_limits(stalls):
    """Stalls of 2.5 to 40 periods injected through the clock: the path is held and rejoined,
    and the goals in force at every period, outside the stalls themselves, keep every velocity
    and acceleration limit as finite differences (what the device is asked to do)."""
    _, config, plan = make()
    config = dataclasses.replace(config, max_missed_fraction=0.5)
    clock = ManualClock()
    device = StallingDevice(config, clock, {}, {k: n * PERIOD_S for k, n in stalls})
    result = Streamer(device, config, plan, clock=clock).run()
    assert result.outcome == "completed"
    assert result.stats.rejoins >= 1 or result.stats.skipped <= 1  # (a stall at the very end)
    held, slots = _goals_in_force(device)
    # a slot without a send is a stall (the machine held its goal): the finite differences
    # that reach into one are the stall's own, which nothing sent can undo
    quiet = np.setdiff1d(np.arange(held.shape[0]), slots)
    for nu, kind in ((1, "velocity"), (2, "acceleration")):
        d = np.abs(np.diff(held, nu, axis=0)) / PERIOD_S**nu  # row i spans slots i..i+nu
        spans_stall = np.zeros(d.shape[0], bool)
        for q in quiet:
            spans_stall[max(0, q - nu) : q] = True  # differences ending in a quiet slot
        for c, lim in enumerate(plan.limits):
            bound = getattr(lim, kind)
            if bound is not None:
                worst = d[~spans_stall, c].max()
                assert worst <= bound * (1 + 1e-9), (kind, lim.channel, worst, bound)


def test_the_log_is_in_time_order_with_the_devices_own_events_while_opening():
    """A driver's events while it opens (UR's "connected") come before "device open", and
    every event's time is at least the one before it."""
    _, config, plan = make()
    clock = ManualClock()

    class Reporting(LoopbackDevice):
        def prepare_stream(self, rate_hz, event):
            self.say = event

        def open(self):
            clock.advance(0.15)  # connecting takes a while
            self.say("loopback: connected")
            super().open()

    out = io.StringIO()
    log = StreamLog(out, plan.channels, plan.units, plan.rate_hz)
    assert Streamer(Reporting(config), config, plan, clock=clock, log=log).run().outcome == (
        "completed"
    )
    events = [line for line in out.getvalue().splitlines() if line.startswith("# event:")]
    assert "connected" in events[0] and "device open" in events[1]
    times = [float(e.split("t=")[1].split()[0]) for e in events]
    assert times == sorted(times) and times[1] >= 0.15
