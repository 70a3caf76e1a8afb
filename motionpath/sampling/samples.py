"""Sampling in time at a fixed rate: `Samples` hold time_s (N,) and values (N, channels)."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from motionpath.errors import InputError
from motionpath.model.timing import MAX_RATE_HZ, MAX_SAMPLES

DERIVATIVE_NAMES = {1: "vel", 2: "acc", 3: "jerk"}


class TimeCurve(Protocol):
    """Anything that evaluates channels in time: `evaluate(time_s (N,), nu) -> (N, channels)`."""

    interval: tuple[float, float]

    def evaluate(self, time_s: np.ndarray, nu: int = 0) -> np.ndarray: ...


@dataclass(frozen=True, eq=False)
class Samples:
    """Sampled motion: `values[nu]` is the nu-th derivative (N, channels); 0 is position."""

    time_s: np.ndarray
    channels: tuple[str, ...]
    values: dict[int, np.ndarray] = field(default_factory=dict)

    @property
    def position(self) -> np.ndarray:
        return self.values[0]

    def columns(self) -> tuple[list[str], np.ndarray]:
        """Column names and a (N, columns) table: t, channels, then derivative blocks."""
        orders = sorted(self.values)
        blocks = [self.time_s[:, None]] + [self.values[nu] for nu in orders]
        return column_names(self.channels, max(orders)), np.hstack(blocks)


def column_names(channels: tuple[str, ...], derivatives: int = 0) -> list[str]:
    """`t`, the channels, then `<channel>.vel`, `.acc`, `.jerk` up to order `derivatives`."""
    names = ["t", *channels]
    for nu in range(1, derivatives + 1):
        names += [f"{c}.{DERIVATIVE_NAMES[nu]}" for c in channels]
    return names


def sample_count(interval: tuple[float, float], rate_hz: float) -> int:
    """Number of samples: every 1/rate from the start, plus the end if it is off the grid."""
    _check_rate(rate_hz)
    duration = interval[1] - interval[0]
    steps = duration * rate_hz
    if not steps < MAX_SAMPLES:
        raise InputError(
            f"{duration:g} s at {rate_hz:g} Hz takes {steps + 1:,.0f} samples, more than the "
            f"{MAX_SAMPLES:,} motionpath takes of one path: lower the rate"
        )
    whole = int(np.floor(steps + 1e-9))
    return whole + 1 + (1 if steps - whole > 1e-9 else 0)


def sample_times(
    interval: tuple[float, float], rate_hz: float, start: int = 0, stop: int | None = None
) -> np.ndarray:
    """Sample times i / rate_hz from the interval's start for i in [start, stop), the last one
    clipped to the interval's end (so the path always ends on its final keyframe)."""
    n = sample_count(interval, rate_hz)
    stop = n if stop is None else min(stop, n)
    t = interval[0] + np.arange(start, stop, dtype=float) / rate_hz
    if stop == n and t.size:
        t[-1] = interval[1]
    return t


def sample(
    curve: TimeCurve, channels: tuple[str, ...], rate_hz: float, derivatives: int = 0
) -> Samples:
    """Sample `curve` at `rate_hz` with derivatives up to order `derivatives` (0..3)."""
    t = sample_times(curve.interval, rate_hz)
    return sample_at(curve, channels, t, derivatives)


def sample_at(
    curve: TimeCurve, channels: tuple[str, ...], time_s: np.ndarray, derivatives: int = 0
) -> Samples:
    if derivatives not in (0, 1, 2, 3):
        raise InputError(f"`derivatives` must be 0..3, got {derivatives!r}")
    values = {nu: curve.evaluate(time_s, nu) for nu in range(derivatives + 1)}
    return Samples(time_s, channels, values)


def iter_chunks(
    curve: TimeCurve,
    channels: tuple[str, ...],
    rate_hz: float,
    derivatives: int = 0,
    chunk: int = 100_000,
) -> Iterator[Samples]:
    """Samples in chunks of at most `chunk` rows, for paths too long to hold in memory."""
    n = sample_count(curve.interval, rate_hz)
    for start in range(0, n, chunk):
        t = sample_times(curve.interval, rate_hz, start, start + chunk)
        yield sample_at(curve, channels, t, derivatives)


def _check_rate(rate_hz: float) -> None:
    if not (isinstance(rate_hz, (int, float)) and np.isfinite(rate_hz) and rate_hz > 0):
        raise InputError(f"rate must be a positive number of Hz, got {rate_hz!r}")
    if rate_hz > MAX_RATE_HZ:
        raise InputError(f"rate {rate_hz:g} Hz: motionpath samples at up to {MAX_RATE_HZ:g} Hz")
