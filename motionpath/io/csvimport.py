"""CSV tables -> path files: ``t,<channels...>`` (seconds) or ``frame,<channels...>`` (with an
fps), one key per kept row.

The header names the columns; the first is `t` or `frame`, the others become channels (in
their order). A unit may follow a name in brackets, ``x[mm]``, and becomes the channel's unit.
`--every N` keeps rows 0, N, 2N, ... and always the last. Capture vs playback rate: see
`motionpath.io.frametable.FrameRate`. Every error is at file:line:col.
"""

from __future__ import annotations

import re

import numpy as np

from motionpath.errors import PathFileError, SourceLocation
from motionpath.io.frametable import (
    NAME_PATTERN,
    FrameRate,
    PathText,
    check_increasing,
    keep_every,
    read_numeric_table,
)

_UNIT = re.compile(r"^(?P<name>[^\[\]]+)\[(?P<unit>[^\[\]]*)\]$")


def csv_path_text(
    file: str,
    rate: FrameRate | None,
    interpolation: str,
    every: int = 1,
    name: str | None = None,
) -> PathText:
    """The path file of a CSV table. A `frame` column needs `rate` (its fps); a `t` column
    takes it optionally (for --capture-fps)."""
    table = _read(file)
    header = table.header
    first = header[0]
    loc0 = SourceLocation(file, _header_line(file), 1)
    if first not in ("t", "frame"):
        raise PathFileError(
            f"the first column must be `t` (seconds) or `frame` (with --fps), not {first!r}", loc0
        )
    if first == "frame" and rate is None:
        raise PathFileError("a `frame` column needs --fps (the rate the frames play at)", loc0)
    if len(header) < 2:
        raise PathFileError("the table names no channel after its first column", loc0)
    channels, unit_list = header_channels(file, header)
    units = dict(zip(channels, unit_list, strict=True))
    key = table.values[:, 0]
    check_increasing(table, 0, key, "frame" if first == "frame" else "time")
    keep = keep_every(key.size, every)
    if keep.size < 2:
        raise PathFileError(f"{file}: a path needs at least 2 rows, this table has {key.size}")
    keyframes = []
    times = None
    if first == "t" and rate is not None:
        times = rate.playback_time_s(key)
    for i in keep:
        kf: dict = (
            {"frame": float(key[i])}
            if first == "frame"
            else {"t": float(key[i] if times is None else times[i])}
        )
        kf.update({ch: float(table.values[i, j]) for j, ch in enumerate(channels, start=1)})
        keyframes.append(kf)
    if first == "t":
        _check_gaps(table, keyframes, keep)
    comments = [f"Imported from {file} by `motionpath import` ({keep.size} of {key.size} rows)."]
    if rate is not None and rate.capture_fps not in (None, rate.fps):
        comments.append(
            f"Captured at {rate.capture:g} fps, played at {rate.fps:g} fps: times x "
            f"{rate.capture:g}/{rate.fps:g}."
        )
    return PathText(
        name=name or file,
        comments=comments,
        fps=rate.fps if first == "frame" else None,
        interpolation={"type": interpolation},
        channels={ch: ({"unit": units[ch]} if units[ch] else {}) for ch in channels},
        keyframes=keyframes,
    )


def header_channels(file: str, header: tuple[str, ...]) -> tuple[list[str], list[str]]:
    """The channels and their units ("" for none) named by a header's columns after the first:
    `x` or `x[mm]`; a column that cannot name a channel is refused at its place."""
    channels, units = [], []
    for j, column in enumerate(header[1:], start=1):
        m = _UNIT.match(column)
        ch, unit = (m["name"].strip(), m["unit"].strip()) if m else (column, "")
        if not NAME_PATTERN.match(ch) or ch in ("t", "frame", "label") or ch in channels:
            why = "appears twice" if ch in channels else "cannot name a channel"
            raise PathFileError(f"column {column!r} {why}", header_location(file, j))
        channels.append(ch)
        units.append(unit)
    return channels, units


def header_location(file: str, field: int = 0) -> SourceLocation:
    """Where field `field` (from 0) of the table's header row is."""
    return SourceLocation(file, _header_line(file), _header_col(file, field) if field else 1)


def _read(file: str):
    return read_numeric_table(file, ",", header=True, what="CSV table", check_names=False)


def _header_line(file: str) -> int:
    from motionpath.io.yaml_source import read_text_file

    for number, line in enumerate(read_text_file(file).decode("utf-8-sig").splitlines(), 1):
        if line.strip() and not line.strip().startswith("#"):
            return number
    return 1


def _header_col(file: str, field: int) -> int:
    from motionpath.io.yaml_source import read_text_file

    line = read_text_file(file).decode("utf-8-sig").splitlines()[_header_line(file) - 1]
    return sum(len(p) + 1 for p in line.split(",")[:field]) + 1


def _check_gaps(table, keyframes: list[dict], keep: np.ndarray) -> None:
    """Keys closer than the path format's minimum gap are refused at their row."""
    from motionpath.io.schema import MIN_KEY_GAP_S

    t = np.array([k["t"] for k in keyframes])
    close = np.flatnonzero(np.diff(t) < MIN_KEY_GAP_S)
    if close.size:
        i = int(keep[close[0] + 1])
        raise PathFileError(
            f"time {t[close[0] + 1]!r} s is less than {MIN_KEY_GAP_S:g} s after the previous "
            "key's; keys must be further apart (use --every N)",
            table.at(i, 0),
        )
