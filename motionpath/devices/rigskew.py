"""Time alignment of a rig, measured: how far apart the devices received the same deadline's
commands.

A rig's log (`motionpath.devices.rig`) holds each device's commands with the host time each send
began and the event ``clock: t=0 is T s on the host's monotonic clock``. A simulator started with
``--stamps FILE`` (Dynamixel: ``--capture FILE``) records when each motion command arrived, on
the same CLOCK_MONOTONIC. In time order, each send is matched to the first receipt at or after
it not taken by an earlier send; the skew of a deadline is the spread (latest minus earliest)
of its devices' receipts. (GRBL merges samples into longer lines and queues them: its receipts
are not its sends' and it is left out of skew figures.)

    skew = receipt_skew(read_log("run.csv"), {"head": head_stamps, "lens": lens_stamps})
    skew.summary()   # {"deadlines": 1500, "p50_ms": ..., "p99_ms": ..., "max_ms": ...}
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from motionpath.devices.log import LogData
from motionpath.errors import InputError

_CLOCK = re.compile(r"clock: t=0 is ([0-9.]+) s on the host's monotonic clock")


@dataclass(frozen=True, eq=False)
class RigSkew:
    """Per deadline shared by two or more devices (D,): its offset on the timeline, the spread
    of the receipts (`skew_s`) and of the sends (`send_spread_s`); `matched` per device: how
    many of its path sends had a receipt."""

    offset_s: np.ndarray
    skew_s: np.ndarray
    send_spread_s: np.ndarray
    matched: dict[str, tuple[int, int]]

    def summary(self) -> dict[str, float]:
        def ms(values: np.ndarray, q: float) -> float:
            return 1e3 * float(np.percentile(values, q)) if values.size else float("nan")

        return {
            "deadlines": int(self.skew_s.size),
            "p50_ms": ms(self.skew_s, 50),
            "p99_ms": ms(self.skew_s, 99),
            "max_ms": ms(self.skew_s, 100),
            "send_p50_ms": ms(self.send_spread_s, 50),
            "send_p99_ms": ms(self.send_spread_s, 99),
            "send_max_ms": ms(self.send_spread_s, 100),
        }


def rig_members(log: LogData) -> dict[str, tuple[list[int], float]]:
    """Device -> (its columns in the log, its rate in Hz), from the log's `rig` and `rates_hz`."""
    if "rig" not in log.meta or "rates_hz" not in log.meta:
        raise InputError("not the log of a rig stream (no `# rig:` / `# rates_hz:` lines)")
    rates = dict(item.split("=", 1) for item in log.meta["rates_hz"].split(";"))
    out = {}
    for item in log.meta["rig"].split(";"):
        name, _, channels = item.partition("=")
        cols = [log.channels.index(c) for c in channels.split(",")]
        out[name] = (cols, float(rates[name]))
    return out


def clock_start(log: LogData) -> float:
    """The host monotonic time of the log's t=0."""
    for text in log.events:
        found = _CLOCK.search(text)
        if found:
            return float(found.group(1))
    raise InputError("the log has no `clock: t=0 is ...` event (a rig stream writes one)")


def receipts(send_s: np.ndarray, stamps_s: np.ndarray) -> np.ndarray:
    """For sends (K,) in time order, the receipt (K,) of each: the first receipt not yet taken
    at or after it (NaN once there are none). Exact where each send is one motion command
    (a Dynamixel sync write, a Maestro target, a UR servoJ), however late the receipt."""
    stamps_s = np.sort(np.asarray(stamps_s, dtype=float))
    out = np.full(send_s.shape, np.nan)
    j = 0
    for k, t in enumerate(send_s):
        j += int(np.searchsorted(stamps_s[j:], t, side="left"))
        if j >= stamps_s.size:
            break
        out[k] = stamps_s[j]
        j += 1
    return out


def receipt_skew(log: LogData, stamps: dict[str, np.ndarray]) -> RigSkew:
    """The skew of every path deadline that two or more of the stamped devices share."""
    members = rig_members(log)
    t0 = clock_start(log)
    t, sample, values = log.commanded
    per: dict[str, dict[int, tuple[float, float]]] = {}
    matched = {}
    for name, arr in stamps.items():
        if name not in members:
            raise InputError(f"stamps for {name!r}: the rig has no such device")
        cols, rate = members[name]
        mine = np.all(np.isfinite(values[:, cols]), axis=1)
        send = t0 + t[mine]
        got = receipts(send, arr)
        path = sample[mine] >= 0
        last = sample[mine].max(initial=-1)
        keep = path & (sample[mine] < last)  # the last sample is off the grid (the path's end)
        keys = np.round(sample[mine][keep] / rate * 1e9).astype(np.int64)
        per[name] = {
            int(k): (float(s), float(r))
            for k, s, r in zip(keys, send[keep], got[keep], strict=True)
        }
        matched[name] = (int(np.isfinite(got[keep]).sum()), int(keep.sum()))
    shared = sorted(set().union(*[set(d) for d in per.values()])) if per else []
    offsets, skew, spread = [], [], []
    for key in shared:
        here = [d[key] for d in per.values() if key in d]
        got = [r for _, r in here if np.isfinite(r)]
        if len(here) < 2 or len(got) < len(here):
            continue
        offsets.append(key * 1e-9)
        skew.append(max(got) - min(got))
        sends = [s for s, _ in here]
        spread.append(max(sends) - min(sends))
    return RigSkew(np.array(offsets), np.array(skew), np.array(spread), matched)


def read_stamps(path: str) -> np.ndarray:
    """A simulator's ``--stamps`` file: receipt times (S,)."""
    with open(path, encoding="utf-8") as f:
        return np.array([float(x) for x in f if x.strip() and not x.startswith("#")])
