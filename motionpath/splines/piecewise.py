"""`PiecewiseCubic`: the one curve representation every spline family produces.

Segment k covers [breakpoints[k], breakpoints[k+1]] and is the cubic
``c[0,k]*x**3 + c[1,k]*x**2 + c[2,k]*x + c[3,k]`` in the local variable
``x = time_s - breakpoints[k]`` (seconds), as in scipy's ``PPoly``.
"""

from __future__ import annotations

import numpy as np

from motionpath.errors import InputError
from motionpath.splines.interval import check_in_interval
from motionpath.splines.segmented import Segmented, check_nu, checked_breakpoints

# Factor applied to coefficient row i when differentiating nu times (rows: x^3, x^2, x, 1).
_DERIVATIVE_ROWS = {
    0: (np.array([1.0, 1.0, 1.0, 1.0]), slice(0, 4)),
    1: (np.array([3.0, 2.0, 1.0]), slice(0, 3)),
    2: (np.array([6.0, 2.0]), slice(0, 2)),
    3: (np.array([6.0]), slice(0, 1)),
}


#: From this many sorted times on, `__call__` evaluates block by segment (`evaluate_sorted`).
_SORTED_MIN = 2048
#: Rows per Horner pass of the sorted evaluation: small enough to stay in the CPU's cache.
_BLOCK = 16384
#: Fewer sorted times per occupied segment than this on average: gather instead of a pass per
#: segment (each pass costs a few numpy calls; measured break-even: about 100 times).
_BLOCK_MIN_TIMES = 100


class PiecewiseCubic(Segmented):
    """A piecewise cubic in time; `coeffs` has shape (4, segments, axes).

    Calling it never extrapolates: times outside the breakpoints raise
    `OutOfRangeError` naming the value and the interval.
    """

    __slots__ = ("breakpoints", "coeffs")

    def __init__(self, breakpoints: np.ndarray, coeffs: np.ndarray):
        bp = checked_breakpoints(breakpoints)
        c = np.array(coeffs, dtype=float)
        if c.ndim != 3 or c.shape[0] != 4 or c.shape[1] != bp.size - 1:
            raise InputError(f"`coeffs` must have shape (4, {bp.size - 1}, axes), got {c.shape}")
        if not np.all(np.isfinite(c)):
            raise InputError("`coeffs` must be finite")
        bp.flags.writeable = False
        c.flags.writeable = False
        self.breakpoints = bp
        self.coeffs = c

    @property
    def axes(self) -> int:
        return self.coeffs.shape[2]

    @property
    def segments(self) -> int:
        return self.coeffs.shape[1]

    def __call__(self, time_s: np.ndarray | float, nu: int = 0) -> np.ndarray:
        """Evaluate the nu-th time derivative at `time_s` (N,) -> (N, axes)."""
        t = self.checked_times(time_s, nu)
        if t.size >= _SORTED_MIN and not np.any(t[1:] < t[:-1]):
            return self._evaluate_blocks(t, nu)
        return self._gather(t, nu)

    def _gather(self, t: np.ndarray, nu: int) -> np.ndarray:
        """The nu-th derivative at checked times t (N,), each time's coefficients gathered."""
        k = self.segment_index(t)
        x = (t - self.breakpoints[k])[:, None]
        factors, rows = _DERIVATIVE_ROWS[nu]
        c = self.coeffs[rows][:, k, :] * factors[:, None, None]
        out = c[0].copy()  # Horner's scheme over the remaining rows
        for row in c[1:]:
            out *= x
            out += row
        return out

    def evaluate_sorted(self, time_s: np.ndarray, nu: int = 0) -> np.ndarray:
        """The nu-th derivative (N, axes) at non-decreasing times time_s (N,) within the curve.

        The fast path for resampling: sorted times fall into contiguous blocks per segment, so
        each block is one Horner pass with its segment's coefficients broadcast, no gather per
        time. Same values as calling the curve (to rounding), same refusal to extrapolate;
        unsorted times raise `InputError` (call the curve itself for those). `__call__` takes
        this path by itself for long sorted inputs. Where segments are dense (fewer than
        `_BLOCK_MIN_TIMES` times per segment on average, e.g. a smoothed time law) a gather per
        time is faster than a pass per segment and is taken instead. The result may be a
        transposed view of an (axes, N) array; np.ascontiguousarray it where C order matters.
        """
        check_nu(nu)
        t = np.asarray(time_s, dtype=float)
        if t.ndim != 1:
            raise InputError(f"`time_s` must be 1-D, got shape {t.shape}")
        if t.size == 0:
            return np.empty((0, self.axes))
        check_in_interval(t[[0, -1]], self.interval)  # sorted: the ends bound the rest
        if t.size > 1 and not np.all(t[1:] >= t[:-1]):  # also fails on a NaN inside
            check_in_interval(t, self.interval)
            raise InputError("`time_s` must be sorted (non-decreasing); call the curve itself")
        return self._evaluate_blocks(t, nu)

    def _evaluate_blocks(self, t: np.ndarray, nu: int) -> np.ndarray:
        """`evaluate_sorted` on checked times: axes-major work array so the inner loops run
        along time, in blocks that stay in the CPU's cache."""
        factors, rows = _DERIVATIVE_ROWS[nu]
        coeffs = self.coeffs[rows] * factors[:, None, None]
        bp = self.breakpoints
        # block k holds the times in [bp[k], bp[k+1]); the last segment also takes t == bp[-1]
        edges = np.searchsorted(t, bp[1:-1], side="left")
        starts = np.concatenate([[0], edges])
        stops = np.concatenate([edges, [t.size]])
        occupied = np.flatnonzero(stops > starts)
        if occupied.size * _BLOCK_MIN_TIMES > t.size:
            return self._gather(t, nu)
        work = np.empty((self.axes, t.size))
        x = np.empty(_BLOCK)
        for k in occupied:
            c = coeffs[:, k, :, None]  # (rows, axes, 1)
            for a in range(starts[k], stops[k], _BLOCK):  # blocks that stay in cache
                b = min(a + _BLOCK, stops[k])
                xb = x[: b - a]
                np.subtract(t[a:b], bp[k], out=xb)
                block = work[:, a:b]
                if c.shape[0] == 1:
                    block[:] = c[0]
                    continue
                np.multiply(xb, c[0], out=block)
                for row in c[1:-1]:
                    block += row
                    block *= xb
                block += c[-1]
        return work.T

    def one_sided(self, knot: int, nu: int, side: str) -> np.ndarray:
        """The nu-th derivative at breakpoint `knot` from `side` "left" or "right" -> (axes,)."""
        if side == "left":
            seg, x = knot - 1, self.breakpoints[knot] - self.breakpoints[knot - 1]
        else:
            seg, x = knot, 0.0
        factors, rows = _DERIVATIVE_ROWS[nu]
        c = self.coeffs[rows, seg, :] * factors[:, None]
        return np.polyval(c, x) if c.shape[0] > 1 else c[0]

    def knot_sides(self, nu: int, knots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`one_sided` at every knot of `knots` (K,) at once (the same arithmetic): the nu-th
        derivative from the left and from the right, each (K, axes)."""
        k = np.asarray(knots, dtype=int)
        factors, rows = _DERIVATIVE_ROWS[nu]
        c = self.coeffs[rows] * factors[:, None, None]  # (n, S, axes)
        right = c[-1, k, :]
        x = (self.breakpoints[k] - self.breakpoints[k - 1])[:, None]
        left = c[0, k - 1, :]
        for row in c[1:]:  # Horner, as np.polyval
            left = left * x + row[k - 1, :]
        return left, right

    def __repr__(self) -> str:
        lo, hi = self.interval
        return (
            f"PiecewiseCubic(segments={self.segments}, axes={self.axes}, interval=[{lo}, {hi}] s)"
        )


def stack_axes(curves: list[PiecewiseCubic]) -> PiecewiseCubic:
    """Join curves that share breakpoints into one curve with their axes side by side."""
    first = curves[0]
    for c in curves[1:]:
        if c.breakpoints.shape != first.breakpoints.shape or not np.array_equal(
            c.breakpoints, first.breakpoints
        ):
            raise InputError("curves to stack must have the same breakpoints")
    return PiecewiseCubic(first.breakpoints, np.concatenate([c.coeffs for c in curves], axis=2))
