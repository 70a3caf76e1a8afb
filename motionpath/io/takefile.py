"""Take files: the CSV `motionpath record` writes and `motionpath fit` reads.

    # motionpath take
    # device: configs/devices/sim-pan-tilt.yaml (dynamixel on /dev/pts/4)
    # rate_hz: 100
    t,pan[deg],tilt[deg]
    0.000012,0.087890625,-0.17578125
    0.010034,0.087890625,-0.087890625

The header names the columns: `t` (seconds) first, then one per channel, with its unit in
brackets when it has one (read by `motionpath.units`: an unknown unit is an error at its
column). Comment lines `# key: value` before the header are kept as the take's `meta`
(`rate_hz` is the rate it was recorded at). Any CSV table of ``t,<channels>`` is a take: rows
need not be evenly spaced, and a channel's field may be empty (or `nan`, `NA`) where its
sample was dropped. Every error is at file:line:col, as for the other tables
(`motionpath.io.frametable`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from typing import TextIO

import numpy as np

from motionpath.errors import InputError, PathFileError, SourceLocation
from motionpath.io.csvimport import header_channels, header_location
from motionpath.io.frametable import check_increasing, read_numeric_table
from motionpath.io.yaml_source import read_text_file
from motionpath.model.take import Take

MAGIC = "motionpath take"
_META = re.compile(r"^#\s*(?P<key>[A-Za-z_][A-Za-z0-9_ ]*?)\s*:\s*(?P<value>.*?)\s*$")
#: A take needs at least this many samples of each channel to be fitted by a cubic.
MIN_SAMPLES = 4


def read_take(file: str) -> Take:
    """The take in CSV file `file` (see the module docstring)."""
    table = read_numeric_table(file, ",", header=True, what="CSV table", check_names=False,
                               missing=True)  # fmt: skip
    header = table.header
    if header[0] != "t":
        hint = " (a take is timed in seconds; `frame` tables are for `motionpath import`)"
        raise PathFileError(
            f"the first column must be `t` (seconds), not {header[0]!r}"
            + (hint if header[0] == "frame" else ""),
            header_location(file),
        )
    if len(header) < 2:
        raise PathFileError("the table names no channel after `t`", header_location(file))
    channels, units = header_channels(file, header)
    for j, unit in enumerate(units, start=1):
        if unit:
            from motionpath.units import check_unit

            try:
                units[j - 1] = check_unit(unit)
            except InputError as exc:
                raise PathFileError(str(exc), header_location(file, j)) from None
    time_s = table.values[:, 0]
    blank = np.flatnonzero(np.isnan(time_s))
    if blank.size:
        raise PathFileError("the time of this row is missing", table.at(int(blank[0]), 0))
    check_increasing(table, 0, time_s, "time")
    values = table.values[:, 1:]
    for c, name in enumerate(channels):
        have = int(np.count_nonzero(np.isfinite(values[:, c])))
        if have < MIN_SAMPLES:
            raise PathFileError(
                f"{file}: channel {name!r} has {have} sample{'s' * (have != 1)}; a take needs "
                f"at least {MIN_SAMPLES} of each channel"
            )
    meta = read_meta(file)
    rate = meta.get("rate_hz")
    rate_hz = None
    if rate is not None:
        try:
            rate_hz = float(rate)
        except ValueError:
            rate_hz = None
        if rate_hz is not None and not (math.isfinite(rate_hz) and rate_hz > 0):
            rate_hz = None
    return Take(
        channels=tuple(channels),
        units=tuple(units),
        time_s=time_s,
        values=values,
        rate_hz=rate_hz,
        meta=meta,
        source=file,
        rows=table.row_lines,
    )


def read_meta(file: str) -> dict[str, str]:
    """The `# key: value` comment lines before the table's header."""
    meta: dict[str, str] = {}
    text = read_text_file(file).decode("utf-8-sig", errors="replace")
    for line in text.splitlines():
        stripped = line.strip()
        if not stripped:
            continue
        if not stripped.startswith("#"):
            break
        m = _META.match(stripped)
        if m:
            meta[m["key"].strip().replace(" ", "_")] = m["value"]
    return meta


def sample_location(take: Take, i: int) -> SourceLocation | None:
    """Where sample `i` of a take read from a file is (its row's line), else None."""
    if take.source is None or take.rows is None or not take.rows[i]:
        return None
    return SourceLocation(take.source, int(take.rows[i]), 1)


def take_header(channels: Iterable[str], units: Iterable[str], meta: dict[str, str]) -> str:
    """The comment lines and the header row of a take file."""
    out = [f"# {MAGIC}"]
    for key, value in meta.items():
        text = " ".join(str(value).split())
        out.append(f"# {key}: {text}")
    columns = ["t"] + [f"{c}[{u}]" if u else c for c, u in zip(channels, units, strict=True)]
    out.append(",".join(columns))
    return "\n".join(out) + "\n"


def take_rows(time_s: np.ndarray, values: np.ndarray) -> str:
    """Rows of a take file: time to the microsecond's thousandth, values to 12 digits, an empty
    field where a value is missing (NaN)."""
    t = np.atleast_1d(np.asarray(time_s, dtype=float))
    x = np.asarray(values, dtype=float).reshape(t.size, -1)
    lines = []
    for ti, row in zip(t.tolist(), x.tolist(), strict=True):
        fields = [f"{ti:.9f}"] + ["" if math.isnan(v) else f"{v + 0.0:.12g}" for v in row]
        lines.append(",".join(fields))
    return "\n".join(lines) + ("\n" if lines else "")


def write_take(stream: TextIO, take: Take) -> None:
    """The whole take file of `take` to a text stream."""
    meta = dict(take.meta)
    if take.rate_hz and "rate_hz" not in meta:
        meta["rate_hz"] = f"{take.rate_hz:g}"
    stream.write(take_header(take.channels, take.units, meta))
    stream.write(take_rows(take.time_s, take.values))
