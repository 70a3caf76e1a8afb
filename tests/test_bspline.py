"""Cubic B-splines (section 10) against scipy's `BSpline`, and their properties: local control,
the convex hull, C2, clamped ends, closed loops; and as a path-file family."""

import numpy as np
import pytest
from scipy.interpolate import BSpline
from scipy.spatial import ConvexHull

from motionpath.checks.continuity import analyze_channels, analyze_groups
from motionpath.curves.build import build_curves
from motionpath.errors import InputError
from motionpath.io.pathfile import parse_path
from motionpath.splines import build_curve
from motionpath.splines.bspline import (
    bspline_curve,
    bspline_piecewise,
    de_boor,
    keyframe_control,
    keyframe_knots,
)


def keys(seed, n=9, axes=2, closed=False, uniform_times=False):
    rng = np.random.default_rng(seed)
    t = (
        np.arange(n, dtype=float) * 0.7 + 1.0
        if uniform_times
        else np.cumsum(rng.uniform(0.1, 2, n))
    )
    p = rng.normal(scale=5.0, size=(n, axes))
    if closed:
        p[-1] = p[0] + rng.normal(size=axes)  # a loop that advances (a turntable)
    return t, p


def scipy_reference(t, p, closed, rule):
    """scipy's B-spline on knots and control points built here independently of ours."""
    n = t.size - 1
    if closed:
        base = t if rule == "keyframes" else np.linspace(t[0], t[-1], n + 1)
        period, offset = base[-1] - base[0], p[-1] - p[0]
        knots = np.r_[base[n - 3 : n] - period, base, base[1:4] + period]
        control = np.r_[[p[n - 1] - offset], p[:n], p[:2] + offset]
    else:
        if rule == "uniform":
            interior = t[0] + (t[-1] - t[0]) * np.arange(1, n - 2) / (n - 2)
        else:
            interior = np.array([(t[j] + t[j + 1] + t[j + 2]) / 3 for j in range(1, n - 2)])
        knots = np.r_[[t[0]] * 4, interior, [t[-1]] * 4]
        control = p
    return BSpline(knots, control, 3)


@pytest.mark.parametrize("closed", [False, True])
@pytest.mark.parametrize("rule", ["keyframes", "uniform"])
@pytest.mark.parametrize("seed", range(3))
def test_equals_scipy_bspline_with_derivatives(closed, rule, seed):
    t, p = keys(seed, n=5 + 3 * seed, closed=closed)
    ours = build_curve("bspline", t, p, closed=closed, knots=rule)
    ref = scipy_reference(t, p, closed, rule)
    x = np.linspace(t[0], t[-1], 3001)
    # the jerk jumps at knots: compare off them (the two knot vectors differ by an ulp there)
    x = x[np.min(np.abs(x[:, None] - ours.breakpoints[None, :]), axis=1) > 1e-9]
    assert ours.interval == (t[0], t[-1])
    for nu in range(4):
        expected = ref(x, nu)
        assert np.max(np.abs(ours(x, nu) - expected)) <= 1e-12 * np.max(np.abs(expected))


def test_de_boor_equals_scipy_and_the_piecewise_form():
    t, p = keys(11, n=10, axes=3)
    knots = keyframe_knots(t, closed=False)
    x = np.linspace(t[0], t[-1], 777)
    ref = BSpline(knots, p, 3)(x)
    np.testing.assert_allclose(de_boor(knots, p, x), ref, atol=1e-12)
    np.testing.assert_allclose(bspline_piecewise(knots, p)(x), ref, atol=1e-12)
    # any knot vector, including a double interior knot (C1 there)
    knots2 = np.r_[[0.0] * 4, 1.0, 2.0, 2.0, 3.5, [5.0] * 4]
    cp = np.random.default_rng(2).normal(size=(8, 1))
    x2 = np.linspace(0, 5, 501)
    np.testing.assert_allclose(
        bspline_piecewise(knots2, cp)(x2), BSpline(knots2, cp, 3)(x2), atol=1e-12
    )
    assert bspline_piecewise(knots2, cp).segments == 4  # the zero-width span is no segment


def test_clamped_ends_and_uniform_keys_give_the_chapters_knots():
    t, p = keys(3, n=8, uniform_times=True)
    curve = bspline_curve(t, p)
    np.testing.assert_allclose(curve(t[[0, -1]]), p[[0, -1]], atol=1e-12)  # starts/ends on them
    knots = keyframe_knots(t, closed=False)
    np.testing.assert_allclose(knots[4:-4], t[2:-2], atol=1e-13)  # evenly spaced: the key times
    assert not np.allclose(curve(t[1:-1]), p[1:-1], atol=1e-3)  # approximating, not through
    # repeating the first control point starts at rest
    p2 = np.r_[p[:1], p]
    t2 = np.r_[t[0] - 1.0, t]
    np.testing.assert_allclose(bspline_curve(t2, p2)(t2[0], nu=1), 0.0, atol=1e-12)


def test_local_control_moves_four_segments_only():
    t, p = keys(5, n=12, axes=1, uniform_times=True)
    base = bspline_curve(t, p, knots="uniform")
    for j in (0, 4, 7, 11):
        moved = p.copy()
        moved[j] += 3.0
        other = bspline_curve(t, moved, knots="uniform")
        changed = np.flatnonzero(np.any(np.abs(other.coeffs - base.coeffs) > 1e-12, axis=(0, 2)))
        assert 1 <= changed.size <= 4
        assert np.all(np.diff(changed) == 1)  # contiguous: the segments of p_j's support
    # interior control point: exactly 4 segments (its support spans 4 knot intervals)
    moved = p.copy()
    moved[6] += 1.0
    other = bspline_curve(t, moved, knots="uniform")
    assert np.sum(np.any(np.abs(other.coeffs - base.coeffs) > 1e-12, axis=(0, 2))) == 4


@pytest.mark.parametrize("closed", [False, True])
def test_convex_hull_of_each_segments_control_points(closed):
    t, p = keys(8, n=10, axes=2, closed=closed)
    if closed:
        p[-1] = p[0]
    knots = keyframe_knots(t, closed)
    control = keyframe_control(p, closed)
    curve = bspline_curve(t, p, closed)
    spans = [j for j in range(3, control.shape[0]) if knots[j + 1] > knots[j]]
    assert len(spans) == curve.segments
    for k, j in enumerate(spans):
        hull = ConvexHull(control[j - 3 : j + 1])
        u = np.linspace(curve.breakpoints[k], curve.breakpoints[k + 1], 50)
        pts = curve(u)
        # every point satisfies every facet inequality normal . x + offset <= 0
        inside = pts @ hull.equations[:, :2].T + hull.equations[:, 2]
        assert np.all(inside <= 1e-9), (k, inside.max())


def test_closed_bspline_is_periodic_and_c2_at_the_seam():
    t, p = keys(9, n=7, axes=2, closed=True)
    curve = bspline_curve(t, p, closed=True)
    offset = p[-1] - p[0]
    np.testing.assert_allclose(curve(t[-1]) - curve(t[0]), offset[None], atol=1e-12)
    for nu in (1, 2):
        np.testing.assert_allclose(curve(t[-1], nu), curve(t[0], nu), atol=1e-10)


def test_refuses_too_few_control_points_and_bad_rules():
    with pytest.raises(InputError, match="at least 4 control points"):
        bspline_curve(np.arange(3.0), np.zeros((3, 1)))
    with pytest.raises(InputError, match="closed B-spline needs at least 4 keys"):
        bspline_curve(np.arange(3.0), np.zeros((3, 1)), closed=True)
    with pytest.raises(InputError, match="`knots` must be one of"):
        bspline_curve(np.arange(5.0), np.zeros((5, 1)), knots="open")
    with pytest.raises(InputError, match="needs 9 knots"):
        bspline_piecewise(np.arange(8.0), np.zeros((5, 1)))


CRANE = """\
interpolation: {type: bspline}
channels:
  x: {unit: m}
  y: {unit: m}
  z: {unit: m, interpolation: {type: bspline, knots: uniform}}
groups: {position: [x, y]}
keyframes:
  - {t: 0, x: 0.0, y: 0.0, z: 0.5}
  - {t: 2, x: 0.4, y: 0.1, z: 0.5}
  - {t: 3, x: 1.0, y: 0.3, z: 1.5}
  - {t: 6, x: 2.0, y: 1.2, z: 3.0}
  - {t: 8, x: 2.2, y: 2.0, z: 3.4}
  - {t: 10, x: 2.5, y: 2.1, z: 3.4}
"""


def test_path_file_bspline_channels_are_c2_and_equal_scipy():
    path = parse_path(CRANE, "crane.yaml")
    assert path.channel("z").interpolation.knots == "uniform"
    curves = build_curves(path)
    t = path.keyframe_time_s
    for i, name in enumerate("xyz"):
        rule = "uniform" if name == "z" else "keyframes"
        ref = scipy_reference(t, path.channel(name).keys.values[:, None], False, rule)
        x = np.linspace(t[0], t[-1], 501)
        np.testing.assert_allclose(curves.channels[i](x), ref(x), atol=1e-12)
    assert {r.cls for r in analyze_channels(curves)} == {"C2"}
    assert {(r.parametric, r.geometric) for r in analyze_groups(curves)} == {("C2", "G2")}
