"""Stream to the simulated Dynamixel bus with 6 servos for 30 s at 500 Hz and 1 kHz.

Reports period error p50/p99/max, missed deadlines, send latency, the time of each feedback
read (a bus round trip through the pty and the simulator), how late the pacer woke, and CPU use
of this process (the streamer; the simulator runs in its own process). Not part of the tests.

    python bench/bench_stream.py [--seconds 30] [--rates 500,1000] [--feedback-every 1,10,0]
"""

from __future__ import annotations

import argparse
import dataclasses
import resource
import time

import numpy as np

from motionpath.curves import build_curves
from motionpath.devices.devicefile import parse_device_file
from motionpath.devices.dynamixel import DynamixelDevice
from motionpath.devices.streamer import Streamer, plan_stream
from motionpath.errors import DeviceError
from motionpath.pathfile import parse_path
from simulators.dynamixel import start_bus

IDS = (1, 2, 3, 4, 5, 6)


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


def run(rate_hz: float, seconds: float, feedback_every: int, spin_ms: float | None) -> dict:
    path = parse_path(path_text(seconds), "bench.yaml")
    with start_bus(ids=IDS) as bus:
        cfg = parse_device_file(device_text(feedback_every, spin_ms), "bench-device.yaml")
        cfg = dataclasses.replace(cfg, port=bus.port)
        plan = plan_stream(path, build_curves(path), cfg, rate_hz)
        streamer = Streamer(DynamixelDevice(cfg), cfg, plan)
        cpu0 = resource.getrusage(resource.RUSAGE_SELF)
        wall0 = time.perf_counter()
        result = streamer.run()
        wall = time.perf_counter() - wall0
        cpu1 = resource.getrusage(resource.RUSAGE_SELF)
    cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
    s = result.stats.summary()
    s.update(rate_hz=rate_hz, wall_s=wall, cpu_percent=100 * cpu / wall, outcome=result.outcome,
             feedback_every=feedback_every)
    return s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--rates", default="500,1000")
    ap.add_argument("--feedback-every", default="1", help="comma list, e.g. 1,10,0 (0: no reads)")
    ap.add_argument("--spin-ms", type=float, default=None, help="pacer spin (default: streamer's)")
    args = ap.parse_args()
    print(
        f"{'rate':>5} {'fb':>3} {'sent':>6} {'missed':>6} {'skip':>5} {'per p50':>8} "
        f"{'per p99':>8} {'per max':>8} {'send p99':>8} {'read p50':>8} {'read p99':>8} "
        f"{'read max':>8} {'wake p99':>8} {'cpu %':>6}  (ms; 6 servos; fb: read every Nth)"
    )
    for rate in (float(r) for r in args.rates.split(",")):
        for every in (int(f) for f in args.feedback_every.split(",")):
            try:
                s = run(rate, args.seconds, every, args.spin_ms)
            except DeviceError as exc:
                print(f"{rate:5.0f} {every:3d} stopped by a fault: {exc}")
                continue
            print(
                f"{rate:5.0f} {every:3d} {s['sent']:6d} {s['missed_deadlines']:6d} "
                f"{s['skipped']:5d} {s['period_error_p50_ms']:8.3f} "
                f"{s['period_error_p99_ms']:8.3f} {s['period_error_max_ms']:8.3f} "
                f"{s['latency_p99_ms']:8.3f} {s['read_p50_ms']:8.3f} {s['read_p99_ms']:8.3f} "
                f"{s['read_max_ms']:8.3f} {s['lateness_p99_ms']:8.3f} {s['cpu_percent']:6.1f}"
                f"  {s['outcome']}"
            )


if __name__ == "__main__":
    main()
