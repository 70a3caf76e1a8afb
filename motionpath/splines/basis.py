"""Basis matrices of the chapter "Spline Representations" (sections 4, 7, 8, 10, 12) and
conversions between representations (its section 14).

A segment in the power basis is the column C = [a, b, c, d] of x(u) = a u^3 + b u^2 + c u + d,
0 <= u <= 1, and C = M_spline . M_geom (Eq. 4). Section 14's conversion between two forms of one
segment is M_geom2 = M_spline2^-1 . M_spline1 . M_geom1; `conversion_matrix` gives that matrix for
every pair of `FORMS` (power, Hermite, Bezier, uniform cubic B-spline), all exact (the four
matrices are invertible). `segment_geometry` / `curve_from_geometry` do it for a whole
`PiecewiseCubic`, segment by segment in its unit parameter u = (t - t_k) / h_k.
"""

from __future__ import annotations

import numpy as np

from motionpath.errors import InputError
from motionpath.splines.piecewise import PiecewiseCubic

#: Hermite matrix M_H (Eq. 14): geometry [p_k, p_k+1, Dp_k, Dp_k+1].
HERMITE = np.array(
    [
        [2.0, -2.0, 1.0, 1.0],
        [-3.0, 3.0, -2.0, -1.0],
        [0.0, 0.0, 1.0, 0.0],
        [1.0, 0.0, 0.0, 0.0],
    ]
)
HERMITE.flags.writeable = False

#: Bezier matrix M_Bez: geometry [p0, p1, p2, p3] (the four control points).
BEZIER = np.array(
    [
        [-1.0, 3.0, -3.0, 1.0],
        [3.0, -6.0, 3.0, 0.0],
        [-3.0, 3.0, 0.0, 0.0],
        [1.0, 0.0, 0.0, 0.0],
    ]
)
BEZIER.flags.writeable = False


def cardinal_matrix(tension: float) -> np.ndarray:
    """Cardinal matrix M_C (Eq. 19) with s = (1 - t)/2; geometry [p_k-1, p_k, p_k+1, p_k+2]."""
    s = (1.0 - tension) / 2.0
    return np.array(
        [
            [-s, 2.0 - s, s - 2.0, s],
            [2.0 * s, s - 3.0, 3.0 - 2.0 * s, -s],
            [-s, 0.0, s, 0.0],
            [0.0, 1.0, 0.0, 0.0],
        ]
    )


def kochanek_bartels_tangents(
    points: np.ndarray, tension: float, continuity: float, bias: float
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 21 for one section: (P'(0), P'(1)) from points [p_k-1, p_k, p_k+1, p_k+2] (4, axes).

    One t, c, b for the section, exactly as the chapter writes it (its sign of c).
    """
    p = np.asarray(points, dtype=float)
    t, c, b = tension, continuity, bias
    d0 = 0.5 * (1 - t) * ((1 + b) * (1 - c) * (p[1] - p[0]) + (1 - b) * (1 + c) * (p[2] - p[1]))
    d1 = 0.5 * (1 - t) * ((1 + b) * (1 + c) * (p[2] - p[1]) + (1 - b) * (1 - c) * (p[3] - p[2]))
    return d0, d1


def power_from_hermite(geometry: np.ndarray) -> np.ndarray:
    """[a, b, c, d] from Hermite geometry [p_k, p_k+1, Dp_k, Dp_k+1] (4, ...)."""
    return np.tensordot(HERMITE, geometry, axes=1)


def hermite_from_power(power: np.ndarray) -> np.ndarray:
    """Hermite geometry [P(0), P(1), P'(0), P'(1)] from [a, b, c, d] (4, ...)."""
    a, b, c, d = power
    return np.stack([d, a + b + c + d, c, 3 * a + 2 * b + c])


def bezier_from_power(power: np.ndarray) -> np.ndarray:
    """The four Bezier control points of a segment from [a, b, c, d] (4, ...)."""
    return np.tensordot(np.linalg.inv(BEZIER), power, axes=1)


def power_from_bezier(control_points: np.ndarray) -> np.ndarray:
    """[a, b, c, d] from the four Bezier control points (4, ...)."""
    return np.tensordot(BEZIER, control_points, axes=1)


def bezier_from_hermite(geometry: np.ndarray) -> np.ndarray:
    """Bezier control points from Hermite geometry: p0, p0 + Dp0/3, p1 - Dp1/3, p1."""
    p0, p1, d0, d1 = geometry
    return np.stack([p0, p0 + d0 / 3.0, p1 - d1 / 3.0, p1])


def unit_power_coefficients(coeffs: np.ndarray, duration_s: np.ndarray) -> np.ndarray:
    """Convert time-domain segment coefficients (4, S, axes) to the unit parameter u = x/dt."""
    h = np.asarray(duration_s, dtype=float)[None, :, None]
    scale = np.concatenate([h**3, h**2, h, np.ones_like(h)], axis=0)
    return coeffs * scale


def time_power_coefficients(unit_coeffs: np.ndarray, duration_s: np.ndarray) -> np.ndarray:
    """Inverse of `unit_power_coefficients`: [a, b, c, d] in u -> coefficients in seconds."""
    h = np.asarray(duration_s, dtype=float)[None, :, None]
    scale = np.concatenate([h**3, h**2, h, np.ones_like(h)], axis=0)
    return unit_coeffs / scale


#: Power basis: the geometry is the coefficient column [a, b, c, d] itself.
POWER = np.eye(4)
POWER.flags.writeable = False

#: Uniform cubic B-spline matrix M_B (section 10, the periodic cubic B-spline; Bartels, Beatty
#: and Barsky, "An Introduction to Splines for Use in Computer Graphics" (1987), Eq. 4.3):
#: geometry [p_k-1, p_k, p_k+1, p_k+2], the four control points of one segment.
BSPLINE = (
    np.array(
        [
            [-1.0, 3.0, -3.0, 1.0],
            [3.0, -6.0, 3.0, 0.0],
            [-3.0, 0.0, 3.0, 0.0],
            [1.0, 4.0, 1.0, 0.0],
        ]
    )
    / 6.0
)
BSPLINE.flags.writeable = False

#: The exact forms one cubic segment converts between, with their basis matrices.
FORMS: dict[str, np.ndarray] = {
    "power": POWER,
    "hermite": HERMITE,
    "bezier": BEZIER,
    "bspline": BSPLINE,
}

# Exact inverses (rational entries; M^-1 . M = I to rounding), used for M_2^-1 . M_1.
_INVERSES: dict[str, np.ndarray] = {
    "power": np.eye(4),
    # Hermite geometry [P(0), P(1), P'(0), P'(1)] of a power column (the constraint matrix, Eq. 13)
    "hermite": np.array([[0, 0, 0, 1], [1, 1, 1, 1], [0, 0, 1, 0], [3, 2, 1, 0]], float),
    # Bezier points of a power column: p0 = d, p1 = d + c/3, p2 = d + 2c/3 + b/3, p3 = a+b+c+d
    "bezier": np.array([[0, 0, 0, 1], [0, 0, 1 / 3, 1], [0, 1 / 3, 2 / 3, 1], [1, 1, 1, 1]], float),
    # B-spline control points of a power column (the inverse of M_B, exact in thirds)
    "bspline": np.array(
        [[0, 2 / 3, -1, 1], [0, -1 / 3, 0, 1], [0, 2 / 3, 1, 1], [6, 11 / 3, 2, 1]], float
    ),
}


def beta_matrix(beta1: float, beta2: float) -> np.ndarray:
    """Barsky's uniformly shaped beta-spline matrix M_beta (section 12; B. A. Barsky and
    J. C. Beatty, "Local control of bias and tension in beta-splines", ACM TOG 2 (1983), and
    Bartels, Beatty and Barsky (1987), ch. 14), geometry [p_k-1, p_k, p_k+1, p_k+2]:

        M_beta = 1/delta [[-2 b1^3, 2(b2 + b1^3 + b1^2 + b1), -2(b2 + b1^2 + b1 + 1), 2],
                          [ 6 b1^3, -3(b2 + 2 b1^3 + 2 b1^2),  3(b2 + 2 b1^2),          0],
                          [-6 b1^3,  6(b1^3 - b1),              6 b1,                    0],
                          [ 2 b1^3,  b2 + 4(b1^2 + b1),         2,                       0]]

    with delta = b2 + 2 b1^3 + 4 b1^2 + 4 b1 + 2; b1 = beta1 > 0 (bias), b2 = beta2 >= 0
    (tension). beta1 = 1, beta2 = 0 is `BSPLINE`.
    """
    b1, b2 = float(beta1), float(beta2)
    if not b1 > 0 or not b2 >= 0:
        raise InputError(f"beta1 must be > 0 and beta2 >= 0, got beta1={b1:g}, beta2={b2:g}")
    delta = b2 + 2 * b1**3 + 4 * b1**2 + 4 * b1 + 2
    return (
        np.array(
            [
                [-2 * b1**3, 2 * (b2 + b1**3 + b1**2 + b1), -2 * (b2 + b1**2 + b1 + 1), 2],
                [6 * b1**3, -3 * (b2 + 2 * b1**3 + 2 * b1**2), 3 * (b2 + 2 * b1**2), 0],
                [-6 * b1**3, 6 * (b1**3 - b1), 6 * b1, 0],
                [2 * b1**3, b2 + 4 * (b1**2 + b1), 2, 0],
            ]
        )
        / delta
    )


def _form(name: str) -> str:
    if name not in FORMS:
        raise InputError(f"unknown segment form {name!r}; known: {', '.join(FORMS)}")
    return name


def conversion_matrix(source: str, target: str) -> np.ndarray:
    """M_target^-1 . M_source (4, 4) (section 14): geometry of `source` form -> `target` form."""
    return _INVERSES[_form(target)] @ FORMS[_form(source)]


def convert_segment(geometry: np.ndarray, source: str, target: str) -> np.ndarray:
    """One (or many) segments' geometry (4, ...) from `source` form to `target` form, exactly
    (section 14); forms are the keys of `FORMS`. Geometry is in the unit parameter u."""
    return np.tensordot(conversion_matrix(source, target), np.asarray(geometry, float), axes=1)


def segment_geometry(curve: PiecewiseCubic, form: str) -> np.ndarray:
    """Each segment of `curve` as `form` geometry (4, segments, axes) in its unit parameter
    u = (t - t_k) / h_k: e.g. "bezier" gives the 4 Bezier points of every segment, "bspline"
    the 4 B-spline control points that make exactly that segment, "hermite" [p_k, p_k+1,
    Dp_k, Dp_k+1] with Dp = velocity * h_k (unit)."""
    unit = unit_power_coefficients(curve.coeffs, np.diff(curve.breakpoints))
    return convert_segment(unit, "power", form)


def curve_from_geometry(breakpoints: np.ndarray, geometry: np.ndarray, form: str) -> PiecewiseCubic:
    """The `PiecewiseCubic` whose segment k over [breakpoints[k], breakpoints[k+1]] (s) is the
    `form` geometry[:, k] (4, segments, axes) in its unit parameter; inverse of
    `segment_geometry`."""
    bp = np.asarray(breakpoints, dtype=float)
    g = np.asarray(geometry, dtype=float)
    if g.ndim != 3 or g.shape[0] != 4 or g.shape[1] != bp.size - 1:
        raise InputError(f"`geometry` must have shape (4, {bp.size - 1}, axes), got {g.shape}")
    unit = convert_segment(g, form, "power")
    return PiecewiseCubic(bp, time_power_coefficients(unit, np.diff(bp)))
