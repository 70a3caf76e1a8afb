"""The time law of a path, as a typed spec: keyed times, constant arc length with eases, fastest.

`TimeLaw` is what a path file's `timing:` says (validated by `motionpath.io.pathfile`) or what a
caller asks for (`--fastest`); `motionpath.timing.laws.timed_curve` builds the curve it names.
"""

from __future__ import annotations

from dataclasses import dataclass

TIMING_MODES = ("keyframes", "arclength", "fastest")
EASE_SHAPES = ("trapezoid", "s-curve")
#: How a fastest law meets each end of the path: at rest (u' = 0), or at the keyed velocity
#: (u' = 1: each channel's velocity there is the one keyframe timing gives it).
FASTEST_ENDS = ("rest", "keyed")
#: How a loop (a closed path, streamed once from rest to rest) starts and stops at rest: the
#: remedy every message about its ends gives.
LOOP_EASE = (
    "ease it in and out with `timing: {mode: arclength, speed: ..., ease: {in: ..., out: ...}}`,"
    " or time it with `timing: {mode: fastest}`"
)
#: the rate a path is sampled and checked at when neither the caller, the device nor the path
#: file says one
DEFAULT_RATE_HZ = 100.0
#: Sample rates and frame rates (a file's `rate:`, `fps:`, `--rate`) are at most this (Hz).
MAX_RATE_HZ = 100_000.0
#: The most samples a path is sampled into (the time and memory of a check, a stream, a file).
MAX_SAMPLES = 10_000_000


@dataclass(frozen=True)
class Ease:
    """Ease in and out of an arc-length law: durations in seconds and the speed profile's shape."""

    in_s: float = 0.0
    out_s: float = 0.0
    shape: str = "s-curve"


@dataclass(frozen=True)
class TimeLaw:
    """`mode` keyframes | arclength | fastest. For arclength exactly one of `speed` (unit/s along
    `group`) and `duration_s`, with `ease`; `group` None means the path's only (or `position`)
    group. For fastest, `ends` (start, end), each one of `FASTEST_ENDS`."""

    mode: str = "keyframes"
    speed: float | None = None
    duration_s: float | None = None
    ease: Ease = Ease()
    group: str | None = None
    ends: tuple[str, str] = ("rest", "rest")

    def __post_init__(self) -> None:
        if self.mode not in TIMING_MODES:
            raise ValueError(f"timing mode {self.mode!r}: one of {', '.join(TIMING_MODES)}")
        if len(self.ends) != 2 or any(e not in FASTEST_ENDS for e in self.ends):
            raise ValueError(f"timing ends {self.ends!r}: two of {', '.join(FASTEST_ENDS)}")

    @property
    def keyed_ends(self) -> tuple[bool, bool]:
        """(start, end): whether a fastest law meets that end at its keyed velocity."""
        return self.ends[0] == "keyed", self.ends[1] == "keyed"

    def as_dict(self) -> dict:
        """The law as a path file's `timing:` mapping would say it (for reports)."""
        if self.mode == "fastest" and any(self.keyed_ends):
            start, end = self.ends
            return {"mode": "fastest", "ends": start if start == end else
                    {"start": start, "end": end}}  # fmt: skip
        if self.mode != "arclength":
            return {"mode": self.mode}
        out: dict = {"mode": "arclength"}
        if self.speed is not None:
            out["speed"] = self.speed
        if self.duration_s is not None:
            out["duration"] = self.duration_s
        out["ease"] = {"in": self.ease.in_s, "out": self.ease.out_s, "shape": self.ease.shape}
        out["group"] = self.group
        return out


KEYFRAMES = TimeLaw()
FASTEST = TimeLaw("fastest")


def fastest_for(timing: TimeLaw) -> TimeLaw:
    """The fastest law of a path whose file says `timing` (`--fastest`): the file's own where it
    is already fastest (with its `ends:`), else FASTEST (from rest to rest)."""
    return timing if timing.mode == "fastest" else FASTEST
