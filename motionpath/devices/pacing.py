"""Clocks and pacing on absolute deadlines.

A cycle's deadline is ``t0 + offset_s[k]`` (never "last send + period"), so lateness does not
accumulate into drift. Waiting sleeps until `spin_s` before the deadline, then spins on the
clock for the last fraction (sleep alone wakes up to ~1 ms late).

While spinning, the pacer also watches for stalls: two clock reads in a row, with nothing but the
loop between them, further apart than `stall_s`. The process was not running then (preempted by
the OS, or its virtual CPU by the host), so a deadline missed across such a gap is the machine's,
not the loop's.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol

import numpy as np


class Clock(Protocol):
    """Monotonic seconds and a sleep; injected so tests need no real time. `spins`: whether a
    wait should spin on `now()` for the last fraction before a deadline (a real clock's sleep
    wakes late; a virtual clock's sleep lands exactly, so spinning would only burn reads)."""

    spins: bool

    def now(self) -> float: ...

    def sleep(self, duration_s: float) -> None: ...


class MonotonicClock:
    """The real clock: `time.perf_counter` and `time.sleep`."""

    spins = True

    def now(self) -> float:
        return time.perf_counter()

    def sleep(self, duration_s: float) -> None:
        if duration_s > 0:
            time.sleep(duration_s)


class ManualClock:
    """A fake clock for tests and dry runs: time moves only when slept on, plus `tick_s` per
    `now()` call (so spin loops end). `call_at(time_s, fn)` runs `fn` once that time is passed.
    Its sleeps land on time, so waits sleep to the deadline instead of spinning, unless a test
    models the real spin (`spins=True`)."""

    def __init__(self, start_s: float = 0.0, tick_s: float = 1e-6, spins: bool = False) -> None:
        self.spins = spins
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


#: A gap between two consecutive clock reads of the spin loop longer than this is a stall.
STALL_S = 0.0002
#: While idle work is pending (a reply awaited) and the wait sleeps, it sleeps in steps this
#: long and does the work between them, so a reply is taken in as it comes, not at the wake.
IDLE_STEP_S = 0.0002
#: No idle work is begun this close to a deadline: taking in a reply (~0.1 ms in Python) would
#: make the send late; a reply that comes this late is taken in after the send instead.
IDLE_GUARD_S = 0.00015


class Pacer:
    """Waits for absolute deadlines ``t0 + offset`` on `clock`.

    `spin_s`: how long before a deadline sleeping stops and spinning starts. Stalls seen while
    spinning are counted (`stall_count`, `stall_total_s`, `stall_max_s`; `last_stall` is the
    last one's (clock time it began, duration_s)); `woke_from_stall` says whether the last wait
    crossed its deadline in a stall (the loop ran before the deadline and next ran after it).
    """

    def __init__(self, clock: Clock, spin_s: float = 0.0005, stall_s: float = STALL_S) -> None:
        self.clock = clock
        self.spin_s = spin_s
        self.stall_s = stall_s
        self.t0 = clock.now()
        self.stall_count = 0
        self.stall_total_s = 0.0
        self.stall_max_s = 0.0
        self.last_stall = (0.0, 0.0)
        self.woke_from_stall = False
        self.entered_late = False  # the last wait began after its deadline (work overran)
        self.overran_s = 0.0  # by how much it began after its deadline
        self.overslept_s = 0.0  # how much later than asked its sleep returned
        self.longest_idle_s = 0.0  # its longest single call of the idle work

    def restart(self, t0: float | None = None) -> None:
        self.t0 = self.clock.now() if t0 is None else t0

    def wait_until(self, offset_s: float, idle: Callable[[], bool] | None = None) -> float:
        """Block until t0 + offset_s; returns the clock's time on waking (>= the deadline).

        `idle` (e.g. collecting a reply; returns whether more of it is pending) is called once
        first, then every IDLE_STEP_S of the sleep while it is pending, and on every turn of the
        spin up to IDLE_GUARD_S before the deadline.
        """
        deadline = self.t0 + offset_s
        pending = idle() if idle is not None else False
        spin_s = self.spin_s if self.clock.spins else 0.0
        while pending and deadline - self.clock.now() > spin_s + IDLE_STEP_S:
            self.clock.sleep(IDLE_STEP_S)
            pending = idle()
        now = self.clock.now()
        remaining = deadline - now
        self.entered_late = remaining < 0
        self.overran_s = max(0.0, -remaining)
        self.overslept_s = 0.0
        self.longest_idle_s = 0.0
        if remaining > spin_s:
            self.clock.sleep(remaining - spin_s)
            woke = self.clock.now()
            self.overslept_s = max(0.0, woke - (deadline - spin_s))
            now = woke
        stalled, mark = False, now
        while now < deadline:
            if idle is not None and deadline - now > IDLE_GUARD_S:
                idle()
                mark = self.clock.now()  # so that the idle work is not taken for a stall
                self.longest_idle_s = max(self.longest_idle_s, mark - now)
            else:
                mark = now
            now = self.clock.now()
            gap = now - mark
            stalled = gap > self.stall_s
            if stalled:
                self._stalled(mark, gap)
        self.woke_from_stall = stalled and mark < deadline
        return now

    def _stalled(self, began: float, duration_s: float) -> None:
        self.stall_count += 1
        self.stall_total_s += duration_s
        self.stall_max_s = max(self.stall_max_s, duration_s)
        self.last_stall = (began, duration_s)

    def due_index(self, offsets_s: np.ndarray, first: int, now: float) -> int:
        """The sample to send at `now`: `first`, or a later one when `now` is already past later
        deadlines (those samples are skipped rather than sent in a burst)."""
        elapsed = now - self.t0
        due = int(np.searchsorted(offsets_s, elapsed, side="right")) - 1
        return max(first, min(due, len(offsets_s) - 1))
