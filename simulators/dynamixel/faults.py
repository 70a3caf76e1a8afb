"""Fault-injection spec for the simulated Dynamixel bus.

Grammar: comma-separated ``key=value`` items, keys may repeat where noted, whitespace ignored::

    spec     := "" | item ("," item)*
    drop=P           each status packet is lost with probability P (0..1)
    crc=P            each status packet that is sent has its CRC corrupted with probability P
    overload=ID@T    servo ID latches hardware error "overload" (bit 5) at fault time T seconds
                     (suffix "s" allowed: 2@1.5s); torque drops, ERR bit 7 is set in every reply
                     from it, only a reboot clears it. May repeat.
    vanish=T         at fault time T seconds the pty is closed: the port disappears
    slow=ID:MS       servo ID answers MS milliseconds late (on top of its return delay). May repeat.
    split=MS         every status packet reaches the port in two parts, the second MS milliseconds
                     after the first (as a USB-serial adapter hands a reply over in chunks)
    seed=N           seed of the random generator used by drop/crc (default 0: reproducible)

Fault time T counts from the first valid instruction packet the bus receives (so a slow client start
does not eat into it); before that packet no timed fault fires.

Example: ``"drop=0.05,crc=0.01,overload=2@1.5s,slow=3:5,seed=7"``.
"""

from __future__ import annotations

from dataclasses import dataclass, field


class FaultSpecError(ValueError):
    """A fault spec string that does not parse; the message names the bad item."""


@dataclass(frozen=True)
class FaultSpec:
    """Parsed faults. `overload` maps id -> time_s, `slow` maps id -> extra delay in seconds."""

    drop_p: float = 0.0
    crc_p: float = 0.0
    overload: dict[int, float] = field(default_factory=dict)
    vanish_s: float | None = None
    slow_s: dict[int, float] = field(default_factory=dict)
    seed: int = 0
    split_s: float = 0.0


def _probability(key: str, text: str) -> float:
    value = float(text)
    if not 0.0 <= value <= 1.0:
        raise FaultSpecError(f"{key}={text}: probability must be within 0..1")
    return value


def _seconds(key: str, text: str) -> float:
    text = text.strip()
    if text.endswith("s"):
        text = text[:-1]
    value = float(text)
    if value < 0:
        raise FaultSpecError(f"{key}: time {value} s is negative")
    return value


def _servo_id(key: str, text: str) -> int:
    value = int(text)
    if not 0 <= value <= 252:
        raise FaultSpecError(f"{key}: servo id {value} is outside 0..252")
    return value


def parse_faults(spec: str) -> FaultSpec:
    """Parse a spec string (grammar in the module docstring) into a FaultSpec."""
    drop_p = crc_p = 0.0
    overload: dict[int, float] = {}
    slow_s: dict[int, float] = {}
    vanish_s: float | None = None
    seed = 0
    split_s = 0.0
    for raw in spec.replace(" ", "").split(","):
        if not raw:
            continue
        key, sep, value = raw.partition("=")
        if not sep or not value:
            raise FaultSpecError(f"fault item {raw!r} is not key=value")
        try:
            if key == "drop":
                drop_p = _probability(key, value)
            elif key == "crc":
                crc_p = _probability(key, value)
            elif key == "overload":
                sid, at, t = value.partition("@")
                if not at:
                    raise FaultSpecError(f"overload={value}: expected ID@T")
                overload[_servo_id(key, sid)] = _seconds(key, t)
            elif key == "vanish":
                vanish_s = _seconds(key, value)
            elif key == "slow":
                sid, colon, ms = value.partition(":")
                if not colon:
                    raise FaultSpecError(f"slow={value}: expected ID:MS")
                delay_ms = float(ms)
                if delay_ms < 0:
                    raise FaultSpecError(f"slow={value}: delay is negative")
                slow_s[_servo_id(key, sid)] = delay_ms / 1000.0
            elif key == "split":
                split_s = float(value) / 1000.0
                if split_s < 0:
                    raise FaultSpecError(f"split={value}: delay is negative")
            elif key == "seed":
                seed = int(value)
            else:
                raise FaultSpecError(
                    f"unknown fault {key!r}; known: drop, crc, overload, vanish, slow, split, seed"
                )
        except FaultSpecError:
            raise
        except ValueError as exc:
            raise FaultSpecError(f"fault item {raw!r}: {exc}") from exc
    return FaultSpec(drop_p, crc_p, overload, vanish_s, slow_s, seed, split_s)
