"""The jerk-limited law on curved paths (issue 16): sequential linear programming over b = u'^2
(motionpath.timing.jerk_slp). Every iterate keeps the discretized limits and never takes longer;
the fitted law keeps every limit on its samples, and comes close to the velocity + acceleration
optimum (a lower bound of any jerk-limited law): the smoothed law it replaced was 1.6-3x that."""

from __future__ import annotations

import dataclasses
import statistics

import numpy as np
import pytest

from motionpath.checks.stream_jumps import stream_jumps
from motionpath.curves.build import build_curves
from motionpath.io.pathfile import parse_path
from motionpath.timing import fastest as fastest_module
from motionpath.timing.fastest import fastest_curve, velocity_acceleration_profile
from motionpath.timing.jerk_slp import (
    NodeAccelerations,
    acceleration_stops,
    jerk_profile,
    jerk_ratio,
    slp_grid,
    travel_time,
)
from tests.test_fastest_jerk import curved_path, ratios


def profile_inputs(curves):
    grid = slp_grid(curves)
    cap = np.full(grid.size, 1e12)
    cap[0] = cap[-1] = 0.0
    upper, _ = velocity_acceleration_profile(curves, grid, cap)
    start = upper * jerk_ratio(NodeAccelerations(curves, grid), upper) ** (-2 / 3)
    return grid, upper, start


def acceleration_ratio(curves, grid, b) -> float:
    worst = 0.0
    nodes = NodeAccelerations(curves, grid)
    for ch, (after, before) in zip(curves.path.channels, nodes(b <= 0), strict=True):
        worst = max(worst, np.abs(after @ b).max() / ch.limits.acceleration,
                    np.abs(before @ b).max() / ch.limits.acceleration)  # fmt: skip
    return worst


@pytest.mark.parametrize("seed", range(3))
def test_every_iterate_keeps_the_discretized_limits_and_time_never_grows(seed):
    _, curves = curved_path(seed)
    grid, upper, start = profile_inputs(curves)
    nodes = NodeAccelerations(curves, grid)
    assert jerk_ratio(nodes, start) == pytest.approx(1.0)
    times = [travel_time(grid, start)]
    for iterations in (1, 2, 3, 6):
        b, done = jerk_profile(nodes, upper, start, max_iterations=iterations)
        assert done <= iterations
        assert np.all(b >= 0) and np.all(b <= upper * (1 + 1e-12))
        assert jerk_ratio(nodes, b) <= 1 + 1e-7
        assert acceleration_ratio(curves, grid, b) <= 1 + 1e-7
        times.append(travel_time(grid, b))
    steps = zip(times, times[1:], strict=False)
    assert all(later <= earlier * (1 + 1e-12) for earlier, later in steps)
    assert times[-1] < 0.8 * times[0]  # it does climb from the scaled-down start


def without_jerk(path):
    channels = [dataclasses.replace(ch, limits=dataclasses.replace(ch.limits, jerk=None))
                for ch in path.channels]  # fmt: skip
    return dataclasses.replace(path, channels=type(path.channels)(channels))


@pytest.mark.slow  # six laws and their bounds: about 2 s
def test_curved_jerk_laws_come_close_to_the_velocity_acceleration_optimum():
    """Six curved paths: duration / (the same path's fastest law without its jerk limits) was
    1.6-3.0 with the smoothed law; the SLP law is 1.06-1.39 (median 1.07)."""
    ratio = []
    for seed in range(6):
        path, curves = curved_path(seed)
        law = fastest_curve(curves, 100.0)
        bound = fastest_curve(build_curves(without_jerk(path)), 100.0)
        ratio.append((law.interval[1] - law.interval[0]) / (bound.interval[1] - bound.interval[0]))
        assert max(ratios(path, law, 1000.0).values()) <= 1.0
        assert stream_jumps(law) == []  # no step of velocity or acceleration anywhere
    assert max(ratio) < 1.5 and statistics.median(ratio) < 1.15, ratio


C1_PATH = """\
interpolation: {type: catmull-rom}
channels:
  x: {limits: {velocity: 100, acceleration: 400, jerk: 4000}}
  y: {limits: {velocity: 100, acceleration: 400, jerk: 4000}}
keyframes:
  - {t: 0, x: 0, y: 0}
  - {t: 1, x: 40, y: 10}
  - {t: 2, x: 60, y: 50}
  - {t: 3, x: 20, y: 80}
"""


def test_a_c1_path_with_jerk_limits_stops_at_its_acceleration_steps():
    """Catmull-Rom keys: the second derivative jumps at every inner key, so the acceleration
    would step there while moving; with jerk limits the law comes to rest at each, and keeps
    every limit at 1 kHz."""
    text = C1_PATH
    path = parse_path(text, "c1.yaml")
    curves = build_curves(path)
    grid = slp_grid(curves)
    stops = acceleration_stops(curves, grid)
    np.testing.assert_allclose(grid[stops], [1.0, 2.0])
    law = fastest_curve(curves, 100.0)
    assert max(ratios(path, law, 1000.0).values()) <= 1.0
    assert stream_jumps(law) == []  # stopped with zero acceleration at both keys
    for key_u in (1.0, 2.0):
        t_key = law.time_at(np.array([key_u]))
        speed = np.abs(law.evaluate(t_key, 1)).max()
        assert speed < 1e-3, speed


def test_a_failed_solve_falls_back_to_the_smoothed_law(monkeypatch):
    """If no SLP law comes out, the smoothed bang-bang law is still within every limit."""
    path, curves = curved_path(0)
    monkeypatch.setattr(fastest_module, "_jerk_law", lambda curves, rate_hz, produced: None)
    law = fastest_curve(curves, 100.0)
    assert max(ratios(path, law, 1000.0).values()) <= 1.0


def test_check_says_where_and_why_a_jerk_limited_fastest_law_stops(tmp_path):
    from tests.helpers import main_cli

    f = tmp_path / "c1.yaml"
    f.write_text(
        "rate: 100\ntiming: {mode: fastest}\n" + C1_PATH
    )
    status, out, _ = main_cli("check", f)
    assert status == 0, out
    assert "the law comes to rest at key 1 (t=" in out and ", key 2 (t=" in out
    assert "the acceleration of a jerk-limited channel (or of a look-at's pan or tilt" in out
    assert "none: velocity and acceleration are continuous in time" in out


INTERPOLATIONS = ["natural", "catmull-rom", "cardinal", "hermite", "kochanek-bartels", "linear"]


def random_path(seed: int):
    """1-6 axes, 2-29 keys, one of the families, one channel (a1) without a jerk limit."""
    rng = np.random.default_rng(seed)
    axes, keys = int(rng.integers(1, 7)), int(rng.integers(2, 30))
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.3, 2.0, keys - 1))])
    q = np.cumsum(rng.normal(0, 40, (keys, axes)), axis=0)
    chans = []
    for i in range(axes):
        lim = f"velocity: {rng.uniform(50, 300):.2f}, acceleration: {rng.uniform(200, 2000):.2f}"
        if i != 1 or axes == 1:
            lim += f", jerk: {rng.uniform(1000, 30000):.2f}"
        chans.append(f"  a{i}: {{limits: {{{lim}}}}}")
    rows = ["  - {t: " + f"{ti:.6f}, " + ", ".join(f"a{i}: {v:.6f}" for i, v in enumerate(r)) + "}"
            for ti, r in zip(t, q, strict=True)]  # fmt: skip
    family = INTERPOLATIONS[seed % len(INTERPOLATIONS)]
    text = (f"interpolation: {{type: {family}}}\nchannels:\n" + "\n".join(chans)
            + "\nkeyframes:\n" + "\n".join(rows) + "\n")  # fmt: skip
    return parse_path(text, f"random-{seed}.yaml")


@pytest.mark.slow  # ten laws of up to 6 axes and 29 keys: several seconds
@pytest.mark.parametrize("seed", [1, 4, 7, 9, 10, 17, 19, 25, 28, 33])
def test_random_paths_keep_every_limit_and_no_jerk_limited_acceleration_steps(seed):
    """Over the families (C1 ones stop at their keys) and with one channel free of a jerk limit:
    every limit at 1 kHz, and no acceleration step on a jerk-limited channel. Four of these had
    such steps before: the coarse grid's velocity + acceleration profile pinched to rest between
    keys, and the LP could bring a free node to rest; neither can now."""
    path = random_path(seed)
    law = fastest_curve(build_curves(path), 100.0)
    assert max(ratios(path, law, 1000.0).values()) <= 1.0
    jerked = {c.name for c in path.channels if c.limits.jerk is not None}
    assert [j for j in stream_jumps(law) if j.channel in jerked] == []
