"""Rigs end to end on the simulators (issue 20): the example rigs of configs/rigs/ streamed with
the README's one command, a fault injected into any one device stopping the whole rig with a
complete log, Ctrl-C decelerating every device, the receive skew measured, and stop motion
across a DFMoco head and a GRBL slider.
"""

from __future__ import annotations

import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest

from motionpath.devices.log import read_log
from motionpath.devices.rigskew import read_stamps, receipt_skew
from tests.helpers import CLI, CONFIGS, REPO, run_cli, wait_until

pytestmark = [pytest.mark.slow, pytest.mark.timeout(180)]

RIGS = CONFIGS / "rigs"
SLIDER_RIG = ("configs/slider-head-focus.yaml", "configs/rigs/slider-head-focus.yaml")
UR_RIG = ("configs/ur-focus.yaml", "configs/rigs/ur-focus.yaml")

try:
    import rtde_control  # noqa: F401

    HAVE_RTDE = True
except ImportError:  # pragma: no cover - the wheel is Linux x86_64 only
    HAVE_RTDE = False
needs_rtde = pytest.mark.skipif(not HAVE_RTDE, reason="ur_rtde is not installed")


def stream(rig: tuple[str, str], log: Path, *extra: str) -> subprocess.CompletedProcess:
    return run_cli("stream", rig[0], "--rig", rig[1], "--log", log, "-q", *extra, timeout=120)


def device_rows(log, channels):
    cols = [log.channels.index(c) for c in channels]
    t, s, v = log.commanded
    mine = np.all(np.isfinite(v[:, cols]), axis=1)
    return t[mine], s[mine], v[mine][:, cols]


def measured(log, channels):
    cols = [log.channels.index(c) for c in channels]
    t, s, v = log.measured
    mine = np.all(np.isfinite(v[:, cols]), axis=1)
    return t[mine], v[mine][:, cols]


@pytest.mark.parametrize(
    "rig, devices",
    [
        (SLIDER_RIG, {"slider": (["slide"], 76), "head": (["pan", "tilt"], 601),
                      "focus": (["focus"], 151)}),
        pytest.param(UR_RIG, {"arm": (["j1", "j2", "j3", "j4", "j5", "j6"], 1501),
                              "lens": (["focus"], 151)}, marks=needs_rtde),
    ],
    ids=["slider-head-focus", "ur-focus"],
)  # fmt: skip
def test_the_example_rigs_stream_end_to_end(tmp_path, rig, devices):
    log_file = tmp_path / "run.csv"
    done = stream(rig, log_file)
    assert done.returncode == 0, done.stderr
    log = read_log(log_file)
    assert log.end == "completed"
    for name, (channels, samples) in devices.items():
        t, s, v = device_rows(log, channels)
        sent = s[s >= 0]
        # in order, first to last; a busy host may skip a few (at most max_missed_fraction 5%)
        assert np.all(np.diff(sent) > 0) and sent[0] == 0 and sent[-1] == samples - 1, name
        assert sent.size >= 0.95 * samples, name
        assert f"{name}: at rest; device left hold" in " | ".join(log.events)
        # every device got to the last sample of the path (its own tolerance)
        _, m = measured(log, channels)
        last = v[s == samples - 1][0]
        assert np.max(np.abs(m[-1] - last)) <= 0.5, name
    # one clock: the devices' first path samples went out within one deadline of each other
    firsts = [device_rows(log, c)[0][device_rows(log, c)[1] == 0][0] for c, _ in devices.values()]
    assert max(firsts) - min(firsts) < 0.005
    assert "every device is at its first sample" in " | ".join(log.events)


FAULTS = [
    # (rig, device, fault spec): every simulator's faults that end a stream
    (SLIDER_RIG, "slider", "alarm=2.5"),
    (SLIDER_RIG, "slider", "jobalarm=0.5"),
    (SLIDER_RIG, "slider", "disconnect=2.5"),
    (SLIDER_RIG, "slider", "jobdisconnect=0.5"),
    (SLIDER_RIG, "head", "overload=2@2.5"),
    (SLIDER_RIG, "head", "vanish=2.5"),
    (SLIDER_RIG, "head", "drop=0.7"),
    (SLIDER_RIG, "head", "crc=0.7"),
    (SLIDER_RIG, "focus", "disconnect=2.5"),
    (SLIDER_RIG, "focus", "dropbytes=0.5"),
    (UR_RIG, "arm", "protective=1.0"),
    (UR_RIG, "arm", "estop=1.0"),
    (UR_RIG, "arm", "drop=1.0"),
    (UR_RIG, "arm", "reset=1.0"),
    (UR_RIG, "arm", "silence=1.0"),
    (UR_RIG, "arm", "program_stopped=1.0"),
    (UR_RIG, "lens", "disconnect=2.0"),
]


@pytest.mark.parametrize(
    "rig, device, spec",
    [pytest.param(*f, marks=needs_rtde) if f[0] is UR_RIG else f for f in FAULTS],
    ids=[f"{f[1]}-{f[2]}" for f in FAULTS],
)
def test_a_fault_on_any_device_stops_the_whole_rig(tmp_path, rig, device, spec):
    log_file = tmp_path / "run.csv"
    done = stream(rig, log_file, "--faults", f"{device}:{spec}")
    assert done.returncode == 1, done.stderr
    # (on a host too busy for a 500 Hz arm, the arm may fault first: the message says so)
    assert f"device {device} faulted first" in done.stderr, done.stderr
    assert "Traceback" not in done.stderr
    log = read_log(log_file)
    assert log.complete and log.end.startswith(f"fault: device {device} faulted first")
    events = " | ".join(log.events)
    assert f"{device}: stopped at once; device left" in events
    names = [item.split("=")[0] for item in log.meta["rig"].split(";")]
    for other in names:
        if other == device:
            continue
        # each other device was brought to rest (or stopped at once if it failed too) and left
        # as its file says, and the log says which
        said = [ev.split(" ", 1)[1] for ev in log.events]
        told = ("device left", "was not open")  # a fault at open: the ones after it never open
        assert any(e.startswith(f"{other}: ") and any(w in e for w in told) for e in said), events


def mid_path(tmp_path: Path, act) -> tuple[int, str, Path]:
    """Stream the slider rig in a subprocess, call act(proc) mid-path (after 900 commands),
    wait for it to end: (exit status, stderr, log file)."""
    log_file = tmp_path / "run.csv"
    argv = [*CLI, "stream", SLIDER_RIG[0], "--rig", SLIDER_RIG[1], "--log", str(log_file), "-q"]
    proc = subprocess.Popen(argv, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    try:
        wait_until(lambda: log_file.exists() and "path start" in log_file.read_text(), 30,
                   message="the path to start")  # fmt: skip
        wait_until(lambda: log_file.read_text().count(",cmd,") > 900, 30)  # mid-path
        act(proc)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, err, log_file


def test_ctrl_c_decelerates_every_device(tmp_path):
    status, err, log_file = mid_path(tmp_path, lambda proc: proc.send_signal(signal.SIGINT))
    assert status == 1, err
    log = read_log(log_file)
    assert log.end == "interrupted"
    events = " | ".join(log.events)
    assert "a stop request: decelerating slider, head, focus to rest within their limits" in events
    for name in ("slider", "head", "focus"):
        assert f"{name}: at rest; device left hold" in events
    # the head's last commands: a stop within its acceleration limits (800, 600 deg/s^2)
    t, s, v = device_rows(log, ["pan", "tilt"])
    tail = v[np.flatnonzero(s >= 0)[-1] :]  # from the last path sample on: the stop
    acc = np.abs(np.diff(tail, 2, axis=0)) * 200.0**2
    assert np.all(acc <= np.array([800, 600]) * 1.01)


def test_a_host_stall_mid_path_ramps_every_device_back_in_together(tmp_path):
    """The rig's process stopped for 40 ms mid-path (SIGSTOP, the simulators run on): every
    device held its goal, all ramp back in together, the move completes, and the head's goals
    from the one it held keep its acceleration limits (800, 600 deg/s^2), no step from rest."""
    import os
    import time

    def stall(proc) -> None:
        os.kill(proc.pid, signal.SIGSTOP)
        time.sleep(0.04)  # the stall (under the head's 100 ms watchdog)
        os.kill(proc.pid, signal.SIGCONT)

    status, err, log_file = mid_path(tmp_path, stall)
    assert status == 0, err
    log = read_log(log_file)
    assert log.end == "completed"
    events = " | ".join(log.events)
    assert "every device held its goal" in events
    assert "rejoin: every device ramps back onto the timeline together" in events
    assert "ramp back onto the path after a stall" in err  # the summary says why samples differ
    t, s, v = device_rows(log, ["pan", "tilt"])
    path = np.flatnonzero(s >= 0)
    t, v = t[path[0] :], v[path[0] :]
    gap = int(np.argmax(np.diff(t)))  # the stall: the longest wait between two goals
    assert np.diff(t)[gap] > 0.03
    # A busy host may also miss a deadline or two later on (under REJOIN_AFTER_S: the row due is
    # sent, the ones missed are skipped, a counted miss, not a stall): the goals are checked from
    # rest on the held goal up to the first such miss, and between misses.
    later = gap + 1 + np.flatnonzero(np.diff(t[gap + 1 :]) > 1.5 / 200.0)
    assert later.size <= 0.05 * (t.size - gap), f"{later.size} missed deadlines after the stall"
    stretches = np.split(np.arange(gap + 1, t.size), later - gap)
    ramp = stretches[0]
    assert ramp.size >= 3, "a second stall right after the first"
    after = np.vstack([v[gap], v[gap], v[gap], v[ramp]])  # at rest on the held goal
    acc = [np.abs(np.diff(after, 2, axis=0))]
    acc += [np.abs(np.diff(v[rows[1:]], 2, axis=0)) for rows in stretches[1:] if rows.size > 3]
    acc = np.vstack(acc) * 200.0**2
    assert np.all(acc.max(axis=0) <= np.array([800, 600]) * 1.01), acc.max(axis=0)


def test_the_skew_between_devices_is_measured_from_the_simulators_stamps(tmp_path):
    """Head (Dynamixel) and focus (Maestro) at 250 Hz: each simulator stamps the receipt of every
    command; the report gives the spread per shared deadline (figures: bench/RESULTS.md)."""
    import struct

    from motionpath.devices.rig import stream_rig
    from motionpath.io.pathfile import load_path
    from motionpath.io.rigfile import parse_rig_file
    from motionpath_simulators.dynamixel import protocol as p
    from motionpath_simulators.dynamixel.capture import read_capture

    text = (RIGS / "slider-head-focus.yaml").read_text()
    rig_file = RIGS / "skew-test.yaml"  # (only parsed: relative device paths as the example's)
    rig = parse_rig_file(text.replace("  slider:\n    file: ../devices/sim-grbl-slider.yaml\n"
                                      "    only: [slide]                   # of that file's axes,"
                                      " only the slide: the head is a device\n", ""),
                         str(rig_file))  # fmt: skip
    assert [m.name for m in rig.members] == ["head", "focus"]
    path = load_path(CONFIGS / "slider-head-focus.yaml")
    import dataclasses

    path = dataclasses.replace(path, channels=path.channels[1:])  # no slide
    # measured, not refused: a busy host may skip deadlines (counted, not matched)
    rig = dataclasses.replace(rig, members=tuple(
        dataclasses.replace(m, config=dataclasses.replace(m.config, rate_hz=250.0,
                                                          max_missed_fraction=0.5))
        for m in rig.members))  # fmt: skip
    cap, stamps = tmp_path / "head.cap", tmp_path / "focus.stamps"
    log_file = tmp_path / "run.csv"
    sim_args = {"head": ["--capture", str(cap)], "focus": ["--stamps", str(stamps)]}
    done = stream_rig(path, rig, log_path=str(log_file), sim_args=sim_args)
    assert done.outcome == "completed"
    head = []
    with open(cap, encoding="utf-8") as f:
        for c in read_capture(f):
            prm = c.packet.params
            if c.direction == "<" and c.packet.inst == p.INST_SYNC_WRITE:
                if struct.unpack_from("<HH", prm) == (116, 4):
                    head.append(c.time_s)
    log = read_log(log_file)
    skew = receipt_skew(log, {"head": np.array(head), "focus": read_stamps(str(stamps))})
    for name, (got, sends) in skew.matched.items():
        # every path command sent was received (a busy host may skip up to half: measured)
        assert sends >= 0.5 * 750 and got == sends, name
    s = skew.summary()
    assert s["deadlines"] >= 0.5 * 750  # the shared deadlines (the last sample aside)
    # a receipt never precedes its send: matched at or after it
    assert np.all(skew.skew_s >= 0)
    print(f"\nskew at 250 Hz (head, focus): p50 {s['p50_ms']:.3f} ms, p99 {s['p99_ms']:.3f} ms, "
          f"max {s['max_ms']:.3f} ms; sends p99 {s['send_p99_ms']:.3f} ms")  # fmt: skip


def test_stop_motion_across_a_dfmoco_head_and_a_grbl_slider(tmp_path):
    shots = tmp_path / "shots.txt"
    log_file = tmp_path / "frames.csv"
    done = run_cli("stream", "configs/stop-motion-head.yaml", "--rig", RIGS / "stop-motion.yaml",
                   "--frames", "--from-frame", "19", "--frame-hook",
                   f"echo {{frame}} >> {shots}", "--log", log_file, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert shots.read_text().split() == [str(k) for k in range(19, 25)]  # once per frame
    log = read_log(log_file)
    assert log.end == "completed"
    events = [e.split(" ", 1)[1] for e in log.events]
    for k in range(19, 25):
        still = events.index(f"frame {k}: every device still (head, slider)")
        assert events[still + 1] == f"frame {k} shot"
    # each frame measured on both devices at its position (the head's own steps, the slider's
    # approach tolerance)
    for channels, tol in ((["pan", "tilt"], 0.01), (["slide"], 0.5)):
        cols = [log.channels.index(c) for c in channels]
        t, s, v = log.measured
        mine = np.all(np.isfinite(v[:, cols]), axis=1)
        tc, sc, vc = device_rows(log, channels)
        for k in range(19, 25):
            target = vc[sc == k][0]
            got = v[mine & (s == k)][:, cols][-1]
            assert np.max(np.abs(got - target)) <= tol, (channels, k)


@pytest.mark.parametrize("device, spec", [("head", "disconnect=2.0"), ("head", "stall=1@1.5"),
                                          ("slider", "alarm=2.0")])  # fmt: skip
def test_a_fault_in_frame_mode_stops_every_device(tmp_path, device, spec):
    log_file = tmp_path / "frames.csv"
    done = run_cli("stream", "configs/stop-motion-head.yaml", "--rig", RIGS / "stop-motion.yaml",
                   "--frames", "--frame-hook", "true", "--faults", f"{device}:{spec}",
                   "--log", log_file, timeout=120)  # fmt: skip
    assert done.returncode == 1, done.stderr
    assert f"device {device} faulted first" in done.stderr and "Traceback" not in done.stderr
    log = read_log(log_file)
    assert log.end.startswith(f"fault: device {device} faulted first")
    events = [e.split(" ", 1)[1] for e in log.events]
    assert f"{device}: stopped at once; device left torque_off" in events  # both files' on_fault
    other = "slider" if device == "head" else "head"
    assert any(e.startswith(f"{other}: its move stopped; device left") for e in events)
    resume = next(e for e in events if e.startswith("fault at frame"))
    assert "resume with --from-frame" in resume


def test_a_few_lost_replies_on_one_device_are_tolerated_and_logged(tmp_path):
    log_file = tmp_path / "run.csv"
    done = stream(SLIDER_RIG, log_file, "--faults", "head:drop=0.03,seed=2")
    assert done.returncode == 0, done.stderr
    log = read_log(log_file)
    assert log.end == "completed"
    lost = [e for e in log.events if "head: communication error 1/" in e]
    assert lost  # retried and counted, the rig went on
    # the head's reads are pipelined in a rig too: a lost reply no longer holds the one loop
    # for the SDK's timeout (it was 3-4 stalls of the whole rig per lost reply)
    stalls = [e for e in log.events if "stall:" in e]
    assert len(stalls) < len(lost), stalls
    assert "head:" in done.stderr and "comm error" in done.stderr


@pytest.mark.parametrize(
    "device, spec",
    [("head", "slow=1:3"), ("head", "split=2"), ("slider", "feedov=3@1.0")],
)
def test_timing_faults_on_one_device_end_the_rig_completed_or_stopped_safely(tmp_path, device,
                                                                            spec):  # fmt: skip
    """Faults that only make a device late (a servo replying 3 ms late, replies split in two,
    a feed override on the slider): the rig either completes, or a device faults and the rig
    stops as for any fault; never a traceback, always a complete log."""
    log_file = tmp_path / "run.csv"
    done = stream(SLIDER_RIG, log_file, "--faults", f"{device}:{spec}")
    assert done.returncode in (0, 1), done.stderr
    assert "Traceback" not in done.stderr
    log = read_log(log_file)
    assert log.complete
    if done.returncode == 0:
        assert log.end == "completed"
    else:
        assert "faulted first" in log.end and "faulted first" in done.stderr
        events = " | ".join(log.events)
        assert "stopped at once; device left" in events
