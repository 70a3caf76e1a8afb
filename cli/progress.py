"""A progress bar on stderr when it is a terminal; silent when piped."""

from __future__ import annotations

import sys
import threading
import time


class Progress:
    """`update(done)` out of `total`; redraws at most 10 times a second."""

    def __init__(self, total: int, label: str, stream=None, enabled: bool | None = None):
        self.total = max(total, 1)
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self._last = 0.0

    def update(self, done: int, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if not force and now - self._last < 0.1:
            return
        self._last = now
        frac = min(done / self.total, 1.0)
        bar = "#" * int(30 * frac)
        self.stream.write(f"\r{self.label} [{bar:<30}] {100 * frac:5.1f}%")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.update(self.total, force=True)
            self.stream.write("\n")
            self.stream.flush()


#: How long work runs before `Busy` says so.
BUSY_DELAY_S = 0.5


class Busy:
    """`with Busy("checking x.yaml"):` a line on a terminal that says what runs and for how
    long, for work that reports no fraction (a pre-flight, drawing a figure). It appears only
    once the work has run `delay_s`, so quick commands print nothing; it is erased at the end.
    `stage(label)` says what runs now."""

    def __init__(self, label: str, stream=None, enabled: bool | None = None, delay_s=None):
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.delay_s = BUSY_DELAY_S if delay_s is None else delay_s
        self.drawn = 0  # how many times the line was drawn (tests look)
        self._width = 0
        self._lock = threading.Lock()
        self._done = threading.Event()
        self._thread = None

    def __enter__(self) -> Busy:
        if self.enabled:
            self._start = time.monotonic()
            if self.delay_s <= 0:
                self._draw()
            self._thread = threading.Thread(target=self._run, name="busy", daemon=True)
            self._thread.start()
        return self

    def stage(self, label: str) -> None:
        with self._lock:
            self.label = label

    def _run(self) -> None:
        if self._done.wait(self.delay_s):
            return
        while True:
            self._draw()
            if self._done.wait(0.1):
                return

    def _draw(self) -> None:
        with self._lock:
            text = f"\r{self.label}... {time.monotonic() - self._start:.1f} s"
            self.stream.write(text.ljust(self._width))
            self.stream.flush()
            self._width = len(text)
            self.drawn += 1

    def __exit__(self, *exc) -> None:
        if self._thread is None:
            return
        self._done.set()
        self._thread.join()
        self._thread = None
        with self._lock:
            if self._width:  # erase the line: what the command prints next starts clean
                self.stream.write("\r" + " " * self._width + "\r")
                self.stream.flush()
