"""Rational curves (NURBS) and exact orbits (#18): the curve against independent evaluations
(de Boor in homogeneous coordinates, scipy's BSpline of the homogeneous points, the analytic
circle), derivatives against finite differences, exact arc length, exact limits, continuity,
arclength timing at constant speed, every downstream command, and every parse error at its
place."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import BSpline

from motionpath.checks.continuity import analyze_channels, analyze_groups
from motionpath.checks.limits import check_limits
from motionpath.curves.build import build_curves
from motionpath.errors import InputError, OutOfRangeError, PathFileError
from motionpath.io.pathfile import parse_path
from motionpath.splines import build_curve
from motionpath.splines.arclength import arc_length_table, step_lengths
from motionpath.splines.nurbs import (
    circle_arc,
    de_boor,
    keyframe_knots,
    nurbs_curve,
    nurbs_piecewise,
    orbit_keys,
    plane_axes,
)
from motionpath.splines.rational import RationalCurve, segment_extrema
from motionpath.timing.laws import timed_curve
from tests.helpers import CONFIGS, DEVICES, main_cli

ORBIT_FILE = CONFIGS / "orbit-nurbs.yaml"
RADIUS = 4.0


def orbit(sweep=360.0, start=0.0, normal=(0.0, 0.0, 1.0), centre=(1.0, -2.0, 1.5), t=(0, 12)):
    ex, ey = plane_axes(np.array(normal))
    times, control, weights, knots = orbit_keys(np.array(centre), RADIUS, ex, ey, start, sweep, *t)
    return nurbs_piecewise(knots, control, weights, 2), np.array(centre), ex, ey


# -- the curve --------------------------------------------------------------------------------


@pytest.mark.parametrize("degree", [1, 2, 3])
@pytest.mark.parametrize("seed", range(4))
def test_nurbs_equals_de_boor_and_scipy_on_homogeneous_points(degree, seed):
    rng = np.random.default_rng(seed)
    n = 9
    inner = np.sort(rng.uniform(0.5, 7.5, n - degree))
    inner[2] = inner[1]  # a double knot
    knots = np.concatenate([[0.0] * (degree + 1), inner, [8.0] * (degree + 1)])
    control = rng.normal(size=(n + 1, 3))
    weights = rng.uniform(0.2, 3.0, n + 1)
    curve = nurbs_piecewise(knots, control, weights, degree)
    t = np.linspace(0, 8, 2001)
    ours = curve(t)
    np.testing.assert_allclose(ours, de_boor(knots, control, weights, degree, t), atol=1e-12)
    num = BSpline(knots, weights[:, None] * control, degree)(t)
    den = BSpline(knots, weights, degree)(t)
    np.testing.assert_allclose(ours, num / den[:, None], atol=1e-12)
    for nu in (1, 2, 3):  # scipy's derivatives of N and w through Leibniz's rule
        n_d = [BSpline(knots, weights[:, None] * control, degree)(t, j) for j in range(nu + 1)]
        w_d = [BSpline(knots, weights, degree)(t, j)[:, None] for j in range(nu + 1)]
        from motionpath.splines.rational import quotient_derivatives

        inside = (t > 0.01) & (t < 7.99) & np.all(np.abs(t[:, None] - inner) > 1e-6, axis=1)
        ref = quotient_derivatives(n_d, w_d)[nu]
        np.testing.assert_allclose(curve(t[inside], nu), ref[inside], rtol=1e-9, atol=1e-9)


def test_unit_weights_are_the_cubic_bspline():
    t = np.array([0, 1, 2, 4, 5, 7, 8.0])
    p = np.random.default_rng(1).normal(size=(7, 2))
    for closed, rule in [(False, "keyframes"), (False, "uniform"), (True, "keyframes")]:
        ours = build_curve("nurbs", t, p, closed=closed, knots=rule)
        ref = build_curve("bspline", t, p, closed=closed, knots=rule)
        x = np.linspace(0, 8, 999)
        for nu in range(4):
            np.testing.assert_allclose(ours(x, nu), ref(x, nu), atol=1e-10)
    assert isinstance(build_curve("rational", t, p), RationalCurve)


def test_rational_curve_interface():
    curve, *_ = orbit()
    assert (curve.axes, curve.segments, curve.interval) == (3, 4, (0.0, 12.0))
    t = np.linspace(0, 12, 5000)
    np.testing.assert_array_equal(curve.evaluate_sorted(t, 2), curve(t, 2))
    with pytest.raises(OutOfRangeError):
        curve(12.5)
    with pytest.raises(InputError, match="nu"):
        curve(1.0, 4)
    with pytest.raises(InputError, match="sorted"):
        curve.evaluate_sorted(t[::-1])
    with pytest.raises(InputError, match="positive"):
        RationalCurve([0, 1], np.zeros((4, 1, 1)), np.array([[0.0], [0], [0], [-1]]))
    with pytest.raises(InputError, match="weights must be within"):
        nurbs_curve(np.arange(4.0), np.zeros(4), [1, 1, 0, 1])


# -- the orbit: points, derivatives, length -----------------------------------------------------


SWEEPS = [360.0, 90.0, 45.0, 200.0, -270.0, 300.0]


@pytest.mark.parametrize("sweep", SWEEPS)
@pytest.mark.parametrize("normal", [(0, 0, 1), (1, 2, 2), (0, 1, 0)])
def test_orbit_points_lie_on_the_circle(sweep, normal):
    curve, centre, ex, ey = orbit(sweep, start=30.0, normal=normal)
    t = np.linspace(0, 12, 20001)
    rel = curve(t) - centre
    assert np.max(np.abs(np.linalg.norm(rel, axis=1) - RADIUS)) <= 1e-12 * RADIUS
    n = np.cross(ex, ey)
    assert np.max(np.abs(rel @ n)) <= 1e-12 * RADIUS  # in the plane
    start = centre + RADIUS * (math.cos(math.radians(30)) * ex + math.sin(math.radians(30)) * ey)
    end_angle = math.radians(30 + sweep)
    end = centre + RADIUS * (math.cos(end_angle) * ex + math.sin(end_angle) * ey)
    np.testing.assert_allclose(curve(0.0)[0], start, atol=1e-12)
    np.testing.assert_allclose(curve(12.0)[0], end, atol=1e-12)


def _angle(sweep_deg, t, duration=12.0, start_deg=0.0):
    """The analytic angle of the A7.1 arc at time t: on each of n equal arcs of sweep a, over
    its parameter u in [0, 1], a/2 + 2 atan((2u - 1) tan(a/4)) (w = cos(a/2))."""
    n = min(4, max(1, math.ceil(abs(sweep_deg) / 90 - 1e-12)))
    a = math.radians(sweep_deg) / n
    span = duration / n
    k = np.minimum((t // span).astype(int), n - 1)
    u = (t - k * span) / span
    tau = math.tan(a / 4)
    theta = math.radians(start_deg) + k * a + a / 2 + 2 * np.arctan((2 * u - 1) * tau)
    rate = 4 * tau / (1 + ((2 * u - 1) * tau) ** 2) / span  # d theta / dt
    return theta, rate


@pytest.mark.parametrize("sweep", SWEEPS)
def test_orbit_against_the_analytic_circle(sweep):
    curve, centre, ex, ey = orbit(sweep)
    t = np.linspace(0, 12, 4001)
    theta, rate = _angle(sweep, t)
    expect = centre + RADIUS * (np.cos(theta)[:, None] * ex + np.sin(theta)[:, None] * ey)
    np.testing.assert_allclose(curve(t), expect, atol=1e-12 * RADIUS)
    v, a = curve(t, 1), curve(t, 2)
    speed = np.linalg.norm(v, axis=1)
    np.testing.assert_allclose(speed, RADIUS * np.abs(rate), rtol=1e-12)
    np.testing.assert_allclose(np.einsum("ij,ij->i", v, curve(t) - centre), 0, atol=1e-11)
    curvature = np.linalg.norm(np.cross(v, a), axis=1) / speed**3
    np.testing.assert_allclose(curvature, 1 / RADIUS, rtol=1e-11)
    # not constant speed in keyframe time: highest mid-arc, lowest at the joints
    n = min(4, math.ceil(abs(sweep) / 90 - 1e-12))
    q = math.radians(abs(sweep)) / n / 4
    assert speed.max() / speed.min() == pytest.approx(1 / math.cos(q) ** 2, rel=1e-6)


def test_orbit_derivatives_against_finite_differences():
    curve, *_ = orbit(360.0)
    h = 1e-5
    # away from the joints at 3, 6, 9 s, where the acceleration jumps
    t = np.concatenate([np.linspace(a + 0.01, a + 2.99, 300) for a in (0, 3, 6, 9)])
    for nu in (1, 2, 3):
        fd = (curve(t + h, nu - 1) - curve(t - h, nu - 1)) / (2 * h)
        scale = np.max(np.abs(curve(t, nu)))
        np.testing.assert_allclose(curve(t, nu), fd, atol=1e-7 * scale)


@pytest.mark.parametrize("sweep", SWEEPS)
def test_orbit_arc_length_is_exact(sweep):
    curve, *_ = orbit(sweep, start=17.0, normal=(1, 2, 2))
    exact = math.radians(abs(sweep)) * RADIUS
    table = arc_length_table(curve)
    assert table.length == pytest.approx(exact, rel=1e-12)
    assert step_lengths(curve, np.linspace(0, 12, 7)).sum() == pytest.approx(exact, rel=1e-12)
    # the inverse: equal steps of length land on equal steps of angle
    s = np.linspace(0, table.length, 25)
    u = table.parameter_at(s)
    theta, _ = _angle(sweep, u)
    np.testing.assert_allclose(np.diff(theta), math.radians(sweep) / 24, atol=1e-11)


def test_circle_arc_is_piegl_and_tillers_construction():
    control, weights, knots = circle_arc(np.zeros(2), 1.0, [1, 0], [0, 1], 0.0, 360.0)
    np.testing.assert_allclose(
        control,
        [[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1], [1, 0]],
        atol=1e-15,
    )
    np.testing.assert_allclose(weights, [1, math.sqrt(0.5)] * 4 + [1], atol=1e-15)
    np.testing.assert_array_equal(knots, [0, 0, 0, 0.25, 0.25, 0.5, 0.5, 0.75, 0.75, 1, 1, 1])
    for sweep, arcs in [(90, 1), (90.5, 2), (180, 2), (270, 3), (271, 4), (-45, 1)]:
        c, w, _ = circle_arc(np.zeros(2), 1.0, [1, 0], [0, 1], 0.0, sweep)
        assert c.shape[0] == 2 * arcs + 1
        assert w[1] == pytest.approx(math.cos(math.radians(sweep / arcs / 2)))
    with pytest.raises(InputError, match="sweep"):
        circle_arc(np.zeros(2), 1.0, [1, 0], [0, 1], 0.0, 400.0)


# -- limits, continuity and timing on the orbit -------------------------------------------------

ORBIT = """
name: orbit
rate: 100
channels:
  x: {unit: m, limits: {velocity: 3, acceleration: 3, jerk: 50}}
  y: {unit: m, limits: {velocity: 3, acceleration: 3}}
  z: {unit: m, limits: {position: [0.5, 3]}}
groups:
  position: [x, y, z]
orbit: {centre: [0, 0, 2], radius: 4, sweep_deg: 360, t: [0, 12]}
"""


@pytest.mark.slow  # over half a second: the slow run
def test_limits_on_the_orbit_are_exact():
    path = parse_path(ORBIT)
    curves = build_curves(path)
    reports = {(r.channel, r.kind): r for r in check_limits(path, curves, 100.0)}
    t = np.linspace(0, 12, 1_200_001)
    theta, rate = _angle(360.0, t)
    vx = -RADIUS * np.sin(theta) * rate  # the analytic circle in keyframe time
    for (ch, kind), nu in [
        (("x", "velocity"), 1),
        (("y", "velocity"), 1),
        (("x", "acceleration"), 2),
    ]:
        i = path.index_of(ch)
        dense = curves.channels[i](t, nu)[:, 0]
        r = reports[(ch, kind)]
        assert abs(r.value) >= np.max(np.abs(dense)) - 1e-12
        assert abs(r.value) == pytest.approx(np.max(np.abs(dense)), rel=1e-9)
        assert curves.channels[i](r.time_s, nu)[0, 0] == pytest.approx(r.value, rel=1e-12)
    assert abs(reports[("x", "velocity")].value) == pytest.approx(np.max(np.abs(vx)), rel=1e-9)
    # the peak speed is mid-arc: R * 4 tan(22.5 deg) / 3 s, reached by each axis at 45 deg
    peak = RADIUS * 4 * math.tan(math.pi / 8) / 3
    speed = np.linalg.norm(curves.group("position")(t, 1), axis=1)
    assert speed.max() == pytest.approx(peak, rel=1e-10)
    # the acceleration jumps at the joints (C1), and from rest at the ends: steps of
    # acceleration, which a jerk limit refuses whatever the rate; the largest is reported
    tau = math.tan(math.pi / 8)
    jump = 32 * RADIUS * tau**3 / ((1 + tau**2) ** 2 * 9.0)
    x = curves.channels[path.index_of("x")]
    ends = [abs(x.one_sided(0, 2, "right")[0]), abs(x.one_sided(x.segments, 2, "left")[0])]
    r = reports[("x", "jerk")]
    assert abs(r.step) == pytest.approx(max(jump, *ends), rel=1e-9)
    assert not r.ok and r.ratio == np.inf and r.step_kind == "acceleration"


def test_segment_extrema_finds_the_roots():
    curve, *_ = orbit(200.0, normal=(1, 2, 2))
    for nu in range(4):
        times, values = segment_extrema(curve, nu)
        t = np.linspace(0, 12, 400_001)
        dense = curve(t, nu)
        for a in range(3):
            assert values[:, a].max() >= dense[:, a].max() - 1e-12
            assert values[:, a].max() == pytest.approx(dense[:, a].max(), rel=1e-9, abs=1e-12)
            assert values[:, a].min() == pytest.approx(dense[:, a].min(), rel=1e-9, abs=1e-12)


@pytest.mark.slow  # over half a second: the slow run
@pytest.mark.parametrize("seed", range(3))
def test_limits_of_a_random_nurbs_are_exact(seed):
    rng = np.random.default_rng(10 + seed)
    t = np.cumsum(rng.uniform(0.3, 1.5, 9))
    values = rng.normal(size=(9, 2))
    weights = rng.uniform(0.3, 3.0, 9)
    for degree in (2, 3):
        curve = nurbs_curve(t, values, weights, degree)
        # dense on every segment up to both of its ends (one-sided at the knots)
        h = np.diff(curve.breakpoints)
        seg = np.repeat(np.arange(curve.segments), 50_001)
        x = (np.tile(np.linspace(0, 1, 50_001), curve.segments)) * h[seg]
        for nu in range(4):
            _, vals = segment_extrema(curve, nu)
            dense = curve.evaluate_segments(seg, x, nu)
            scale = np.max(np.abs(dense))
            assert np.all(vals.max(0) >= dense.max(0) - 1e-12 * scale)
            np.testing.assert_allclose(vals.max(0), dense.max(0), rtol=1e-7, atol=1e-9 * scale)
            np.testing.assert_allclose(vals.min(0), dense.min(0), rtol=1e-7, atol=1e-9 * scale)


def test_continuity_of_the_orbit():
    path = parse_path(ORBIT)
    curves = build_curves(path)
    groups = analyze_groups(curves)
    assert [(g.time_s, g.parametric, g.geometric) for g in groups] == [
        (3.0, "C1", "G2"),
        (6.0, "C1", "G2"),
        (9.0, "C1", "G2"),
    ]
    tau = math.tan(math.pi / 8)
    jump = 32 * RADIUS * tau**3 / ((1 + tau**2) ** 2 * 9.0)
    at3 = {r.channel: r for r in analyze_channels(curves) if r.time_s == 3.0}
    assert at3["x"].cls == "C1"  # at 90 deg the tangential acceleration is along -x
    assert at3["x"].jumps["acceleration"] == pytest.approx(-jump, rel=1e-12)
    assert at3["y"].cls == at3["z"].cls == "C2"


def test_arclength_timing_runs_the_orbit_at_constant_speed():
    path = parse_path(ORBIT.replace("rate: 100", "rate: 100\ntiming: {mode: arclength, speed: 2}"))
    curves = build_curves(path)
    timed = timed_curve(path, curves, 100.0)
    assert timed.interval[1] == pytest.approx(2 * math.pi * RADIUS / 2, rel=1e-12)
    t = np.linspace(*timed.interval, 50_001)[1:-1]
    v = timed.evaluate(t, 1)[:, :3]
    a = timed.evaluate(t, 2)[:, :3]
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 2.0, rtol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(a, axis=1), 2.0**2 / RADIUS, rtol=1e-6)
    reports = {(r.channel, r.kind): r for r in check_limits(path, timed, 100.0)}
    assert abs(reports[("x", "acceleration")].value) == pytest.approx(1.0, rel=1e-6)  # v^2/R
    assert abs(reports[("y", "velocity")].value) == pytest.approx(2.0, rel=1e-9)


def test_fastest_timing_keeps_the_limits_on_the_orbit():
    path = parse_path(ORBIT.replace("rate: 100", "rate: 100\ntiming: {mode: fastest}"))
    timed = timed_curve(path, build_curves(path), 100.0)
    reports = check_limits(path, timed, 100.0)
    assert all(r.ok for r in reports), [(r.channel, r.kind, r.value) for r in reports]
    # as fast as the limits allow: some acceleration limit is reached
    worst = max(abs(r.value) / r.limit for r in reports if r.kind == "acceleration")
    assert 0.99 <= worst <= 1.0 + 1e-9
    # faster than the keyframe timing (12 s), and at most the circle at the velocity limit
    duration = timed.interval[1] - timed.interval[0]
    assert 2 * math.pi * RADIUS / 3.0 < duration < 12.0


# -- the path file ------------------------------------------------------------------------------


def test_nurbs_keyframes_with_weights_and_knots():
    path = parse_path(
        """
interpolation: {type: rational, degree: 2, knots: [0, 0, 0, 2, 2, 4, 4, 4]}
channels: {x: {unit: m}, y: {unit: m}}
groups: {position: [x, y]}
keyframes:
  - {t: 0, x: 1, y: 0}
  - {t: 1, x: 1, y: 1, weight: 0.7071067811865476}
  - {t: 2, x: 0, y: 1}
  - {t: 3, x: -1, y: 1, weight: 0.7071067811865476}
  - {t: 4, x: -1, y: 0}
"""
    )
    assert path.channel("x").interpolation.type == "nurbs"
    curve = build_curves(path).group("position")
    r = np.linalg.norm(curve(np.linspace(0, 4, 1001)), axis=1)
    assert np.max(np.abs(r - 1)) <= 1e-12
    assert arc_length_table(curve).length == pytest.approx(math.pi, rel=1e-12)
    default = parse_path(
        """
interpolation: {type: nurbs, degree: 2}
channels: {x: {unit: m}}
keyframes: [{t: 0, x: 0}, {t: 1, x: 1, weight: 3}, {t: 2, x: 0}, {t: 4, x: 2}]
"""
    )
    np.testing.assert_array_equal(default.channel("x").keys.weight, [1, 3, 1, 1])
    np.testing.assert_array_equal(
        keyframe_knots(np.array([0, 1, 2, 4.0]), 2), [0, 0, 0, 1.5, 4, 4, 4]
    )


def test_orbit_file_keys_and_keyframes():
    path = parse_path(
        ORBIT + "  \nkeyframes: [{t: 0, label: a}]\n".replace("[{t: 0, label: a}]", "[]")
    )
    assert path.keyframe_time_s.tolist() == [0, 1.5, 3, 4.5, 6, 7.5, 9, 10.5, 12]
    x = path.channel("x")
    assert (x.interpolation.type, x.interpolation.degree) == ("nurbs", 2)
    np.testing.assert_allclose(x.keys.weight, [1, math.sqrt(0.5)] * 4 + [1])
    mixed = parse_path(
        ORBIT.replace(
            "  z: {unit: m, limits: {position: [0.5, 3]}}",
            "  z: {unit: m, limits: {position: [0.5, 3]}}\n  focus: {unit: m}",
        )
        + "keyframes: [{t: 0, label: start, focus: 2}, {t: 5, focus: 3}, {t: 12, focus: 2}]\n"
    )
    assert mixed.keyframe_time_s.tolist() == [0, 1.5, 3, 4.5, 5, 6, 7.5, 9, 10.5, 12]
    assert mixed.keyframe_labels[0] == "start"
    np.testing.assert_array_equal(mixed.channel("focus").keys.keyframe, [0, 4, 9])
    np.testing.assert_array_equal(mixed.channel("x").keys.keyframe, [0, 1, 2, 3, 5, 6, 7, 8, 9])


def _place(text: str, marker: str) -> tuple[int, int]:
    """(line, column) from 1 of the first `marker` in text."""
    at = text.index(marker)
    return text[:at].count("\n") + 1, at - text.rfind("\n", 0, at)


BAD = [
    # (replace in ORBIT, with, message, where the error points: the first such text)
    ("radius: 4", "radius: -4", "orbit radius must be positive", "-4"),
    ("radius: 4,", "radius: 4, normal: [0, 0],", "orbit normal must be a list of 3", "[0, 0]"),
    ("radius: 4,", "radius: 4, normal: [0, 0, 0],", "orbit normal must not be zero", "[0, 0, 0]"),
    ("radius: 4,", "radius: 4, plane: [x, q],", "orbit plane must name two", "[x, q]"),
    ("radius: 4,", "radius: 4, plane: [x, y], normal: [0, 0, 1],", "give one of", "[x, y]"),
    ("radius: 4,", "radius: 4, normal: [0, 0, 1], axis: [0, 1, 0],", "give one of", "[0, 1, 0]"),
    ("sweep_deg: 360", "sweep_deg: 400", "orbit sweep_deg must be within", "400"),
    ("sweep_deg: 360", "sweep_deg: 0", "must not be 0", "0"),
    ("t: [0, 12]", "t: [5, 5]", "must be after the start", "5]"),
    ("t: [0, 12]", "t: 5", "orbit t must be \\[start, end\\]", "5"),
    ("centre: [0, 0, 2]", "centre: [0, 0]", "orbit centre must be a list of 3", "[0, 0]"),
    ("centre: [0, 0, 2]", "center: [0, 0, 2]", "did you mean 'centre'", "center"),
    ("centre: [0, 0, 2]", "centre: [0, 0, .inf]", "must be a finite number", ".inf"),
    ("orbit: {", "orbit: {group: nope, ", "'nope' is not a group", "nope"),
    ("orbit: {", "orbit: {channels: [x, w], ", "unknown channel 'w'", "w]"),
    ("orbit: {", "orbit: {channels: [x], ", "an orbit moves 2 or 3 channels", "[x]"),
    ("orbit: {", "orbit: {channels: [x, x], ", "named twice", "x]"),
    ("orbit: {", "orbit: {group: position, channels: [x, y], ", "not both", "[x, y]"),
    ("orbit: {centre: [0, 0, 2], ", "orbit: {", "orbit needs `centre:`", "{"),
    (
        "orbit: {centre: [0, 0, 2],",
        "orbit: {channels: [x, y], normal: [0, 0, 1], centre: [0, 0],",
        "a normal needs 3",
        "[0, 0, 1]",
    ),
    ("orbit: {", "orbit: {speed: 3, ", "unknown key 'speed' in `orbit`", "speed"),
    ("t: [0, 12]", "t: [0, 0.00001]", "must be after", "0.00001"),
]


@pytest.mark.parametrize("old,new,message,marker", BAD)
def test_orbit_errors_are_located(old, new, message, marker):
    text = ORBIT.replace(old, new, 1)
    assert text != ORBIT
    with pytest.raises(PathFileError, match=message) as info:
        parse_path(text, "orbit.yaml")
    loc = info.value.location
    at = text.index(new) + new.index(marker)  # the marker inside the replacement
    line, col = text[:at].count("\n") + 1, at - text.rfind("\n", 0, at)
    assert (loc.file, loc.line, loc.col) == ("orbit.yaml", line, col), str(info.value)


KEYED = """
interpolation: {type: nurbs}
channels: {x: {unit: m}, y: {unit: m, interpolation: {type: natural}}}
keyframes:
  - {t: 0, x: 0, y: 0}
  - {t: 1, x: 1, y: 1}
  - {t: 2, x: 0, y: 0}
  - {t: 3, x: 2, y: 1}
"""

BAD_KEYED = [
    # (replace in KEYED, with, message, (line, text the error points at on that line))
    ("{t: 1, x: 1, y: 1}", "{t: 1, x: 1, y: 1, weight: 0}", "weight must be within", (6, "0}")),
    (
        "{t: 1, x: 1, y: 1}",
        "{t: 1, x: 1, y: 1, weight: yes}",
        "weight must be a finite",
        (6, "yes"),
    ),
    (
        "{t: 1, x: 1, y: 1}",
        "{t: 1, y: 1, weight: 2}",
        "no channel keyed here uses nurbs",
        (6, "weight"),
    ),
    ("{type: nurbs}", "{type: nurbs, degree: 4}", "degree must be one of 1, 2, 3", (2, "4}")),
    ("{type: nurbs}", "{type: nurbs, degree: 2.5}", "degree must be one of", (2, "2.5")),
    ("{type: natural}", "{type: natural, degree: 2}", "degree needs `type: nurbs`", (3, "2}")),
    ("{type: nurbs}", "{type: nurbs, knots: [0, 0, 0, 2, 1]}", "knot 4 .* is before", (2, "1]")),
    ("{type: natural}", "{type: natural, knots: [0, 1]}", "needs `type: nurbs`", (3, "[0, 1]")),
    (
        "{type: natural}",
        "{type: natural, knots: uniform}",
        "needs `type: bspline` or",
        (3, "uniform"),
    ),
    ("{type: nurbs}", "{type: nurbs, knots: often}", "knots must be one of", (2, "often")),
    ("{type: nurbs}", "{type: nurbs, knots: [0, 0, 3]}", "needs 8 knots, got 3", (2, "[0, 0, 3]")),
    ("{t: 3, x: 2, y: 1}", "{t: 3, y: 1}", "needs at least 4 control points", (3, "x: {")),
    ("{type: nurbs}", "{type: nurbs, ends: natural}", "ends` can only be clamped", (2, "natural")),
]


@pytest.mark.parametrize("old,new,message,where", BAD_KEYED)
def test_nurbs_key_errors_are_located(old, new, message, where):
    text = KEYED.replace(old, new, 1)
    assert text != KEYED
    with pytest.raises(PathFileError, match=message) as info:
        parse_path(text, "k.yaml")
    loc = info.value.location
    line, marker = where
    col = text.splitlines()[line - 1].index(marker) + 1
    assert (loc.file, loc.line, loc.col) == ("k.yaml", line, col), str(info.value)


def test_knot_vector_that_does_not_fit_the_keys_is_located():
    text = KEYED.replace("{type: nurbs}", "{type: nurbs, knots: [0, 0, 0, 0, 1, 1, 1, 1]}")
    with pytest.raises(PathFileError, match="domain") as info:
        parse_path(text, "k.yaml")
    assert (info.value.location.line, info.value.location.col) == (2, 37)
    # 8 knots for 4 keys of degree 3 fit when their domain is the keys' [0, 3] s
    ok = parse_path(
        KEYED.replace("{type: nurbs}", "{type: nurbs, knots: [0, 0, 0, 0, 3, 3, 3, 3]}")
    )
    assert ok.channel("x").interpolation.knots == (0, 0, 0, 0, 3, 3, 3, 3)
    six = (
        "interpolation: {type: nurbs, degree: 2, knots: [0, 0, 0, 1, 1, 1, 3, 3, 3]}\n"
        "channels: {x: {unit: m}}\n"
        "keyframes: [{t: 0, x: 0}, {t: 1, x: 1}, {t: 1.5, x: 0}, {t: 2, x: 1}, {t: 2.5, x: 0},"
        " {t: 3, x: 1}]\n"
    )
    with pytest.raises(PathFileError, match="repeated 3 times; at most 2") as info:
        parse_path(six, "k.yaml")
    assert (info.value.location.line, info.value.location.col) == (1, 48)


def test_orbit_channels_cannot_be_keyed_or_interpolated():
    keyed = ORBIT + "keyframes: [{t: 0, x: 1}, {t: 12, x: 2}]\n"
    with pytest.raises(PathFileError, match="moved by `orbit:`.*cannot key it") as info:
        parse_path(keyed, "o.yaml")
    at = keyed.index("x: 1}")
    assert (info.value.location.line, info.value.location.col) == (
        keyed[:at].count("\n") + 1,
        at - keyed.rfind("\n", 0, at),
    )
    own = ORBIT.replace("x: {unit: m,", "x: {unit: m, interpolation: {type: natural},")
    with pytest.raises(PathFileError, match="takes no `interpolation:`") as info:
        parse_path(own, "o.yaml")
    assert info.value.location.line == 5
    closed = ORBIT.replace("sweep_deg: 360", "sweep_deg: 180") + "closed: true\n"
    with pytest.raises(PathFileError, match="full circle") as info:
        parse_path(closed, "o.yaml")
    assert info.value.location.line == 10
    outside = ORBIT.replace("groups:", "  focus: {unit: m}\ngroups:")
    outside += "keyframes: [{t: 1, focus: 1}, {t: 5, focus: 2}]\n"
    with pytest.raises(PathFileError, match="must lie within") as info:
        parse_path(outside, "o.yaml")
    assert info.value.location.line == 11


# -- downstream: the example file through every command ----------------------------------------


def write_orbit(tmp_path):
    f = tmp_path / "orbit.yaml"
    f.write_text(ORBIT)
    return f


@pytest.mark.slow  # renders whole figures: the slow run
def test_orbit_example_checks_samples_plots_and_streams(tmp_path):
    status, out, err = main_cli("check", ORBIT_FILE)
    assert status == 0, out + err
    assert "within limits" in out
    status, out, err = main_cli("sample", ORBIT_FILE, "-o", tmp_path / "o.csv", "--rate", "20")
    assert status == 0, err
    rows = np.loadtxt(tmp_path / "o.csv", delimiter=",", skiprows=1)
    header = (tmp_path / "o.csv").read_text().splitlines()[0].split(",")
    xyz = rows[:, [header.index(c) for c in ("x", "y", "z")]]
    np.testing.assert_allclose(np.linalg.norm(xyz[:, :2], axis=1), 4.0, rtol=1e-12)
    status, out, err = main_cli(
        "plot", ORBIT_FILE, "--view", "path", "--hull", "-o", tmp_path / "o.png"
    )
    assert status == 0, err
    status, out, err = main_cli(
        "stream", ORBIT_FILE, "--device", DEVICES / "freed-loopback.yaml", "--dry-run"
    )
    assert status == 0, out + err
    status, out, err = main_cli("export", ORBIT_FILE, "-o", tmp_path / "o.gltf")
    assert status == 0, err
    assert "resampled" in out + err  # a rational curve has no exact CUBICSPLINE form
    status, out, err = main_cli("export", write_orbit(tmp_path), "-o", tmp_path / "k.gltf")
    assert status == 0, err
    assert "(a rational NURBS curve)" in out + err


def _radius_errors() -> dict[str, float]:
    """Max |r - R| / R of an orbit keyed at 8 points 45 deg apart (R = 4 m, 1 s apart, closed)
    with each family, and of the exact orbit, on 800,001 samples."""
    angles = np.radians(np.arange(9) * 45.0)
    keys = np.column_stack([RADIUS * np.cos(angles), RADIUS * np.sin(angles)])
    t = np.arange(9.0)
    samples = np.linspace(0, 8, 800_001)
    out = {}
    for family in ("catmull-rom", "natural", "bspline"):
        r = np.linalg.norm(build_curve(family, t, keys, closed=True)(samples), axis=1)
        assert np.all(r <= RADIUS + 1e-12)  # always inside the circle
        out[family] = float(np.max(np.abs(r - RADIUS))) / RADIUS
    times, control, weights, knots = orbit_keys(
        np.zeros(2), RADIUS, np.eye(2)[0], np.eye(2)[1], 0.0, 360.0, 0.0, 8.0
    )
    exact = nurbs_piecewise(knots, control, weights, 2)(samples)
    out["orbit"] = float(np.max(np.abs(np.linalg.norm(exact, axis=1) - RADIUS))) / RADIUS
    return out


def test_the_docs_radius_table():
    """docs/splines.md prints the radius error of each family: the numbers are measured here."""
    from tests.helpers import REPO

    text = (REPO / "docs" / "splines.md").read_text()
    errors = _radius_errors()
    rows = {
        "catmull-rom": "| closed Catmull-Rom |",
        "natural": "| closed natural spline |",
        "bspline": "| closed B-spline (the 8 points as control points) |",
    }
    for family, start in rows.items():
        line = next(li for li in text.splitlines() if li.startswith(start))
        mm, rel = [c.strip() for c in line.split("|")[2:4]]
        assert mm == f"{errors[family] * RADIUS * 1000:.3g} mm", (family, mm)
        mantissa, exponent = f"{errors[family]:.2e}".split("e")
        assert rel == f"{mantissa}e{int(exponent)}", (family, rel)
    assert "| `orbit:` (rational, exact) | below 1e-11 mm | below 1e-15 (rounding) |" in text
    assert errors["orbit"] < 1e-15
    assert errors["orbit"] * RADIUS * 1000 < 1e-11


@pytest.mark.parametrize("old,new,message,marker", BAD[:6])
def test_orbit_errors_through_the_command(tmp_path, old, new, message, marker):
    text = ORBIT.replace(old, new, 1)
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    at = text.index(new) + new.index(marker)
    line, col = text[:at].count("\n") + 1, at - text.rfind("\n", 0, at)
    status, out, err = main_cli("validate", f)
    assert status == 2
    assert err.startswith(f"{f}:{line}:{col}: "), err
    assert "Traceback" not in err
