"""Limits of an axis and the report of one limit's worst case: the vocabulary every check uses.

`KINDS` and `DERIVATIVE_ORDER` say which derivative each kind of limit bounds; `UNIT_SUFFIX`
how its unit reads (`deg/s^2`). They exist once, here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

KINDS = ("position", "velocity", "acceleration", "jerk")
#: kind of limit -> the derivative of position it bounds
DERIVATIVE_ORDER = {"position": 0, "velocity": 1, "acceleration": 2, "jerk": 3}
ROTATION_KINDS = ("angular_velocity", "angular_acceleration")
#: kind -> what follows the unit: `deg` + `/s^2`
UNIT_SUFFIX = {
    "position": "",
    "velocity": "/s",
    "acceleration": "/s^2",
    "jerk": "/s^3",
    "angular_velocity": "/s",
    "angular_acceleration": "/s^2",
}
#: relative slack of a limit check (rounding, not tolerance)
RELATIVE_SLACK = 1e-12


def with_suffix(unit: str, kind: str) -> str:
    """`deg/s^2` for unit deg and kind acceleration; the suffix alone when there is no unit."""
    return f"{unit}{UNIT_SUFFIX[kind]}"


@dataclass(frozen=True)
class Limits:
    """One axis's limits in its unit: position range, |velocity|, |acceleration|, |jerk|."""

    position: tuple[float, float] | None = None
    velocity: float | None = None
    acceleration: float | None = None
    jerk: float | None = None

    def by_kind(self) -> dict[str, Any]:
        return {
            "position": self.position,
            "velocity": self.velocity,
            "acceleration": self.acceleration,
            "jerk": self.jerk,
        }

    @property
    def empty(self) -> bool:
        return all(v is None for v in self.by_kind().values())


def within(kind: str, limit: Any, value: float) -> bool:
    """Whether `value` keeps `limit` (a range for position, a magnitude otherwise)."""
    if kind == "position":
        lo, hi = limit
        span = hi - lo
        return lo - RELATIVE_SLACK * span <= value <= hi + RELATIVE_SLACK * span
    return abs(value) <= limit * (1 + RELATIVE_SLACK)


@dataclass(frozen=True)
class LimitReport:
    """The worst case of one limit on one channel; `value` is signed, `limit` as in the file.

    `source` says whose limit it is when a path and a device both set one: "path" or "device"
    ("" when only the path is checked)."""

    channel: str
    kind: str
    limit: float | tuple[float, float]
    value: float
    time_s: float
    ok: bool
    unit: str = ""
    source: str = ""
    note: str = ""  # what was measured when it is not the curve itself, e.g. "on the samples sent"
    #: a step of the derivative below this kind at time_s (right minus left, e.g. a velocity step
    #: in unit/s for an acceleration limit): the derivative itself is unbounded there, whatever
    #: the rate (a C0 knot, or a velocity at an end where the machine is at rest); 0.0 for none
    step: float = 0.0
    key: int | None = None  # the keyframe the step is at, when it is at one
    #: the derivative order that steps, when lower than the one below this kind (a velocity
    #: step makes the jerk unbounded too); None: the one below
    step_order: int | None = None

    @property
    def step_kind(self) -> str:
        """What steps: `velocity` for an acceleration limit (`angular_velocity` for an
        angular acceleration limit), or the lower derivative of `step_order`."""
        if self.kind == "angular_acceleration":
            return "angular_velocity"
        if self.step_order is not None:
            return KINDS[self.step_order]
        return KINDS[DERIVATIVE_ORDER[self.kind] - 1]

    @property
    def ratio(self) -> float:
        """|value| / limit for magnitude limits; for position, how far the value goes outside;
        infinite for a step."""
        if self.step:
            return float("inf")
        if self.kind == "position":
            lo, hi = self.limit
            return float(max(0.0, (lo - self.value) / (hi - lo), (self.value - hi) / (hi - lo)))
        return abs(self.value) / self.limit

    def limit_text(self) -> str:
        u = with_suffix(self.unit, self.kind)
        if self.kind == "position":
            return f"[{self.limit[0]:g}, {self.limit[1]:g}] {u}".rstrip()
        return f"{self.limit:g} {u}".rstrip()

    def describe(self) -> str:
        """One sentence, the same wherever a limit is refused: `pan jerk +3.2 deg/s^3 exceeds
        the path limit 1 deg/s^3 at t=1.2000 s`."""
        u = with_suffix(self.unit, self.kind)
        verb = "is outside" if self.kind == "position" else "exceeds"
        whose = f"the {self.source or 'path'} limit"
        note = f" ({self.note})" if self.note else ""
        if self.step:
            return (
                f"{self.channel} {self.step_text()}: its {self.kind.replace('_', ' ')} there "
                "is unbounded, "
                f"whatever the rate ({whose} is {self.limit_text()}){note}"
            )
        return (
            f"{self.channel} {self.kind.replace('_', ' ')} {self.value:+.6g} {u}".rstrip()
            + f" {verb} {whose} {self.limit_text()} at t={self.time_s:.4f} s{note}"
        )

    def step_text(self) -> str:
        """`velocity step +50 mm/s at t=1.0000 s (key 1)`, or from rest at an end."""
        u = with_suffix(self.unit, self.step_kind)
        key = f" (key {self.key})" if self.key is not None else ""
        what = self.step_kind.replace("_", " ")
        return f"{what} step {self.step:+.6g} {u} at t={self.time_s:.4f} s{key}"

    def as_dict(self) -> dict:
        limit = list(self.limit) if isinstance(self.limit, tuple) else self.limit
        out = {
            "channel": self.channel,
            "kind": self.kind,
            "limit": limit,
            "value": self.value,
            "time_s": self.time_s,
            "ok": self.ok,
            "unit": self.unit,
        }
        if self.source:
            out["source"] = self.source
        if self.note:
            out["note"] = self.note
        if self.step:
            out["step"] = self.step
            out["step_kind"] = self.step_kind
            out["value"] = None  # unbounded (JSON has no infinity)
            if self.key is not None:
                out["key"] = self.key
        return out
