"""The jerk-limited fastest law: the 7-segment profile on straight lines (time-optimal, exact),
the smoothed law elsewhere; sampled at 1 kHz and 20 kHz, every limit holds."""

import math

import numpy as np
import pytest

from motionpath.checks.stream_jumps import stream_jumps
from motionpath.curves.build import build_curves
from motionpath.curves.oriented import OrientedCurve
from motionpath.io.pathfile import load_path, parse_path
from motionpath.sampling.samples import sample_times
from motionpath.timing.fastest import fastest_curve
from motionpath.timing.jerk_line import constant_rates, double_s, folded_limits, line_law
from tests.helpers import CONFIGS

KINDS = ("velocity", "acceleration", "jerk")


def line_path(seed: int, axes: int = 6, keys: int = 2):
    """A straight line in joint space (linear, collinear keys at one rate), random limits."""
    rng = np.random.default_rng(seed)
    q0, q1 = rng.uniform(-100, 100, axes), rng.uniform(-100, 100, axes)
    frac = np.linspace(0.0, 1.0, keys)
    lim = [rng.uniform(50, 200, axes), rng.uniform(200, 1000, axes), rng.uniform(1e3, 2e4, axes)]
    chans = "\n".join(
        f"  a{i}: {{limits: {{velocity: {lim[0][i]:.3f}, acceleration: {lim[1][i]:.3f}, "
        f"jerk: {lim[2][i]:.3f}}}}}"
        for i in range(axes)
    )
    rows = "\n".join(
        "  - {t: "
        + f"{k}, "
        + ", ".join(f"a{i}: {v:.12f}" for i, v in enumerate(q0 + f * (q1 - q0)))
        + "}"
        for k, f in enumerate(frac)
    )
    path = parse_path(
        f"interpolation: {{type: linear}}\nchannels:\n{chans}\nkeyframes:\n{rows}\n", "l.yaml"
    )
    return path, build_curves(path)


def curved_path(seed: int):
    rng = np.random.default_rng(seed)
    keys, axes = 5, 3
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 1.5, keys - 1))])
    q = np.cumsum(rng.normal(0, 50, (keys, axes)), axis=0)
    chans = "\n".join(
        f"  a{i}: {{limits: {{velocity: {rng.uniform(80, 300):.3f}, acceleration: "
        f"{rng.uniform(300, 1500):.3f}, jerk: {rng.uniform(2000, 20000):.3f}}}}}"
        for i in range(axes)
    )
    rows = "\n".join(
        "  - {t: " + f"{ti:.6f}, " + ", ".join(f"a{i}: {v:.6f}" for i, v in enumerate(r)) + "}"
        for ti, r in zip(t, q, strict=True)
    )
    path = parse_path(
        f"interpolation: {{type: natural}}\nchannels:\n{chans}\nkeyframes:\n{rows}\n", "c.yaml"
    )
    return path, build_curves(path)


def ratios(path, curve, rate_hz: float) -> dict[str, float]:
    """Worst |derivative| / limit per kind over samples at rate_hz (and the last instant)."""
    t0, t1 = curve.interval
    t = np.append(np.arange(0.0, t1 - t0, 1 / rate_hz) + t0, t1)
    out = {}
    for nu, kind in enumerate(KINDS, start=1):
        lim = np.array([getattr(c.limits, kind) or np.inf for c in path.channels])
        out[kind] = float(np.max(np.abs(curve.evaluate(t, nu)) / lim))
    return out


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("rate_hz", [1000.0, 20000.0])
def test_straight_line_law_keeps_every_limit_at_1_and_20_khz(seed, rate_hz):
    path, curves = line_path(seed)
    fast = fastest_curve(curves, 100.0)
    r = ratios(path, fast, rate_hz)
    assert max(r.values()) <= 1.0
    # time-optimal: a bang-bang jerk profile touches the jerk limit, and the speed or the
    # acceleration limit of the tightest axis unless the move is too short for them
    assert r["jerk"] >= 1 - 1e-6
    # it goes from the first key to the last, from rest to rest
    ends = np.array(fast.interval)
    np.testing.assert_allclose(
        fast.evaluate(ends, 0), curves.evaluate(np.array(curves.interval), 0), atol=1e-9
    )
    np.testing.assert_allclose(fast.evaluate(ends, 1), 0.0, atol=1e-9)
    np.testing.assert_allclose(fast.evaluate(ends, 2), 0.0, atol=1e-9)


def test_collinear_keys_are_a_straight_line_too():
    path, curves = line_path(7, keys=4)
    rate = constant_rates(curves)
    assert rate is not None
    fast = fastest_curve(curves, 100.0)
    law = line_law(curves, rate)
    assert fast.interval[1] - fast.interval[0] == pytest.approx(law.interval[1] - law.interval[0])
    assert max(ratios(path, fast, 20000.0).values()) <= 1.0


def test_a_curved_path_is_not_taken_for_a_line():
    _, curves = curved_path(0)
    assert constant_rates(curves) is None


@pytest.mark.parametrize(
    ("distance", "v", "a", "j", "duration"),
    [
        # speed and acceleration reached: T = L/v + v/a + a/j
        (10.0, 2.0, 4.0, 8.0, 10 / 2 + 2 / 4 + 4 / 8),
        # acceleration reached, not speed: T = a/j + sqrt((a/j)^2 + 4 L / a)
        (1.0, 100.0, 2.0, 8.0, 0.25 + math.sqrt(0.0625 + 2.0)),
        # neither: T = 4 (L / (2 j))^(1/3)
        (0.1, 100.0, 100.0, 8.0, 4 * (0.1 / 16) ** (1 / 3)),
        # no jerk limit (j = inf): the trapezoid, T = L/v + v/a
        (10.0, 2.0, 4.0, math.inf, 5.5),
        # no acceleration limit (a = inf): speed reached by jerk alone, T = L/v + 2 sqrt(v/j)
        (10.0, 2.0, math.inf, 8.0, 5 + 2 * math.sqrt(0.25)),
    ],
)
def test_double_s_durations_match_the_closed_forms(distance, v, a, j, duration):
    plan = double_s(distance, v, a, j)
    assert sum(seg[0] for seg in plan) == pytest.approx(duration, rel=1e-12)
    # integrate the plan: it covers the distance and ends at rest
    pos = speed = 0.0
    for dt, acc, jerk in plan:
        jerk = 0.0 if dt == 0 else jerk
        pos += ((jerk / 6 * dt + acc / 2) * dt + speed) * dt
        speed += (jerk / 2 * dt + acc) * dt
        assert abs(speed) <= v * (1 + 1e-12)
    assert pos == pytest.approx(distance, rel=1e-12)
    assert speed == pytest.approx(0.0, abs=1e-12 * v if math.isfinite(v) else 1e-9)


def test_folded_limits_are_the_tightest_axis():
    path, curves = line_path(3)
    rate = constant_rates(curves)
    v, a, j = folded_limits(curves, rate)
    for value, kind in zip((v, a, j), KINDS, strict=True):
        per_axis = [
            getattr(c.limits, kind) / abs(q) for c, q in zip(path.channels, rate, strict=True)
        ]
        assert value == pytest.approx(min(per_axis), rel=1e-8)


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("rate_hz", [1000.0, 20000.0])
def test_curved_jerk_law_keeps_every_limit_at_1_and_20_khz(seed, rate_hz):
    path, curves = curved_path(seed)
    fast = fastest_curve(curves, 100.0)
    assert max(ratios(path, fast, rate_hz).values()) <= 1.0


def test_straight_line_law_has_continuous_acceleration():
    path, curves = line_path(2)
    assert stream_jumps(fastest_curve(curves, 100.0)) == []


@pytest.mark.slow  # the orbit's jerk-limited law on the look-at's pan: about 1.5 s
def test_a_look_ats_jerk_limit_holds_under_the_fastest_law_at_1_and_20_khz():
    """configs/orbit-look-at.yaml: pan is produced by the look-at and has a jerk limit. The law
    is jerk-limited on it too (the channels' bang-bang law stepped pan's acceleration from rest):
    sampled at 1 kHz and 20 kHz, every produced and channel limit holds, one of them binds, and
    the camera rests at the path's C1 keys (where pan's acceleration would step moving)."""
    path = load_path(CONFIGS / "orbit-look-at.yaml")
    curves = build_curves(path)
    fast = fastest_curve(curves, 100.0)
    oriented = OrientedCurve(curves, fast)
    pan = oriented.produced_names.index("pan")
    for rate_hz in (1000.0, 20000.0):
        assert max(ratios(path, fast, rate_hz).values()) <= 1.0
        times = sample_times(fast.interval, rate_hz)
        for nu, kind in enumerate(KINDS, start=1):
            values = np.max(np.abs(oriented.evaluate_produced(times, nu)), axis=0)
            for p, value in zip(oriented.produced, values, strict=True):
                limit = getattr(p.limits, kind)
                assert limit is None or value <= limit * (1 + 1e-9), (p.name, kind, value)
    # the samples' third differences (what a stream's pre-flight checks) at 1 kHz (at 20 kHz
    # the angles' rounding, ~1e-12 deg, times rate^3 is already tens of deg/s^3)
    angle = oriented.evaluate_produced(sample_times(fast.interval, 1000.0), 0)[:, pan]
    assert np.abs(np.diff(angle, 3)).max() * 1000.0**3 <= 200.0 * (1 + 1e-6)
    assert max(ratios(path, fast, 20000.0).values()) >= 0.99  # a limit binds (x, y acceleration)
    rests = np.ravel(fast.time_at(np.array([3.0, 6.0, 9.0])))
    speed = np.linalg.norm(fast.evaluate(rests, 1)[:, :3], axis=1)
    assert np.all(speed <= 1e-6), speed


@pytest.mark.slow  # the rotation head's law and its samples at 20 kHz: about 1 s
def test_a_rotation_groups_angular_acceleration_limit_is_in_the_fastest_law():
    """configs/head-rotation.yaml: no channel limits its acceleration, the head its angular
    acceleration. The channels' bang-bang law stepped the velocity at the start, so the head's
    angular acceleration there was a spike, and the law was slowed as a whole until the samples
    at 100 Hz stopped seeing it: 33.87 s, the head at a few % of its angular velocity. Now the
    head is in the law (its angular velocity's components in u, in the sequential LP): every
    limit holds at 1 kHz and 20 kHz samples, the head starts from rest without a step, and a
    limit binds."""
    path = load_path(CONFIGS / "head-rotation.yaml")
    curves = build_curves(path)
    fast = fastest_curve(curves, 100.0)
    assert fast.interval[1] - fast.interval[0] < 5.0
    oriented = OrientedCurve(curves, fast)
    limits = path.rotations[0].limits
    worst = []
    for rate_hz in (1000.0, 20000.0):
        assert max(ratios(path, fast, rate_hz).values()) <= 1.0
        _, omega, alpha = oriented.rotation_values(sample_times(fast.interval, rate_hz), 1)[0]
        w, a = np.linalg.norm(omega, axis=1), np.linalg.norm(alpha, axis=1)
        assert w.max() <= limits.angular_velocity * (1 + 1e-9)
        assert a.max() <= limits.angular_acceleration * (1 + 1e-9)
        worst += [w.max() / limits.angular_velocity, a.max() / limits.angular_acceleration]
    worst.append(max(ratios(path, fast, 20000.0).values()))
    assert max(worst) >= 0.99
    # from rest: the angular velocity grows from 0 within the acceleration limit (no step)
    _, omega, _ = oriented.rotation_values(sample_times(fast.interval, 1000.0)[:3], 1)[0]
    step = np.linalg.norm(omega[1], axis=0) * 1000.0
    assert step <= limits.angular_acceleration
