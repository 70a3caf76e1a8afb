"""`ends: rest`: a curve that starts and stops with zero velocity AND zero acceleration.

A cubic spline has one end condition per end: `clamped` gives zero velocity but leaves an
acceleration step from rest (a jerk spike on the machine), `natural` zero acceleration but a
velocity step. For both, the first and the last segment are each replaced by three cubic pieces
on equal thirds, joined C2, that keep the segment's position, velocity and acceleration at its
inner key (so that key's class is unchanged: C2 inside a natural spline) and start (stop) at its
outer key with zero velocity and acceleration. This is the standard remedy of adding knots near
the ends to carry the extra end conditions (de Boor, "A Practical Guide to Splines", 2001,
ch. IV, end conditions); the inside of the curve is untouched.

Per end piece: nodes s_0..s_3, values P and velocities V (the Hermite form, Eq. 9-16 of the
chapter), P_1, P_2, V_1, V_2 unknown; four linear equations: the acceleration at s_0 and at s_3
as given, and equal accelerations on both sides of s_1 and s_2.
"""

from __future__ import annotations

import numpy as np

from motionpath.splines.hermite import hermite_curve
from motionpath.splines.piecewise import PiecewiseCubic


def _acceleration_rows(h: float) -> tuple[np.ndarray, np.ndarray]:
    """Rows (3, 8) over z = (P_0..P_3, V_0..V_3): the acceleration at the start and at the end
    of each of the three pieces of step h."""
    start = np.zeros((3, 8))
    end = np.zeros((3, 8))
    for i in range(3):
        start[i, [i, i + 1, 4 + i, 5 + i]] = [-6 / h**2, 6 / h**2, -4 / h, -2 / h]
        end[i, [i, i + 1, 4 + i, 5 + i]] = [6 / h**2, -6 / h**2, 2 / h, 4 / h]
    return start, end


def rest_piece(
    time_s: tuple[float, float],
    position: np.ndarray,
    velocity: np.ndarray,
    acceleration: np.ndarray,
) -> PiecewiseCubic:
    """Three C2 cubic pieces on equal thirds of [time_s[0], time_s[1]] with the given position,
    velocity and acceleration (2, axes) at both ends."""
    t0, t1 = time_s
    h = (t1 - t0) / 3.0
    start, end = _acceleration_rows(h)
    rows = np.stack([start[0], end[0] - start[1], end[1] - start[2], end[2]])  # (4, 8)
    rhs_acc = np.stack([acceleration[0], np.zeros_like(acceleration[0]),
                        np.zeros_like(acceleration[0]), acceleration[1]])  # fmt: skip
    unknown = [1, 2, 5, 6]  # P_1, P_2, V_1, V_2
    known = [0, 3, 4, 7]  # P_0, P_3, V_0, V_3
    z_known = np.stack([position[0], position[1], velocity[0], velocity[1]])  # (4, axes)
    x = np.linalg.solve(rows[:, unknown], rhs_acc - rows[:, known] @ z_known)
    p = np.stack([position[0], x[0], x[1], position[1]])
    v = np.stack([velocity[0], x[2], x[3], velocity[1]])
    nodes = t0 + (t1 - t0) * (np.arange(4) / 3.0)  # as `rest_end_times` computes them
    nodes[0], nodes[-1] = t0, t1
    return hermite_curve(nodes, p, v, v)


def rest_end_times(key_times_s: np.ndarray) -> np.ndarray:
    """The breakpoints `with_rest_ends` adds to a curve with these keys (the thirds of its first
    and last segment)."""
    t = np.asarray(key_times_s, dtype=float)
    thirds = np.arange(4)[1:3] / 3.0
    first = t[0] + (t[1] - t[0]) * thirds
    if t.size == 2:
        return first
    return np.concatenate([first, t[-2] + (t[-1] - t[-2]) * thirds])


def _state(curve: PiecewiseCubic, knot: int, side: str) -> tuple[np.ndarray, ...]:
    return tuple(curve.one_sided(knot, nu, side) for nu in range(3))


def with_rest_ends(curve: PiecewiseCubic) -> PiecewiseCubic:
    """`curve` (open, any axes) with its first and last segment replaced by rest pieces."""
    bp, segs = curve.breakpoints, curve.segments
    rest = np.zeros(curve.axes)
    if segs == 1:
        p0, p1 = curve.one_sided(0, 0, "right"), curve.one_sided(1, 0, "left")
        piece = rest_piece((bp[0], bp[1]), np.stack([p0, p1]), np.stack([rest, rest]),
                           np.stack([rest, rest]))  # fmt: skip
        return piece
    p1, v1, a1 = _state(curve, 1, "left")
    first = rest_piece((bp[0], bp[1]), np.stack([curve.one_sided(0, 0, "right"), p1]),
                       np.stack([rest, v1]), np.stack([rest, a1]))  # fmt: skip
    pn, vn, an = _state(curve, segs - 1, "right")
    last = rest_piece((bp[-2], bp[-1]), np.stack([pn, curve.one_sided(segs, 0, "left")]),
                      np.stack([vn, rest]), np.stack([an, rest]))  # fmt: skip
    breakpoints = np.concatenate([first.breakpoints[:-1], bp[1:-1], last.breakpoints[1:]])
    coeffs = np.concatenate([first.coeffs, curve.coeffs[:, 1:-1], last.coeffs], axis=1)
    return PiecewiseCubic(breakpoints, coeffs)
