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

