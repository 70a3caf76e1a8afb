"""The velocity + acceleration fastest law: exact interval bounds, exact envelopes, exact passes,
and a law that never exceeds a limit on its samples or between them."""

import numpy as np
import pytest

from motionpath.curves.build import build_curves
from motionpath.io.pathfile import parse_path
from motionpath.timing import fastest
from motionpath.timing.retime import ParameterLaw, RetimedCurve
from motionpath.timing.topp_bounds import MARGIN, HalfPlanes, interval_halfplanes
from motionpath.timing.topp_passes import BIG, _caps, _lines, _pair_caps, envelope, reach

FAMILIES = ("natural", "catmull-rom", "linear", "kochanek-bartels, continuity: 0.8")


def random_path(seed: int, family: str = "natural", axes: int = 3, keys: int = 8):
    """Random keys; channel 0 has velocity only, channel 1 acceleration only, others both."""
    rng = np.random.default_rng(seed)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.3, 1.5, keys - 1))])
    q = np.cumsum(rng.normal(0, 50, (keys, axes)), axis=0)
    limits = []
    for i in range(axes):
        vel, acc = (
            f"velocity: {rng.uniform(40, 300):.3f}",
            f"acceleration: {rng.uniform(200, 2000):.3f}",
        )
        limits.append(vel if i == 0 else acc if i == 1 else f"{vel}, {acc}")
    chans = "\n".join(f"  a{i}: {{limits: {{{lim}}}}}" for i, lim in enumerate(limits))
    rows = "\n".join(
        "  - {t: " + f"{ti:.6f}, " + ", ".join(f"a{i}: {v:.6f}" for i, v in enumerate(r)) + "}"
        for ti, r in zip(t, q, strict=True)
    )
    text = f"interpolation: {{type: {family}}}\nchannels:\n{chans}\nkeyframes:\n{rows}\n"
    path = parse_path(text, "r.yaml")
    return path, build_curves(path)


def worst_ratio(path, curve, times) -> float:
    """Worst |derivative| / limit over `times` for velocity and acceleration."""
    worst = 0.0
    for nu, kind in ((1, "velocity"), (2, "acceleration")):
        lim = np.array([getattr(c.limits, kind) or np.inf for c in path.channels])
        worst = max(worst, float(np.max(np.abs(curve.evaluate(times, nu)) / lim)))
    return worst


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_law_keeps_every_limit_on_samples_and_between_them(family, seed):
    path, curves = random_path(seed, family)
    fast = fastest.fastest_curve(curves, 100.0)
    t0, t1 = fast.interval
    samples = np.arange(0.0, t1 - t0, 1 / 100.0) + t0
    dense = np.linspace(t0, t1, 200_001)
    near_knots = fast.time_at(np.unique(np.concatenate([c.breakpoints for c in curves.channels])))
    dense = np.sort(np.concatenate([dense, np.clip(near_knots + 1e-9, t0, t1), near_knots]))
    assert worst_ratio(path, fast, samples) <= 1.0
    worst = worst_ratio(path, fast, dense)
    assert worst <= 1.0
    assert worst >= 1 - 1e-6  # tight: some limit is reached (to its margin)


def test_bernstein_bounds_cover_the_whole_interval_and_are_exact_at_grid_points():
    path, curves = random_path(4, "catmull-rom", axes=3, keys=6)
    grid, _ = fastest._grid(curves)
    planes = interval_halfplanes(curves, grid)
    rng = np.random.default_rng(0)
    x = rng.uniform(0.0, 2.0, grid.size)  # any profile, within limits or not
    ratio = planes.ratio(x)
    # the true worst ratio on each interval, on 41 points per interval (x linear in u), the
    # last a hair inside: at a knot a C1 curve's q_uu is the next piece's
    theta = np.linspace(0.0, 1.0 - 1e-9, 41)
    u = grid[:-1, None] + np.diff(grid)[:, None] * theta[None, :]
    xs = x[:-1, None] + (x[1:] - x[:-1])[:, None] * theta[None, :]
    upp = ((x[1:] - x[:-1]) / (2 * np.diff(grid)))[:, None]
    q1 = curves.evaluate(u.ravel(), 1).reshape(*u.shape, -1)
    q2 = curves.evaluate(u.ravel(), 2).reshape(*u.shape, -1)
    true = np.zeros(grid.size - 1)
    for i, ch in enumerate(path.channels):
        if ch.limits.velocity is not None:
            v = np.abs(q1[..., i]) * np.sqrt(xs) / (ch.limits.velocity * (1 - MARGIN))
            true = np.maximum(true, (v**2).max(axis=1))
        if ch.limits.acceleration is not None:
            a = np.abs(q2[..., i] * xs + q1[..., i] * upp) / (ch.limits.acceleration * (1 - MARGIN))
            true = np.maximum(true, a.max(axis=1))
    assert np.all(ratio >= true * (1 - 1e-12))
    # conservative only by O(h^2): a few parts in 1e3 on this grid
    assert np.median(ratio / true) < 1.001


def test_envelope_is_the_exact_lower_envelope_on_its_range():
    rng = np.random.default_rng(3)
    n, lines = 400, 9
    slope = rng.normal(0, 1, (n, lines))
    icpt = rng.uniform(0, 5, (n, lines))
    icpt[:, -1] = BIG  # an absent line
    x_max = rng.uniform(0.5, 10, n)
    env = envelope(slope, icpt, x_max)
    t = np.linspace(0, 1, 2001)[None, :] * x_max[:, None]
    true = np.min(slope[:, :, None] * t[:, None, :] + icpt[:, :, None], axis=1)
    kept = np.full_like(true, np.inf)
    for r in range(n):
        if r in env.full:
            s, c = slope[r], icpt[r]
        else:
            s, c = env.slope[r, : env.count[r]], env.icpt[r, : env.count[r]]
        kept[r] = np.min(s[:, None] * t[r][None, :] + c[:, None], axis=0)
    np.testing.assert_allclose(kept, true, rtol=1e-9)


def test_reach_equals_the_passes_over_every_line():
    path, curves = random_path(5, "natural", axes=4, keys=6)
    grid, _ = fastest._grid(curves)
    planes = interval_halfplanes(curves, grid)
    cap = np.full(grid.size, 1e12)
    cap[0] = cap[-1] = 0.0
    x = reach(planes, cap)
    # the same recurrences, every line of every interval, no envelope
    (fs, fc), (bs, bc), (ls, lc) = _lines(planes)
    ref_cap = cap.copy()
    y_cap, z_cap = _caps(planes, grid.size - 1)
    ref_cap[:-1] = np.minimum(ref_cap[:-1], y_cap)
    ref_cap[1:] = np.minimum(ref_cap[1:], z_cap)
    ref_cap[:-1] = np.minimum(ref_cap[:-1], _pair_caps(fs, fc, ls, lc))
    back = ref_cap.copy()
    for k in range(grid.size - 2, -1, -1):
        back[k] = max(0.0, min(back[k], float(np.min(bs[k] * back[k + 1] + bc[k]))))
    ref = np.zeros(grid.size)
    for k in range(grid.size - 1):
        ref[k + 1] = max(0.0, min(back[k + 1], float(np.min(fs[k] * ref[k] + fc[k]))))
    np.testing.assert_allclose(x, ref, rtol=1e-9, atol=1e-12)
    assert planes.ratio(x).max() <= 1 + fastest.REPAIR_TOLERANCE


def test_a_violation_is_repaired_where_it_happens(monkeypatch):
    """A pass that ignores one interval's bound is repaired there: the caps fall only around it,
    and the rest of the profile is the unrepaired one."""
    path, curves = random_path(6, "natural")
    grid, knots = fastest._grid(curves)
    cap = np.full(grid.size, 1e12)
    cap[0] = cap[-1] = 0.0
    clean, _ = fastest.velocity_acceleration_profile(curves, grid, cap)
    k = int(np.argmax(clean))  # the fastest point; lift it past its bound on the first pass
    calls = []

    def lifted(planes, caps):
        x = reach(planes, caps)
        if not calls:
            x = x.copy()
            x[k] *= 1.5
        calls.append(1)
        return x

    monkeypatch.setattr(fastest, "reach", lifted)
    x, repairs = fastest.velocity_acceleration_profile(curves, grid, cap)
    assert repairs >= 1
    planes = interval_halfplanes(curves, grid)
    assert planes.ratio(x).max() <= 1 + 1e-10
    far = np.abs(np.arange(grid.size) - k) > grid.size // 4
    np.testing.assert_allclose(x[far], clean[far], rtol=1e-12)


def test_the_law_is_no_slower_than_the_previous_collocation_and_scaling():
    """Against a plain collocation at both ends of each interval made feasible by one time
    scaling (the previous method): never slower on these paths."""
    for seed in range(3):
        path, curves = random_path(seed, "natural", axes=3, keys=12)
        fast = fastest.fastest_curve(curves, 100.0)
        grid, _ = fastest._grid(curves)
        planes = interval_halfplanes(curves, grid)
        # collocation: drop the middle Bernstein coefficient, then scale to fit
        keep = np.ones(planes.alpha.shape[1], bool)
        acc = planes.alpha.shape[1] // 3
        keep[acc : 2 * acc] = False
        colloc = HalfPlanes(planes.alpha[:, keep], planes.beta[:, keep], planes.w0, planes.w1)
        cap = np.full(grid.size, 1e12)
        cap[0] = cap[-1] = 0.0
        x = reach(colloc, cap)
        law = fastest._law_from_profile(grid, x, curves.interval[0])
        curve = RetimedCurve(curves, ParameterLaw(law, curves.interval), "fastest")
        dense = np.linspace(*curve.interval, 100_001)
        scale = max(worst_ratio(path, curve, dense), 1.0) ** 0.5
        assert fast.interval[1] - fast.interval[0] <= (law.interval[1] - law.interval[0]) * scale
