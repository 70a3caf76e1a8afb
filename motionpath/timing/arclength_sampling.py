"""Samples equally spaced by arc length along a group curve, with the time of passing each.

Sample k sits at s_k = k * step (the last one at the full length, so the last step may be
shorter). All channels are evaluated at the same curve parameter u_k; the `t` column is the
time at which the path passes u_k under its time law, and derivative columns are the physical
ones at that time. The achieved arc-step error is measured independently of the table that
placed the samples (see `motionpath.splines.arclength.step_lengths`).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from motionpath.curves.build import PathCurves
from motionpath.errors import InputError
from motionpath.sampling.samples import TimeCurve
from motionpath.splines.arclength import arc_length_table, step_lengths

#: A remainder below this fraction of the step is rounding: the last full step ends the path.
_END_SLACK = 1e-9


class ArcLengthSampler:
    """Plan of `count` samples every `step` along group `group`; `chunks()` yields tables."""

    def __init__(self, curves: PathCurves, timed: TimeCurve, group: str, step: float):
        if not step > 0:
            raise InputError(f"the arc-length step must be positive, got {step!r}")
        self.curves = curves
        self.timed = timed
        self.group = group
        self.step = float(step)
        self.curve = curves.group(group)
        self.table = arc_length_table(self.curve)
        self.length = self.table.length
        if not self.length > 0:
            raise InputError(f"group {group!r} does not move: its arc length is 0")
        whole = int(np.floor(self.length / self.step + _END_SLACK))
        self.last_short = self.length - whole * self.step > _END_SLACK * self.step
        self.count = whole + 1 + (1 if self.last_short else 0)
        self.max_error = 0.0
        self.last_step = self.length - (self.count - 2) * self.step

    def arc_positions(self, start: int, stop: int) -> np.ndarray:
        """s_k (n,) for k in [start, stop)."""
        k = np.arange(start, min(stop, self.count), dtype=float)
        s = k * self.step
        if stop >= self.count and s.size:
            s[-1] = self.length
        return s

    def chunks(self, derivatives: int = 0, chunk: int = 50_000) -> Iterator[np.ndarray]:
        """Tables (n, 1 + channels * (derivatives + 1)): t, channels, derivative blocks."""
        prev_u = None
        for start in range(0, self.count, chunk):
            s = self.arc_positions(start, start + chunk)
            u = self.table.parameter_at(s)
            self._measure(prev_u, u, start)
            prev_u = u[-1]
            t = u if self.timed is self.curves else self.timed.time_at(u)
            blocks = [t[:, None], self.curves.evaluate(u, 0)]
            for nu in range(1, derivatives + 1):
                blocks.append(self.timed.evaluate(t, nu))
            yield np.hstack(blocks)

    def _measure(self, prev_u: float | None, u: np.ndarray, start: int) -> None:
        pts = u if prev_u is None else np.concatenate([[prev_u], u])
        if pts.size < 2:
            return
        steps = step_lengths(self.curve, pts)
        want = np.full(steps.size, self.step)
        if start + u.size >= self.count:
            want[-1] = self.last_step
        err = np.abs(steps - want) / self.step
        self.max_error = max(self.max_error, float(err.max()))

    def summary(self) -> str:
        path = self.curves.path
        unit = path.channel(path.groups[self.group][0]).unit
        u = f" {unit}" if unit else ""
        last = f" (last step {self.last_step:.6g}{u})" if self.last_short else ""
        return (
            f"arc length {self.length:.10g}{u} along group {self.group!r}: {self.count} samples "
            f"every {self.step:g}{u}{last}; arc-step error {self.max_error:.2e} of the step "
            f"(target 1e-9)"
        )
