"""Section 14: conversion between the power, Hermite, Bezier and uniform B-spline forms of a
segment and of a whole `PiecewiseCubic`, against independently written formulas."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from motionpath.errors import InputError
from motionpath.splines import PiecewiseCubic
from motionpath.splines.basis import (
    BSPLINE,
    FORMS,
    beta_matrix,
    conversion_matrix,
    convert_segment,
    curve_from_geometry,
    segment_geometry,
)

PAIRS = list(itertools.permutations(FORMS, 2))
finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


def power_of(geometry: np.ndarray, form: str) -> np.ndarray:
    """[a, b, c, d] of x(u) from each form's own definition, written out (not the matrices)."""
    g = geometry
    if form == "power":
        return g
    if form == "hermite":  # x(0)=p0, x(1)=p1, x'(0)=d0, x'(1)=d1
        p0, p1, d0, d1 = g
        return np.stack([2 * p0 - 2 * p1 + d0 + d1, -3 * p0 + 3 * p1 - 2 * d0 - d1, d0, p0])
    if form == "bezier":  # sum of Bernstein polynomials, expanded
        p0, p1, p2, p3 = g
        return np.stack([-p0 + 3 * p1 - 3 * p2 + p3, 3 * p0 - 6 * p1 + 3 * p2, 3 * (p1 - p0), p0])
    # uniform B-spline blending functions (1-u)^3/6, (3u^3-6u^2+4)/6, (-3u^3+3u^2+3u+1)/6, u^3/6
    p0, p1, p2, p3 = g
    return np.stack(
        [
            (-p0 + 3 * p1 - 3 * p2 + p3) / 6,
            (3 * p0 - 6 * p1 + 3 * p2) / 6,
            (-3 * p0 + 3 * p2) / 6,
            (p0 + 4 * p1 + p2) / 6,
        ]
    )


@pytest.mark.parametrize("form", FORMS)
def test_each_basis_matrix_is_its_forms_definition(form):
    g = np.random.default_rng(1).normal(size=(4, 7, 3))
    np.testing.assert_allclose(convert_segment(g, form, "power"), power_of(g, form), atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(
    geometry=arrays(np.float64, (4, 3, 2), elements=finite),
    pair=st.sampled_from(PAIRS),
)
def test_every_pair_round_trips_to_1e12(geometry, pair):
    source, target = pair
    there = convert_segment(geometry, source, target)
    back = convert_segment(there, target, source)
    scale = max(1.0, float(np.max(np.abs(geometry))))
    assert np.max(np.abs(back - geometry)) <= 1e-12 * scale
    # and the converted geometry is the same cubic
    np.testing.assert_allclose(
        power_of(there, target), power_of(geometry, source), atol=1e-12 * scale
    )


def test_conversion_matrices_compose_and_invert():
    for a, b, c in itertools.permutations(FORMS, 3):
        np.testing.assert_allclose(
            conversion_matrix(b, c) @ conversion_matrix(a, b), conversion_matrix(a, c), atol=1e-13
        )
        np.testing.assert_allclose(
            conversion_matrix(b, a) @ conversion_matrix(a, b), np.eye(4), atol=1e-13
        )
    with pytest.raises(InputError, match="unknown segment form 'nurbs'"):
        conversion_matrix("nurbs", "power")


@st.composite
def curves(draw):
    steps = draw(st.lists(st.floats(0.01, 5.0), min_size=1, max_size=8))
    bp = np.concatenate([[draw(st.floats(-100, 100))], np.array(steps)])
    bp = np.cumsum(bp)
    axes = draw(st.integers(1, 3))
    coeffs = draw(arrays(np.float64, (4, bp.size - 1, axes), elements=finite))
    return PiecewiseCubic(bp, coeffs)


@settings(max_examples=60, deadline=None)
@given(curve=curves(), form=st.sampled_from(list(FORMS)))
def test_whole_curves_round_trip_through_every_form(curve, form):
    geometry = segment_geometry(curve, form)
    assert geometry.shape == (4, curve.segments, curve.axes)
    back = curve_from_geometry(curve.breakpoints, geometry, form)
    np.testing.assert_array_equal(back.breakpoints, curve.breakpoints)
    t = np.linspace(*curve.interval, 57)
    scale = max(1.0, float(np.max(np.abs(curve(t)))))
    assert np.max(np.abs(back(t) - curve(t))) <= 1e-12 * scale


def test_bezier_and_bspline_geometry_of_a_curve_evaluate_it():
    rng = np.random.default_rng(4)
    bp = np.cumsum(rng.uniform(0.2, 2.0, 6))
    curve = PiecewiseCubic(bp, rng.normal(size=(4, 5, 2)))
    h = np.diff(bp)
    u = np.linspace(0, 0.99, 11)  # the random curve jumps at its knots: stay inside
    bern = np.stack([(1 - u) ** 3, 3 * u * (1 - u) ** 2, 3 * u**2 * (1 - u), u**3], axis=1)
    bsp = (
        np.stack(
            [(1 - u) ** 3, 3 * u**3 - 6 * u**2 + 4, -3 * u**3 + 3 * u**2 + 3 * u + 1, u**3], axis=1
        )
        / 6
    )
    bez, bs = segment_geometry(curve, "bezier"), segment_geometry(curve, "bspline")
    for k in range(5):
        expected = curve(bp[k] + u * h[k])
        np.testing.assert_allclose(bern @ bez[:, k], expected, atol=1e-11)
        np.testing.assert_allclose(bsp @ bs[:, k], expected, atol=1e-11)
    hermite = segment_geometry(curve, "hermite")  # [p_k, p_k+1, v_k h, v_k+1 h]
    np.testing.assert_allclose(hermite[2, 1], curve(bp[1], 1)[0] * h[1], atol=1e-11)


def test_beta_matrix_is_barskys_and_b_spline_at_unit_bias_zero_tension():
    np.testing.assert_allclose(beta_matrix(1.0, 0.0), BSPLINE, atol=1e-15)
    rng = np.random.default_rng(5)
    for b1, b2 in [(2.0, 0.0), (0.5, 3.0), (1.7, 10.0)]:
        m = beta_matrix(b1, b2)
        v = rng.normal(size=(5, 2))
        left, right = m @ v[:4], m @ v[1:]  # segments sharing the joint between them
        d = lambda c, nu, u: np.polyval(np.polyder(c, nu), u)  # noqa: E731
        for ax in range(2):
            lc, rc = left[:, ax], right[:, ax]
            assert d(rc, 0, 0) == pytest.approx(d(lc, 0, 1), abs=1e-12)
            assert d(rc, 1, 0) == pytest.approx(b1 * d(lc, 1, 1), abs=1e-12)
            assert d(rc, 2, 0) == pytest.approx(b1**2 * d(lc, 2, 1) + b2 * d(lc, 1, 1), abs=1e-12)
        np.testing.assert_allclose(m.sum(axis=1), [0, 0, 0, 1], atol=1e-15)  # sums to one
    with pytest.raises(InputError, match="beta1 must be > 0"):
        beta_matrix(0.0, 1.0)
