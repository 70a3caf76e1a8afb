"""What every curve made of segments in time shares: breakpoints, the interval, which segment a
time is in, and the checks on the times it is asked at (`PiecewiseCubic`, `RationalCurve`)."""

from __future__ import annotations

import numpy as np

from motionpath.errors import InputError
from motionpath.splines.interval import check_in_interval

#: The derivative orders a curve evaluates (position up to jerk).
DERIVATIVES = (0, 1, 2, 3)


class Segmented:
    """Base of the curves in time: `breakpoints` (S+1,) increasing, seconds; a subclass sets
    them and says how many `segments` and `axes` it has."""

    __slots__ = ()
    breakpoints: np.ndarray

    @property
    def interval(self) -> tuple[float, float]:
        return float(self.breakpoints[0]), float(self.breakpoints[-1])

    def segment_index(self, time_s: np.ndarray) -> np.ndarray:
        """Segment index of each time; the last breakpoint belongs to the last segment."""
        idx = np.searchsorted(self.breakpoints, time_s, side="right") - 1
        return np.clip(idx, 0, self.breakpoints.size - 2)

    def knot_sides(self, nu: int, knots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The nu-th derivative at breakpoints `knots` (K,) (interior ones: 1..segments-1)
        from the left and from the right, each (K, axes); one `one_sided` call per knot here,
        a subclass may do all at once."""
        k = np.asarray(knots, dtype=int)
        empty = np.zeros((0, self.axes))
        left = np.array([self.one_sided(int(i), nu, "left") for i in k]) if k.size else empty
        right = np.array([self.one_sided(int(i), nu, "right") for i in k]) if k.size else empty
        return left, right

    def checked_times(self, time_s: np.ndarray | float, nu: int) -> np.ndarray:
        """time_s as a checked 1-D float array (a scalar becomes (1,)), inside the interval;
        `nu` one of `DERIVATIVES`."""
        check_nu(nu)
        t = np.atleast_1d(np.asarray(time_s, dtype=float))
        if t.ndim != 1:
            raise InputError(f"`time_s` must be a scalar or 1-D, got shape {t.shape}")
        check_in_interval(t, self.interval)
        return t


def checked_breakpoints(breakpoints) -> np.ndarray:
    """breakpoints as a 1-D float array of at least 2 strictly increasing values."""
    bp = np.array(breakpoints, dtype=float)
    if bp.ndim != 1 or bp.size < 2:
        raise InputError(f"`breakpoints` must be 1-D with at least 2 values, got shape {bp.shape}")
    if not np.all(np.diff(bp) > 0):
        raise InputError("`breakpoints` must be strictly increasing")
    return bp


def check_nu(nu: int) -> None:
    if nu not in DERIVATIVES:
        raise InputError(f"`nu` must be 0, 1, 2 or 3, got {nu!r}")
