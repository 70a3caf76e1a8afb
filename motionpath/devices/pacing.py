"""Clocks and pacing on absolute deadlines.

A cycle's deadline is ``t0 + offset_s[k]`` (never "last send + period"), so lateness does not
accumulate into drift. Waiting sleeps until `spin_s` before the deadline, then spins on the
clock for the last fraction (sleep alone wakes up to ~1 ms late).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol

import numpy as np


class Clock(Protocol):
    """Monotonic seconds and a sleep; injected so tests need no real time."""

    def now(self) -> float: ...

    def sleep(self, duration_s: float) -> None: ...


class MonotonicClock:
    """The real clock: `time.perf_counter` and `time.sleep`."""

    def now(self) -> float:
        return time.perf_counter()

    def sleep(self, duration_s: float) -> None:
        if duration_s > 0:
            time.sleep(duration_s)


class ManualClock:
    """A fake clock for tests and dry runs: time moves only when slept on, plus `tick_s` per
    `now()` call (so spin loops end). `call_at(time_s, fn)` runs `fn` once that time is passed."""

    def __init__(self, start_s: float = 0.0, tick_s: float = 1e-6) -> None:
        self.time_s = start_s
        self.tick_s = tick_s
        self.sleeps = 0
        self._events: list[tuple[float, Callable[[], None]]] = []

    def now(self) -> float:
        self.time_s += self.tick_s
        self._fire()
        return self.time_s

    def sleep(self, duration_s: float) -> None:
        self.sleeps += 1
        if duration_s > 0:
            self.time_s += duration_s
        self._fire()

    def advance(self, duration_s: float) -> None:
        """Let time pass as if work took `duration_s` (e.g. a slow device)."""
        self.time_s += duration_s
        self._fire()

    def call_at(self, time_s: float, fn: Callable[[], None]) -> None:
        self._events.append((time_s, fn))
        self._events.sort(key=lambda e: e[0])

    def _fire(self) -> None:
        while self._events and self._events[0][0] <= self.time_s:
            _, fn = self._events.pop(0)
            fn()


class Pacer:
    """Waits for absolute deadlines ``t0 + offset`` on `clock`.

    `spin_s`: how long before a deadline sleeping stops and spinning starts.
    """

    def __init__(self, clock: Clock, spin_s: float = 0.0005) -> None:
        self.clock = clock
        self.spin_s = spin_s
        self.t0 = clock.now()

    def restart(self, t0: float | None = None) -> None:
        self.t0 = self.clock.now() if t0 is None else t0

    def wait_until(self, offset_s: float, idle: Callable[[], None] | None = None) -> float:
        """Block until t0 + offset_s; returns the clock's time on waking (>= the deadline).

        `idle` (e.g. collecting a reply) is called once first, then on every turn of the spin.
        """
        deadline = self.t0 + offset_s
        if idle is not None:
            idle()
        now = self.clock.now()
        remaining = deadline - now
        if remaining > self.spin_s:
            self.clock.sleep(remaining - self.spin_s)
            now = self.clock.now()
        while now < deadline:
            if idle is not None:
                idle()
            now = self.clock.now()
        return now

    def due_index(self, offsets_s: np.ndarray, first: int, now: float) -> int:
        """The sample to send at `now`: `first`, or a later one when `now` is already past later
        deadlines (those samples are skipped rather than sent in a burst)."""
        elapsed = now - self.t0
        due = int(np.searchsorted(offsets_s, elapsed, side="right")) - 1
        return max(first, min(due, len(offsets_s) - 1))
