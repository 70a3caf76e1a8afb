"""Rejoining the path after a stall: the timeline is held where the machine stopped, and ramped
back in within the limits.

While the host stalls (the process does not run), the device holds its last goal x_h, so when
the loop runs again the machine is at rest there and the path's timeline has moved on. Skipping to
the sample that is due would send a jump of velocity x stall. Instead the path time s resumes at
sample h with a rate r_j (samples per period) that rises from 0 to 1 by the smootherstep
10u^3 - 15u^4 + 6u^5, u = j / M, j = 1..M. With M odd the rates sum to (M + 1) / 2
(r_j + r_(M-j) = 1),
so the ramp's last goal is exactly sample h + (M + 1) / 2 and the stream goes on with the
planned samples after it, (M - 1) / 2 periods (plus the stall) behind the planned timeline.
Goals between samples come from the Catmull-Rom cubic through the samples (uniform in s), which
reproduces the path to the samples' own smoothness.

What is sent is what is checked: the goals from rest at x_h, through the ramp and into the first
planned samples after it, as finite differences at the stream's period, keep every velocity,
acceleration and jerk limit. The smallest M that does is taken; if none up to `MAX_RAMP_S` does
(the path is at a limit there, say), `RejoinError`: the machine stays stopped at x_h.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionpath.checks.device_limits import AxisLimits
from motionpath.errors import DeviceError

#: The longest ramp tried back onto the path (seconds).
MAX_RAMP_S = 30.0
_REL_TOL = 1e-9


class RejoinError(DeviceError):
    """No ramp within the limits brings the machine back onto the path from where it stopped."""


@dataclass(frozen=True)
class Rejoin:
    """The rest of the move from where the machine holds: `rows` (M, C), one per period, the ramp
    and then the path; `s` (M,) the path position of each row in samples (whole numbers where a
    row is a planned sample); `ramp` how many rows are the ramp; `behind_s` how much later than
    planned the rest of the path runs, besides the stall itself."""

    rows: np.ndarray
    s: np.ndarray
    ramp: int
    behind_s: float


def plan_rejoin(
    samples: np.ndarray,
    held_s: float,
    limits: list[AxisLimits],
    period_s: float,
    held: np.ndarray | None = None,
) -> Rejoin:
    """The shortest ramp from rest at path position held_s (in samples; the machine holds the
    goal there, `held` (C,) when the caller knows it) back onto the path `samples` (N, C),
    spaced `period_s` in path time, and the rest of the path after it; see the module
    docstring. Every goal of the result, from rest at the held goal, keeps every limit as
    finite differences at the period, or `RejoinError`. Goals between samples are the one
    Catmull-Rom curve through all the samples, so a ramp cut short by another stall is held on
    a point of the same curve the next ramp starts from."""
    last = samples.shape[0] - 1
    whole = abs(held_s - round(held_s)) < 1e-9
    if whole:  # the planned samples themselves
        start = int(round(held_s))
        base, base_s = samples[start:], np.arange(start, last + 1, dtype=float)
    else:  # between samples (a stall during a ramp): the path at the same fractional offset
        base_s = held_s + np.arange(int(np.floor(last - held_s)) + 1)
        if base_s[-1] < last:
            base_s = np.append(base_s, last)
        base = _catmull_rom(samples, base_s)
    rest = np.repeat(base[:1] if held is None else np.asarray(held, float)[None], 3, axis=0)
    max_cycles = max(3, int(MAX_RAMP_S / period_s))
    tried = 3
    while tried <= max_cycles:
        m = tried | 1  # odd: the rates sum to (m + 1) / 2, a whole number of samples
        ramp_s = np.minimum(np.cumsum(_smoothstep_rates(m)), base.shape[0] - 1)
        resume = (m + 1) // 2 + 1  # the ramp's last goal is base[resume - 1]
        path_s = np.interp(ramp_s, np.arange(base_s.size), base_s)
        ramp = _catmull_rom(samples, path_s)
        rows = np.vstack([ramp, base[resume:]])
        if _within(np.vstack([rest, rows]), limits, period_s):
            s = np.concatenate([path_s, base_s[resume:]])
            return Rejoin(rows, s, m, (m - 1) / 2 * period_s)
        tried = int(tried * 1.5) + 1
    raise RejoinError(
        f"no ramp of up to {MAX_RAMP_S:g} s brings the machine back onto the path from where it "
        "stopped within its limits: it stays stopped there"
    )


def _smoothstep_rates(m: int) -> np.ndarray:
    """r_j = 10u^3 - 15u^4 + 6u^5 at u = j/m, j = 1..m (r_m = 1): the rate's first and second
    derivatives vanish at both ends, so the goals' acceleration has no step (a jerk limit needs
    that) where the ramp leaves rest and where it joins the path."""
    u = np.arange(1, m + 1) / m
    return u**3 * (10.0 + u * (6.0 * u - 15.0))


def _catmull_rom(samples: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The uniform Catmull-Rom cubic through samples (N, C) at fractional indices s (M,)."""
    n = samples.shape[0]
    i = np.clip(np.floor(s).astype(int), 0, n - 1)
    f = (s - i)[:, None]
    p0 = samples[np.clip(i - 1, 0, n - 1)]
    p1 = samples[i]
    p2 = samples[np.clip(i + 1, 0, n - 1)]
    p3 = samples[np.clip(i + 2, 0, n - 1)]
    return p1 + 0.5 * f * (
        (p2 - p0) + f * ((2 * p0 - 5 * p1 + 4 * p2 - p3) + f * (3 * (p1 - p2) + p3 - p0))
    )


def _within(goals: np.ndarray, limits: list[AxisLimits], period_s: float) -> bool:
    """Whether goals (M, C), one per period, keep every axis's velocity, acceleration and jerk
    limit as finite differences."""
    for nu, kind in ((1, "velocity"), (2, "acceleration"), (3, "jerk")):
        d = np.abs(np.diff(goals, nu, axis=0)) / period_s**nu
        for c, lim in enumerate(limits):
            bound = getattr(lim, kind)
            if bound is not None and d[:, c].max(initial=0.0) > bound * (1 + _REL_TOL):
                return False
    return True


@dataclass(frozen=True)
class TimelineRejoin:
    """The rest of a move for each of several devices after one stall: per device its rows
    (M, C), their times (M,) after the restart, s (M,) their path positions in samples, and
    how many are the ramp; `ramp_s` the common ramp's length, `behind_s` how much later than
    planned the rest runs besides the stall (ramp_s / 2)."""

    rows: list[np.ndarray]
    times_s: list[np.ndarray]
    s: list[np.ndarray]
    ramp_rows: list[int]
    ramp_s: float
    behind_s: float


def _ramp_advance(t: np.ndarray, ramp_s: float) -> np.ndarray:
    """Path seconds advanced by time t (>= 0) after the restart: the rate is the smootherstep
    of t / ramp_s (its integral ramp_s (2.5u^4 - 3u^5 + u^6)), then 1."""
    u = np.clip(t / ramp_s, 0.0, 1.0)
    return ramp_s * u**4 * (2.5 + u * (u - 3.0)) + np.maximum(t - ramp_s, 0.0)


def plan_timeline_rejoin(
    samples: list[np.ndarray],
    held_s: list[float],
    limits: list[list[AxisLimits]],
    periods_s: list[float],
    held: list[np.ndarray] | None = None,
) -> TimelineRejoin:
    """Several devices on one timeline, each at rest on its held goal (`held`, else the path
    at `held_s`, in its samples (N_i, C_i) spaced periods_s[i]): one ramp of the path time from
    rest (the smootherstep rate of `plan_rejoin`, common to all so they stay in lockstep), each
    device's goals at its own deadlines on the Catmull-Rom curve through its samples. The
    shortest ramp whose goals, from rest, keep every device's limits as finite differences at
    its period, or `RejoinError`."""
    n_dev = len(samples)
    held = held or [None] * n_dev
    ramp_s = 3.0 * max(periods_s)
    while ramp_s <= MAX_RAMP_S:
        out: list[tuple] = []
        for i in range(n_dev):
            pos, period = samples[i], periods_s[i]
            last = pos.shape[0] - 1
            start = float(held_s[i])
            remaining_s = (last - start) * period
            # this device's deadlines until the path time reaches its last sample
            span = ramp_s + max(remaining_s - ramp_s / 2, 0.0)
            t = np.arange(1, int(np.ceil(span / period - 1e-9)) + 1) * period
            s = np.minimum(start + _ramp_advance(t, ramp_s) / period, last)
            if s.size == 0 or s[-1] < last:
                t, s = np.append(t, t[-1] + period if t.size else period), np.append(s, last)
            rows = _catmull_rom(pos, s)
            rest = pos[[min(int(round(start)), last)]] if held[i] is None else held[i][None]
            ramp = int(np.searchsorted(t, ramp_s, side="left")) + 1
            check = np.vstack([np.repeat(rest, 3, axis=0), rows])  # every goal it will get
            if not _within(check, limits[i], period):
                break
            out.append((rows, t, s, min(ramp, s.size)))
        else:
            return TimelineRejoin(
                [o[0] for o in out], [o[1] for o in out], [o[2] for o in out],
                [o[3] for o in out], ramp_s, ramp_s / 2,
            )  # fmt: skip
        ramp_s *= 1.5
    raise RejoinError(
        f"no ramp of up to {MAX_RAMP_S:g} s brings the devices back onto the path from where "
        "they stopped within their limits: they stay stopped there"
    )
