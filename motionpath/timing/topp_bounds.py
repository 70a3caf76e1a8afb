"""Velocity and acceleration bounds of a time law that hold on each whole grid interval.

On a grid u_0..u_N (every knot of every channel in it, so each interval lies in one cubic
piece) let x = u'^2 be linear in u on each interval: y = x_k, z = x_{k+1}, and u'' =
(z - y) / (2h) constant (h = u_{k+1} - u_k). With theta = (u - u_k) / h in [0, 1], a channel's

* acceleration q_uu x + q_u u'' is a quadratic in theta whose three Bernstein coefficients are
  linear in (y, z);
* squared velocity q_u^2 x: q_u^2 (a quartic) lies below a line w0 (1 - theta) + w1 theta (its
  chord raised by the largest excess of its Bernstein coefficients over it), and that line times
  x is a quadratic whose three Bernstein coefficients w0 y, (w0 z + w1 y) / 2, w1 z are linear
  in (y, z).

A polynomial on [0, 1] lies in the hull of its Bernstein coefficients, so bounding every
coefficient by the limit bounds the whole interval, not only its ends (collocation lets a peak
between grid points through). The bound is conservative by O(h^2) (the gap between a control
polygon and its curve), and exact at the grid points (the first and last coefficient are the
values there). Each bound is linear in (y, z), normalized by its limit (`HalfPlanes`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionpath.curves.build import PathCurves
from motionpath.splines import PiecewiseCubic

#: Relative margin below each limit, for the rounding of the law's evaluation (~1e-13).
MARGIN = 1e-9


@dataclass(frozen=True)
class HalfPlanes:
    """The bounds on (y, z) = (x_k, x_{k+1}) of each interval k (x = u'^2, (1/s)^2 of u), each
    normalized by its limit:

    * acceleration: bands |alpha y + beta z| <= 1, alpha, beta (N, 3A) (A limited channels);
    * velocity: w0 y <= 1, (w1 y + w0 z) / 2 <= 1, w1 z <= 1, w0, w1 (N, V) >= 0."""

    alpha: np.ndarray
    beta: np.ndarray
    w0: np.ndarray
    w1: np.ndarray

    def ratio(self, x: np.ndarray) -> np.ndarray:
        """The worst bound (N,) on each interval for the profile x (N+1,); <= 1 is within."""
        y, z = x[:-1, None], x[1:, None]
        out = np.zeros(x.size - 1)
        if self.alpha.shape[1]:
            out = np.maximum(out, np.max(np.abs(self.alpha * y + self.beta * z), axis=1))
        if self.w0.shape[1]:
            w0, w1 = self.w0, self.w1
            vel = np.maximum(np.maximum(w0 * y, w1 * z), (w1 * y + w0 * z) / 2)
            out = np.maximum(out, np.max(vel, axis=1))
        return out


def taylor_terms(curves: PathCurves, grid: np.ndarray):
    """(h (N,), g1, g2, g3 (N, C)): interval widths and q_u, q_uu, q_uuu at each interval's
    start from inside it: from the cubic piece that holds the interval's midpoint (so no knot's
    side is ambiguous), read from its coefficients; other curves by their derivatives at the
    midpoint, expanded back to the start."""
    h = np.diff(grid)
    mid = grid[:-1] + h / 2
    cols = [[], [], []]
    for c in curves.channels:
        if type(c) is PiecewiseCubic:
            seg = c.segment_index(mid)
            x = (grid[:-1] - c.breakpoints[seg])[:, None]
            c0, c1, c2 = c.coeffs[0, seg], c.coeffs[1, seg], c.coeffs[2, seg]
            parts = ((3 * c0 * x + 2 * c1) * x + c2, 6 * c0 * x + 2 * c1, 6 * c0)
        else:
            hm = (h / 2)[:, None]
            q1, q2, q3 = (c(mid, nu) for nu in (1, 2, 3))
            parts = (q1 - q2 * hm + q3 * hm**2 / 2, q2 - q3 * hm, q3)
        for col, part in zip(cols, parts, strict=True):
            col.append(part)
    g1, g2, g3 = (np.hstack(col) for col in cols)
    return h, g1, g2, g3


def _linear_bound_of_square(d0, d1, d2):
    """(w0, w1) with q^2 <= w0 (1 - theta) + w1 theta on [0, 1], for the quadratic q of Bernstein
    coefficients d0, d1, d2: the chord of q^2 (degree 4) raised by its control points' largest
    excess over it (O(h^2) on a grid interval)."""
    e = [d0 * d0, d0 * d1, (2 * d1 * d1 + d0 * d2) / 3, d1 * d2, d2 * d2]
    excess = np.maximum.reduce([e[j] - (e[0] * (1 - j / 4) + e[4] * j / 4) for j in (1, 2, 3)])
    raise_by = np.maximum(excess, 0.0)
    return e[0] + raise_by, e[4] + raise_by


def interval_halfplanes(curves: PathCurves, grid: np.ndarray) -> HalfPlanes:
    """The bounds on (x_k, x_{k+1}) of every velocity and acceleration limit, per interval of
    `grid` (N+1,) (see the module docstring)."""
    h, g1, g2, g3 = taylor_terms(curves, grid)
    hh = h[:, None]
    inv2h = 1.0 / (2 * hh)
    chans = curves.path.channels
    acc = [i for i, c in enumerate(chans) if c.limits.acceleration is not None]
    vel = [i for i, c in enumerate(chans) if c.limits.velocity is not None]
    a_lim = np.array([chans[i].limits.acceleration for i in acc]) * (1 - MARGIN)
    a1, a2, a3 = g1[:, acc], g2[:, acc], g3[:, acc]
    # Bernstein coefficients b = r * (y or z) + p * (z - y) / (2h) of the acceleration
    p0, r0 = a1, a2  # at the start, on y
    p1, r1 = a1 + 1.5 * a2 * hh, a2 + a3 * hh / 2  # middle control point, on y
    p2 = a1 + a2 * hh + a3 * hh**2 / 2  # at the end, on z
    r2 = a2 + a3 * hh
    alpha = np.concatenate([r0 - p0 * inv2h, r1 - p1 * inv2h, -p2 * inv2h], axis=1)
    beta = np.concatenate([p0 * inv2h, p1 * inv2h, r2 + p2 * inv2h], axis=1)
    inv_lim = np.tile(1.0 / a_lim, 3) if acc else np.zeros(0)
    v2 = (np.array([chans[i].limits.velocity for i in vel]) * (1 - MARGIN)) ** 2
    v1, v2_, v3 = g1[:, vel], g2[:, vel], g3[:, vel]
    w0, w1 = _linear_bound_of_square(v1, v1 + v2_ * hh / 2, v1 + v2_ * hh + v3 * hh**2 / 2)
    return HalfPlanes(alpha * inv_lim, beta * inv_lim, w0 / v2, w1 / v2)
