"""Retiming to limits: the fastest law keeps every limit on the samples sent, and is tight."""

import textwrap

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from motionpath.checks.stream_jumps import stream_jumps
from motionpath.curves.build import build_curves
from motionpath.errors import InputError, PathFileError
from motionpath.io.pathfile import parse_path
from motionpath.model.timing import FASTEST
from motionpath.splines import PiecewiseCubic
from motionpath.timing.fastest import _fine_times, fastest_curve, moving_average, scale_time
from motionpath.timing.laws import dense_limit_reports, timed_curve
from motionpath.timing.retime import RetimedCurve, invert_monotone

RATE = 200.0


def path_of(
    limits_xy="{velocity: 400, acceleration: 1500}",
    pan="{velocity: 90, acceleration: 300}",
    family="catmull-rom",
    continuity=0.0,
):
    text = f"""\
    rate: {RATE}
    interpolation: {{type: {family}, continuity: {continuity}}}
    channels:
      x: {{unit: mm, limits: {limits_xy}}}
      y: {{unit: mm, limits: {limits_xy}}}
      pan: {{unit: deg, limits: {pan}}}
    groups: {{position: [x, y]}}
    keyframes:
      - {{t: 0, x: 0, y: 0, pan: 0}}
      - {{t: 1, x: 200, y: 50, pan: 20}}
      - {{t: 3, x: 400, y: 300, pan: 60}}
      - {{t: 4, x: 500, y: 320, pan: 45}}
      - {{t: 6, x: 700, y: 100, pan: 0}}
    """
    path = parse_path(textwrap.dedent(text), "fast.yaml")
    return path, build_curves(path)


def ratios(path, curve, rate):
    return {(r.channel, r.kind): r.ratio for r in dense_limit_reports(path, curve, rate)}


def fine_ratio(path, curve):
    """Worst ratio on times 4 times finer than the law's own fine times (64 per sample period,
    both sides of breakpoints): a narrow peak between the law's own points is seen here."""
    times = _fine_times(curve.law.u_of_t, 4 * RATE)
    worst = 0.0
    for i, ch in enumerate(path.channels):
        for nu, kind in ((1, "velocity"), (2, "acceleration"), (3, "jerk")):
            limit = getattr(ch.limits, kind)
            if limit is not None:
                worst = max(worst, np.abs(curve.evaluate(times, nu)[:, i]).max() / limit)
    return worst


def test_fastest_keeps_every_limit_on_the_dense_output_and_is_tight():
    path, curves = path_of()
    fast = timed_curve(path, curves, RATE, FASTEST)
    r = ratios(path, fast, RATE)
    assert max(r.values()) <= 1 + 1e-9
    assert fine_ratio(path, fast) <= 1 + 1e-9
    assert fine_ratio(path, fast) >= 1 - 1e-4  # a limit is reached: no slack left anywhere
    assert max(r.values()) >= 0.95  # and nearly so on the samples themselves
    # it starts and ends at rest on the path's ends
    lo, hi = fast.interval
    np.testing.assert_allclose(
        fast.evaluate(np.array([lo, hi]), 0),
        curves.evaluate(np.array(curves.interval), 0),
        atol=1e-9,
    )
    assert np.abs(fast.evaluate(np.array([lo, hi]), 1)).max() <= 1e-9
    # far faster than the keyed 6 s, which exceeds nothing here but is slower
    assert hi - lo < 6.0


def test_fastest_is_within_limits_at_other_rates_too():
    path, curves = path_of()
    fast = fastest_curve(curves, RATE)
    for rate in (RATE * 3.7, RATE * 11):
        assert max(ratios(path, fast, rate).values()) <= 1 + 1e-6


def test_scaling_a_law_scales_derivatives_by_powers():
    coeffs = np.array([[[1.0]], [[-2.0]], [[3.0]], [[0.5]]])
    law = PiecewiseCubic(np.array([0.0, 2.0]), coeffs)
    slow = scale_time(law, 2.5)
    t = np.linspace(0, 2, 11)
    for nu in range(4):
        np.testing.assert_allclose(slow(t * 2.5, nu), law(t, nu) / 2.5**nu, rtol=1e-12)


def test_moving_average_is_exact_and_c2():
    # a bang-bang u(t): accelerate, then decelerate (piecewise quadratic, C1)
    coeffs = np.zeros((4, 2, 1))
    coeffs[:, 0, 0] = (0, 0.5, 0, 0)
    coeffs[:, 1, 0] = (0, -0.5, 1, 0.5)
    law = PiecewiseCubic(np.array([0.0, 1.0, 2.0]), coeffs)
    smooth = moving_average(law, 0.4)
    assert smooth.interval == pytest.approx((0.0, 2.4))
    assert smooth(0.0)[0, 0] == pytest.approx(0.0)
    assert smooth(2.4)[0, 0] == pytest.approx(1.0)
    # against the moving average by brute-force quadrature at a few times
    for t in (0.1, 0.55, 1.2, 2.0):
        tau = np.linspace(t - 0.4, t, 20001)  # shifted: smooth(t) averages u over [t-w, t]
        u = law(np.clip(tau, 0, 2))[:, 0]
        assert smooth(t)[0, 0] == pytest.approx(np.trapezoid(u, tau) / 0.4, abs=1e-8)
    for k in range(1, smooth.segments):
        for nu in (0, 1, 2):
            left, right = smooth.one_sided(k, nu, "left"), smooth.one_sided(k, nu, "right")
            assert abs(right - left)[0] <= 1e-9


def test_jerk_limits_give_a_c2_law_within_jerk():
    path, curves = path_of(
        limits_xy="{velocity: 400, acceleration: 1500, jerk: 20000}",
        pan="{velocity: 90, acceleration: 300, jerk: 3000}",
        family="natural",
    )
    fast = fastest_curve(curves, RATE)
    r = ratios(path, fast, RATE)
    assert max(r.values()) <= 1 + 1e-9
    assert fine_ratio(path, fast) >= 1 - 1e-4
    # natural splines are C2, and the smoothed law too: nothing jumps in the stream
    assert stream_jumps(fast) == []


def test_fastest_without_jerk_limits_switches_acceleration_and_says_so():
    path, curves = path_of()
    jumps = stream_jumps(fastest_curve(curves, RATE))
    assert any(j.cause == "law" and "jerk limits" in j.remedy for j in jumps)


def test_a_channel_that_keeps_its_value_has_no_stream_jumps_from_rounding():
    """An orbit in a level plane keeps its height at 1950 mm: its derivatives are rounding
    (1e-13 mm/s), which `check` listed under the bang-bang fastest law as "z acceleration steps
    127 times ... the largest +1.8e-14 mm/s^2" (configs/jib-move.yaml timed fastest). Only the
    moving channels' steps are real."""
    path = parse_path(textwrap.dedent("""\
        channels:
          x: {unit: mm, limits: {velocity: 300, acceleration: 500}}
          y: {unit: mm, limits: {velocity: 300, acceleration: 500}}
          z: {unit: mm}
        groups: {position: [x, y, z]}
        orbit: {group: position, centre: [0, 0, 1950], radius: 1732.0508076, normal: [0, 0, 1],
                start_deg: 45, sweep_deg: 90, t: [0, 10]}
        """), "level-orbit.yaml")  # fmt: skip
    jumps = stream_jumps(fastest_curve(build_curves(path), RATE))
    assert {j.channel for j in jumps} == {"x", "y"}, [(j.channel, j.size) for j in jumps]


def test_fastest_stops_at_a_kink():
    path, curves = path_of(family="kochanek-bartels", continuity=0.8)
    fast = fastest_curve(curves, RATE)
    assert max(ratios(path, fast, RATE).values()) <= 1 + 1e-9
    t_knot = fast.time_at(np.array([1.0, 3.0, 4.0]))
    np.testing.assert_allclose(fast.evaluate(t_knot, 1), 0.0, atol=1e-6)


def test_fastest_needs_limits():
    text = "channels: {x: {unit: mm}}\nkeyframes: [{t: 0, x: 0}, {t: 1, x: 1}]\n"
    path = parse_path(text, "n.yaml")
    with pytest.raises(PathFileError, match="no channel has a velocity or acceleration limit"):
        fastest_curve(build_curves(path), RATE)


def test_invert_monotone_with_flat_parts():
    coeffs = np.zeros((4, 3, 1))
    coeffs[:, 0, 0] = (0, 1, 0, 0)  # t^2 on [0, 1]
    coeffs[:, 1, 0] = (0, 0, 0, 1)  # flat at 1 on [1, 2]
    coeffs[:, 2, 0] = (1, 0, 0, 1)  # 1 + x^3 on [2, 3]
    curve = PiecewiseCubic(np.array([0.0, 1.0, 2.0, 3.0]), coeffs)
    y = np.array([0.0, 0.25, 1.0, 1.125, 2.0])
    t = invert_monotone(curve, y)
    np.testing.assert_allclose(t, [0.0, 0.5, 1.0, 2.5, 3.0], atol=1e-12)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 1000),
    vel=st.floats(50, 500),
    acc=st.floats(100, 3000),
)
def test_property_fastest_within_limits_for_random_paths(seed, vel, acc):
    rng = np.random.default_rng(seed)
    keys = rng.integers(3, 7)
    t = np.cumsum(rng.uniform(0.3, 2.0, keys)) - 0.3
    rows = "\n".join(
        f"  - {{t: {ti:.6f}, x: {x:.6f}, pan: {p:.6f}}}"
        for ti, x, p in zip(t, rng.normal(0, 200, keys), rng.normal(0, 40, keys), strict=True)
    )
    text = (
        f"interpolation: {{type: natural}}\nchannels:\n  x: {{limits: {{velocity: {vel}, "
        f"acceleration: {acc}}}}}\n  pan: {{limits: {{velocity: {vel / 4}}}}}\n"
        f"keyframes:\n{rows}\n"
    )
    path = parse_path(text, "r.yaml")
    fast = fastest_curve(build_curves(path), RATE)
    assert isinstance(fast, RetimedCurve)
    r = ratios(path, fast, RATE)
    assert max(r.values()) <= 1 + 1e-9
    # tight: some limit is reached to 0.1% (the law is slowed until its samples keep every
    # limit, so a peak between samples may sit a little below its limit: 1.1e-4 seen)
    assert fine_ratio(path, fast) >= 1 - 1e-3


def test_evaluate_sorted_matches_the_curve_and_refuses_what_it_cannot_do():
    from motionpath.errors import OutOfRangeError
    from motionpath.splines import build_curve

    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.2, 1.5, 12))
    curve = build_curve("kochanek-bartels", t, rng.normal(size=(12, 3)), tension=0.3, bias=0.2)
    times = np.concatenate([np.linspace(t[0], t[-1], 50_001), t])
    times.sort()
    for nu in range(4):
        np.testing.assert_allclose(
            curve.evaluate_sorted(times, nu), curve(times, nu), rtol=1e-12, atol=1e-12
        )
    with pytest.raises(OutOfRangeError):
        curve.evaluate_sorted(np.array([t[0] - 1e-9, t[0]]))
    with pytest.raises(InputError, match="sorted"):
        curve.evaluate_sorted(np.array([t[1], t[0]]))
