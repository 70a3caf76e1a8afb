"""Cubic beta-splines ("Spline Representations", section 12) with bias beta1 and tension beta2,
constant (uniformly shaped) or per key (discretely shaped), as an exact `PiecewiseCubic`.

A beta-spline approximates its control points V_0..V_n like a B-spline. Its segments meet with
geometric, not parametric, continuity: at joint i, in the unit parameter u of each segment,

    Q_i(0) = Q_i-1(1),   Q_i'(0) = b1 Q_i-1'(1),   Q_i''(0) = b1^2 Q_i-1''(1) + b2 Q_i-1'(1)

(Barsky's beta-constraints: G2, the unit tangent and curvature agree; B. A. Barsky, "The
Beta-spline", thesis, Utah 1981; Bartels, Beatty and Barsky, "An Introduction to Splines for Use
in Computer Graphics" (1987), ch. 14). beta1 = 1, beta2 = 0 is the uniform cubic B-spline.

**Construction.** With constant beta1, beta2, segment i (geometry [V_i-1, V_i, V_i+1, V_i+2]) is
Barsky's matrix form `basis.beta_matrix(beta1, beta2)` . geometry. We build the same curve in
Bezier form, which also takes a beta1/beta2 per joint (a discretely shaped beta-spline, Barsky
and Beatty, ACM TOG 2 (1983); geometrically as in W. Boehm, "Curvature continuous curves and
surfaces", CAGD 2 (1985)): the two inner Bezier points of segment i lie on the leg V_i V_i+1,

    b_i,1 = V_i + r_i (V_i+1 - V_i),   b_i,2 = V_i + s_i (V_i+1 - V_i),   s_i = A_i r_i,
    r_i = (B_i+1 - 1) / (A_i B_i+1 - 1),
    A_j = ((1 + b1_j)^2 + b2_j / 2) / (1 + b1_j),
    B_j = (b1_j (1 + b1_j)^2 + b2_j / 2) / (b1_j^2 (1 + b1_j)),

and the joint point divides the two inner points beside it in the ratio 1 : b1_i,

    J_i = (b1_i b_i-1,2 + b_i,1) / (1 + b1_i).

These fractions are what the three beta-constraints at a joint demand of Bezier points on the
two legs through V_i (derived in docs/splines.md), so every joint is G2 with its own beta1,
beta2; each control point moves four segments, and the weights sum to one (affine invariance).
With constant betas this is exactly M_beta (tested). Continuously shaped beta-splines (betas
varying within a segment) are not cubic and are not built.

**Time.** Segment i is mapped linearly onto [t_i, t_i+1], the times of keys i and i+1, so it is
a `PiecewiseCubic` segment. The time velocity then changes at joint i by the factor
b1_i h_i-1 / h_i (h: the segment durations) and the acceleration by the b2 term: a beta-spline
is G2 but in general only C0 in time, and `check` reports that.

**Ends.** Open: the curve starts at V_0 and ends at V_n (the phantom inner points
V_0 - r_0 (V_1 - V_0) / b1_0 and its mirror at the end; with beta1 = 1, beta2 = 0 the phantom
vertices 2 V_0 - V_1 and 2 V_n - V_n-1 of a uniform B-spline); it does not start at rest.
Closed: the control points wrap round with the loop's offset V_n - V_0, as for every closed
channel.
"""

from __future__ import annotations

import numpy as np

from motionpath.errors import InputError
from motionpath.splines.basis import power_from_bezier, time_power_coefficients
from motionpath.splines.piecewise import PiecewiseCubic


def _shape(beta: np.ndarray | float, count: int, name: str) -> np.ndarray:
    b = np.broadcast_to(np.asarray(beta, dtype=float), (count,)).copy()
    if not np.all(np.isfinite(b)):
        raise InputError(f"`{name}` must be finite")
    return b


def leg_fractions(
    beta1_start: np.ndarray, beta2_start: np.ndarray, beta1_end: np.ndarray, beta2_end: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(r, s) of each leg V_i V_i+1 (S,) from the betas of its joints i and i+1: the inner
    Bezier points are at fractions r < s of the leg from V_i."""
    b1, b2 = beta1_start, beta2_start
    a = ((1 + b1) ** 2 + b2 / 2) / (1 + b1)
    c1, c2 = beta1_end, beta2_end
    b = (c1 * (1 + c1) ** 2 + c2 / 2) / (c1**2 * (1 + c1))
    r = (b - 1) / (a * b - 1)
    return r, a * r


def beta_bezier(
    values: np.ndarray, beta1: np.ndarray | float, beta2: np.ndarray | float, closed: bool
) -> np.ndarray:
    """Bezier points (4, segments, axes) of the beta-spline of control points values (K, axes)
    with beta1 > 0, beta2 >= 0 per key (K,) or scalars; K-1 segments (the last key of a closed
    curve repeats the first: its betas are not used)."""
    v = np.asarray(values, dtype=float)
    if v.ndim == 1:
        v = v[:, None]
    k = v.shape[0]
    if k < (4 if closed else 3):
        raise InputError(
            f"a {'closed ' if closed else ''}beta-spline needs at least {4 if closed else 3} "
            f"keys, got {k}"
        )
    b1 = _shape(beta1, k, "beta1")
    b2 = _shape(beta2, k, "beta2")
    if np.any(b1 <= 0) or np.any(b2 < 0):
        raise InputError("beta1 must be > 0 and beta2 >= 0 at every key")
    n = k - 1  # segments
    if closed:
        b1[n], b2[n] = b1[0], b2[0]
    r, s = leg_fractions(b1[:-1], b2[:-1], b1[1:], b2[1:])
    leg = v[1:] - v[:-1]  # (n, axes)
    inner1 = v[:-1] + r[:, None] * leg
    inner2 = v[:-1] + s[:, None] * leg
    joints = np.empty_like(v)  # J_0..J_n
    w = b1[1:n, None]
    joints[1:n] = (w * inner2[:-1] + inner1[1:]) / (1 + w)
    if closed:
        offset = v[n] - v[0]
        w0 = b1[0]
        joints[0] = (w0 * (inner2[-1] - offset) + inner1[0]) / (1 + w0)
        joints[n] = joints[0] + offset
    else:
        joints[0], joints[n] = v[0], v[n]
    return np.stack([joints[:-1], inner1, inner2, joints[1:]])


def beta_spline_curve(
    time_s: np.ndarray,
    values: np.ndarray,
    beta1: np.ndarray | float = 1.0,
    beta2: np.ndarray | float = 0.0,
    closed: bool = False,
) -> PiecewiseCubic:
    """The beta-spline of keys time_s (K,) s, control values (K, axes), bias beta1 and tension
    beta2 per key (K,) or constant; segment i runs over [t_i, t_i+1] (module docstring)."""
    t = np.asarray(time_s, dtype=float)
    bez = beta_bezier(values, beta1, beta2, closed)
    if t.ndim != 1 or t.size != bez.shape[1] + 1:
        raise InputError(f"`time_s` must have one time per key ({bez.shape[1] + 1})")
    return PiecewiseCubic(t, time_power_coefficients(power_from_bezier(bez), np.diff(t)))
