"""Time alignment of a rig: the skew between devices receiving the same deadline's commands.

    python bench/bench_rig.py --seconds 4 --rates 100 250 500

A rig of three simulated devices on one clock (`motionpath.devices.rig`): a Dynamixel pan/tilt
head and a Maestro focus servo at RATE, and a UR arm at its controller's 500 Hz (its own
rate whatever RATE is: each device samples the same timeline). Each simulator stamps when it
received each motion command (UR and Maestro `--stamps`, Dynamixel `--capture`), on the host's
CLOCK_MONOTONIC; `motionpath.devices.rigskew` matches them to the log's sends and reports, per
deadline the devices share, the spread of the receipts (skew) and of the sends, p50/p99/max.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from motionpath.devices.log import read_log  # noqa: E402
from motionpath.devices.rig import RigFaultError, stream_rig  # noqa: E402
from motionpath.devices.rigskew import read_stamps, receipt_skew  # noqa: E402
from motionpath.io.pathfile import load_path  # noqa: E402
from motionpath.io.rigfile import parse_rig_file  # noqa: E402

PATH = """
name: bench rig
interpolation: {{type: natural, ends: clamped}}
channels:
  j1: {{unit: deg, limits: {{velocity: 60, acceleration: 120}}}}
  j2: {{unit: deg, limits: {{velocity: 60, acceleration: 120}}}}
  j3: {{unit: deg, limits: {{velocity: 60, acceleration: 120}}}}
  j4: {{unit: deg, limits: {{velocity: 60, acceleration: 120}}}}
  j5: {{unit: deg, limits: {{velocity: 60, acceleration: 120}}}}
  j6: {{unit: deg, limits: {{velocity: 60, acceleration: 120}}}}
  pan: {{unit: deg, limits: {{velocity: 60, acceleration: 120}}}}
  tilt: {{unit: deg, limits: {{velocity: 30, acceleration: 60}}}}
  focus: {{unit: deg, limits: {{velocity: 60, acceleration: 120}}}}
keyframes:
  - {{t: 0, j1: 0, j2: -90, j3: 90, j4: -90, j5: -90, j6: 0, pan: 0, tilt: 0, focus: 0}}
  - {{t: {half}, j1: 20, j2: -80, j3: 95, j4: -100, j5: -90, j6: 10, pan: 25, tilt: 8,
      focus: 20}}
  - {{t: {end}, j1: 0, j2: -90, j3: 90, j4: -90, j5: -90, j6: 0, pan: 0, tilt: 0, focus: 0}}
"""

RIG = """
name: bench
devices:
  head: {{file: {devices}/sim-pan-tilt.yaml, rate: {rate}, max_missed_fraction: 0.2}}
  lens:
    driver: maestro
    port: sim:maestro
    settings: {{baud: 115200, pulse_range_us: [992, 2000], start: {{focus: 0}}}}
    rate: {rate}
    feedback_every: 5
    max_missed_fraction: 0.2
    approach: {{speed_fraction: 0.5, tolerance: 0.5, timeout_s: 5}}
    axes:
      focus: {{axis: 0, unit: deg, scale: 5.555556, zero: 1500,
              limits: {{position: [-80, 80], velocity: 120, acceleration: 600}}}}
{arm}"""

ARM = """  arm: {{file: {devices}/sim-ur5e.yaml, port: "sim:ur", feedback_every: 5,
        max_missed_fraction: 0.2}}
"""


def run(rate: float, seconds: float, with_arm: bool, folder: Path) -> dict:
    path_file = folder / "path.yaml"
    path_file.write_text(PATH.format(half=seconds / 2, end=seconds))
    devices = REPO / "configs" / "devices"
    arm = ARM.format(devices=devices) if with_arm else ""
    rig = parse_rig_file(RIG.format(devices=devices, rate=rate, arm=arm), str(folder / "rig.yaml"))
    path = load_path(path_file)
    if not with_arm:
        path = _without_arm(path)
    files = {name: folder / f"{name}-{rate:g}.stamps" for name in ("head", "lens", "arm")}
    sim_args = {
        "head": ["--capture", str(files["head"])],
        "lens": ["--stamps", str(files["lens"])],
        "arm": ["--stamps", str(files["arm"])],
    }
    log_file = folder / f"rig-{rate:g}.csv"
    done = stream_rig(path, rig, log_path=str(log_file), sim_args=sim_args)
    stamps = {"head": _capture_stamps(files["head"]), "lens": read_stamps(str(files["lens"]))}
    if with_arm:
        stamps["arm"] = read_stamps(str(files["arm"]))
    skew = receipt_skew(read_log(log_file), stamps)
    out = skew.summary()
    out["outcome"] = done.outcome
    out["matched"] = skew.matched
    out["missed"] = {n: int(st.missed_deadlines) for n, st in done.result.stats.items()}
    pair = {}
    if with_arm:
        for name in ("head", "lens"):  # the arm against each other device
            sub = receipt_skew(read_log(log_file), {"arm": stamps["arm"], name: stamps[name]})
            pair[name] = sub.summary()
    out["arm_pairs"] = pair
    return out


def _without_arm(path):
    import dataclasses

    keep = tuple(c for c in path.channels if not c.name.startswith("j"))
    return dataclasses.replace(path, channels=keep)


def _capture_stamps(file: Path):
    """Receipt times of the goal-position sync writes in a Dynamixel bus capture."""
    import struct

    import numpy as np

    from motionpath_simulators.dynamixel import protocol as p
    from motionpath_simulators.dynamixel.capture import read_capture

    times = []
    with open(file, encoding="utf-8") as f:
        for c in read_capture(f, str(file)):
            prm = c.packet.params
            if c.direction == "<" and c.packet.inst == p.INST_SYNC_WRITE and len(prm) >= 4:
                addr, size = struct.unpack_from("<HH", prm)
                if addr == 116 and size == 4:
                    times.append(c.time_s)
    return np.array(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--rates", type=float, nargs="+", default=[100.0, 250.0, 500.0])
    parser.add_argument("--no-arm", action="store_true", help="head and lens only (no ur_rtde)")
    args = parser.parse_args()
    print(
        "| rate Hz | devices | deadlines | skew p50 / p99 / max ms | send spread p50 / p99 / "
        "max ms | arm-head skew p50 / p99 / max ms | arm-lens skew p50 / p99 / max ms |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    with tempfile.TemporaryDirectory() as tmp:
        for rate in args.rates:
            try:
                r = run(rate, args.seconds, not args.no_arm, Path(tmp))
            except RigFaultError as exc:  # reported, not hidden: the run stopped safely
                print(f"| {rate:g} | fault | - | {exc} | | | |", flush=True)
                continue
            devs = "head+lens" + ("+arm@500" if not args.no_arm else "")
            pairs = r["arm_pairs"]

            def trio(s):
                return f"{s['p50_ms']:.3f} / {s['p99_ms']:.3f} / {s['max_ms']:.3f}"

            print(f"| {rate:g} | {devs} | {r['deadlines']} | {trio(r)} | "
                  f"{r['send_p50_ms']:.3f} / {r['send_p99_ms']:.3f} / {r['send_max_ms']:.3f} | "
                  f"{trio(pairs['head']) if pairs else '-'} | "
                  f"{trio(pairs['lens']) if pairs else '-'} |", flush=True)  # fmt: skip
            print(
                f"<!-- {r['outcome']}; matched (receipts, path sends): {r['matched']}; "
                f"missed deadlines: {r['missed']} -->"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
