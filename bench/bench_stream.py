"""Stream to the simulated Dynamixel bus with 6 servos for 30 s at 500 Hz and 1 kHz.

Reports period error p50/p99/max, missed deadlines, send latency, the time of each feedback
read (a bus round trip through the pty and the simulator), how late the pacer woke, and CPU use
of this process (the streamer; the simulator runs in its own process). Not part of the tests.

    python bench/bench_stream.py [--seconds 30] [--rates 500,1000] [--feedback-every 1,10,0]
        [--repeat N] [--log-dir DIR | none] [--spin-ms MS]

Each rate starts with a `bare` row: the same pacer on the same deadlines with nothing to send
and no simulator running, what this machine gives any loop. `--realtime none,fifo,mlock,pin,all`
runs the bare pacer and the stream under each set of real-time options in turn (interleaved;
`motionpath.devices.realtime`): fifo = SCHED_FIFO 20, mlock = memory locked, pin = the loop on
the last CPU and the simulator on the others. Missed deadlines by cause:
"stalled", passed while the process was not running (seen by the pacer's spin); "slow", the
cycle before (send, read, log) ran past the deadline, "own" of those the ones where our own work
did (the device's send and read alone would have kept it); the rest woke late otherwise.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from motionpath.devices.drivers.dynamixel import DynamixelDevice
from motionpath.devices.log import StreamLog
from motionpath.devices.pacing import MonotonicClock, Pacer
from motionpath.devices.realtime import FIFO_SPIN_S, realtime, under_fifo
from motionpath.devices.streamer import DEFAULT_SPIN_S, Streamer, gc_paused, plan_stream
from motionpath.errors import DeviceError
from motionpath.io.devicefile import parse_device_file
from motionpath.io.pathfile import parse_path
from motionpath.model.device import Realtime
from motionpath_simulators.dynamixel import start_bus

IDS = (1, 2, 3, 4, 5, 6)
#: the option sets of --realtime
REALTIME_SETS = {
    "none": None,
    "fifo": Realtime(priority=20, lock_memory=False, cpu=None),
    "mlock": Realtime(priority=None, lock_memory=True, cpu=None),
    "pin": Realtime(priority=None, lock_memory=False, cpu=-1),
    "all": Realtime(),
}


def path_text(seconds: float) -> str:
    chans = "\n".join(
        f"  j{i}: {{unit: deg, limits: {{position: [-90, 90], velocity: 90, acceleration: 200}}}}"
        for i in IDS
    )
    n = max(2, int(seconds / 2.5))
    rows = []
    for k in range(n + 1):
        vals = ", ".join(f"j{i}: {20 * np.sin(k + i) if 0 < k < n else 0:.3f}" for i in IDS)
        rows.append(f"  - {{t: {k * seconds / n:.4f}, {vals}}}")
    return (
        "name: bench\ninterpolation: {type: natural, ends: clamped}\nchannels:\n"
        + chans
        + "\nkeyframes:\n"
        + "\n".join(rows)
        + "\n"
    )


def device_text(feedback_every: int, spin_ms: float | None = None) -> str:
    axes = "\n".join(
        f"  j{i}: {{axis: {i}, unit: deg, ticks_per_rev: 4096, zero: 2048}}" for i in IDS
    )
    return (
        "driver: dynamixel\nport: sim\nsettings: {return_delay_us: 0, watchdog_ms: 200}\n"
        f"feedback_every: {feedback_every}\nfollowing_error: 20\napproach: false\n"
        + ("" if spin_ms is None else f"spin_ms: {spin_ms}\n")
        + "axes:\n"
        + axes
        + "\n"
    )


def run(
    rate_hz: float,
    seconds: float,
    feedback_every: int,
    spin_ms: float | None,
    log_dir: str | None,
    options: Realtime | None = None,
) -> dict:
    path = parse_path(path_text(seconds), "bench.yaml")
    with start_bus(ids=IDS) as bus:
        cfg = parse_device_file(device_text(feedback_every, spin_ms), "bench-device.yaml")
        cfg = dataclasses.replace(cfg, port=bus.port)
        plan = plan_stream(path, cfg, rate_hz)
        log = None
        if log_dir is not None:
            log_path = Path(log_dir) / f"bench-{rate_hz:g}-{feedback_every}.csv"
            log = StreamLog(log_path, plan.channels, plan.units, rate_hz, device="bench")
        streamer = Streamer(DynamixelDevice(cfg), cfg, plan, log=log)
        cpu0 = resource.getrusage(resource.RUSAGE_SELF)
        wall0 = time.perf_counter()
        with contextlib.ExitStack() as rt:  # the options take effect once the bus is open
            streamer.after_open = lambda event: rt.enter_context(realtime(options, print))
            result = streamer.run()
        wall = time.perf_counter() - wall0
        cpu1 = resource.getrusage(resource.RUSAGE_SELF)
    cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
    s = result.stats.summary()
    s.update(rate_hz=rate_hz, wall_s=wall, cpu_percent=100 * cpu / wall, outcome=result.outcome,
             feedback_every=feedback_every)
    return s


def bare_loop(
    rate_hz: float, seconds: float, spin_ms: float | None, options: Realtime | None = None
) -> dict:
    """The machine's floor: the same pacer on the same deadlines with nothing to do, no simulator.
    What it misses, any loop on this machine misses."""
    spin_s = DEFAULT_SPIN_S if spin_ms is None else 1e-3 * spin_ms
    pacer = Pacer(MonotonicClock(), spin_s)
    offsets = np.arange(int(seconds * rate_hz) + 1) / rate_hz
    late = skipped = 0
    lateness = []
    with gc_paused(), realtime(options, print):
        if spin_ms is None and under_fifo():  # as the streamer does
            pacer.spin_s = FIFO_SPIN_S
        pacer.restart()
        k = 0
        while k < offsets.size:
            now = pacer.wait_until(float(offsets[k]))
            due = pacer.due_index(offsets, k, now)
            skipped += due - k
            k = due
            lateness.append(now - pacer.t0 - offsets[k])
            late += lateness[-1] > 0.5 / rate_hz
            k += 1
    return {
        "missed": late + skipped,
        "skipped": skipped,
        "wake_p99_ms": 1e3 * float(np.percentile(lateness, 99)),
        "stalls": pacer.stall_count,
        "stall_max_ms": 1e3 * pacer.stall_max_s,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--rates", default="500,1000")
    ap.add_argument("--feedback-every", default="1", help="comma list, e.g. 1,10,0 (0: no reads)")
    ap.add_argument("--repeat", type=int, default=1, help="run each rate's set this many times")
    ap.add_argument("--spin-ms", type=float, default=None, help="pacer spin (default: streamer's)")
    ap.add_argument("--realtime", default="none", help=f"comma list of {', '.join(REALTIME_SETS)}")
    ap.add_argument(
        "--log-dir",
        default=None,
        help="write each stream's log here, as `motionpath stream --log` does "
        "(default: a temporary directory beside this file; 'none': no log)",
    )
    args = ap.parse_args()
    tmp = None
    if args.log_dir is None:
        tmp = tempfile.TemporaryDirectory(dir=Path(__file__).parent, prefix=".bench-logs-")
        args.log_dir = tmp.name
    elif args.log_dir == "none":
        args.log_dir = None
    print(
        f"{'rate':>5} {'fb':>3} {'sent':>6} {'missed':>6} {'skip':>5} {'per p50':>8} "
        f"{'per p99':>8} {'per max':>8} {'send p99':>8} {'read p50':>8} {'read p99':>8} "
        f"{'read max':>8} {'wake p99':>8} {'cpu %':>6} {'stalled':>7} {'slow':>5} {'own':>4} "
        f"{'stalls':>6} {'stall max':>9}  (ms; 6 servos; fb: read every Nth; missed in a stall "
        "/ after a slow cycle / of those, after our own work)"
    )
    rates = [float(r) for r in args.rates.split(",")]
    sets = args.realtime.split(",")
    for rate, name in ((r, n) for r in rates for _ in range(args.repeat) for n in sets):
        options = REALTIME_SETS[name]
        b = bare_loop(rate, args.seconds, args.spin_ms, options)
        print(
            f"{rate:5.0f} {'-':>3} {'bare':>6} {b['missed']:6d} {b['skipped']:5d} "
            f"{'':62} {b['wake_p99_ms']:8.3f} {'':6} {'':7} {'':5} {'':4} {b['stalls']:6d} "
            f"{b['stall_max_ms']:9.2f}  the pacer alone, nothing sent [realtime {name}]",
            flush=True,
        )
        for every in (int(f) for f in args.feedback_every.split(",")):
            try:
                s = run(rate, args.seconds, every, args.spin_ms, args.log_dir, options)
            except DeviceError as exc:
                print(f"{rate:5.0f} {every:3d} stopped by a fault: {exc}")
                continue
            print(
                f"{rate:5.0f} {every:3d} {s['sent']:6d} {s['missed_deadlines']:6d} "
                f"{s['skipped']:5d} {s['period_error_p50_ms']:8.3f} "
                f"{s['period_error_p99_ms']:8.3f} {s['period_error_max_ms']:8.3f} "
                f"{s['latency_p99_ms']:8.3f} {s['read_p50_ms']:8.3f} {s['read_p99_ms']:8.3f} "
                f"{s['read_max_ms']:8.3f} {s['lateness_p99_ms']:8.3f} {s['cpu_percent']:6.1f} "
                f"{s['missed_in_stalls']:7d} {s['missed_after_work']:5d} "
                f"{s['missed_after_own_work']:4d} {s['stalls']:6d} "
                f"{s['stall_max_ms']:9.2f} {s['comm_errors']:3d} errors"
                f"  {s['outcome']} [realtime {name}]",
                flush=True,
            )


if __name__ == "__main__":
    main()
