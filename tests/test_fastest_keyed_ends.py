"""The fastest law that meets a path's ends at their keyed velocity (`timing: {mode: fastest,
ends: keyed}`): a shot cut in mid-move. Exact where the optimum is known in closed form, never
slower than keyframe timing where that keeps the limits, within every limit on the whole path,
and refused, at the file's line and column, where it cannot be kept."""

import json

import numpy as np
import pytest

from motionpath.curves.build import build_curves
from motionpath.errors import PathFileError
from motionpath.io.pathfile import parse_path
from motionpath.timing import jerk_line
from motionpath.timing.laws import timed_curve
from tests.helpers import main_cli
from tests.test_fastest_bounds import worst_ratio


def line_text(ends: str, seconds: float = 10.0, limits: str = "velocity: 40, acceleration: 20"):
    """A path file: pan from 0 to 100 deg in `seconds` by linear interpolation (keyed
    100/seconds deg/s)."""
    return (
        "interpolation: {type: linear}\n"
        f"timing: {{mode: fastest, ends: {ends}}}\n"
        f"channels:\n  pan: {{unit: deg, limits: {{{limits}}}}}\n"
        f"keyframes:\n  - {{t: 0, pan: 0}}\n  - {{t: {seconds}, pan: 100}}\n"
    )


def line(ends: str, seconds: float = 10.0, limits: str = "velocity: 40, acceleration: 20"):
    path = parse_path(line_text(ends, seconds, limits), "line.yaml")
    return path, build_curves(path)


def dense_times(curve, n: int = 200_001) -> np.ndarray:
    t0, t1 = curve.interval
    return np.linspace(t0, t1, n)


def test_the_file_says_which_ends_are_keyed():
    assert line("keyed")[0].timing.ends == ("keyed", "keyed")
    assert line("rest")[0].timing.keyed_ends == (False, False)
    assert line("{start: keyed}")[0].timing.ends == ("keyed", "rest")
    assert line("{end: keyed}")[0].timing.as_dict() == {
        "mode": "fastest", "ends": {"start": "rest", "end": "keyed"}}  # fmt: skip
    with pytest.raises(PathFileError) as bad:
        line("keyd")
    assert "line.yaml:2:" in str(bad.value) and "did you mean 'keyed'" in str(bad.value)
    with pytest.raises(PathFileError) as bad:
        line("{start: keyed, middle: rest}")
    assert "middle" in str(bad.value) and "line.yaml:2:" in str(bad.value)
    text = (
        "timing: {mode: keyframes, ends: keyed}\nchannels: {pan: {}}\n"
        "keyframes:\n  - {t: 0, pan: 0}\n  - {t: 1, pan: 1}\n"
    )
    with pytest.raises(PathFileError, match="unknown key 'ends' in `timing` .mode keyframes."):
        parse_path(text, "k.yaml")


@pytest.mark.parametrize(
    "ends, duration_s, start_v, end_v",
    [
        # 10 -> 40 deg/s at 20 deg/s^2 (1.5 s, 37.5 deg), cruise 25 deg (0.625 s), 40 -> 10
        ("keyed", 3.625, 10.0, 10.0),
        # 10 -> 40 (1.5 s, 37.5 deg), cruise 22.5 deg (0.5625 s), 40 -> 0 (2 s, 40 deg)
        ("{start: keyed}", 4.0625, 10.0, 0.0),
        ("{end: keyed}", 4.0625, 0.0, 10.0),
        ("rest", 4.5, 0.0, 0.0),  # 0 -> 40 (2 s, 40 deg), cruise 20 deg (0.5 s), 40 -> 0
    ],
)
def test_a_straight_move_takes_the_trapezoid_from_and_to_its_keyed_speed(
    ends, duration_s, start_v, end_v
):
    path, curves = line(ends)
    curve = timed_curve(path, curves, 100.0)
    t0, t1 = curve.interval
    # x = u'^2 linear in u is exactly constant acceleration on a line; only where the profile
    # switches (to cruise, to braking) between two grid points is it cut across that interval
    assert t1 - t0 == pytest.approx(duration_s, rel=1e-6)
    assert t1 - t0 >= duration_s * (1 - 1e-12)  # never faster than the optimum
    v = curve.evaluate(np.array([t0, t1]), 1)[:, 0]
    assert v[0] == pytest.approx(start_v, abs=1e-12) and v[1] == pytest.approx(end_v, abs=1e-12)
    assert curve.evaluate(np.array([t1]), 0)[0, 0] == pytest.approx(100.0, abs=1e-9)
    assert worst_ratio(path, curve, dense_times(curve)) <= 1.0 + 1e-9


def keyed_peaks(curves, n: int = 60_001):
    """Per channel the largest |velocity| and |acceleration| under keyframe timing."""
    u = np.linspace(*curves.interval, n)
    return (np.abs(curves.evaluate(u, 1)).max(axis=0), np.abs(curves.evaluate(u, 2)).max(axis=0))


def curved(seed: int, family: str, slack: float):
    """A random 3-axis path whose limits are `slack` times keyframe timing's own peaks (so
    keyframe timing keeps them: a law with u' = 1 at both ends exists)."""
    rng = np.random.default_rng(seed)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.3, 1.5, 7))])
    q = np.cumsum(rng.normal(0, 50, (8, 3)), axis=0)
    rows = "\n".join("  - {t: " + f"{ti:.6f}, " + ", ".join(f"a{i}: {v:.6f}" for i, v in
                                                           enumerate(r)) + "}"
                     for ti, r in zip(t, q, strict=True))  # fmt: skip
    interp = f"interpolation: {{type: {family}}}\n"
    plain = parse_path(interp + "channels: {a0: {}, a1: {}, a2: {}}\nkeyframes:\n" + rows, "c")
    vel, acc = keyed_peaks(build_curves(plain))
    chans = "".join(
        f"  a{i}: {{limits: {{velocity: {float(v)!r}, acceleration: {float(a)!r}}}}}\n"
        for i, (v, a) in enumerate(zip(slack * vel, slack * acc, strict=True))
    )
    head = interp + "timing: {mode: fastest, ends: keyed}\n"
    path = parse_path(head + "channels:\n" + chans + "keyframes:\n" + rows, "c.yaml")
    return path, build_curves(path)


@pytest.mark.parametrize("family", ["natural", "catmull-rom", "kochanek-bartels, continuity: 0.8"])
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("slack", [1.0 + 1e-6, 1.5])
def test_on_curved_paths_the_ends_move_as_keyed_never_slower_than_keyframe_timing(
    family, seed, slack
):
    """Keyframe timing is a law with u' = 1 at both ends that keeps these limits: the fastest
    law with keyed ends is at most as long (it is the optimum over such laws), meets both ends
    at keyframe timing's velocity, and keeps every limit between its samples too."""
    path, curves = curved(seed, family, slack)
    u0, u1 = curves.interval
    keyed = timed_curve(path, curves, 100.0)
    rest = timed_curve(path, curves, 100.0, _fastest(("rest", "rest")))
    t0, t1 = keyed.interval
    np.testing.assert_allclose(keyed.evaluate(np.array([t0, t1]), 1),
                               curves.evaluate(np.array([u0, u1]), 1), rtol=1e-12,
                               atol=1e-12)  # fmt: skip
    assert worst_ratio(path, keyed, dense_times(keyed)) <= 1.0 + 1e-9
    assert t1 - t0 <= (u1 - u0) * (1 + 1e-3)  # O(h) of the grid at the binding peak
    if slack > 1.1:
        assert t1 - t0 < u1 - u0
    # starting and ending at speed saves the time of getting up to it and down from it
    assert t1 - t0 < rest.interval[1] - rest.interval[0]


def _fastest(ends):
    from motionpath.model.timing import TimeLaw

    return TimeLaw("fastest", ends=ends)


def test_never_slower_than_keyframe_timing_where_that_keeps_the_limits():
    """Keyframe timing is a law with u' = 1 at both ends: where it keeps every limit, the
    fastest law with keyed ends is at most as long (the optimum over such laws)."""
    text = (
        "interpolation: {type: natural, ends: natural}\n"
        "timing: {mode: fastest, ends: keyed}\n"
        "channels:\n"
        "  pan: {unit: deg, limits: {velocity: 40, acceleration: 60}}\n"
        "  tilt: {unit: deg, limits: {velocity: 30, acceleration: 50}}\n"
        "keyframes:\n"
        "  - {t: 0, pan: 0, tilt: 0}\n  - {t: 2, pan: 30, tilt: 10}\n"
        "  - {t: 4, pan: 10, tilt: 20}\n  - {t: 6, pan: 50, tilt: 5}\n"
    )
    path = parse_path(text, "p.yaml")
    curves = build_curves(path)
    u = np.linspace(0.0, 6.0, 60_001)
    assert worst_ratio(path, curves, u) <= 1.0  # keyframe timing keeps the limits
    curve = timed_curve(path, curves, 100.0)
    t0, t1 = curve.interval
    assert t1 - t0 < 6.0
    np.testing.assert_allclose(curve.evaluate(np.array([t0, t1]), 1),
                               curves.evaluate(np.array([0.0, 6.0]), 1), atol=1e-12)  # fmt: skip


def test_a_keyed_end_over_a_limit_or_too_fast_to_stop_from_is_refused_at_its_line(tmp_path):
    with pytest.raises(PathFileError) as bad:  # 100 deg/s at both ends, limit 40
        timed_curve(*line("keyed", seconds=1.0), 100.0)
    msg = str(bad.value)
    assert "line.yaml:2:" in msg and "pan's keyed velocity at the start, +100 deg/s" in msg
    assert "exceeds its limit 40" in msg and "`ends: rest`" in msg
    # 100 deg/s at the start, a stop 10 deg on: 250 deg are needed at 20 deg/s^2
    with pytest.raises(PathFileError, match="cannot slow down from its keyed velocity at the st"):
        timed_curve(*line("{start: keyed}", 1.0, "velocity: 200, acceleration: 20"), 100.0)
    with pytest.raises(PathFileError, match="cannot reach its keyed velocity at the end"):
        timed_curve(*line("{end: keyed}", 1.0, "velocity: 200, acceleration: 20"), 100.0)
    # the command: exit 2, the file's place, no traceback
    f = tmp_path / "fast.yaml"
    f.write_text(line_text("keyed", seconds=1.0))
    status, out, err = main_cli("check", str(f))
    assert status == 2 and f"{f}:2:" in err and "Traceback" not in err, err


def test_what_it_cannot_keep_exactly_is_refused_not_approximated():
    """Jerk-limited laws off a straight line, produced channels' limits and NURBS channels are
    fitted by uniform time scaling, which would change the end velocity: refused, with why."""
    text = (
        "timing: {mode: fastest, ends: keyed}\n"
        "channels:\n  pan: {unit: deg, limits: {velocity: 40, acceleration: 20, jerk: 50}}\n"
        "keyframes:\n  - {t: 0, pan: 0}\n  - {t: 5, pan: 30}\n  - {t: 10, pan: 100}\n"
    )
    path = parse_path(text, "bent.yaml")
    with pytest.raises(PathFileError) as bad:
        timed_curve(path, build_curves(path), 100.0)
    assert "bent.yaml:1:" in str(bad.value)
    assert "pan has a jerk limit off a straight line: use `ends: rest`" in str(bad.value)


def ruckig_duration(distance, v, a, j, v0, v1) -> tuple[float, float]:
    """(duration s, lowest velocity) of ruckig's 1-DoF move from v0 to v1 at zero
    acceleration (ruckig is in the test extra; a bare install skips these comparisons)."""
    ruckig = pytest.importorskip("ruckig")
    otg, inp, traj = ruckig.Ruckig(1), ruckig.InputParameter(1), ruckig.Trajectory(1)
    inp.current_position, inp.target_position = [0.0], [distance]
    inp.current_velocity, inp.target_velocity = [v0], [v1]
    inp.current_acceleration = inp.target_acceleration = [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v], [a], [j]
    otg.calculate(inp, traj)
    lowest = min(traj.at_time(t)[1][0] for t in np.linspace(0, traj.duration, 2001))
    return traj.duration, lowest


def test_the_seven_segments_between_two_speeds_are_ruckigs_optimum():
    """double_s from v0 to v1 against ruckig (time-optimal for one axis) on 400 random moves: the
    same duration to 1e-12, the end speed and distance exact; where double_s finds no move,
    ruckig's goes back along the path (its velocity turns negative), which a law along a path
    cannot do."""
    rng = np.random.default_rng(7)
    solved = refused = 0
    for _ in range(400):
        v, a, j = rng.uniform(0.5, 5), rng.uniform(0.5, 20), rng.uniform(1, 200)
        v0 = rng.uniform(0, v) if rng.random() < 0.8 else 0.0
        v1 = rng.uniform(0, v) if rng.random() < 0.8 else 0.0
        plan = jerk_line.double_s(1.0, v, a, j, v0, v1)
        duration, lowest = ruckig_duration(1.0, v, a, j, v0, v1)
        if plan is None:
            refused += 1
            assert lowest < 0.0
            continue
        solved += 1
        pos, speed = 0.0, v0
        for dt, acc, jerk in plan:
            assert abs(jerk) in (0.0, j) and abs(acc) <= a * (1 + 1e-12)
            pos += ((jerk / 6 * dt + acc / 2) * dt + speed) * dt
            speed += (jerk / 2 * dt + acc) * dt
            assert -1e-12 <= speed <= v * (1 + 1e-12)
        assert pos == pytest.approx(1.0, abs=1e-12) and speed == pytest.approx(v1, abs=1e-12)
        assert sum(p[0] for p in plan) == pytest.approx(duration, rel=1e-12)
    assert solved > 300 and refused > 20


def test_a_jerk_limited_straight_move_with_keyed_ends_is_ruckigs_and_keeps_every_limit():
    """Six axes on a straight line, keyed at half the folded speed limit: the law meets both
    ends at the keyed velocity with zero acceleration, takes ruckig's time for the same move,
    and keeps every velocity, acceleration and jerk limit at 20 kHz."""
    rng = np.random.default_rng(3)
    for _ in range(5):
        q0, q1 = rng.uniform(-100, 100, 6).tolist(), rng.uniform(-100, 100, 6).tolist()
        vel, acc = rng.uniform(50, 200, 6).tolist(), rng.uniform(200, 1000, 6).tolist()
        jerk = rng.uniform(1e3, 2e4, 6).tolist()
        d = np.abs(np.subtract(q1, q0))
        v_s, a_s, j_s = (float(np.min(np.divide(lim, d))) for lim in (vel, acc, jerk))
        seconds = 2.0 / v_s  # keyed at half the speed limit
        chans = "".join(
            f"  a{i}: {{limits: {{velocity: {vel[i]!r}, acceleration: {acc[i]!r}, "
            f"jerk: {jerk[i]!r}}}}}\n"
            for i in range(6)
        )
        keys = "".join(
            f"  - {{t: {t!r}, " + ", ".join(f"a{i}: {x!r}" for i, x in enumerate(q)) + "}\n"
            for t, q in ((0.0, q0), (seconds, q1))
        )
        text = ("interpolation: {type: linear}\ntiming: {mode: fastest, ends: keyed}\n"
                f"channels:\n{chans}keyframes:\n{keys}")  # fmt: skip
        path = parse_path(text, "line6.yaml")
        curves = build_curves(path)
        curve = timed_curve(path, curves, 100.0)
        t0, t1 = curve.interval
        expected, _ = ruckig_duration(1.0, v_s, a_s, j_s, 1 / seconds, 1 / seconds)
        assert t1 - t0 == pytest.approx(expected, rel=1e-6)  # the folded limits' margin
        ends = np.array([t0, t1])
        keyed_v = np.vstack([np.subtract(q1, q0)] * 2) / seconds
        np.testing.assert_allclose(curve.evaluate(ends, 1), keyed_v, rtol=1e-12)
        assert np.abs(curve.evaluate(ends, 2)).max() < 1e-9
        times = np.linspace(t0, t1, int(20_000 * (t1 - t0)) + 1)
        for nu, lim in ((1, vel), (2, acc), (3, jerk)):
            assert np.all(np.abs(curve.evaluate(times, nu)) <= np.array(lim) * (1 + 1e-9)), nu


def test_a_moving_start_is_what_the_stream_refuses_and_check_says_so(tmp_path):
    """A stream starts from rest: a keyed end where an acceleration limit is set is a step from
    rest, refused by check as by the stream's pre-flight; `sample` writes it (a shot cut in
    mid-move, for a 3-D package) with the same warning."""
    f = tmp_path / "cut.yaml"
    f.write_text(line_text("keyed"))
    status, out, _ = main_cli("check", str(f))
    assert status == 1
    assert "time law: fastest (its start and end at the keyed velocity), 0 to 3.625 s" in out
    assert "it starts moving at +10.1 deg/s from rest" in out and "a time law from rest" in out
    status, out, _ = main_cli("check", str(f), "--json")
    assert json.loads(out)["timing"]["ends"] == ["keyed", "keyed"]
    status, out, err = main_cli("sample", str(f), "--rate", "100")
    assert status == 0 and "starts moving at +10.1 deg/s from rest" in err
    rows = np.loadtxt(out.splitlines()[1:], delimiter=",")
    assert rows[1, 1] - rows[0, 1] == pytest.approx(0.1 + 0.5 * 20 * 0.01**2)  # 10 deg/s, +a
    assert rows[-1, 0] == pytest.approx(3.625)
    # --fastest on a file that already says fastest keeps the file's ends
    assert main_cli("sample", str(f), "--rate", "100", "--fastest")[1] == out
    doc = json.loads(main_cli("sample", str(f), "--format", "json")[1])
    assert doc["timing"] == "fastest" and doc["ends"] == ["keyed", "keyed"]
