"""Fitting a take (motionpath.fitting): the least-squares spline against scipy's, the ends at
rest, the knot selection, the cleaning (outliers, dropped samples), and the property that every
fit meets its tolerance on the path file as motionpath loads it, on noisy inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from motionpath.checks.preflight import preflight
from motionpath.curves.build import build_curves
from motionpath.errors import InputError
from motionpath.fitting.clean import (
    gaps,
    noise_sigma,
    outlier_candidates,
    pair_lines,
    running_median,
)
from motionpath.fitting.fit import FitError, fit_take, time_decimals, tolerances
from motionpath.fitting.keys import decimals_for
from motionpath.fitting.knots import KnotSelection, select_knots
from motionpath.fitting.lsq import band_solve, clamped_knots, collocation, solve, spline_curve
from motionpath.io.pathfile import parse_path
from motionpath.model.take import Take


def minimum_jerk(t, t0, t1, x0, x1):
    s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    return x0 + (x1 - x0) * s**3 * (10 - 15 * s + 6 * s * s)


def hand_take(seed=0, rate=100.0, duration=8.0, noise=0.05, spikes=(), drop=(), jitter=0.05):
    """A pan/tilt take shaped as a hand moves (minimum-jerk moves, a tremor), with noise, timing
    jitter, spikes (index, channel, size) and dropped rows (slice)."""
    rng = np.random.default_rng(seed)
    n = int(rate * duration) + 1
    t = np.arange(n) / rate + rng.uniform(-jitter, jitter, n) / rate
    t[0] = 0.0
    pan = minimum_jerk(t, 0.5, 1.9, 0, -35) + minimum_jerk(t, 2.2, 4.2, 0, 75)
    pan += minimum_jerk(t, 4.6, 5.7, 0, -28) + minimum_jerk(t, 5.9, 7.1, 0, -12)
    tilt = minimum_jerk(t, 0.5, 1.7, 0, 12) + minimum_jerk(t, 2.2, 3.8, 0, -20)
    tilt += minimum_jerk(t, 4.4, 5.4, 0, 13) + minimum_jerk(t, 5.7, 6.8, 0, -5)
    y = np.stack([pan, tilt], axis=1)
    y += 0.08 * np.sin(2 * np.pi * 9.0 * t)[:, None] + rng.normal(0, noise, y.shape)
    for i, c, size in spikes:
        y[i, c] += size
    keep = np.ones(n, bool)
    for part in drop:
        keep[part] = False
    return Take(("pan", "tilt"), ("deg", "deg"), t[keep], y[keep], rate_hz=rate, source="hand")


def loaded_deviation(fit) -> np.ndarray:
    """|sample - curve| (N, C) with the curve of the path file as motionpath loads it, NaN where
    the sample was not fitted (missing or an outlier)."""
    curves = build_curves(parse_path(fit.text, "fitted.yaml"))
    take = fit.take
    dev = np.abs(take.values - curves.evaluate(take.time_s))
    return np.where(fit.fitted, dev, np.nan)


# ----- the least-squares spline -----------------------------------------------------------------


def test_least_squares_spline_is_scipys():
    from scipy.interpolate import make_lsq_spline

    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 10, 400))
    t[[0, -1]] = 0.0, 10.0
    y = np.stack([np.sin(t), np.cos(1.7 * t) * 20], axis=1) + rng.normal(0, 0.01, (400, 2))
    knots = clamped_knots(0.0, 10.0, np.sort(rng.uniform(0.5, 9.5, 9)))
    col = collocation(knots, t)
    ours = solve(col, y, np.ones_like(y))
    theirs = make_lsq_spline(t, y, knots, 3).c
    assert np.allclose(ours, theirs, rtol=0, atol=1e-5 * np.ptp(y))
    # weights: a sample left out is as if it were not there
    w = np.ones_like(y)
    w[::7, 0] = 0.0
    ours = solve(col, y, w)
    keep = w[:, 0] > 0
    theirs = make_lsq_spline(t[keep], y[keep, 0], knots, 3).c
    assert np.allclose(ours[:, 0], theirs, atol=1e-5 * np.ptp(y[:, 0]))
    # the B-spline as a PiecewiseCubic is the same curve
    curve = spline_curve(knots, ours)
    assert np.allclose(curve(t), col.evaluate(ours), atol=1e-12 * np.ptp(y))


def test_rest_ends_have_zero_velocity_and_acceleration():
    t = np.linspace(0, 4, 300)
    y = (np.sin(2 * t) + t)[:, None]
    knots = clamped_knots(0.0, 4.0, np.array([0.7, 1.5, 2.2, 3.1]))
    curve = spline_curve(knots, solve(collocation(knots, t), y, np.ones_like(y), rest=True))
    for nu in (1, 2):
        assert np.allclose(curve(np.array([0.0, 4.0]), nu), 0.0, atol=1e-12)


def test_band_solve_is_a_solve():
    rng = np.random.default_rng(1)
    m, p = 40, 3
    a = np.zeros((m, m))
    for d in range(p + 1):
        v = rng.uniform(-1, 1, m - d)
        a += np.diag(v, -d) + (np.diag(v, d) if d else 0)
    a = a @ a.T + m * np.eye(m)  # SPD, half bandwidth 6: keep the band of width 3 only
    a = np.triu(np.tril(a, p), -p) + m * np.eye(m)
    band = np.array([np.concatenate([np.diag(a, -d), np.zeros(d)]) for d in range(p + 1)])
    band = np.array([np.roll(row, d) for d, row in enumerate(band)])  # band[d, i] = a[i, i-d]
    rhs = rng.normal(size=(m, 2))
    assert np.allclose(band_solve(band, rhs), np.linalg.solve(a, rhs))


# ----- knots --------------------------------------------------------------------------------------


def _fewest_even_knots(sel: KnotSelection) -> int:
    for n in range(1, 400):
        if sel.fit(np.linspace(sel.a, sel.b, n + 2)[1:-1]).met:
            return n
    raise AssertionError("no even spacing meets the target")


@pytest.mark.parametrize("signal", ["sines", "hand"])
def test_knot_selection_needs_fewer_knots_than_even_spacing(signal):
    """Where the detail is spread evenly (sines) no worse than the fewest evenly spaced knots
    that meet the tolerance; where it is local (a hand's moves and holds) fewer."""
    rng = np.random.default_rng(0)
    if signal == "sines":
        t = np.linspace(0, 20, 2000)
        y = np.stack([30 * np.sin(t) + 5 * np.sin(3.1 * t), 10 * np.cos(0.7 * t)], axis=1)
        y += rng.normal(0, 0.05, y.shape)
    else:
        take = hand_take()
        t, y = take.time_s, take.values
    sel = KnotSelection(t, y, np.ones_like(y), np.array([0.5, 0.5]), (0.0, 20.0), rest=False,
                        decimals=2, target=0.999)  # fmt: skip
    fit = select_knots(sel)
    assert fit.met and fit.worst <= 0.999
    even = _fewest_even_knots(sel)
    if signal == "sines":
        assert fit.interior.size <= even, (fit.interior.size, even)
    else:
        assert fit.interior.size < 0.8 * even, (fit.interior.size, even)
    assert np.all(np.round(fit.interior, 2) == fit.interior)  # on the 10 ms grid


def test_no_spline_meets_a_tolerance_below_the_noise():
    take = hand_take(noise=0.5)
    with pytest.raises(FitError, match=r"(pan|tilt): no spline .* within 0.01 deg .*noise"):
        fit_take(take, 0.01)


# ----- cleaning -----------------------------------------------------------------------------------


def test_outlier_candidates_are_spikes_not_ramps_nor_runs():
    t = np.linspace(0, 1, 101)
    y = np.stack([100 * t, np.sin(6 * t)], axis=1)
    y[50, 0] += 5.0  # a spike on a ramp
    y[20:24, 1] += 3.0  # four in a row: motion, not a glitch
    y[70, 1] -= 2.0
    y[80:, 0] += 30.0  # a step: the edge of a fast move
    flagged = outlier_candidates(t, y, np.array([0.5, 0.5]), sigma=5.0)
    assert set(np.flatnonzero(flagged[:, 0])) == {50}
    assert set(np.flatnonzero(flagged[:, 1])) == {70}
    assert np.all(running_median(100 * t) == 100 * t)  # a ramp's running median is itself
    jittered = np.sort(t + np.random.default_rng(0).uniform(-0.003, 0.003, t.size))
    assert np.allclose(pair_lines(jittered, 3 * jittered)[1:-1], 3 * jittered[1:-1])


def test_gaps_count_the_dropped_samples():
    t = np.delete(np.arange(200) * 0.01, np.r_[50:60, 120])
    found = gaps(t)
    assert [(round(g.start_s, 2), round(g.end_s, 2), g.dropped) for g in found] == [
        (0.49, 0.6, 10),
        (1.19, 1.21, 1),
    ]


def test_noise_is_estimated_from_second_differences():
    rng = np.random.default_rng(5)
    t = np.linspace(0, 10, 5000)
    y = (20 * np.sin(t) + rng.normal(0, 0.1, t.size))[:, None]
    assert noise_sigma(y)[0] == pytest.approx(0.1, rel=0.1)


# ----- the whole fit ------------------------------------------------------------------------------


def test_a_hand_take_is_fitted_within_its_tolerance_with_few_keys():
    spikes = [(120, 0, 15.0), (400, 1, -8.0), (401, 1, -7.5)]
    take = hand_take(spikes=spikes, drop=[slice(500, 520)])
    fit = fit_take(take, 0.5)
    dev = loaded_deviation(fit)
    assert np.nanmax(dev) <= 0.5
    assert fit.ok and all(c.max_error <= 0.5 for c in fit.channels)
    assert fit.keys_per_s < 4  # against 100 samples/s
    assert fit.dropped == 20 and len(fit.gaps) == 1
    assert fit.outlier[120, 0] and fit.outlier[400, 1] and fit.outlier[401, 1]
    assert fit.outlier.sum() == 3
    assert [c.outliers for c in fit.channels] == [1, 2]
    # natural keys at rest: C2 at every knot, no step at the ends, limits exact on the curve
    report = preflight(fit.path)
    assert all(k.cls == "C2" for k in report.knots)
    assert "interpolation: {type: natural, ends: rest}" in fit.text
    for nu in (1, 2):
        assert np.allclose(fit.evaluate(np.array(fit.path.interval), nu), 0.0, atol=1e-9)


def test_free_ends_are_hermite_keys_that_are_the_fit_exactly():
    take = hand_take(seed=2)
    fit = fit_take(take, 0.25, ends="free")
    assert "interpolation: {type: hermite}" in fit.text and "tangent:" in fit.text
    path = parse_path(fit.text, "free.yaml")
    assert all(k.cls == "C2" for k in preflight(path).knots)
    assert np.nanmax(loaded_deviation(fit)) <= 0.25


def test_missing_values_of_one_channel_leave_the_other():
    take = hand_take(seed=4)
    values = take.values.copy()
    values[100:130, 1] = np.nan
    take = Take(take.channels, take.units, take.time_s, values, rate_hz=100)
    fit = fit_take(take, 0.5)
    assert fit.channels[1].missing == 30 and fit.channels[0].missing == 0
    assert not fit.fitted[100:130, 1].any() and fit.fitted[100:130, 0].all()
    assert np.nanmax(loaded_deviation(fit)) <= 0.5


def test_outliers_off_fits_every_sample():
    fit = fit_take(hand_take(), 0.5, outlier_sigma=None)
    assert not fit.outlier.any()
    assert np.nanmax(loaded_deviation(fit)) <= 0.5
    # a glitch one sample wide is then a spike no smooth curve can pass within 0.5 of
    with pytest.raises(FitError, match=r"pan: .* at t=3\.00\d* s the closest is"):
        fit_take(hand_take(spikes=[(300, 0, 4.0)]), 0.5, outlier_sigma=None)


def test_channel_specs_and_units_go_into_the_path():
    fit = fit_take(hand_take(), 0.5, channel_specs={"pan": {"limits": {"velocity": 90}}},
                   name="taught")  # fmt: skip
    path = fit.path
    assert path.name == "taught"
    assert [c.unit for c in path.channels] == ["deg", "deg"]
    assert path.channels[0].limits.velocity == 90


def test_tolerances_and_their_errors():
    take = hand_take(duration=1)
    assert tolerances(take, 0.5).tolist() == [0.5, 0.5]
    assert tolerances(take, {"pan": 1, "tilt": 2}).tolist() == [1, 2]
    for bad, match in ((0, "positive"), (-1, "positive"), (math.nan, "positive"),
                       ({"pan": 1}, "no tolerance for channel 'tilt'"),
                       ({"pan": 1, "tilt": 1, "roll": 1}, "not a channel")):  # fmt: skip
        with pytest.raises(InputError, match=match):
            tolerances(take, bad)
    with pytest.raises(InputError, match="ends must be"):
        fit_take(take, 0.5, ends="clamped")


def test_key_times_and_values_are_rounded_as_a_person_writes_them():
    assert time_decimals(hand_take(rate=100)) == 2
    assert time_decimals(hand_take(rate=200)) == 3
    assert decimals_for(0.5) == 5 and decimals_for(0.1) == 5 and decimals_for(2.0) == 4
    fit = fit_take(hand_take(), 0.5)
    for key in fit.key_time_s:
        assert round(key, 2) == key
    assert "pan: 0.12345678" not in fit.text  # values to 5 decimals, not 17 digits
    line = next(x for x in fit.text.splitlines() if x.startswith("  - {t: 0,"))
    assert len(line) < 60, line


# ----- the property: any noisy take is fitted within its tolerance ---------------------------


@st.composite
def noisy_takes(draw):
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    channels = draw(st.integers(1, 3))
    rate = draw(st.sampled_from([50.0, 100.0, 125.0, 200.0]))
    duration = draw(st.floats(1.0, 6.0))
    tol = draw(st.floats(0.02, 3.0))
    noise = draw(st.floats(0.0, 0.2)) * tol  # sigma up to a fifth of the tolerance
    jitter = draw(st.floats(0.0, 0.4))  # timing jitter, fraction of a period
    ends = draw(st.sampled_from(["rest", "free"]))
    n = int(rate * duration) + 1
    t = np.arange(n) / rate + rng.uniform(-jitter / 2, jitter / 2, n) / rate + 5.0
    y = np.zeros((n, channels))
    for c in range(channels):
        for _ in range(draw(st.integers(0, 4))):
            move_s = rng.uniform(0.3, 2.5)
            if ends == "rest":  # a take that is to start and end at rest does
                move_s = min(move_s, 0.8 * (t[-1] - t[0]))
                t0 = rng.uniform(t[0], t[-1] - move_s)
            else:
                t0 = rng.uniform(t[0] - move_s, t[-1])
            y[:, c] += minimum_jerk(t, t0, t0 + move_s, 0, rng.normal(0, 60 * tol))
        if ends == "free" and draw(st.booleans()):
            y[:, c] += rng.uniform(0, 20 * tol) * np.sin(rng.uniform(0.2, 3) * t)
    y += rng.normal(0, noise if noise > 0 else 1e-300, y.shape) if noise > 0 else 0.0
    spikes = []
    for _ in range(draw(st.integers(0, 3))):
        i, c = int(rng.integers(4, n - 4)), int(rng.integers(channels))
        if all(abs(i - j) > 4 for j, _ in spikes):
            y[i, c] += rng.choice([-1, 1]) * rng.uniform(15, 60) * tol
            spikes.append((i, c))
    keep = np.ones(n, bool)
    if draw(st.booleans()) and n > 60:  # a stretch of dropped samples
        a = int(rng.integers(10, n - 30))
        keep[a : a + int(rng.integers(1, 15))] = False
    empty = rng.random(y.shape) < draw(st.floats(0, 0.02))
    for i, c in spikes:
        empty[i, c] = False
    y[empty] = np.nan  # empty fields
    if not all(np.count_nonzero(np.isfinite(y[keep, c])) >= 8 for c in range(channels)):
        keep[:] = True
    names = ("a", "b", "c")[:channels]
    index = np.flatnonzero(keep)
    injected = np.zeros((index.size, channels), bool)
    where = {j: k for k, j in enumerate(index)}
    for i, c in spikes:
        if i in where:
            injected[where[i], c] = True
    take = Take(names, ("mm",) * channels, t[keep], y[keep], rate_hz=rate)
    return take, tol, ends, injected


@pytest.mark.slow  # over half a second: the slow run
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(noisy_takes())
def test_every_fit_meets_its_tolerance_on_noisy_takes(case):
    take, tol, ends, injected = case
    fit = fit_take(take, tol, ends=ends)
    dev = loaded_deviation(fit)
    assert np.all(np.nan_to_num(dev) <= tol), (np.nanmax(dev), tol)
    # every sample is either fitted within the tolerance, missing, or an outlier that is off
    # the curve by more than the tolerance
    off = np.abs(fit.residual)
    assert np.all(off[fit.outlier] > tol * (1 - 1e-3))
    assert np.all(fit.outlier[injected])  # the spikes put in are found
    assert np.count_nonzero(fit.outlier & ~injected) <= max(2, 0.005 * take.size)
    assert fit.keys <= max(8, take.size // 4)  # it is an approximation, not the samples again
