"""What the frame-table formats share (.chan, CSV, Dragonframe raw moves): the frame-rate
arithmetic (capture fps vs playback fps), numeric rows read with the line and column of every
field, and the text of a path file written so that every number reads back bit for bit.

Frame-rate arithmetic (`FrameRate`, tested in tests/test_frametable.py):

* a frame is a frame: frame n of a table plays at ``n / fps`` seconds (`fps` = the playback
  rate, the rig's), whatever rate it was captured at. The path file we write keeps `fps:` and
  `frame: n`, so the parser computes exactly the same ``n / fps``;
* times in seconds (a CSV `t` column) were measured in the capture clock: played at `fps`
  frames per second a capture made at `capture_fps` runs ``fps / capture_fps`` times as fast,
  so a source time t plays at ``t * capture_fps / fps``. A move shot at 24 fps and played at
  25 fps (``--capture-fps 24 --fps 25``) is 24/25 as long; without `capture_fps` the times
  stay as they are.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path as FsPath

import numpy as np

from motionpath.errors import InputError, PathFileError, SourceLocation
from motionpath.io.yaml_source import read_text_file
from motionpath.model.timing import MAX_RATE_HZ

#: Channel names a table may give: what a path file takes unquoted and the CLI prints plainly.
NAME_PATTERN = re.compile(r"^[A-Za-z_][A-Za-z0-9_\-]*$")


@dataclass(frozen=True)
class FrameRate:
    """Playback rate `fps` (frames per second on the rig) and the rate the table was captured
    at, `capture_fps` (None: the same). See the module docstring for the arithmetic."""

    fps: float
    capture_fps: float | None = None

    def __post_init__(self) -> None:
        for name in ("fps", "capture_fps"):
            value = getattr(self, name)
            if value is None and name == "capture_fps":
                continue
            if not (isinstance(value, (int, float)) and 0 < value <= MAX_RATE_HZ):
                raise InputError(
                    f"`{name}` must be a number in (0, {MAX_RATE_HZ:g}], got {value!r}"
                )

    @property
    def capture(self) -> float:
        return float(self.capture_fps or self.fps)

    @property
    def speed(self) -> float:
        """How many times faster than captured the move plays (25/24 for 24 -> 25 fps)."""
        return self.fps / self.capture

    def frame_time_s(self, frames: np.ndarray) -> np.ndarray:
        """Playback time (s) of frame numbers (N,): n / fps, computed in one division."""
        return np.asarray(frames, dtype=float) / float(self.fps)

    def playback_time_s(self, source_time_s: np.ndarray) -> np.ndarray:
        """Playback time (s) of times measured in the capture clock (N,)."""
        t = np.asarray(source_time_s, dtype=float)
        if self.capture_fps is None or self.capture_fps == self.fps:
            return t
        return t * self.capture / float(self.fps)

    def frames_in(self, interval: tuple[float, float]) -> np.ndarray:
        """The whole frame numbers whose playback time lies in `interval` (s), ascending."""
        lo, hi = interval
        # within 1e-6 of a frame counts (float32 times, as glTF's, are that close to n / fps)
        first = math.ceil(lo * self.fps - 1e-6 * max(1.0, abs(lo * self.fps)))
        last = math.floor(hi * self.fps + 1e-6 * max(1.0, abs(hi * self.fps)))
        return np.arange(first, last + 1, dtype=float)


@dataclass(frozen=True, eq=False)
class NumericTable:
    """Rows of numbers read from a text file: `values` (N, C), `header` (C names or None),
    and where each row and field is (for errors after reading)."""

    file: str
    header: tuple[str, ...] | None
    values: np.ndarray
    row_lines: np.ndarray  # (N,) the line (from 1) of each row
    field_cols: tuple[tuple[int, ...], ...]  # per row, the column (from 1) of each field

    def at(self, row: int, field: int) -> SourceLocation:
        """Where field `field` of row `row` is."""
        return SourceLocation(self.file, int(self.row_lines[row]), self.field_cols[row][field])


def _fields(line: str, sep: str | None) -> list[tuple[int, str]]:
    """(column from 1, text) of each field of a line: split on `sep`, or on whitespace."""
    if sep is None:
        return [(m.start() + 1, m.group()) for m in re.finditer(r"\S+", line)]
    out, start = [], 0
    for part in line.split(sep):
        stripped = part.strip()
        lead = len(part) - len(part.lstrip())
        out.append((start + lead + 1, stripped))
        start += len(part) + len(sep)
    return out


def read_numeric_table(
    file: str | FsPath,
    sep: str | None,
    *,
    header: bool | None,
    what: str,
    widths: Iterable[int] | None = None,
    check_names: bool = True,
    missing: bool = False,
) -> NumericTable:
    """Read a table of numbers. sep: ',' for CSV, None for whitespace (.chan, raw moves).
    header: True (the first row names the columns), False (none), None (a first row that is
    not numbers is the header). Blank lines and lines starting with '#' are skipped. Every row
    must have as many fields as the first (or one of `widths` when given). With `missing`, an
    empty field or one of `MISSING` (nan, NA, ...) is a missing value, NaN. Each error is a
    `PathFileError` at file:line:col."""
    file = str(file)
    try:
        text = read_text_file(file).decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise PathFileError(f"{file}: not UTF-8 text ({exc.reason} at byte {exc.start})") from exc
    names: tuple[str, ...] | None = None
    rows: list[list[float]] = []
    lines: list[int] = []
    cols: list[tuple[int, ...]] = []
    width = None
    allowed = tuple(widths) if widths is not None else None
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        fields = _fields(line, sep)
        if names is None and not rows and header is not False:
            if header or not _is_number(fields[0][1]):
                names = tuple(f for _, f in fields)
                locs = [SourceLocation(file, number, c) for c, _ in fields]
                _check_names(names, locs, check_names)
                width = len(names)
                continue
        if width is None:
            width = len(fields)
            if allowed is not None and width not in allowed:
                raise PathFileError(
                    f"{what} rows have {' or '.join(map(str, allowed))} fields, this one has "
                    f"{width}",
                    SourceLocation(file, number, 1),
                )
        if len(fields) != width:
            raise PathFileError(
                f"row has {len(fields)} fields, but the "
                f"{'header' if names else 'first row'} has {width}",
                SourceLocation(file, number, fields[min(width, len(fields)) - 1][0]),
            )
        row = []
        for col, field in fields:
            value = math.nan if missing and field in MISSING else _number(field)
            if value is None:
                shown = field if len(field) <= 30 else field[:27] + "..."
                raise PathFileError(
                    f"{shown!r} is not a finite number", SourceLocation(file, number, col)
                )
            row.append(value)
        rows.append(row)
        lines.append(number)
        cols.append(tuple(c for c, _ in fields))
    if not rows:
        raise PathFileError(f"{file}: no rows of numbers in this {what}")
    return NumericTable(file, names, np.array(rows, dtype=float), np.array(lines), tuple(cols))


#: What a field with no measurement may say in a table read with `missing=True`.
MISSING = frozenset({"", "nan", "NaN", "NAN", "NA", "N/A", "null"})


def _is_number(text: str) -> bool:
    return _number(text) is not None


def _number(text: str) -> float | None:
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) and abs(value) <= 1e12 else None


def _check_names(names: tuple[str, ...], locs: list[SourceLocation], pattern: bool) -> None:
    seen: set[str] = set()
    for name, loc in zip(names, locs, strict=True):
        if pattern and not NAME_PATTERN.match(name):
            raise PathFileError(
                f"column name {name!r} cannot name a channel (letters, digits, _ and -, not "
                "starting with a digit)",
                loc,
            )
        if name in seen:
            raise PathFileError(f"column {name!r} appears twice", loc)
        seen.add(name)


def check_increasing(table: NumericTable, column: int, times: np.ndarray, what: str) -> None:
    """Refuse a row whose time (or frame) is not after the previous row's, at its field."""
    bad = np.flatnonzero(~(np.diff(times) > 0))
    if bad.size:
        i = int(bad[0]) + 1
        raise PathFileError(
            f"{what} {table.values[i, column]:g} is not after the previous row's "
            f"{table.values[i - 1, column]:g}",
            table.at(i, column),
        )


def keep_every(count: int, every: int) -> np.ndarray:
    """Indices of rows kept by `--every N`: 0, N, 2N, ... and always the last."""
    if every < 1:
        raise InputError(f"--every must be at least 1, got {every}")
    idx = np.arange(0, count, every)
    return idx if idx[-1] == count - 1 else np.r_[idx, count - 1]


# --- writing a path file (YAML text, every float in its shortest exact form) ----------------


def yaml_scalar(value) -> str:
    """A YAML flow scalar that the path-file reader reads back as exactly `value`."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        x = float(value)
        if not math.isfinite(x):
            raise InputError(f"cannot write the non-finite number {x!r} into a path file")
        if x == int(x) and abs(x) < 1e15:
            return str(int(x)) if x != 0 or math.copysign(1, x) > 0 else "0"
        return repr(x)
    if isinstance(value, str):
        if NAME_PATTERN.match(value) and value not in ("true", "false", "null", "yes", "no"):
            return value
        import json

        return json.dumps(value)
    if isinstance(value, dict):
        return (
            "{" + ", ".join(f"{yaml_scalar(k)}: {yaml_scalar(v)}" for k, v in value.items()) + "}"
        )
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(yaml_scalar(v) for v in value) + "]"
    raise InputError(f"cannot write {type(value).__name__} into a path file")


@dataclass
class PathText:
    """A path file to write: the parts in the order of docs/path-format.md. `channels` maps
    name -> its spec (unit, interpolation, ...); `keyframes` are dicts written in flow style."""

    name: str
    comments: list[str]
    channels: dict[str, dict]
    keyframes: list[dict]
    fps: float | None = None
    interpolation: dict | None = None
    groups: dict[str, list[str]] | None = None
    rotations: dict[str, dict] | None = None
    frame: dict | None = None
    #: what the command says on stderr besides its summary (e.g. how a move was resampled)
    notes: list[str] | None = None

    def text(self) -> str:
        out = [f"# {c}".rstrip() for c in self.comments]
        out.append(f"name: {yaml_scalar(self.name)}")
        if self.fps is not None:
            out.append(f"fps: {yaml_scalar(float(self.fps))}")
        if self.frame:
            out.append(f"frame: {yaml_scalar(self.frame)}")
        if self.interpolation:
            out.append(f"interpolation: {yaml_scalar(self.interpolation)}")
        out.append("channels:")
        for name, spec in self.channels.items():
            out.append(f"  {yaml_scalar(name)}: {yaml_scalar(spec) if spec else '{}'}")
        if self.groups:
            out.append("groups:")
            out += [f"  {yaml_scalar(g)}: {yaml_scalar(m)}" for g, m in self.groups.items()]
        if self.rotations:
            out.append("rotations:")
            out += [f"  {yaml_scalar(g)}: {yaml_scalar(s)}" for g, s in self.rotations.items()]
        out.append("keyframes:")
        out += [f"  - {yaml_scalar(k)}" for k in self.keyframes]
        return "\n".join(out) + "\n"
