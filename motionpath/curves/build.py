"""Build the curves of a `Path`: one `PiecewiseCubic` per channel over the whole path interval."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionpath.model.path import Channel, Path
from motionpath.orientation.rotation_curve import build_rotation_curves
from motionpath.splines import PiecewiseCubic, build_curve, stack_axes
from motionpath.splines.bezier_fit import BezierFit, fit_bezier, merge_axes
from motionpath.splines.interval import check_in_interval
from motionpath.splines.rational import RationalCurve, stack_rational
from motionpath.splines.rest_ends import rest_end_times


@dataclass(frozen=True, eq=False)
class PathCurves:
    """The curves of a path in keyframe time; `channels[i]` belongs to `path.channels[i]`."""

    path: Path
    channels: tuple[PiecewiseCubic, ...]
    rotations: tuple = ()  # a RotationCurve per path.rotations
    #: per channel its `BezierFit` (bezier channels: the representation and its error bound)
    #: or None; empty when no channel is bezier
    fits: tuple[BezierFit | None, ...] = ()

    def internal_s(self, names: tuple[str, ...] | None = None) -> np.ndarray:
        """Breakpoint times that only subdivide a segment between keys (no knots: a Bezier
        segment's pieces, the thirds of an `ends: rest` end segment) of the named channels
        (default: all)."""
        names = self.path.channel_names if names is None else names
        found = [
            f.internal_s
            for f, n in zip(self.fits, self.path.channel_names, strict=False)
            if f is not None and n in names
        ]
        found += [
            rest_end_times(c.keys.time_s)
            for c in self.path.channels
            if c.name in names and c.interpolation.ends == "rest" and not self.path.closed
            and c.keys.time_s.size > 1
        ]  # fmt: skip
        return np.concatenate(found) if found else np.zeros(0)

    @property
    def interval(self) -> tuple[float, float]:
        return self.path.interval

    def evaluate(self, time_s: np.ndarray, nu: int = 0) -> np.ndarray:
        """The nu-th derivative of every channel at time_s (N,) -> (N, channels)."""
        return np.hstack([c(time_s, nu) for c in self.channels])

    def time_law(self, time_s: np.ndarray, order: int) -> tuple[np.ndarray, list[np.ndarray]]:
        """Keyframe timing: u = t, u' = 1, u'' = 0 (see `RetimedCurve.time_law`)."""
        t = np.atleast_1d(np.asarray(time_s, dtype=float))
        check_in_interval(t, self.interval, where="the path")
        return t, [t, np.ones_like(t), np.zeros_like(t)][: order + 1]

    def time_at(self, u: np.ndarray) -> np.ndarray:
        """When the path passes keyframe time u: at u."""
        return np.atleast_1d(np.asarray(u, dtype=float))

    def group(self, name: str) -> PiecewiseCubic | RationalCurve:
        """One curve with the group's channels as axes (they share their breakpoints; a NURBS
        group's channels share their weights too: a `RationalCurve`)."""
        idx = [self.path.index_of(n) for n in self.path.groups[name]]
        parts = [self.channels[i] for i in idx]
        if any(isinstance(c, RationalCurve) for c in parts):
            return stack_rational(parts)
        if any(not np.array_equal(c.breakpoints, parts[0].breakpoints) for c in parts):
            return merge_axes(parts)  # Bezier channels subdivide on their own
        return stack_axes(parts)


def channel_curve(channel: Channel, interval: tuple[float, float], closed: bool) -> PiecewiseCubic:
    """A channel's curve through its keys, held constant outside them to span `interval`."""
    k = channel.keys
    interp = channel.interpolation
    if k.time_s.size == 1:
        coeffs = np.zeros((4, 1, 1))
        coeffs[3, 0, 0] = k.values[0]
        return PiecewiseCubic(np.array(interval), coeffs)
    curve = build_curve(
        interp.type,
        k.time_s,
        k.values[:, None],
        tension=k.tension,
        continuity=k.continuity,
        bias=k.bias,
        velocity_in=k.velocity_in[:, None],
        velocity_out=k.velocity_out[:, None],
        closed=closed,
        ends=interp.ends,
        beta1=k.beta1,
        beta2=k.beta2,
        knots=interp.knots,
        weights=k.weight,
        degree=interp.degree,
    )
    return extend_with_holds(curve, interval)


def extend_with_holds(curve, interval: tuple[float, float]):
    """Prepend/append constant segments so the curve covers `interval`."""
    if isinstance(curve, RationalCurve):
        return curve.with_holds(interval)
    lo, hi = curve.interval
    bp, coeffs = curve.breakpoints, curve.coeffs
    if interval[0] < lo:
        hold = np.zeros((4, 1, curve.axes))
        hold[3, 0] = curve(lo)[0]
        bp, coeffs = np.r_[interval[0], bp], np.concatenate([hold, coeffs], axis=1)
    if interval[1] > hi:
        hold = np.zeros((4, 1, curve.axes))
        hold[3, 0] = curve(hi)[0]
        bp, coeffs = np.r_[bp, interval[1]], np.concatenate([coeffs, hold], axis=1)
    return curve if bp is curve.breakpoints else PiecewiseCubic(bp, coeffs)


def bezier_fit_of(channel: Channel, path: Path) -> BezierFit | None:
    """A bezier channel's representation (`splines.bezier_fit`); None for other channels."""
    k = channel.keys
    if channel.interpolation.type != "bezier" or k.time_s.size < 2:
        return None
    return fit_bezier(
        k.time_s, k.values, channel.handles, path.fps or 1.0, channel.interpolation.smoothing
    )


def build_curves(path: Path) -> PathCurves:
    """Interpolate every channel of `path` with its own family and keys."""
    fits = tuple(bezier_fit_of(c, path) for c in path.channels)
    curves = tuple(
        channel_curve(c, path.interval, path.closed)
        if f is None
        else extend_with_holds(f.curve, path.interval)
        for c, f in zip(path.channels, fits, strict=True)
    )
    if all(f is None for f in fits):
        fits = ()
    return PathCurves(path, curves, build_rotation_curves(path), fits)
