"""A jerk-limited fastest profile along any path: sequential linear programming over b = u'^2.

On a grid u_0..u_N over the path parameter (`slp_grid`), with b = u'^2 at the nodes (0 at both
ends and where the path must stop), a channel q's velocity q_u sqrt(b) and its acceleration
a = q_uu b + q_u b_u / 2 (u'' = b_u / 2, b_u the three-point difference, one-sided at a node at
rest) are linear in b. Its jerk over interval i is the change of a over the interval's duration
dt_i = 2 h_i / (sqrt(b_i) + sqrt(b_(i+1))) (exact for b linear on the interval; 1.5 times
that next to a stop the law leaves or reaches with u'' = 0, where u grows as t^3: `time_weights`):
|a_(i+1) - a_i| <= J dt_i. That right-hand side is convex in b, so its tangent plane at the
current profile b^k lies below it everywhere: with the tangent in its place the constraints are
linear, and every solution of them keeps the jerk limit (an inner approximation, exact at b^k,
so b^k itself is feasible; the tangent also bounds how far b can grow in one step, a trust
region). The travel time T(b) = sum_i dt_i is convex in b; each step maximizes its
linearization -grad T(b^k) . b over that polytope (HiGHS dual simplex), then takes the best
point of the segment from b^k to the solution (inside the polytope: feasible) by a line search
on T itself. This is the sequential scheme of L. Consolini, M. Locatelli, A. Minari, "A
sequential approach for speed planning under jerk constraints" (arXiv:2105.15095, 2021), with a
general LP where they solve their linearized problem by its special structure.

Guarantee: every iterate keeps every velocity, acceleration and jerk limit in this discretized
sense and T never increases; the iteration stops at a stationary point of the discretized
problem (a local, not necessarily global, optimum of it) or after `MAX_ITERATIONS`. The law
through the profile (`c2_law`) is then checked between grid points by the caller (`fastest`),
which repairs an excess where it happens (a tighter jerk bound on those intervals, solved again)
and finally fits the law to its samples, which is what makes the streamed samples exact.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from motionpath.curves.build import PathCurves
from motionpath.splines import PiecewiseCubic

if TYPE_CHECKING:
    from scipy import sparse

# scipy (HiGHS, sparse matrices, splines) is imported where a law is computed, not with the
# module: `motionpath --help` and every path without jerk limits never load it.

#: Grid points in all (at least), and at least this many per key interval: the profile's
#: discretization, not the law's accuracy (the law is checked and fitted on fine times after).
POINTS = 150
MIN_PER_INTERVAL = 4
#: The least b of a node that may move, relative to its upper bound.
FLOOR = 1e-9
#: Iterations at most, and the relative gain in travel time below which it stops.
MAX_ITERATIONS = 40
TOLERANCE = 1e-3


def slp_grid(curves: PathCurves) -> np.ndarray:
    """Grid (N+1,) over the path parameter: every knot, and evenly spaced points between."""
    knots = np.unique(np.concatenate([c.breakpoints for c in curves.channels]))
    per = max(MIN_PER_INTERVAL, int(np.ceil(POINTS / max(knots.size - 1, 1))))
    pieces = [np.linspace(a, b, per + 1)[:-1] for a, b in zip(knots[:-1], knots[1:], strict=True)]
    return np.concatenate([*pieces, knots[-1:]])


def _first_differences(grid: np.ndarray, rest: np.ndarray) -> tuple[sparse.csr_matrix, ...]:
    """db/du at each node as matrices (N+1, N+1), seen from the interval after the node and
    from the one before: the three-point central difference at a moving node, the one-sided
    difference towards that interval at a node at rest (b = 0, where b is not smooth)."""
    from scipy import sparse

    n = grid.size
    h = np.diff(grid)
    h0, h1 = h[:-1], h[1:]
    inner = np.arange(1, n - 1)
    rows = [np.tile(inner, 3)]
    cols = [np.concatenate([inner - 1, inner, inner + 1])]
    vals = [np.concatenate([-h1 / (h0 * (h0 + h1)), (h1 - h0) / (h0 * h1), h0 / (h1 * (h0 + h1))])]
    central = sparse.csr_matrix((vals[0], (rows[0], cols[0])), shape=(n, n)).tolil()
    after, before = central.copy(), central.copy()
    for k in rest:
        if k + 1 < n:
            after[k, :] = 0
            after[k, k], after[k, k + 1] = -1 / h[k], 1 / h[k]
        if k > 0:
            before[k, :] = 0
            before[k, k - 1], before[k, k] = -1 / h[k - 1], 1 / h[k - 1]
    return after.tocsr(), before.tocsr()


def moving_nodes(q1: np.ndarray) -> np.ndarray:
    """(n,) bool: at which grid nodes some channel moves with u, from |q_u| (n, channels)
    (there a stop needs u'' = 0 too)."""
    return np.any(q1 > 1e-9 * np.maximum(q1.max(axis=0), 1e-300), axis=1)


def time_weights(b: np.ndarray, moving: np.ndarray | None) -> np.ndarray:
    """(N,) w_i in dt_i = 2 w_i h_i / (sqrt(b_i) + sqrt(b_(i+1))): 1 (b linear in u, u''
    constant), or 1.5 on an interval from or to a stop where the path moves with u (`moving`):
    the law leaves and reaches it with u'' = 0 too (`c2_law`), so there u grows as t^3 from the
    stop, not t^2, and takes 3 h / sqrt(b) to cross the interval, not 2 h / sqrt(b)."""
    if moving is None:
        return np.ones(b.size - 1)
    still = (b <= 0.0) & moving
    return np.where(still[:-1] ^ still[1:], 1.5, 1.0)


def travel_time(grid: np.ndarray, b: np.ndarray, moving: np.ndarray | None = None) -> float:
    """T = sum 2 w h / (sqrt(b_i) + sqrt(b_(i+1))) (s, `time_weights`); inf where two
    neighbours are at rest."""
    r = np.sqrt(np.maximum(b, 0.0))
    s = r[:-1] + r[1:]
    if np.any(s <= 0):
        return float("inf")
    return float(np.sum(2 * np.diff(grid) * time_weights(b, moving) / s))


def jerk_profile(
    nodes: NodeAccelerations,
    upper: np.ndarray,
    start: np.ndarray,
    jerk_scale: np.ndarray | None = None,
    max_iterations: int = 0,
) -> tuple[np.ndarray, int]:
    """b = u'^2 (N+1,) on the grid of `nodes` keeping every channel's velocity, acceleration
    and jerk limits (discretized, see the module docstring), from the feasible `start` (N+1,),
    each b_k at most `upper[k]` (the velocity + acceleration profile: no jerk-limited one is
    faster anywhere; 0 where the path stops); `jerk_scale` (N,) <= 1 tightens the jerk limits
    interval by interval (a local repair, see `fastest`); `max_iterations` (0: MAX_ITERATIONS).
    Returns (b, iterations)."""
    from scipy import sparse
    from scipy.optimize import linprog

    curves, grid = nodes.curves, nodes.grid
    n = grid.size
    fixed = upper <= 0.0
    # the nodes at rest stay so: each interval's time weight is fixed, folded into its width
    h = np.diff(grid) * time_weights(np.where(fixed, 0.0, 1.0), nodes.moving)
    free = np.flatnonzero(~fixed)
    acc_rows, acc_bound, deltas, jerk_of_row = [], [], [], []
    # a node's acceleration from before differs from the one from after only at rest (one-sided
    # differences) and at knots (one-sided derivatives of the path): elsewhere one row pair
    knots = np.unique(np.concatenate([c.breakpoints for c in curves.channels]))
    two_sided = np.flatnonzero(fixed | np.isin(grid, knots))
    for ch, (a_after, a_before) in zip(curves.path.channels, nodes(fixed),
                                       strict=True):  # fmt: skip
        lim = ch.limits
        if lim.acceleration is not None:
            before = a_before[two_sided]
            acc_rows += [a_after, -a_after, before, -before]
            acc_bound += [np.full(n, lim.acceleration)] * 2
            acc_bound += [np.full(two_sided.size, lim.acceleration)] * 2
        if lim.jerk is not None:
            # over interval i: (a at i+1 from before - a at i from after) / dt_i
            deltas.append(a_before[1:] - a_after[:-1])
            jerk_of_row.append(np.full(n - 1, float(lim.jerk)))
    a_acc = sparse.vstack(acc_rows, format="csc")[:, free].tocsr() if acc_rows else None
    b_acc = np.concatenate(acc_bound) if acc_bound else np.zeros(0)
    if deltas:
        delta = sparse.vstack(deltas, format="csc")[:, free].tocsr()
        scale = np.ones(n - 1) if jerk_scale is None else jerk_scale
        jerk_row = np.concatenate(jerk_of_row) * np.tile(scale, len(deltas))
    else:  # no jerk limit: a plain LP (the tangent rows are none)
        delta, jerk_row = sparse.csr_matrix((0, free.size)), np.zeros(0)
    interval = np.tile(np.arange(n - 1), len(deltas))
    column = np.full(n, -1)
    column[free] = np.arange(free.size)
    b = np.where(fixed, 0.0, np.minimum(start, upper))
    # a free node never reaches rest: the tangent needs sqrt(b) > 0 to be conservative there,
    # and the law stops only where the path must (`c2_law` splits at the nodes at rest)
    floor = np.minimum(FLOOR * upper[free], b[free])
    bounds = np.stack([floor, upper[free]], axis=1)
    t_now = travel_time(grid, b, nodes.moving)
    iterations = 0
    while iterations < (max_iterations or MAX_ITERATIONS):
        iterations += 1
        r = np.sqrt(b)
        s_sum = r[:-1] + r[1:]
        moving = s_sum > 0
        # |delta a_i| <= 2 h_i J / (r_i + r_(i+1)), convex in b: its tangent at b (exact there,
        # below it elsewhere) keeps the limit; a node at rest stays there (no term)
        safe = np.where(moving, s_sum, 1.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            d_lo = np.where(r[:-1] > 0, -h / (safe**2 * r[:-1]), 0.0)
            d_hi = np.where(r[1:] > 0, -h / (safe**2 * r[1:]), 0.0)
        rows = np.flatnonzero(moving[interval])
        i, jerk = interval[rows], jerk_row[rows]
        lo, hi = column[i], column[i + 1]
        keep_lo, keep_hi = lo >= 0, hi >= 0
        k = np.arange(rows.size)
        values = np.concatenate([-jerk[keep_lo] * d_lo[i][keep_lo],
                                 -jerk[keep_hi] * d_hi[i][keep_hi]])  # fmt: skip
        where = (np.concatenate([k[keep_lo], k[keep_hi]]),
                 np.concatenate([lo[keep_lo], hi[keep_hi]]))  # fmt: skip
        tangent = sparse.csr_matrix((values, where), shape=(rows.size, free.size))
        sub = delta[rows]
        bound = jerk * (2 * h[i] / safe[i] - d_lo[i] * b[i] - d_hi[i] * b[i + 1])
        blocks = [sub + tangent, -sub + tangent]
        if a_acc is not None:
            blocks.insert(0, a_acc)
        a_ub = sparse.vstack(blocks, format="csr")
        b_ub = np.concatenate([b_acc, bound, bound])
        if a_ub.shape[0] == 0:
            a_ub = b_ub = None
        gain = _time_gradient(h, b)[free]
        gain /= max(float(gain.max()), 1e-300)  # scaled: the LP's tolerances are absolute
        res = linprog(-gain, A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs-ds")
        if res.status != 0:
            break
        target = b.copy()
        target[free] = np.clip(res.x, floor, upper[free])
        best, t_best = b, t_now
        for alpha in (1.0, 0.75, 0.5, 0.25):
            trial = b + alpha * (target - b)
            t_trial = travel_time(grid, trial, nodes.moving)
            if t_trial < t_best:
                best, t_best = trial, t_trial
        gained = (t_now - t_best) / t_now if np.isfinite(t_now) else 1.0
        b, t_now = best, t_best
        if gained < TOLERANCE:
            break
    return b, iterations


def _time_gradient(h: np.ndarray, b: np.ndarray) -> np.ndarray:
    """-dT/db (N+1,) at b, the intervals' widths `h` (N,) weighted (`time_weights`): how much
    travel time each node's b saves, per unit of b."""
    r = np.sqrt(np.maximum(b, 0.0))
    s = np.maximum(r[:-1] + r[1:], 1e-300)
    per = h / s**2  # d/dr of 2h/(r_i + r_(i+1)) is -2h/s^2; dr/db = 1/(2r)
    g = np.zeros_like(b)
    g[:-1] += per
    g[1:] += per
    return g / np.maximum(r, 1e-300)


class NodeAccelerations:
    """Per channel, its acceleration at each node of `grid` from the interval after it and from
    the one before, as matrices (N+1, N+1) acting on b: built once per grid and set of nodes at
    rest (`fixed`, (N+1,) bool), and shared by every round of the profile on that grid."""

    def __init__(self, curves: PathCurves, grid: np.ndarray) -> None:
        self.curves, self.grid = curves, grid
        self.moving = moving_nodes(np.abs(curves.evaluate(grid, 1)))
        self._by_fixed: dict[bytes, list] = {}

    def __call__(self, fixed: np.ndarray) -> list:
        key = np.ascontiguousarray(fixed, bool).tobytes()
        if key not in self._by_fixed:
            self._by_fixed[key] = _accelerations(self.curves, self.grid, fixed)
        return self._by_fixed[key]


def _accelerations(curves: PathCurves, grid: np.ndarray, fixed: np.ndarray):
    from scipy import sparse

    after_d, before_d = _first_differences(grid, np.flatnonzero(fixed))
    span = grid[-1] - grid[0]
    q_after = [curves.evaluate(grid, nu) for nu in (1, 2)]
    q_before = [curves.evaluate(np.maximum(grid - 1e-9 * span, grid[0]), nu) for nu in (1, 2)]
    out = []
    for c in range(q_after[0].shape[1]):
        a_after = sparse.diags(q_after[1][:, c]) + sparse.diags(0.5 * q_after[0][:, c]) @ after_d
        a_before = (sparse.diags(q_before[1][:, c])
                    + sparse.diags(0.5 * q_before[0][:, c]) @ before_d)  # fmt: skip
        out.append((a_after.tocsr(), a_before.tocsr()))
    return out


def jerk_ratio(nodes: NodeAccelerations, b: np.ndarray) -> float:
    """The largest |delta a_i| / dt_i / J over the intervals and jerk-limited channels of the
    profile b on the grid of `nodes` (the discretized jerk of `jerk_profile`)."""
    curves, grid = nodes.curves, nodes.grid
    fixed = b <= 0.0
    r = np.sqrt(np.maximum(b, 0.0))
    s = r[:-1] + r[1:]
    dt = 2 * np.diff(grid) * time_weights(b, nodes.moving) / np.where(s > 0, s, np.inf)
    worst = 0.0
    for ch, (a_after, a_before) in zip(curves.path.channels, nodes(fixed),
                                       strict=True):  # fmt: skip
        if ch.limits.jerk is None:
            continue
        da = np.abs(a_before[1:] @ b - a_after[:-1] @ b)
        j = np.divide(da, dt, out=np.zeros_like(da), where=dt > 0)
        worst = max(worst, float(j.max(initial=0.0)) / ch.limits.jerk)
    return worst


def c2_law(grid: np.ndarray, b: np.ndarray, start_s: float, moving: np.ndarray) -> PiecewiseCubic:
    """u(t) from the profile b = u'^2 on the grid: node times from u' = sqrt(b) (b linear on
    each interval; u as t^3 next to a stop where `moving`, `time_weights`), then between every
    two nodes at rest (the ends, and the stops inside) the C2 cubic spline through (t_k, u_k)
    at rest at both of its ends (u' = 0), where `moving` (N+1,) says some channel moves with u
    (q_u != 0) also with u'' = 0, so that no channel's acceleration q_u u'' steps there
    (`_rest_spline`): u is C2 everywhere and its third derivative bounded."""
    r = np.sqrt(np.maximum(b, 0.0))
    dt = 2 * np.diff(grid) * time_weights(b, moving) / (r[:-1] + r[1:])
    t = start_s + np.concatenate([[0.0], np.cumsum(dt)])
    rest = np.flatnonzero(b <= 0.0)
    rest = np.unique(np.concatenate([[0], rest, [grid.size - 1]]))
    coeffs = np.zeros((4, grid.size - 1))
    for lo, hi in zip(rest[:-1], rest[1:], strict=True):
        coeffs[:, lo:hi] = _rest_spline(t[lo : hi + 1], grid[lo : hi + 1],
                                        bool(moving[lo]), bool(moving[hi]))  # fmt: skip
    return PiecewiseCubic(t, coeffs[:, :, None])


def _rest_spline(t: np.ndarray, y: np.ndarray, still_lo: bool, still_hi: bool) -> np.ndarray:
    """Power coefficients (4, m) (highest first) of the cubic spline through (t_k, y_k),
    k = 0..m, C2, with y' = 0 at both ends and also y'' = 0 at an end marked `still_*`. Each
    extra end condition is paid for by leaving the node next to that end free (y_1, y_(m-1)).
    Unknowns: the second derivatives M_0..M_m, then the free y's."""
    from scipy.interpolate import CubicSpline

    m = t.size - 1
    h = np.diff(t)
    if m < 3 or not (still_lo or still_hi):
        return CubicSpline(t, y, bc_type=((1, 0.0), (1, 0.0))).c
    free = [k for k, on in ((1, still_lo), (m - 1, still_hi)) if on]
    iy = {k: m + 1 + i for i, k in enumerate(free)}  # the unknown column of a free y
    n = m + 1 + len(free)
    mat = np.zeros((n, n))
    rhs = np.zeros(n)

    def add_y(row: int, k: int, weight: float) -> None:
        if k in iy:
            mat[row, iy[k]] += weight
        else:
            rhs[row] -= weight * y[k]

    for k in range(1, m):  # C2 at the inner nodes
        row = k - 1
        mat[row, k - 1] += h[k - 1]
        mat[row, k] += 2 * (h[k - 1] + h[k])
        mat[row, k + 1] += h[k]
        add_y(row, k + 1, -6 / h[k])
        add_y(row, k, 6 / h[k] + 6 / h[k - 1])
        add_y(row, k - 1, -6 / h[k - 1])
    row = m - 1
    # y'(t_0) = (y_1 - y_0)/h_0 - h_0 (2 M_0 + M_1)/6 = 0
    mat[row, 0], mat[row, 1] = -h[0] / 3, -h[0] / 6
    add_y(row, 1, 1 / h[0])
    add_y(row, 0, -1 / h[0])
    # y'(t_m) = (y_m - y_(m-1))/h + h (M_(m-1) + 2 M_m)/6 = 0
    mat[row + 1, m - 1], mat[row + 1, m] = h[-1] / 6, h[-1] / 3
    add_y(row + 1, m, 1 / h[-1])
    add_y(row + 1, m - 1, -1 / h[-1])
    row += 2
    for on, k in ((still_lo, 0), (still_hi, m)):
        if on:  # M_k = 0
            mat[row, k] = 1.0
            row += 1
    sol = np.linalg.solve(mat, rhs) if n <= 400 else _solve_sparse(mat, rhs)
    big_m = sol[: m + 1]
    yy = y.astype(float).copy()
    for k, col in iy.items():
        yy[k] = sol[col]
    c3 = (big_m[1:] - big_m[:-1]) / (6 * h)
    c2 = big_m[:-1] / 2
    c1 = (yy[1:] - yy[:-1]) / h - h * (2 * big_m[:-1] + big_m[1:]) / 6
    return np.stack([c3, c2, c1, yy[:-1]])


def _solve_sparse(mat: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    from scipy import sparse
    from scipy.sparse.linalg import spsolve

    return spsolve(sparse.csc_matrix(mat), rhs)


def acceleration_stops(curves: PathCurves, grid: np.ndarray) -> np.ndarray:
    """Grid indices of the knots of `acceleration_step_knots`."""
    knots = acceleration_step_knots(curves)
    return np.unique([int(np.argmin(np.abs(grid - k))) for k in knots]).astype(int)


def acceleration_step_knots(curves: PathCurves) -> np.ndarray:
    """Inner knots (u) where a jerk-limited channel's second derivative jumps (a C1 knot): its
    acceleration would step there while moving, so with a jerk limit the path stops there.
    `curves` may be seen with its produced channels (`fastest._WithProduced`): a look-at's pan
    steps where the camera path's second derivative does."""
    jerked = [c for c, ch in enumerate(curves.path.channels) if ch.limits.jerk is not None]
    lo, hi = curves.interval
    knots = np.unique(np.concatenate([c.breakpoints for c in curves.channels]))
    knots = knots[(knots > lo) & (knots < hi)]
    if not jerked or knots.size == 0:
        return np.zeros(0)
    left = curves.evaluate(knots - 1e-9 * (hi - lo), 2)[:, jerked]
    right = curves.evaluate(knots, 2)[:, jerked]
    scale = np.maximum(np.maximum(np.abs(left), np.abs(right)), 1e-300)
    return knots[np.any(np.abs(right - left) > 1e-6 * scale, axis=1)]
