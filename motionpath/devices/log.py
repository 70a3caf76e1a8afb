"""The stream log: every commanded sample and every measurement, written and flushed as it goes.

Format (CSV, documented in docs/devices.md)::

    # motionpath stream log v1
    # device: sim-pan-tilt (dynamixel on /dev/pts/4)
    # channels: pan,tilt
    # units: deg,deg
    # rate_hz: 200
    # start: 2025-01-01T12:00:00.000000+00:00
    time_s,kind,sample,pan,tilt
    0.000000,cmd,-1,0,0
    # event: approach done
    0.400000,cmd,0,0,0
    0.400400,meas,0,0.02,-0.01
    # end: completed

`time_s` counts from the start of the stream; `kind` is `cmd` (commanded), `meas` (measured) or
`err` (the following error of the measurement just before it);
`sample` is the path sample index (-1 for the approach move and the stopping trajectory, which are
not part of the path; for `meas` and `err`, the last path sample commanded). The following error
has one definition, the streamer's (`following_error`): measured minus the goal commanded one cycle
before the read (the device has had a period to reach it), signed, in the channels' units; it is
what the trip compares with the `# following_limit:` line's thresholds. Lines starting with `#` may
appear anywhere: `# key: value` metadata before the header, `# event: ...` as it happens, and a
last `# end: completed | interrupted | fault: <message>`; a log without `# end:` was cut short.
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import IO, Any

import numpy as np

from motionpath.errors import DeviceError, InputError
from motionpath.model.text import plural

FORMAT_LINE = "# motionpath stream log v1"
KINDS = ("cmd", "meas", "err")


def following_error(measured: np.ndarray, commanded_before: np.ndarray) -> np.ndarray:
    """The following error (C,) of one read: measured minus the goal commanded one cycle before
    the read, in the channels' units. The one definition: the trip, the summary, the log's `err`
    rows and `plot --log` all use it."""
    return np.asarray(measured, dtype=float) - np.asarray(commanded_before, dtype=float)


def following_limit_text(thresholds) -> str:
    """The `# following_limit:` line's value: each threshold, empty where none (inf)."""
    return ",".join("" if not np.isfinite(f) else f"{f:g}" for f in thresholds)


def following_fault(
    measured: np.ndarray, commanded_before: np.ndarray, thresholds: np.ndarray, axes, after=""
) -> DeviceError | None:
    """The trip: a DeviceError naming the first axis (of `axes`, with .channel and .unit) whose
    |following error| is above its threshold (axes,), else None."""
    err = np.abs(following_error(measured, commanded_before))
    over = np.flatnonzero(err > thresholds)
    if not over.size:
        return None
    c = int(over[0])
    lim = axes[c]
    return DeviceError(
        f"following error on {lim.channel}: measured {measured[c]:g} {lim.unit}, commanded "
        f"{commanded_before[c]:g} {lim.unit} (error {err[c]:g} > {thresholds[c]:g}); the axis "
        f"is not following (blocked, overloaded or without torque){after}"
    )


class StreamLog:
    """Append-only writer; each row is flushed at once (a crash loses nothing already sent)."""

    def __init__(
        self,
        target: str | FsPath | IO[str],
        channels: tuple[str, ...],
        units: tuple[str, ...],
        rate_hz: float,
        device: str = "",
        meta: dict[str, Any] | None = None,
        start: _dt.datetime | None = None,
    ) -> None:
        if isinstance(target, (str, FsPath)):
            self._file: IO[str] = open(target, "w", encoding="utf-8", newline="\n")  # noqa: SIM115
            self._owned = True
        else:
            self._file, self._owned = target, False
        self.closed = False
        #: the write that failed (disk full, file too large, ...); the log then stops writing
        self.error: OSError | None = None
        #: told of that failure once (the streamer then comes to a decelerated stop)
        self.on_error: Callable[[OSError], None] | None = None
        start = start or _dt.datetime.now(_dt.timezone.utc)
        lines = [
            FORMAT_LINE,
            f"# device: {device}",
            f"# channels: {','.join(channels)}",
            f"# units: {','.join(units)}",
            f"# rate_hz: {rate_hz:g}",
            f"# start: {start.isoformat()}",
        ]
        lines += [f"# {key}: {value}" for key, value in (meta or {}).items()]
        lines.append(",".join(["time_s", "kind", "sample", *channels]))
        self._write("\n".join(lines) + "\n")

    def _write(self, text: str) -> None:
        if self.error is not None:
            return
        try:
            self._file.write(text)
            self._file.flush()
        except OSError as exc:  # what is written stays; the run decides what to do
            self.error = exc
            if self.on_error is not None:
                self.on_error(exc)

    def _row(self, kind: str, time_s: float, sample: int, values: np.ndarray) -> None:
        cells = ",".join(format(float(v), ".10g") for v in values)
        self._write(f"{time_s:.6f},{kind},{sample},{cells}\n")

    def command(self, time_s: float, sample: int, values: np.ndarray) -> None:
        self._row("cmd", time_s, sample, values)

    def measure(self, time_s: float, sample: int, values: np.ndarray) -> None:
        self._row("meas", time_s, sample, values)

    def following(self, time_s: float, sample: int, values: np.ndarray) -> None:
        """The following error of the measurement just logged (see `following_error`)."""
        self._row("err", time_s, sample, values)

    def event(self, text: str) -> None:
        self._write(f"# event: {_one_line(text)}\n")

    def close(self, outcome: str) -> None:
        """Write the `# end:` line and close (idempotent)."""
        if self.closed:
            return
        self.closed = True
        self._write(f"# end: {_one_line(outcome)}\n")
        if self._owned:
            self._file.close()


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


@dataclass(frozen=True, eq=False)
class LogData:
    """A stream log read back. Arrays have one row per data line: time_s (N,), kind (N,) of
    "cmd"/"meas", sample (N,) int, values (N, C)."""

    meta: dict[str, str]
    channels: tuple[str, ...]
    units: tuple[str, ...]
    time_s: np.ndarray
    kind: np.ndarray
    sample: np.ndarray
    values: np.ndarray
    events: list[str] = field(default_factory=list)
    end: str | None = None
    #: when each event was written: the time of the data row before it (0 before any)
    event_times_s: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def complete(self) -> bool:
        """True when the log has its `# end:` line (the stream finished writing it)."""
        return self.end is not None

    def of_kind(self, kind: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(time_s, sample, values) of the rows of one kind ("cmd", "meas" or "err")."""
        m = self.kind == kind
        return self.time_s[m], self.sample[m], self.values[m]

    @property
    def commanded(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.of_kind("cmd")

    @property
    def measured(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.of_kind("meas")

    @property
    def errors(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The following errors the streamer computed (`err` rows; none in older logs)."""
        return self.of_kind("err")

    @property
    def following_limits(self) -> np.ndarray:
        """The trip threshold per channel (C,), NaN where none or not recorded."""
        cells = self.meta.get("following_limit", "").split(",")
        out = np.full(len(self.channels), np.nan)
        for i, c in enumerate(cells[: len(self.channels)]):
            try:
                out[i] = float(c)
            except ValueError:
                pass
        return out


def read_log(path: str | FsPath) -> LogData:
    """Read a stream log written by `StreamLog` (also a cut-short one)."""
    meta: dict[str, str] = {}
    events: list[str] = []
    event_times: list[float] = []
    end: str | None = None
    header: list[str] | None = None
    times: list[float] = []
    kinds: list[str] = []
    samples: list[int] = []
    rows: list[list[float]] = []
    with open(path, encoding="utf-8") as f:
        first = f.readline().rstrip("\n")
        if first != FORMAT_LINE:
            raise InputError(f"{path}: not a motionpath stream log (first line {first!r})")
        for lineno, raw in enumerate(f, start=2):
            line = raw.rstrip("\n")
            if not line:
                continue
            if line.startswith("#"):
                key, _, value = line[1:].strip().partition(":")
                value = value.strip()
                if key == "event":
                    events.append(value)
                    event_times.append(times[-1] if times else 0.0)
                elif key == "end":
                    end = value
                elif header is None:
                    meta[key.strip()] = value
                continue
            cells = line.split(",")
            if header is None:
                header = cells
                if header[:3] != ["time_s", "kind", "sample"]:
                    raise InputError(f"{path}:{lineno}: expected the header time_s,kind,sample,...")
                continue
            if len(cells) != len(header):
                if raw.endswith("\n"):
                    raise InputError(
                        f"{path}:{lineno}: {plural(len(cells), 'cell')}, "
                        f"the header has {len(header)}"
                    )
                break  # a last line cut short by a crash
            try:
                times.append(float(cells[0]))
                samples.append(int(cells[2]))
                rows.append([float(c) for c in cells[3:]])
            except ValueError as exc:
                raise InputError(f"{path}:{lineno}: {exc}") from None
            if cells[1] not in KINDS:
                raise InputError(f"{path}:{lineno}: kind {cells[1]!r} is not cmd, meas or err")
            kinds.append(cells[1])
    if header is None:
        raise InputError(f"{path}: no header line (time_s,kind,sample,...)")
    channels = tuple(header[3:])
    units = tuple(meta.get("units", "").split(",")) if meta.get("units") else ("",) * len(channels)
    return LogData(
        meta=meta,
        channels=channels,
        units=units,
        time_s=np.array(times, dtype=float),
        kind=np.array(kinds, dtype=object).astype(str) if kinds else np.array([], dtype=str),
        sample=np.array(samples, dtype=int),
        values=np.array(rows, dtype=float).reshape(len(rows), len(channels)),
        events=events,
        end=end,
        event_times_s=np.array(event_times, dtype=float),
    )
