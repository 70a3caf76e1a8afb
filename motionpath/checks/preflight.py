"""The one pre-flight: everything that must hold before a move runs, computed once.

    report = preflight(path, device=config, rate_hz=None, law=None)
    report.ok            # the verdict `check` prints and `stream` obeys
    report.refuse()      # raise LimitExceededError with the first failure, as `stream` does

Every command asks this function: `check` prints it, `sample` and `plot` warn or draw from it,
`stream` (and its dry run) refuses to move on it, so what is checked cannot differ between them.
It computes, for the path under its time law at the rate it will be sampled or sent:

* every limit (position, velocity, acceleration, jerk) of every channel, exact on keyframe
  curves and on the samples under a retimed law (`motionpath.checks.limits`), of look-at
  (produced) channels and rotation outputs, and the angular limits of rotation groups;
* with a device, per device axis the tighter of the path's and the device's limits, and the
  samples that would be sent checked by their finite differences (`device_limits`);
* continuity at every knot (channels, groups, rotations) and, under a retimed law, the jumps
  in time of what is sent (`stream_jumps`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from motionpath.checks.axis_units import fit_units
from motionpath.checks.continuity import (
    EndStep,
    GroupKnotReport,
    KnotReport,
    analyze_channels,
    analyze_groups,
    end_steps,
)
from motionpath.checks.device_limits import AxisLimits, combined_limits, trajectory_reports
from motionpath.checks.device_limits import axis_limits as path_axis_limits
from motionpath.checks.limits import check_limits
from motionpath.checks.stream_jumps import StreamJump, stream_jumps
from motionpath.curves.build import PathCurves, build_curves
from motionpath.curves.oriented import OrientedCurve, RotationKnotReport, rotation_knots
from motionpath.curves.streamable import stream_source
from motionpath.errors import InputError, LimitExceededError
from motionpath.model.device import DeviceConfig
from motionpath.model.limits import LimitReport, Limits
from motionpath.model.path import Path
from motionpath.model.timing import DEFAULT_RATE_HZ, MAX_RATE_HZ, TimeLaw
from motionpath.sampling.samples import TimeCurve, sample, sample_count
from motionpath.timing.laws import dense_limit_reports, timed_curve
from motionpath.timing.retime import RetimedCurve


def resolve_rate(
    path: Path,
    device: DeviceConfig | None = None,
    rate_hz: float | None = None,
    frames: bool = False,
) -> float:
    """The rate a path is sampled, checked and sent at: the caller's, else (frame by frame) the
    path's fps, else the device file's, else the path file's, else DEFAULT_RATE_HZ."""
    if frames:
        if not path.fps:
            raise InputError(
                "frame mode needs the path's frames per second: add `fps:` to the path"
            )
        return float(path.fps)
    device_rate = device.rate_hz if device is not None else None
    rate = float(rate_hz or device_rate or path.rate_hz or DEFAULT_RATE_HZ)
    if not 0 < rate <= MAX_RATE_HZ:
        raise InputError(f"rate {rate:g} Hz: motionpath samples at up to {MAX_RATE_HZ:g} Hz")
    return rate


@dataclass(frozen=True, eq=False)
class Preflight:
    """The pre-flight report of one move (see the module docstring).

    `stream_path` has every streamable name as a channel (channels, look-at channels, rotation
    outputs) and `stream_curve` evaluates them under the law. With a device, `axis_limits` are
    per device axis in device-file order and `time_s` (N,), `positions` (N, axes) the samples
    that would be sent, in path units."""

    path: Path
    curves: PathCurves
    law: TimeLaw
    rate_hz: float
    timed: TimeCurve
    oriented: OrientedCurve
    stream_path: Path
    stream_curve: TimeCurve
    limits: tuple[LimitReport, ...]
    knots: tuple[KnotReport, ...]
    groups: tuple[GroupKnotReport, ...]
    rotation_knots: tuple[RotationKnotReport, ...]
    stream_jumps: tuple[StreamJump, ...] | None
    #: steps from rest at the ends of the keyframe curves (keyframe timing; a retimed law
    #: starts and stops on its own terms, see `stream_jumps`)
    ends: tuple[EndStep, ...] = ()
    device: DeviceConfig | None = None
    axis_limits: tuple[AxisLimits, ...] = ()
    time_s: np.ndarray | None = None
    positions: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        return all(r.ok for r in self.limits)

    @property
    def failures(self) -> list[LimitReport]:
        """The limits exceeded, worst (by ratio) first."""
        return sorted((r for r in self.limits if not r.ok), key=lambda r: -r.ratio)

    @property
    def retimed(self) -> bool:
        return isinstance(self.timed, RetimedCurve)

    def refuse(self, what: str = "path") -> None:
        """Raise LimitExceededError naming the worst failure, if any (the words `check` uses)."""
        bad = self.failures
        if bad:
            more = f" (and {len(bad) - 1} more, see `motionpath check`)" if len(bad) > 1 else ""
            raise LimitExceededError(f"{what}: {bad[0].describe()}{more}; nothing was moved")


def preflight(
    path: Path,
    device: DeviceConfig | None = None,
    *,
    rate_hz: float | None = None,
    law: TimeLaw | None = None,
    curves: PathCurves | None = None,
    frames: bool = False,
) -> Preflight:
    """The pre-flight report of `path` under `law` (default: its `timing:`) at `rate_hz` (see
    `resolve_rate`), against `device`'s limits too when given (its axes in their channels'
    units: `motionpath.checks.axis_units`; `Preflight.device` is that device). Raises InputError
    when the device maps a name the path does not have, or a unit of another kind; limits
    exceeded are reported, not raised (see `Preflight.refuse`)."""
    rate = resolve_rate(path, device, rate_hz, frames)
    curves = curves or build_curves(path)
    law = law or path.timing
    timed = timed_curve(path, curves, rate, law)
    oriented = OrientedCurve(curves, timed)
    stream_path, stream_curve = stream_source(path, curves, timed, oriented)
    axis_limits: tuple[AxisLimits, ...] = ()
    if device is not None:
        _check_axis_map(stream_path, device)
        device = fit_units(stream_path, device)
        axis_limits = tuple(combined_limits(stream_path, device))
    checked = _with_limits(stream_path, axis_limits)
    plain = len(path.channels)
    # channels: exact on keyframe curves, on the samples under a retimed law
    reports = _sourced(check_limits(_first(checked, plain), timed, rate), axis_limits)
    # look-at channels and rotation outputs: on the samples of the stream curve
    extra = [c for c in checked.channels[plain:] if not c.limits.empty]
    if extra:
        only_extra = dataclasses.replace(
            checked,
            channels=tuple(
                c if i >= plain else dataclasses.replace(c, limits=Limits())
                for i, c in enumerate(checked.channels)
            ),
        )
        found = dense_limit_reports(only_extra, stream_curve, rate)
        reports += _sourced(found, axis_limits)
    reports += oriented.rotation_limit_reports(rate)
    time_s = positions = None
    if device is not None:
        samples = sample(stream_curve, stream_path.channel_names, rate)
        idx = [stream_path.index_of(a.channel) for a in device.axes]
        time_s, positions = samples.time_s, samples.position[:, idx]
        reports += _sent_sample_reports(time_s, positions, list(axis_limits), reports)
    elif isinstance(timed, RetimedCurve):
        reports += _sample_reports_from_rest(stream_path, stream_curve, rate, reports)
    elif extra:  # keyframe timing: the channels' ends are exact (`end_steps`), produced ones not
        names = {c.name for c in extra}
        reports += _sample_reports_from_rest(stream_path, stream_curve, rate, reports, names)
    jumps = tuple(stream_jumps(timed)) if isinstance(timed, RetimedCurve) else None
    return Preflight(
        path, curves, law, rate, timed, oriented, stream_path, stream_curve, tuple(reports),
        knots=tuple(analyze_channels(curves)), groups=tuple(analyze_groups(curves)),
        rotation_knots=tuple(rotation_knots(oriented)), stream_jumps=jumps,
        ends=() if jumps is not None else tuple(end_steps(curves)), device=device,
        axis_limits=axis_limits, time_s=time_s, positions=positions,
    )  # fmt: skip


def _check_axis_map(stream_path: Path, device: DeviceConfig) -> None:
    names = stream_path.channel_names
    for axis in device.axes:
        key = f"axes.{axis.channel}"
        if axis.channel not in names:
            raise device.error(
                key,
                f"device axis {axis.channel!r} is not a channel of the path "
                f"(path channels: {', '.join(names)})",
            )


def _with_limits(stream_path: Path, axis_limits: tuple[AxisLimits, ...]) -> Path:
    """`stream_path` with each device axis's channel holding the combined limits."""
    if not axis_limits:
        return stream_path
    by_name = {lim.channel: lim.limits for lim in axis_limits}
    return dataclasses.replace(
        stream_path,
        channels=tuple(
            dataclasses.replace(c, limits=by_name[c.name]) if c.name in by_name else c
            for c in stream_path.channels
        ),
    )


def _first(path: Path, count: int) -> Path:
    return dataclasses.replace(path, channels=path.channels[:count])


def _sourced(reports: list[LimitReport], axis_limits: tuple[AxisLimits, ...]) -> list[LimitReport]:
    """Name whose limit each report is ("path" or "device") where a device is involved."""
    if not axis_limits:
        return list(reports)
    by_name = {lim.channel: lim for lim in axis_limits}
    return [
        dataclasses.replace(r, source=by_name[r.channel].source(r.kind))
        if r.channel in by_name
        else dataclasses.replace(r, source="path")
        for r in reports
    ]


#: Up to this many samples, a retimed path's samples are checked without a device as a stream
#: checks those it sends (their finite differences, from rest); a longer one on its samples
#: only (the stream's pre-flight still checks what it sends).
SENT_SAMPLES_CHECKED = 2_000_000


def _sample_reports_from_rest(
    stream_path: Path,
    stream_curve: TimeCurve,
    rate_hz: float,
    found: list[LimitReport],
    names: set[str] | None = None,
) -> list[LimitReport]:
    """Without a device, what any stream of the path at rate_hz would send, against the
    path's own limits: so that `check` refuses exactly what a device without limits of its
    own would (a time law's peak between two samples shows in their finite differences; a
    look-at's pan starts from rest like the channels, whose step there the curves' check lists
    under `ends`). `names`: only these channels (default: all)."""
    limited = [c for c in stream_path.channels
               if not c.limits.empty and (names is None or c.name in names)]  # fmt: skip
    if not limited or sample_count(stream_curve.interval, rate_hz) > SENT_SAMPLES_CHECKED:
        return []
    samples = sample(stream_curve, stream_path.channel_names, rate_hz)
    idx = [stream_path.index_of(c.name) for c in limited]
    limits = [path_axis_limits(c.name, c.unit, c.limits, Limits()) for c in limited]
    return _sent_sample_reports(samples.time_s, samples.position[:, idx], limits, found)


def _sent_sample_reports(
    time_s: np.ndarray,
    positions: np.ndarray,
    axis_limits: list[AxisLimits],
    found: list[LimitReport],
) -> list[LimitReport]:
    """What the samples sent break that the curve's own check has not already reported: a device
    is asked to jump from sample to sample, and from rest into the first one."""
    already = {(r.channel, r.kind) for r in found if not r.ok}
    return [
        r
        for r in trajectory_reports(time_s, positions, axis_limits, from_rest=True, to_rest=True)
        if (r.channel, r.kind) not in already
    ]
