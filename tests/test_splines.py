"""The spline core against scipy and against the chapter's matrices."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicHermiteSpline, CubicSpline

from motionpath.errors import InputError, OutOfRangeError
from motionpath.splines import (
    FAMILIES,
    PiecewiseCubic,
    build_curve,
    check_in_interval,
    hermite_curve,
)
from motionpath.splines.basis import (
    BEZIER,
    HERMITE,
    bezier_from_hermite,
    bezier_from_power,
    cardinal_matrix,
    hermite_from_power,
    kochanek_bartels_tangents,
    power_from_bezier,
    power_from_hermite,
    unit_power_coefficients,
)
from motionpath.splines.families import APPROXIMATING


def random_keys(seed, n=12, axes=3):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.05, 3.0, n)) - 1.0
    return t, rng.normal(scale=10.0, size=(n, axes))


def rel_err(a, b):
    return np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300)


@pytest.mark.parametrize("seed", range(5))
def test_natural_equals_scipy_natural_cubic_spline(seed):
    t, p = random_keys(seed)
    ours = build_curve("natural", t, p, ends="natural")
    ref = CubicSpline(t, p, bc_type="natural")
    x = np.linspace(t[0], t[-1], 2001)
    for nu in range(4):
        assert rel_err(ours(x, nu), ref(x, nu)) < 1e-12


def test_clamped_natural_equals_scipy_clamped():
    t, p = random_keys(7)
    ours = build_curve("natural", t, p, ends="clamped")
    ref = CubicSpline(t, p, bc_type="clamped")
    x = np.linspace(t[0], t[-1], 999)
    assert rel_err(ours(x), ref(x)) < 1e-12
    assert rel_err(ours(x, 2), ref(x, 2)) < 1e-11


def test_periodic_natural_equals_scipy_periodic():
    t, p = random_keys(3, n=9)
    p[-1] = p[0]
    ours = build_curve("natural", t, p, closed=True)
    ref = CubicSpline(t, p, bc_type="periodic")
    x = np.linspace(t[0], t[-1], 1001)
    for nu in range(3):
        assert rel_err(ours(x, nu), ref(x, nu)) < 1e-12


def test_periodic_large_system_uses_cyclic_solver():
    t = np.linspace(0, 10, 700)
    p = np.c_[np.cos(t * 2 * np.pi / 10), np.sin(t * 2 * np.pi / 10)]
    p[-1] = p[0]
    ours = build_curve("natural", t, p, closed=True)
    ref = CubicSpline(t, p, bc_type="periodic")
    x = np.linspace(0, 10, 5000)
    assert rel_err(ours(x, 1), ref(x, 1)) < 1e-10


@pytest.mark.parametrize("seed", range(5))
def test_hermite_equals_scipy_cubic_hermite_spline(seed):
    t, p = random_keys(seed)
    v = np.random.default_rng(seed + 100).normal(size=p.shape)
    ours = build_curve("hermite", t, p, velocity_in=v, velocity_out=v)
    ref = CubicHermiteSpline(t, p, v)
    x = np.linspace(t[0], t[-1], 2001)
    for nu in range(4):
        assert rel_err(ours(x, nu), ref(x, nu)) < 1e-12


def seed_segment(matrix_geometry, u):
    """x(u) = U . M . G evaluated at the unit parameters u."""
    matrix, geometry = matrix_geometry
    powers = np.stack([u**3, u**2, u, np.ones_like(u)], axis=1)
    return powers @ matrix @ geometry


@pytest.mark.parametrize("tension", [0.0, 0.5, -0.4])
def test_cardinal_segments_equal_eq18_on_uniform_keys(tension):
    dt = 0.4
    t = 2.0 + dt * np.arange(9)
    p = np.random.default_rng(1).normal(size=(9, 2))
    curve = build_curve("cardinal", t, p, tension=tension)
    u = np.linspace(0, 1, 11)
    for k in range(1, 7):
        expected = seed_segment((cardinal_matrix(tension), p[k - 1 : k + 3]), u)
        got = curve(t[k] + u * dt)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-13)


def test_catmull_rom_is_cardinal_with_zero_tension():
    t, p = np.arange(6.0), np.random.default_rng(2).normal(size=(6, 1))
    x = np.linspace(0, 5, 101)
    np.testing.assert_array_equal(
        build_curve("catmull-rom", t, p)(x), build_curve("cardinal", t, p, tension=0.0)(x)
    )


@pytest.mark.parametrize("tcb", [(0.0, 0.0, 0.0), (0.3, -0.5, 0.2), (-0.2, 0.7, -0.6)])
def test_kochanek_bartels_segments_equal_eq21_on_uniform_keys(tcb):
    tension, continuity, bias = tcb
    dt = 1.0
    t = np.arange(10) * dt
    p = np.random.default_rng(4).normal(size=(10, 3))
    curve = build_curve("kochanek-bartels", t, p, tension=tension, continuity=continuity, bias=bias)
    u = np.linspace(0, 1, 13)
    for k in range(1, 8):
        d0, d1 = kochanek_bartels_tangents(p[k - 1 : k + 3], tension, continuity, bias)
        geometry = np.stack([p[k], p[k + 1], d0, d1])
        expected = seed_segment((HERMITE, geometry), u)
        np.testing.assert_allclose(curve(t[k] + u * dt), expected, rtol=0, atol=1e-13)


def test_kochanek_bartels_sign_of_continuity_follows_the_chapter():
    """Eq. 21: P'(0) at p_k weights the incoming chord by (1+b)(1-c). With c = 1, b = 0 the
    tangent leaving p_k is (1-t)(p_k+1 - p_k), the outgoing chord (the `splines` library's
    sign would give the incoming one)."""
    t = np.arange(4.0)
    p = np.array([[0.0], [1.0], [3.0], [4.0]])
    curve = build_curve("kochanek-bartels", t, p, continuity=1.0)
    np.testing.assert_allclose(curve.one_sided(1, 1, "right"), p[2] - p[1])
    np.testing.assert_allclose(curve.one_sided(1, 1, "left"), p[1] - p[0])


def test_per_key_tcb_sets_tangents_at_that_key_only():
    t = np.arange(6.0)
    p = np.random.default_rng(5).normal(size=(6, 1))
    tension = np.zeros(6)
    tension[3] = 0.8
    curve = build_curve("kochanek-bartels", t, p, tension=tension)
    base = build_curve("kochanek-bartels", t, p)
    x = np.linspace(0, 2, 50)  # segments 0..1 do not touch key 3
    np.testing.assert_array_equal(curve(x), base(x))
    expected = 0.5 * (1 - 0.8) * (p[4] - p[2])
    np.testing.assert_allclose(curve.one_sided(3, 1, "right"), expected, atol=1e-14)


def test_non_uniform_kb_with_zero_continuity_is_c1_in_time():
    t, p = random_keys(9)
    rng = np.random.default_rng(9)
    curve = build_curve(
        "kochanek-bartels",
        t,
        p,
        tension=rng.uniform(-1, 1, t.size),
        bias=rng.uniform(-1, 1, t.size),
    )
    for k in range(1, t.size - 1):
        np.testing.assert_allclose(
            curve.one_sided(k, 1, "left"), curve.one_sided(k, 1, "right"), atol=1e-9
        )


def test_natural_is_c2_and_catmull_rom_only_c1():
    t, p = random_keys(11, axes=1)
    natural = build_curve("natural", t, p)
    cr = build_curve("catmull-rom", t, p)
    jumps_nat = [
        abs(natural.one_sided(k, 2, "right") - natural.one_sided(k, 2, "left"))
        for k in range(1, t.size - 1)
    ]
    jumps_cr = [
        abs(cr.one_sided(k, 2, "right") - cr.one_sided(k, 2, "left")) for k in range(1, t.size - 1)
    ]
    assert max(jumps_nat) < 1e-9
    assert max(jumps_cr) > 1e-3


def test_end_conditions():
    t, p = random_keys(12, axes=2)
    clamped = build_curve("catmull-rom", t, p, ends="clamped")
    np.testing.assert_allclose(clamped(t[[0, -1]], 1), 0.0, atol=1e-12)
    natural = build_curve("catmull-rom", t, p, ends="natural")
    np.testing.assert_allclose(natural(t[[0, -1]], 2), 0.0, atol=1e-9)


def test_closed_kb_is_periodic_and_turntable_offset_allowed():
    t = np.array([0.0, 1.0, 2.5, 4.0])
    p = np.array([[0.0], [100.0], [250.0], [360.0]])  # a turntable: +360 per loop
    curve = build_curve("kochanek-bartels", t, p, closed=True, tension=0.1)
    np.testing.assert_allclose(curve(0.0, 1), curve(4.0, 1), atol=1e-12)


def test_linear_and_step():
    t = np.array([0.0, 1.0, 3.0])
    p = np.array([[0.0], [2.0], [-2.0]])
    lin = build_curve("linear", t, p)
    np.testing.assert_allclose(lin(np.array([0.5, 2.0])), [[1.0], [0.0]])
    step = build_curve("step", t, p)
    np.testing.assert_allclose(
        step(np.array([0.0, 0.99, 1.0, 2.9, 3.0])), [[0.0], [0.0], [2.0], [2.0], [-2.0]]
    )
    np.testing.assert_array_equal(step(np.array([0.5, 2.0]), 1), 0.0)


def test_no_extrapolation_names_the_time_and_interval():
    curve = build_curve("natural", *random_keys(1))
    with pytest.raises(OutOfRangeError, match=r"time 100.0 s is outside"):
        curve(np.array([curve.interval[0], 100.0]))
    with pytest.raises(OutOfRangeError):
        curve(np.nan)


def test_bad_input_messages_name_the_argument():
    with pytest.raises(InputError, match="strictly increasing"):
        build_curve("natural", np.array([0.0, 1.0, 1.0]), np.zeros((3, 1)))
    with pytest.raises(InputError, match="unknown interpolation 'cubic'"):
        build_curve("cubic", np.array([0.0, 1.0]), np.zeros((2, 1)))
    with pytest.raises(InputError, match="coeffs"):
        PiecewiseCubic(np.array([0.0, 1.0]), np.zeros((4, 2, 1)))
    with pytest.raises(InputError, match="nu"):
        build_curve("natural", np.array([0.0, 1.0]), np.zeros((2, 1)))(0.5, nu=4)


def test_basis_conversions_round_trip():
    rng = np.random.default_rng(3)
    geometry = rng.normal(size=(4, 5, 2))
    power = power_from_hermite(geometry)
    np.testing.assert_allclose(hermite_from_power(power), geometry, atol=1e-13)
    bez = bezier_from_power(power)
    np.testing.assert_allclose(bez, bezier_from_hermite(geometry), atol=1e-13)
    np.testing.assert_allclose(power_from_bezier(bez), power, atol=1e-13)
    # M_H is the inverse of the boundary constraint matrix of Eq. 13
    constraint = np.array([[0, 0, 0, 1], [1, 1, 1, 1], [0, 0, 1, 0], [3, 2, 1, 0]], float)
    np.testing.assert_allclose(HERMITE @ constraint, np.eye(4), atol=1e-15)
    assert BEZIER.shape == (4, 4)


def test_bezier_control_points_of_a_curve_segment_reproduce_it():
    t, p = random_keys(6, axes=2)
    curve = build_curve("catmull-rom", t, p)
    dt = np.diff(t)
    unit = unit_power_coefficients(curve.coeffs, dt)  # (4, S, axes) in u
    bez = bezier_from_power(unit)
    k = 3
    u = np.linspace(0, 1, 9)
    bern = np.stack([(1 - u) ** 3, 3 * u * (1 - u) ** 2, 3 * u**2 * (1 - u), u**3], axis=1)
    np.testing.assert_allclose(bern @ bez[:, k, :], curve(t[k] + u * dt[k]), atol=1e-12)


# ---- property tests -------------------------------------------------------------------------

key_times = st.lists(st.floats(0.01, 5.0), min_size=2, max_size=12).map(
    lambda steps: np.cumsum(steps)
)


@st.composite
def keys(draw, min_keys=2):
    times = draw(key_times.filter(lambda t: t.size >= min_keys))
    values = np.array(
        draw(st.lists(st.floats(-1e3, 1e3), min_size=times.size, max_size=times.size))
    )
    return times, values[:, None]


@settings(max_examples=60, deadline=None)
@given(
    keys(),
    st.sampled_from([f for f in FAMILIES if f not in APPROXIMATING]),
    st.sampled_from(["natural", "clamped"]),
)
def test_every_family_passes_through_its_keys(k, family, ends):
    """Every interpolating family (B-, beta-splines and NURBS approximate: tests/test_bspline.py,
    tests/test_nurbs.py)."""
    t, p = k
    curve = build_curve(family, t, p, ends=ends, tension=0.3, bias=-0.2, continuity=0.1)
    scale = 1.0 + np.max(np.abs(p))
    np.testing.assert_allclose(curve(t), p, atol=1e-9 * scale)


@settings(max_examples=60, deadline=None)
@given(
    keys(min_keys=3),
    st.sampled_from(["natural", "cardinal", "catmull-rom", "kochanek-bartels", "hermite"]),
    st.floats(-1, 1),
    st.floats(-1, 1),
)
def test_zero_continuity_families_are_c1_in_time(k, family, tension, bias):
    t, p = k
    curve = build_curve(family, t, p, tension=tension, bias=bias)
    scale = (1.0 + np.max(np.abs(p))) / np.min(np.diff(t))
    for knot in range(1, t.size - 1):
        left, right = curve.one_sided(knot, 1, "left"), curve.one_sided(knot, 1, "right")
        assert np.max(np.abs(left - right)) <= 1e-8 * scale


@settings(max_examples=40, deadline=None)
@given(keys(min_keys=3), st.sampled_from(FAMILIES[:5]), st.integers(1, 3))
def test_derivatives_match_finite_differences(k, family, nu):
    t, p = k
    curve = build_curve(family, t, p, tension=0.2, continuity=-0.3, bias=0.4)
    # inside each segment, away from knots, central differences of order nu-1
    seg = np.argmax(np.diff(t))
    mid = 0.5 * (t[seg] + t[seg + 1])
    h = 1e-3 * (t[seg + 1] - t[seg])
    f = curve(np.array([mid - h, mid + h]), nu - 1)
    fd = (f[1] - f[0]) / (2 * h)
    exact = curve(mid, nu)[0]
    scale = 1.0 + np.max(np.abs(curve(np.linspace(t[seg], t[seg + 1], 20), nu)))
    assert abs(fd[0] - exact[0]) <= 1e-4 * scale


def test_hermite_core_rejects_mismatched_rows():
    with pytest.raises(InputError, match="velocity_out"):
        hermite_curve(np.array([0.0, 1.0]), np.zeros((2, 1)), np.zeros((3, 1)), np.zeros((2, 1)))


def test_long_sorted_input_takes_the_block_path_with_the_same_values():
    t, p = random_keys(21, n=40)
    curve = build_curve("kochanek-bartels", t, p, tension=0.3, continuity=-0.2)
    x = np.linspace(t[0], t[-1], 50_001)
    x[1000:1003] = t[5]  # repeated times exactly on a breakpoint
    x.sort()
    perm = np.random.default_rng(0).permutation(x.size)  # unsorted: the general path
    for nu in range(4):
        general = np.empty((x.size, p.shape[1]))
        general[perm] = curve(x[perm], nu)
        np.testing.assert_array_equal(curve(x, nu), general)


def test_evaluate_sorted_checks_ends_order_and_nan():
    t, p = random_keys(22)
    curve = build_curve("natural", t, p)
    x = np.linspace(t[0], t[-1], 5000)
    for nu in range(4):
        np.testing.assert_allclose(
            curve.evaluate_sorted(x, nu), curve(x, nu), rtol=1e-12, atol=1e-9
        )
    assert curve.evaluate_sorted(np.array([])).shape == (0, p.shape[1])
    with pytest.raises(OutOfRangeError, match=r"time 100.0 s is outside the curve's interval"):
        curve.evaluate_sorted(np.array([t[0], 100.0]))
    y = x.copy()
    y[17] = np.nan  # a NaN inside is no order problem: it is outside every interval
    with pytest.raises(OutOfRangeError, match="time nan s is outside"):
        curve.evaluate_sorted(y)
    with pytest.raises(InputError, match="sorted"):
        curve.evaluate_sorted(x[::-1])
    with pytest.raises(InputError, match="nu"):
        curve.evaluate_sorted(x, nu=4)


def test_check_in_interval_names_the_first_bad_value_and_the_interval():
    check_in_interval(np.array([0.0, 0.5, 1.0]), (0.0, 1.0))
    check_in_interval(np.array([]), (0.0, 1.0))
    with pytest.raises(
        OutOfRangeError, match=r"^time 2.0 s is outside the curve's interval \[0.0, 1.0\] s$"
    ):
        check_in_interval(np.array([0.5, 2.0, -1.0]), (0.0, 1.0))
    with pytest.raises(OutOfRangeError, match=r"^time -1.0 s is outside the path \[0.0, 1.0\] s$"):
        check_in_interval(np.float64(-1.0), (0.0, 1.0), where="the path")
    with pytest.raises(OutOfRangeError, match="time nan s"):
        check_in_interval(np.array([[0.5, np.nan]]), (0.0, 1.0))
    with pytest.raises(OutOfRangeError, match=r"^arc length 2.0 is outside \[0.0, 1.0\]$"):
        check_in_interval([2.0], (0.0, 1.0), name="arc length", unit="", where="")
    check_in_interval([1.0 + 1e-13], (0.0, 1.0), slack=1e-12)
