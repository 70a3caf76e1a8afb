"""Knot selection: as few knots as keep the least-squares cubic spline within the tolerance.

The tolerance is a bound on the largest deviation, per channel, of the spline from every
sample it is fitted to (not a sum of squares): the fit is an error-bounded approximation in the
sense of Piegl and Tiller ("The NURBS Book", 2nd ed., 1997, section 9.5), made in two passes.

1. Knot insertion where the error is worst. Start with no interior knot (one cubic); fit
   (`lsq.solve`); in every knot span where some sample is further from the spline than its
   tolerance, insert one knot, at the sample where the deviation (in tolerances, over all
   channels) is largest; refit; repeat until every sample is within the tolerance. This is
   the strategy of Dierckx's curfit ("Curve and Surface Fitting with Splines", Oxford 1993,
   section 5.2.1: new knots go into the intervals where the residual is largest) with the
   maximum deviation in place of the sum of squares as the measure.
2. Knot removal where a knot is not needed. Insertion places knots greedily, so some are
   redundant once their neighbours exist. Every interior knot is tried for removal, the least
   significant first (the smallest jump of the third derivative at the knot times the cube of
   the neighbouring spans: the share of the spline that knot alone carries), and removed when
   the refitted spline still meets the tolerance; this is the knot-removal idea of Lyche and
   Morken ("A data reduction strategy for splines with applications to the approximation of
   functions and data", IMA J. Numer. Anal. 8, 1988), with a refit and the tolerance test in
   place of their weighted norm. The refit is local (the basis functions around the knot, the
   rest of the spline held: still a spline on the remaining knots), so a pass costs as much as
   one fit, however many knots; the knots kept are fitted over the whole take once more at the
   end.

`select_knots` makes both starts, insertion from no knot and the fewest evenly spaced knots that
meet the tolerance (bisection on their count), removes knots from each, and keeps the fewer.

Knots are placed on a grid of `decimals` decimal places of a second (2 for a 100 Hz take: 10 ms)
where the grid has a place, so that key times read as a person would write them, and at least
MIN_SPAN_SAMPLES sample spacings apart.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionpath.errors import InputError
from motionpath.fitting.lsq import (
    REST_MIN_INTERIOR,
    clamped_knots,
    collocation,
    reduced_index,
    solve,
    solve_mapped,
)

#: Rounds of insertion before giving up (each at least doubles the knots where it is needed).
MAX_ROUNDS = 60
#: New knots keep at least this many usual sample spacings from the others.
MIN_SPAN_SAMPLES = 1.5
#: Knot removal passes over all knots.
REMOVAL_PASSES = 2
#: A removal trial refits this many basis functions on each side of those the knot touched.
LOCAL_WINDOW = 6


@dataclass(frozen=True, eq=False)
class KnotFit:
    """A spline fitted to the samples (by least squares; after a removal, by least squares
    around the knot removed): its knot vector, coefficients (n, C), its values at the samples
    (N, C) and the largest deviation in tolerances (`worst`, over the samples fitted)."""

    knots: np.ndarray
    coef: np.ndarray
    fitted: np.ndarray
    worst: float
    met: bool  # every sample fitted is within `target` tolerances

    @property
    def interior(self) -> np.ndarray:
        return self.knots[4:-4]


class KnotSelection:
    """Fits of samples (t (N,), y (N, C), weights w (N, C): 1 fitted, 0 left out) on [a, b],
    deviations measured in tolerances `tol` (C,), against `target` (a little below 1, so the
    written keys' rounding stays inside the tolerance)."""

    def __init__(
        self,
        time_s: np.ndarray,
        values: np.ndarray,
        weights: np.ndarray,
        tolerance: np.ndarray,
        domain: tuple[float, float],
        *,
        rest: bool,
        decimals: int,
        target: float,
    ) -> None:
        self.t = np.asarray(time_s, dtype=float)
        self.y = np.where(weights > 0, values, 0.0)
        self.w = np.asarray(weights, dtype=float)
        self.tol = np.asarray(tolerance, dtype=float)
        self.a, self.b = domain
        self.rest = rest
        self.decimals = decimals
        self.target = target
        self.min_gap_s = MIN_SPAN_SAMPLES * float(np.median(np.diff(self.t)))
        self.fits = 0  # least-squares solves made (for the report and benchmarks)

    def fit(self, interior: np.ndarray) -> KnotFit:
        knots = clamped_knots(self.a, self.b, interior)
        col = collocation(knots, self.t)
        coef = solve(col, self.y, self.w, self.rest)
        self.fits += 1
        fitted = col.evaluate(coef)
        worst = float(np.max(self.deviation(fitted), initial=0.0))
        return KnotFit(knots, coef, fitted, worst, worst <= self.target)

    def deviation(self, fitted: np.ndarray) -> np.ndarray:
        """Per sample, the largest deviation over the channels fitted there, in tolerances."""
        r = np.abs(self.y - fitted) / self.tol[None, :]
        return np.max(np.where(self.w > 0, r, 0.0), axis=1)

    # ----- 1. insertion --------------------------------------------------------------------

    def insert(self, interior: np.ndarray | None = None) -> KnotFit:
        """Knot insertion until every sample fitted is within the target (or no span can be
        split any more: the best fit there is returned, `met` False)."""
        inner = self.first_knots() if interior is None else np.asarray(interior, dtype=float)
        best = self.fit(inner)
        for _ in range(MAX_ROUNDS):
            if best.met:
                return best
            new = self._new_knots(inner, best)
            if new.size == 0:
                return best
            inner = np.union1d(inner, new)
            best = self.fit(inner)
        return best

    @property
    def least_interior(self) -> int:
        """Interior knots the fit cannot do without (two at rest: see `lsq`)."""
        return REST_MIN_INTERIOR if self.rest else 0

    def first_knots(self) -> np.ndarray:
        """Where insertion starts: no interior knot (one cubic), or at rest the two a spline
        at rest at both ends needs, at the thirds."""
        if not self.rest:
            return np.zeros(0)
        third = (self.b - self.a) / 3.0
        first = self._placed(self.a + third, self.a, self.b - third)
        second = self._placed(self.b - third, self.a + third, self.b)
        if first is None or second is None or not first < second:
            raise InputError(
                "the take is too short to start and end at rest (a spline at rest at both "
                "ends needs two knots inside it); fit it with free ends"
            )
        return np.array([first, second])

    def _new_knots(self, inner: np.ndarray, fit: KnotFit) -> np.ndarray:
        dev = self.deviation(fit.fitted)
        breaks = np.concatenate([[self.a], inner, [self.b]])
        span = np.clip(np.searchsorted(breaks, self.t, side="right") - 1, 0, breaks.size - 2)
        out = []
        for s in np.unique(span[dev > self.target]):
            members = np.flatnonzero(span == s)
            mass = np.cumsum(dev[members] ** 2)
            k = members[min(int(np.searchsorted(mass, 0.5 * mass[-1])), members.size - 1)]
            knot = self._placed(self.t[k], breaks[s], breaks[s + 1])
            if knot is not None:
                out.append(knot)
        return np.array(sorted(set(out)), dtype=float)

    def _placed(self, time_s: float, lo: float, hi: float) -> float | None:
        """A knot at time_s moved inside [lo + gap, hi - gap] (the worst sample is often next
        to a knot already there), on the grid where the grid has a place; None when the span
        is too short to split."""
        gap = max(self.min_gap_s, 1e-6)
        if hi - lo < 2 * gap:
            return None
        at = min(max(time_s, lo + gap), hi - gap)
        snapped = round(at, self.decimals)
        return float(snapped if lo + gap <= snapped <= hi - gap else at)

    # ----- evenly spaced knots -------------------------------------------------------------

    def uniform(self, count: int) -> np.ndarray | None:
        """`count` interior knots evenly spaced on [a, b] (on the grid where that keeps them
        apart), None when they would be closer than the minimum gap."""
        span = self.b - self.a
        gap = max(self.min_gap_s, 1e-6)
        if span / (count + 1) < gap:
            return None
        inner = np.linspace(self.a, self.b, count + 2)[1:-1]
        snapped = np.round(inner, self.decimals)
        breaks = np.concatenate([[self.a], snapped, [self.b]])
        return snapped if np.all(np.diff(breaks) >= gap) else inner

    def fewest_uniform(self, most: int | None = None) -> KnotFit | None:
        """The fit on the fewest evenly spaced knots that meets the target (bisection on the
        count; more knots do not fit worse in practice), None when even `most` of them (default:
        as many as keep the minimum gap) do not."""
        gap = max(self.min_gap_s, 1e-6)
        hi = max(self.least_interior, int((self.b - self.a) / gap) - 1)
        if most is not None:
            hi = min(hi, max(most, self.least_interior))
        lo = self.least_interior
        first = self.uniform(hi)
        if first is None:
            return None
        best = self.fit(first)
        if not best.met:
            return None
        while lo < hi:
            mid = (lo + hi) // 2
            knots = self.uniform(mid)
            trial = self.fit(knots) if knots is not None else None
            if trial is not None and trial.met:
                best, hi = trial, mid
            else:
                lo = mid + 1
        return best

    # ----- 2. removal ----------------------------------------------------------------------

    def remove(self, fit: KnotFit) -> KnotFit:
        """Knot removal from a fit that meets the target; the result still meets it. Each
        trial is a local refit (`_without`): the cost of a pass grows with the take's length,
        not with its square. The knots kept are then fitted once more over the whole take, and
        that fit is the result where it meets the target (else the locally refitted spline,
        which does)."""
        best = fit
        for _ in range(REMOVAL_PASSES):
            removed = False
            inner = best.interior
            for knot in inner[np.argsort(_significance(best))]:
                if best.interior.size <= self.least_interior:
                    break
                trial = self._without(best, knot)
                if trial is not None:
                    best, removed = trial, True
            if not removed:
                break
        if best is fit:
            return fit
        again = self.fit(best.interior)
        return again if again.met else best

    def _without(self, fit: KnotFit, knot: float) -> KnotFit | None:
        """The fit with interior knot `knot` removed, refitted locally: the basis functions
        whose support held the knot, and LOCAL_WINDOW more on each side, are fitted again to
        the samples under them; every other coefficient is kept (the spline outside is the
        same, so are its deviations there). None when the refit misses the target there."""
        u = fit.knots
        j = int(np.flatnonzero(u == knot)[0])  # its place in the knot vector
        new_u = np.delete(u, j)
        n = new_u.size - 4
        # new coefficients i < j - 4 are the old ones; i >= j are the old i + 1
        lo, hi = max(0, j - 4 - LOCAL_WINDOW), min(n - 1, j - 1 + LOCAL_WINDOW)
        if self.rest:  # a window reaching a tied end takes the whole tie
            lo = 0 if lo <= 2 else lo
            hi = n - 1 if hi >= n - 3 else hi
        fixed = np.zeros((n, fit.coef.shape[1]))
        fixed[:lo] = fit.coef[:lo]
        fixed[hi + 1 :] = fit.coef[hi + 2 :]
        unknown = np.full(n, -1)
        unknown[lo : hi + 1] = np.arange(hi - lo + 1)
        if self.rest:
            unknown[lo : hi + 1] = _tied(np.arange(lo, hi + 1), n) - _tied(np.array([lo]), n)[0]
        t0, t1 = new_u[lo], new_u[hi + 4]
        inside = np.flatnonzero((self.t >= t0) & (self.t <= t1))
        if inside.size == 0:
            return None
        local = collocation(new_u, self.t[inside])
        coef = solve_mapped(local, self.y[inside], self.w[inside], unknown, fixed)
        self.fits += 1
        values = local.evaluate(coef)
        r = np.abs(self.y[inside] - values) / self.tol[None, :]
        worst_here = float(np.max(np.where(self.w[inside] > 0, r, 0.0), initial=0.0))
        if worst_here > self.target:
            return None
        fitted = fit.fitted.copy()
        fitted[inside] = values
        worst = float(np.max(self.deviation(fitted), initial=0.0))
        return KnotFit(new_u, coef, fitted, worst, worst <= self.target)


def _tied(index: np.ndarray, n: int) -> np.ndarray:
    """Coefficient indices -> unknowns with the ends at rest (`lsq.reduced_index`)."""
    return reduced_index(index, n, True)


def _significance(fit: KnotFit) -> np.ndarray:
    """Per interior knot: the jump of the third derivative there times the cube of the wider of
    its two spans, relative to the channel's range, the largest over the channels: how much of
    the spline rests on that knot alone (only the order matters)."""
    from motionpath.fitting.lsq import spline_curve

    curve = spline_curve(fit.knots, fit.coef)
    bp = curve.breakpoints
    if bp.size <= 2:
        return np.zeros(0)
    third = 6.0 * curve.coeffs[0]  # (segments, C): the constant third derivative of each
    jump = np.abs(np.diff(third, axis=0))  # (segments - 1, C) at the interior breakpoints
    scale = np.maximum(np.diff(bp)[:-1], np.diff(bp)[1:]) ** 3
    size = jump * scale[:, None]
    spread = np.ptp(fit.fitted, axis=0)
    size = size / np.where(spread > 0, spread, 1.0)[None, :]
    return np.max(size, axis=1)


def select_knots(selection: KnotSelection) -> KnotFit:
    """The fewer knots of two starts, each followed by removal (module docstring): insertion
    from no knot, and the fewest evenly spaced knots that meet the target. Insertion wins where
    the take's detail is local (a hand's moves between holds); even spacing where it is spread
    evenly, or where insertion cannot split the spans it would need to (a tolerance near the
    noise). When neither meets the target, the closer fit is returned (`met` False)."""
    inserted = selection.insert()
    if inserted.met:
        inserted = selection.remove(inserted)
    # even spacing is worth its removal pass only if it starts with less than twice as many
    most = 2 * inserted.interior.size + 2 if inserted.met else None
    even = selection.fewest_uniform(most)
    if even is not None:
        even = selection.remove(even)
        if not inserted.met or even.interior.size < inserted.interior.size:
            return even
    return inserted
