"""Beta-splines (section 12): Barsky's matrix form on uniform keys, the uniform B-spline at
beta1 = 1, beta2 = 0, G2 at every joint with per-key betas, and what `check` reports."""

import numpy as np
import pytest
from scipy.interpolate import BSpline

from motionpath.checks.continuity import analyze_channels, analyze_groups
from motionpath.curves.build import build_curves
from motionpath.errors import InputError
from motionpath.io.pathfile import parse_path
from motionpath.splines import build_curve
from motionpath.splines.beta import beta_spline_curve
from motionpath.splines.bspline import bspline_curve


def barsky(b1: float, b2: float) -> np.ndarray:
    """Barsky's uniformly shaped beta-spline matrix, typed in from Barsky and Beatty (1983) /
    Hearn and Baker's beta-spline section (rows: u^3, u^2, u, 1)."""
    d = b2 + 2 * b1**3 + 4 * b1**2 + 4 * b1 + 2
    rows = [
        [-2 * b1**3, 2 * (b2 + b1**3 + b1**2 + b1), -2 * (b2 + b1**2 + b1 + 1), 2],
        [6 * b1**3, -3 * (b2 + 2 * b1**3 + 2 * b1**2), 3 * (b2 + 2 * b1**2), 0],
        [-6 * b1**3, 6 * (b1**3 - b1), 6 * b1, 0],
        [2 * b1**3, b2 + 4 * (b1**2 + b1), 2, 0],
    ]
    return np.array(rows) / d


def unit_segment(curve, k):
    """Segment k's power coefficients in its unit parameter (rows u^3..1)."""
    h = curve.breakpoints[k + 1] - curve.breakpoints[k]
    return curve.coeffs[:, k, :] * np.array([h**3, h**2, h, 1.0])[:, None]


@pytest.mark.parametrize("b1,b2", [(1.0, 0.0), (2.0, 0.0), (0.5, 3.0), (1.7, 10.0), (0.2, 0.4)])
def test_uniform_keys_equal_barskys_matrix_form(b1, b2):
    rng = np.random.default_rng(int(b1 * 10 + b2))
    t = 2.0 + 0.5 * np.arange(10)
    v = rng.normal(size=(10, 3))
    curve = beta_spline_curve(t, v, b1, b2)
    m = barsky(b1, b2)
    for k in range(1, 8):  # interior segments: geometry [V_k-1, V_k, V_k+1, V_k+2]
        np.testing.assert_allclose(unit_segment(curve, k), m @ v[k - 1 : k + 3], atol=1e-12)


def test_closed_uniform_keys_equal_the_matrix_form_on_every_segment():
    t = np.arange(8, dtype=float)
    v = np.random.default_rng(1).normal(size=(8, 2))
    v[-1] = v[0]
    curve = beta_spline_curve(t, v, 1.3, 2.0, closed=True)
    ext = np.r_[v[6:7], v[:7], v[:2]]  # V_-1, V_0..V_6, V_7 = V_0, V_8 = V_1
    for k in range(7):
        np.testing.assert_allclose(
            unit_segment(curve, k), barsky(1.3, 2.0) @ ext[k : k + 4], atol=1e-12
        )


def test_unit_bias_zero_tension_is_the_uniform_cubic_b_spline():
    rng = np.random.default_rng(3)
    t = np.arange(9, dtype=float) * 0.4
    v = rng.normal(size=(9, 2))
    ours = beta_spline_curve(t, v, 1.0, 0.0)
    # scipy: uniform knots, phantom vertices 2 V_0 - V_1 and 2 V_n - V_n-1 (curve through the ends)
    h = 0.4
    knots = t[0] + h * np.arange(-3, t.size + 3)
    control = np.r_[[2 * v[0] - v[1]], v, [2 * v[-1] - v[-2]]]
    x = np.linspace(t[0], t[-1], 1001)
    ref = BSpline(knots, control, 3)
    for nu in range(3):
        np.testing.assert_allclose(ours(x, nu), ref(x, nu), atol=1e-11 * 10**nu)
    # closed: the same curve as the closed uniform B-spline family
    v[-1] = v[0] + 1.0
    np.testing.assert_allclose(
        beta_spline_curve(t, v, 1.0, 0.0, closed=True).coeffs,
        bspline_curve(t, v, closed=True).coeffs,
        atol=1e-12,
    )


@pytest.mark.parametrize("closed", [False, True])
def test_per_key_betas_are_g2_at_every_joint(closed):
    rng = np.random.default_rng(7)
    n = 10
    t = np.cumsum(rng.uniform(0.3, 2.0, n))
    v = rng.normal(size=(n, 3))
    b1 = rng.uniform(0.2, 4.0, n)
    b2 = rng.uniform(0.0, 8.0, n)
    if closed:
        v[-1] = v[0]
    curve = beta_spline_curve(t, v, b1, b2, closed=closed)
    h = np.diff(t)
    joints = list(range(1, n - 1)) + ([n - 1] if closed else [])
    for i in joints:  # beta-constraints in the unit parameters of the two segments
        left = i - 1
        right = j = i % (n - 1)  # the seam of a closed curve is joint 0 (its betas are key 0's)
        for ax in range(3):
            lc = unit_segment(curve, left)[:, ax]
            rc = unit_segment(curve, right)[:, ax]
            l0, l1, l2 = (np.polyval(np.polyder(lc, nu), 1.0) for nu in range(3))
            r0, r1, r2 = (np.polyval(np.polyder(rc, nu), 0.0) for nu in range(3))
            assert r0 == pytest.approx(l0, abs=1e-12)
            assert r1 == pytest.approx(b1[j] * l1, abs=1e-11)
            assert r2 == pytest.approx(b1[j] ** 2 * l2 + b2[j] * l1, abs=1e-10)
    if not closed:
        np.testing.assert_allclose(curve(t[[0, -1]]), v[[0, -1]], atol=1e-12)
    # in time: the velocity jumps by beta1 h_i-1 / h_i at joint i
    i = 4
    ratio = curve.one_sided(i, 1, "right") / curve.one_sided(i, 1, "left")
    np.testing.assert_allclose(ratio, b1[i] * h[i - 1] / h[i], rtol=1e-10)


def test_local_control_and_affine_invariance():
    rng = np.random.default_rng(9)
    t = np.cumsum(rng.uniform(0.3, 2.0, 12))
    v = rng.normal(size=(12, 2))
    b1, b2 = rng.uniform(0.5, 2, 12), rng.uniform(0, 3, 12)
    base = beta_spline_curve(t, v, b1, b2)
    moved = v.copy()
    moved[6] += 1.0
    other = beta_spline_curve(t, moved, b1, b2)
    changed = np.flatnonzero(np.any(np.abs(other.coeffs - base.coeffs) > 1e-12, axis=(0, 2)))
    np.testing.assert_array_equal(changed, [4, 5, 6, 7])
    rot = np.array([[0.6, -0.8], [0.8, 0.6]])
    turned = beta_spline_curve(t, v @ rot.T + [3.0, -1.0], b1, b2)
    x = np.linspace(t[0], t[-1], 200)
    np.testing.assert_allclose(turned(x), base(x) @ rot.T + [3.0, -1.0], atol=1e-12)


def test_refuses_bad_betas():
    with pytest.raises(InputError, match="beta1 must be > 0"):
        build_curve("beta-spline", np.arange(4.0), np.zeros((4, 1)), beta1=0.0)
    with pytest.raises(InputError, match="beta2 >= 0"):
        build_curve("beta-spline", np.arange(4.0), np.zeros((4, 1)), beta2=-1.0)
    with pytest.raises(InputError, match="at least 3 keys"):
        build_curve("beta-spline", np.arange(2.0), np.zeros((2, 1)))


PATH = """\
interpolation: {type: beta-spline, beta1: 1.0, beta2: 4.0}
channels:
  slide: {unit: mm}
  lift: {unit: mm}
  focus: {unit: m, interpolation: {type: beta-spline, beta2: 0.0}}
  tilt: {unit: deg}
groups: {position: [slide, lift], mixed: [tilt, focus]}
keyframes:
  - {t: 0, slide: 0, lift: 0, focus: 1, tilt: 0}
  - {t: 1, slide: 100, lift: 20, focus: 2, tilt: 5}
  - {t: 2, slide: 300, lift: 100, focus: 2.5, tilt: 12}
  - {t: 3, slide: 600, lift: 400, focus: 3, tilt: 30, beta1: 1.5, beta2: 2}
  - {t: 4, slide: 900, lift: 450, focus: 2, tilt: 33}
  - {t: 5, slide: 950, lift: 400, focus: 2, tilt: 20}
"""


def test_path_file_betas_and_the_check_report():
    path = parse_path(PATH, "beta.yaml")
    slide, focus = path.channel("slide"), path.channel("focus")
    np.testing.assert_array_equal(slide.keys.beta1, [1, 1, 1, 1.5, 1, 1])
    np.testing.assert_array_equal(slide.keys.beta2, [4, 4, 4, 2, 4, 4])
    np.testing.assert_array_equal(focus.keys.beta2, [0, 0, 0, 2, 0, 0])
    curves = build_curves(path)
    t = path.keyframe_time_s
    np.testing.assert_allclose(
        curves.channels[0].coeffs,
        beta_spline_curve(t, slide.keys.values, slide.keys.beta1, slide.keys.beta2).coeffs,
    )
    by_knot = {(r.channel, r.index): r for r in analyze_channels(curves)}
    # key 3 has beta1 = 1.5: the velocity jumps (C0 in time); elsewhere beta2 > 0 on slide
    # jumps the acceleration (C1); focus with beta1 = 1, beta2 = 0 is C2 but at key 3
    assert by_knot["slide", 3].cls == "C0" and by_knot["focus", 3].cls == "C0"
    assert by_knot["slide", 2].cls == "C1" and by_knot["focus", 2].cls == "C2"
    groups = analyze_groups(curves)
    same = [g for g in groups if g.group == "position"]  # one beta per key: a G2 curve
    assert [(g.parametric, g.geometric) for g in same] == [
        ("C1", "G2"),
        ("C1", "G2"),
        ("C0", "G2"),
        ("C1", "G2"),
    ]
    # channels with different tensions are no one beta-spline: the group is G1 where they differ
    mixed = {g.index: g.geometric for g in groups if g.group == "mixed"}
    assert mixed[1] == "G1" and mixed[3] == "G2"  # at key 3 both have beta2 = 2
