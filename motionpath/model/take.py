"""A take: positions measured over time (a move recorded by hand, or any table of samples).

`Take` is what `motionpath record` produces and `motionpath fit` reads: sample times (N,) in
seconds, strictly increasing, and values (N, C) in the channels' units, NaN where a sample of a
channel is missing (a dropped read, an empty field of a CSV row). `meta` keeps what the file's
comment lines said (the device, the rate asked for), as text.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from motionpath.errors import InputError


@dataclass(frozen=True, eq=False)
class Take:
    """Samples of `channels` (units in `units`, "" for none) at `time_s`; see the module doc.
    `rows` (N,) is where each sample came from, for errors (the CSV line; 0 when not from a
    file); `source` the file it was read from."""

    channels: tuple[str, ...]
    units: tuple[str, ...]
    time_s: np.ndarray
    values: np.ndarray
    rate_hz: float | None = None  # the rate it was recorded at, when known
    meta: dict[str, str] = field(default_factory=dict)
    source: str | None = None
    rows: np.ndarray | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.time_s, dtype=float)
        x = np.asarray(self.values, dtype=float)
        if x.ndim == 1:
            x = x[:, None]
        if t.ndim != 1 or x.shape != (t.size, len(self.channels)):
            raise InputError(
                f"a take of {len(self.channels)} channels needs times (N,) and values "
                f"(N, {len(self.channels)}), got {t.shape} and {x.shape}"
            )
        if len(self.units) != len(self.channels):
            raise InputError("a take needs one unit per channel")
        if t.size and (not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0)):
            raise InputError("a take's times must be finite and strictly increasing")
        rows = np.zeros(t.size, dtype=int) if self.rows is None else np.asarray(self.rows)
        for name, value in (("time_s", t), ("values", x), ("rows", rows)):
            value = np.array(value)
            value.flags.writeable = False
            object.__setattr__(self, name, value)

    @property
    def size(self) -> int:
        return int(self.time_s.size)

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0]) if self.size else 0.0

    @property
    def median_period_s(self) -> float:
        """The usual spacing of its samples (s); 0 with fewer than two."""
        return float(np.median(np.diff(self.time_s))) if self.size > 1 else 0.0

    @property
    def sample_rate_hz(self) -> float:
        """The rate it was recorded at, else the one its samples show (1 / median spacing)."""
        if self.rate_hz:
            return float(self.rate_hz)
        period = self.median_period_s
        return 1.0 / period if period > 0 else 0.0
