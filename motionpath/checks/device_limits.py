"""The limits a stream keeps: per device axis, the tighter of the path's and the device's, and
the check of a sampled trajectory (what a position-streamed device is asked to do) against them.

Trajectories are (M, C) positions in path units at times (M,). The check uses the positions
themselves (range) and their finite differences (velocity, acceleration, jerk); the curve's own
analytic peaks are checked by `motionpath.checks.limits`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionpath.errors import LimitExceededError
from motionpath.model.device import DeviceConfig
from motionpath.model.limits import KINDS, LimitReport, Limits
from motionpath.model.path import Path
from motionpath.sampling.differences import HELD_SAMPLES, sent_differences

#: finite differences of samples that are themselves exact: only rounding is forgiven
_REL_TOL = 1e-9


@dataclass(frozen=True)
class AxisLimits:
    """The tighter of path and device limits of one axis; `*_source` says whose ("path" or
    "device") for messages. None: no limit of that kind."""

    channel: str
    unit: str
    position: tuple[float, float] | None
    velocity: float | None
    acceleration: float | None
    jerk: float | None = None
    position_source: str = ""
    velocity_source: str = ""
    acceleration_source: str = ""
    jerk_source: str = ""

    @property
    def limits(self) -> Limits:
        return Limits(self.position, self.velocity, self.acceleration, self.jerk)

    def source(self, kind: str) -> str:
        return {
            "position": self.position_source,
            "velocity": self.velocity_source,
            "acceleration": self.acceleration_source,
            "jerk": self.jerk_source,
        }[kind]


def _tighter(path_value, device_value, kind: str, channel: str):
    if path_value is None:
        return device_value, "device" if device_value is not None else ""
    if device_value is None:
        return path_value, "path"
    if kind == "position":
        lo, hi = max(path_value[0], device_value[0]), min(path_value[1], device_value[1])
        if not lo < hi:
            raise LimitExceededError(
                f"{channel}: the path's position range {list(path_value)} and the device's "
                f"{list(device_value)} do not overlap"
            )
        src = "device" if (lo, hi) != tuple(path_value) else "path"
        return (lo, hi), src
    return (path_value, "path") if path_value <= device_value else (device_value, "device")


def axis_limits(name: str, unit: str, path_limits: Limits, device_limits: Limits) -> AxisLimits:
    """The tighter of `path_limits` and `device_limits` for one axis, kind by kind."""
    fields: dict = {}
    for kind in KINDS:
        value, src = _tighter(
            path_limits.by_kind()[kind], device_limits.by_kind()[kind], kind, name
        )
        fields[kind], fields[f"{kind}_source"] = value, src
    return AxisLimits(name, unit, **fields)


def combined_limits(path: Path, config: DeviceConfig) -> list[AxisLimits]:
    """Per device axis (in config order), the tighter of the path channel's and device limits.
    `path` holds every streamable name as a channel (see `motionpath.curves.streamable`)."""
    out = []
    for axis in config.axes:
        channel = path.channel(axis.channel)
        out.append(
            axis_limits(axis.channel, channel.unit or axis.unit, channel.limits, axis.limits)
        )
    return out


def trajectory_reports(
    time_s: np.ndarray,
    positions: np.ndarray,
    limits: list[AxisLimits],
    from_rest: bool = True,
    to_rest: bool = True,
) -> list[LimitReport]:
    """The first violation per axis and kind of `positions` (M, C) at `time_s` (M,): range, and
    finite-difference velocity, acceleration and jerk; empty when every sample keeps every limit.
    `from_rest`/`to_rest` add held samples before/after, so starting or ending in motion counts
    as the jump it is."""
    t = np.asarray(time_s, dtype=float)
    x = np.asarray(positions, dtype=float)
    if x.ndim != 2 or x.shape != (t.size, len(limits)):
        raise ValueError(f"positions must be ({t.size}, {len(limits)}), got {x.shape}")
    if t.size == 0:
        return []
    out: list[LimitReport] = []

    def report(lim: AxisLimits, kind: str, value: float, k: int, note: str) -> None:
        bound = lim.limits.by_kind()[kind]
        out.append(
            LimitReport(lim.channel, kind, bound, float(value), float(t[k]), False, lim.unit,
                        lim.source(kind), note)  # fmt: skip
        )

    for c, lim in enumerate(limits):
        if lim.position is not None:
            lo, hi = lim.position
            tol = _REL_TOL * (hi - lo)
            bad = np.flatnonzero((x[:, c] < lo - tol) | (x[:, c] > hi + tol))
            if bad.size:
                report(lim, "position", x[bad[0], c], int(bad[0]), f"sample {bad[0]}")
    pad = HELD_SAMPLES
    derivs, index = sent_differences(t, x, from_rest, to_rest)
    for c, lim in enumerate(limits):
        for order, kind in enumerate(("velocity", "acceleration", "jerk"), start=1):
            bound = lim.limits.by_kind()[kind]
            if bound is None or len(derivs) < order:
                continue
            v = derivs[order - 1][:, c]
            bad = np.flatnonzero(np.abs(v) > bound * (1 + _REL_TOL))
            if not bad.size:
                continue
            j = int(bad[0])
            k = int(index[min(j + (order + 1) // 2, index.size - 1)])
            note = f"sample {k}, on the samples sent"
            if from_rest and j < order + pad - 1 and derivs[0].shape[0] > pad:
                note += (
                    f"; it starts moving at {derivs[0][pad, c]:+.4g} {lim.unit}/s from rest "
                    "(clamped ends, a hold keyframe, or a time law from rest, bring it to rest)"
                )
            elif to_rest and j >= v.size - order - pad + 1 and derivs[0].shape[0] > pad:
                note += (
                    f"; it ends moving at {derivs[0][-pad - 1, c]:+.4g} {lim.unit}/s, not at "
                    "rest (clamped ends, a hold keyframe, or a time law to rest, bring it to rest)"
                )
            report(lim, kind, v[j], k, note)
    return out


def check_trajectory(
    what: str,
    time_s: np.ndarray,
    positions: np.ndarray,
    limits: list[AxisLimits],
    from_rest: bool = True,
    to_rest: bool = True,
) -> None:
    """Raise LimitExceededError naming the first violation of `trajectory_reports`."""
    bad = trajectory_reports(time_s, positions, limits, from_rest, to_rest)
    if bad:
        raise LimitExceededError(f"{what}: {bad[0].describe()}; nothing was moved")

