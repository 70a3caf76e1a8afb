"""Bezier keys with handles: Blender's handles and evaluation, the piecewise-cubic representation
and its error bound, path files, and the checks downstream.

The reference is Blender itself: tests/data/blender_bezier.json was written by Blender 5.0.1's
`FCurve.evaluate` (tests/fixtures/blender_bezier_fixture.py, run by hand with `bpy`). A second,
independent reference is `_blender_float32`, Blender's evaluation (fcurve.cc:
fcurve_eval_keyframes_interpolate, BKE_fcurve_correct_bezpart, findzero, solve_cubic, berekeny)
re-written here in 32-bit floats on Blender's own handle positions: it shows that what is left
between our float64 curve and Blender is Blender's float32 rounding.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from motionpath.checks.continuity import analyze_channels, analyze_groups
from motionpath.checks.preflight import preflight
from motionpath.curves.build import build_curves
from motionpath.errors import InputError, PathFileError
from motionpath.io.pathfile import load_path, parse_path
from motionpath.model.bezier import BezierHandles
from motionpath.splines import build_curve
from motionpath.splines.arclength import arc_length_table
from motionpath.splines.bezier_fit import PROMISED_RELATIVE, fit_bezier, refine
from motionpath.splines.bezier_keys import BezierChannel
from tests.helpers import CONFIGS, REPO

FIXTURE = json.loads((REPO / "tests" / "data" / "blender_bezier.json").read_text())
CASES = sorted(FIXTURE["cases"])
FPS = 24.0  # the fixture's frames become seconds at 24 fps (any rate would do)


def _keys(case: dict) -> tuple[np.ndarray, np.ndarray, BezierHandles]:
    keys = case["keys"]

    def off(o):
        return (o[0] / FPS, o[1]) if o else (math.nan, math.nan)

    handles = BezierHandles(
        np.array([k["left_type"] for k in keys], dtype=object),
        np.array([k["right_type"] for k in keys], dtype=object),
        np.array([off(k["left_offset"]) for k in keys]),
        np.array([off(k["right_offset"]) for k in keys]),
    )
    t = np.array([k["frame"] for k in keys]) / FPS
    return t, np.array([k["value"] for k in keys]), handles


@pytest.mark.parametrize("name", CASES)
def test_handle_positions_are_blenders(name):
    case = FIXTURE["cases"][name]
    t, v, handles = _keys(case)
    bez = BezierChannel.from_keys(t, v, handles, FPS)
    scale = np.array([FPS, 1.0])  # compare in Blender's frames
    assert np.abs(bez.left * scale - case["blender_left"]).max() < 5e-6
    assert np.abs(bez.right * scale - case["blender_right"]).max() < 5e-6


@pytest.mark.parametrize("name", CASES)
def test_evaluation_matches_blender_at_and_between_frames(name):
    case = FIXTURE["cases"][name]
    t, v, handles = _keys(case)
    fit = fit_bezier(t, v, handles, FPS)
    samples = np.array(case["samples"])
    time_s = samples[:, 0] / FPS
    ours, exact = fit.curve(time_s)[:, 0], fit.bezier(time_s)
    blender = samples[:, 1]
    span = np.ptp(v)
    # Blender evaluates in float32: a few ulp of values up to 4 are ~2e-6
    assert np.abs(ours - blender).max() <= 1e-6 * span
    assert np.abs(ours - blender).max() < 5e-6
    assert np.abs(ours - exact).max() <= fit.bound  # the representation keeps its bound


@pytest.mark.parametrize("name", CASES)
def test_blender_float32_rewrite_reproduces_blender(name):
    """The residual is float32 rounding: the same algorithm in float32 lands on Blender's
    numbers far closer than our float64 curve does."""
    case = FIXTURE["cases"][name]
    frames = np.array(case["samples"])[:, 0]
    keys = np.array([[k["frame"], k["value"]] for k in case["keys"]], dtype=np.float32)
    left = np.array(case["blender_left"], dtype=np.float32)
    right = np.array(case["blender_right"], dtype=np.float32)
    emulated = np.array([_blender_float32(keys, left, right, f) for f in frames])
    assert np.abs(emulated - np.array(case["samples"])[:, 1]).max() < 5e-7


def _blender_float32(key, left, right, frame) -> float:
    """fcurve_eval_keyframes for one frame, in float32 like Blender (see the module doc)."""
    f32 = np.float32
    x = f32(frame)
    if x <= key[0, 0]:
        return float(key[0, 1])
    if x >= key[-1, 0]:
        return float(key[-1, 1])
    hit = np.flatnonzero(np.abs(key[:, 0] - x) < 1e-4)
    if hit.size:
        return float(key[hit[0], 1])
    a = int(np.searchsorted(key[:, 0], x)) - 1
    v1, v2, v3, v4 = key[a].copy(), right[a].copy(), left[a + 1].copy(), key[a + 1].copy()
    if (
        abs(v1[1] - v4[1]) < 1.1920929e-07
        and abs(v2[1] - v3[1]) < 1.1920929e-07
        and abs(v3[1] - v4[1]) < 1.1920929e-07
    ):
        return float(v1[1])
    h1, h2 = v1 - v2, v4 - v3
    span, len1, len2 = v4[0] - v1[0], abs(h1[0]), abs(h2[0])
    if len1 + len2 != 0:
        if len1 > span:
            v2 = v1 - (span / len1) * h1
        if len2 > span:
            v3 = v4 - (span / len2) * h2
    q0, q1, q2, q3 = v1[0], v2[0], v3[0], v4[0]
    c = [
        float(f32(q0 - x)),
        float(f32(3) * (q1 - q0)),
        float(f32(3) * (q0 - f32(2) * q1 + q2)),
        float(q3 - q0 + f32(3) * (q1 - q2)),
    ]
    u = f32(_solve_cubic_first_root(*c))
    f1, f2, f3, f4 = v1[1], v2[1], v3[1], v4[1]
    d0, d1 = f1, f32(3) * (f2 - f1)
    d2, d3 = f32(3) * (f1 - f32(2) * f2 + f3), f4 - f1 + f32(3) * (f2 - f3)
    return float(d0 + u * d1 + u * u * d2 + u * u * u * d3)


def _solve_cubic_first_root(c0, c1, c2, c3) -> float:
    """fcurve.cc solve_cubic (double), the first root in [SMALL, 1.000001] (SMALL = -1e-10)."""

    def ok(r):
        return float(np.float32(r)) >= -1e-10 and float(np.float32(r)) <= 1.000001

    def cbrt(d):
        return (
            0.0 if d == 0 else (-math.exp(math.log(-d) / 3) if d < 0 else math.exp(math.log(d) / 3))
        )

    if c3 != 0.0:
        a, b, c = c2 / c3 / 3, c1 / c3, c0 / c3
        p = b / 3 - a * a
        q = (2 * a * a * a - a * b + c) / 2
        d = q * q + p * p * p
        if d > 0.0:
            t = math.sqrt(d)
            return cbrt(-q + t) + cbrt(-q - t) - a
        if d == 0.0:
            t = cbrt(-q)
            roots = [2 * t - a, -t - a]
        else:
            phi = math.acos(-q / math.sqrt(-(p * p * p)))
            t = math.sqrt(-p)
            p = math.cos(phi / 3)
            q = math.sqrt(3 - 3 * p * p)
            roots = [2 * t * p - a, -t * (p + q) - a, -t * (p - q) - a]
        return next(r for r in roots if ok(r))
    a, b, c = c2, c1, c0
    if a != 0.0:
        p = math.sqrt(b * b - 4 * a * c)
        return next(r for r in ((-b - p) / (2 * a), (-b + p) / (2 * a)) if ok(r))
    return -c / b


# -- the representation ---------------------------------------------------------------------


def _random_free(seed: int, count: int = 6) -> tuple[np.ndarray, np.ndarray, BezierHandles]:
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.2, 2.0, count))
    v = rng.uniform(-50, 50, count)
    steps = np.diff(t)
    lo = np.r_[steps[0], steps] * rng.uniform(0.0, 1.3, count)  # some overlap the neighbour
    hi = np.r_[steps, steps[-1]] * rng.uniform(0.0, 1.3, count)
    slope_l, slope_r = rng.uniform(-80, 80, count), rng.uniform(-80, 80, count)
    free = np.array(["free"] * count, dtype=object)
    left = np.stack([-lo, -lo * slope_l], axis=1)
    right = np.stack([hi, hi * slope_r], axis=1)
    return t, v, BezierHandles(free, free.copy(), left, right)


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 5, 7, 8, 9])  # no vertical tangent
def test_bound_holds_and_meets_the_promise(seed):
    t, v, handles = _random_free(seed)
    fit = fit_bezier(t, v, handles)  # (seeds 4, 6: both handles of a segment overlap: refused)
    assert fit.relative <= PROMISED_RELATIVE and fit.ok
    dense = np.linspace(t[0], t[-1], 40001)
    err = np.abs(fit.curve(dense)[:, 0] - fit.bezier(dense)).max()
    assert err <= fit.bound
    assert err > fit.bound / 20  # and the bound is not loose
    assert np.all(fit.curve(t)[:, 0] == v)  # keys exactly


def test_thirds_handles_make_one_exact_segment():
    t, v = np.array([0.0, 3.0, 4.5]), np.array([1.0, 7.0, -2.0])
    free = np.array(["free"] * 3, dtype=object)
    left = np.array([[-1.0, 0.0], [-1.0, -2.0], [-0.5, 4.0]])
    right = np.array([[1.0, 5.0], [0.5, 1.0], [0.5, 0.0]])
    fit = fit_bezier(t, v, BezierHandles(free, free.copy(), left, right))
    assert (fit.pieces, fit.exact_segments, fit.internal_s.size) == (2, 2, 0)
    dense = np.linspace(0, 4.5, 2001)
    assert np.abs(fit.curve(dense)[:, 0] - fit.bezier(dense)).max() < 1e-13
    # u = (t - t0) / h: the value is Bernstein's cubic in that u, written out independently
    u = dense[dense <= 3.0] / 3.0
    p = (1.0, 6.0, 5.0, 7.0)
    want = (1 - u) ** 3 * p[0] + 3 * u * (1 - u) ** 2 * p[1] + 3 * u**2 * (1 - u) * p[2]
    want += u**3 * p[3]
    assert np.abs(fit.curve(dense[dense <= 3.0])[:, 0] - want).max() < 1e-13


def test_derivatives_by_the_chain_rule():
    t, v, handles = _random_free(11, 4)
    bez = BezierChannel.from_keys(t, v, handles)
    fit = fit_bezier(t, v, handles)
    inner = np.linspace(t[0], t[-1], 997)[1:-1]
    inner = inner[np.min(np.abs(inner[:, None] - t[None, :]), axis=1) > 1e-3]
    h = 1e-6
    for nu in (1, 2, 3):  # central differences of the order below, independent of the formula
        fd = (bez(inner + h, nu - 1) - bez(inner - h, nu - 1)) / (2 * h)
        exact = bez(inner, nu)
        assert np.allclose(exact, fd, rtol=1e-4, atol=1e-4 * np.abs(exact).max())
    v1 = fit.curve(inner, 1)[:, 0]
    assert np.abs(v1 - bez(inner, 1)).max() < 1e-6 * np.abs(bez(inner, 1)).max()


def test_zero_length_handle_is_fine_vertical_handles_are_refused():
    t, v = np.array([0.0, 1.0, 2.0]), np.array([0.0, 1.0, 0.0])
    free = np.array(["free"] * 3, dtype=object)
    left = np.array([[-0.3, 0.0], [-0.3, -0.2], [0.0, 0.0]])  # the last key: zero length
    right = np.array([[0.3, 0.5], [0.3, 0.2], [0.3, 0.0]])
    fit = fit_bezier(t, v, BezierHandles(free, free.copy(), left, right))
    dense = np.linspace(0, 2, 20001)
    assert np.abs(fit.curve(dense)[:, 0] - fit.bezier(dense)).max() <= fit.bound <= 1e-9
    with pytest.raises(InputError, match="vertical tangent"):  # both handles span the segment
        right2 = right.copy()
        right2[0] = [1.0, 0.5]
        left2 = left.copy()
        left2[1] = [-1.0, -0.2]
        fit_bezier(t, v, BezierHandles(free, free.copy(), left2, right2))


def test_family_row_and_refine():
    t, v = np.array([0.0, 1.0, 2.5]), np.array([[0.0, 1.0], [3.0, 2.0], [1.0, 5.0]])
    curve = build_curve("bezier", t, v)
    dense = np.linspace(0, 2.5, 1001)
    for a in range(2):
        fit = fit_bezier(t, v[:, a])
        assert np.abs(curve(dense)[:, a] - fit.bezier(dense)).max() <= 1e-9 * np.ptp(v[:, a])
    r = refine(curve, [0.3, 1.7])
    assert np.abs(r(dense, 2) - curve(dense, 2)).max() < 1e-9


# -- path files -----------------------------------------------------------------------------

HEAD = """\
fps: 24
channels:
  x: {unit: mm, interpolation: {type: bezier}}
  y: {unit: mm, interpolation: {type: natural}}
keyframes:
"""


def _bad(keyframes: str) -> PathFileError:
    with pytest.raises(PathFileError) as info:
        parse_path(HEAD + keyframes, "bad.yaml")
    return info.value


def test_handles_parse_in_frames_and_seconds():
    path = parse_path(
        HEAD
        + "  - {frame: 0, x: 0, y: 0}\n"
        + "  - {frame: 24, x: 10, y: 1, handles: {x: {left: [-6, -2], right: [12, 5]}}}\n"
        + "  - {t: 2, x: 0, y: 0, handles: {x: {type: aligned, left: [-0.25, 1]}}}\n",
        "ok.yaml",
    )
    h = path.channel("x").handles
    assert list(h.left_type) == ["auto-clamped", "free", "aligned"]
    assert np.allclose(h.left[1], [-0.25, -2]) and np.allclose(h.right[1], [0.5, 5])
    assert np.allclose(h.left[2], [-0.25, 1]) and np.isnan(h.right[2]).all()


@pytest.mark.parametrize(
    ("keyframe", "at", "message"),
    [
        ("{t: 1, x: 1, y: 1, handles: {x: bouncy}}", "bouncy", "unknown handle type"),
        ("{t: 1, x: 1, y: 1, handles: {x: {left: auto-clampd}}}", "auto-clampd", "auto-clamped"),
        ("{t: 1, x: 1, y: 1, handles: {y: vector}}", "y: vector", "need `type: bezier`"),
        ("{t: 1, x: 1, y: 1, handles: {x: {left: 3}}}", "3}", "type or an offset"),
        ("{t: 1, x: 1, y: 1, handles: {x: {left: [0.1, 1]}}}", "0.1", "<= 0"),
        ("{t: 1, x: 1, y: 1, handles: {x: {right: [0, 1]}}}", "0, 1", "vertical"),
        ("{t: 1, x: 1, y: 1, handles: {x: {type: vector, right: [1, 1]}}}", "[1, 1]", "computed"),
        ("{t: 1, x: 1, y: 1, handles: {x: free}}", "free", "needs its position"),
        ("{t: 1, x: 1, y: 1, handles: {x: {right: [1, 1], lft: [1, 1]}}}", "lft", "'left'"),
        ("{t: 1, y: 1, handles: {x: vector}}", "x: vector", "not keyed"),
        ("{t: 1, x: 1, y: 1, handles: {x: {type: free, right: [1, 1]}}}", "{type", "left handle"),
    ],
)
def test_handle_errors_name_line_and_column(keyframe, at, message):
    err = _bad("  - {t: 0, x: 0, y: 0}\n  - " + keyframe + "\n")
    assert message in err.message
    col = len("  - ") + keyframe.index(at) + 1
    assert (err.location.file, err.location.line, err.location.col) == ("bad.yaml", 7, col)


def test_default_handle_type_errors():
    for interp, message in (
        ("{type: natural, handles: auto}", "needs `type: bezier`"),
        ("{type: bezier, handles: free}", "must be computed"),
    ):
        text = (
            HEAD.replace("{type: natural}", interp)
            + "  - {t: 0, x: 0, y: 0}\n  - {t: 1, x: 1, y: 1}\n"
        )
        with pytest.raises(PathFileError, match=message) as info:
            parse_path(text, "bad.yaml")
        assert info.value.location.line == 4


# -- downstream -----------------------------------------------------------------------------


def test_example_knots_are_keys_only_and_classes_follow_handles():
    path = load_path(CONFIGS / "bezier-dolly.yaml")
    curves = build_curves(path)
    assert curves.channels[0].segments > 3  # subdivided...
    knots = analyze_channels(curves)
    assert {k.time_s for k in knots} == {2.0, 4.0}  # ...but only the keys are knots
    cls = {(k.channel, k.time_s): k.cls for k in knots}
    assert cls["dolly", 2.0] == "C1"  # aligned handles: C1
    assert cls["dolly", 4.0] == "C1"  # free but collinear
    assert cls["pan", 4.0] == "C0"  # vector handles: a corner
    assert all(f.ok for f in curves.fits)


GROUPED = """\
channels:
  x: {unit: mm, interpolation: {type: bezier}, limits: {velocity: 500}}
  y: {unit: mm, interpolation: {type: bezier, handles: auto}}
groups: {position: [x, y]}
timing: {mode: arclength, speed: 100, ease: {in: 0.5, out: 0.5}}
keyframes:
  - {t: 0, x: 0, y: 0}
  - {t: 1, x: 100, y: 40, handles: {x: {type: aligned, right: [0.4, 60]}}}
  - {t: 2.5, x: 150, y: 120}
  - {t: 4, x: 300, y: 100}
"""


def test_groups_arc_length_and_retiming_on_bezier_channels():
    path = parse_path(GROUPED, "grouped.yaml")
    curves = build_curves(path)
    group = curves.group("position")  # channels subdivided apart, refined to one curve
    dense = np.linspace(0, 4, 3001)
    assert np.allclose(group(dense), curves.evaluate(dense), atol=1e-12)
    assert [g.time_s for g in analyze_groups(curves)] == [1.0, 2.5]
    table = arc_length_table(group)
    chord = np.linalg.norm(np.diff(group(dense), axis=0), axis=1).sum()
    assert table.length == pytest.approx(chord, rel=1e-6)
    report = preflight(path, rate_hz=200)  # retimed: the stream is checked on samples
    assert report.retimed and report.ok


@pytest.mark.slow  # over half a second: the slow run
def test_plot_and_stream_dry_run_on_the_example(tmp_path):
    from tests.helpers import main_cli

    code, out, err = main_cli(
        "plot", str(CONFIGS / "bezier-dolly.yaml"), "-o", str(tmp_path / "p.png")
    )
    assert code == 0, err
    code, out, err = main_cli(
        "sample", str(CONFIGS / "bezier-dolly.yaml"), "--rate", "50", "-o", str(tmp_path / "s.csv")
    )
    assert code == 0, err
    rows = np.loadtxt(tmp_path / "s.csv", delimiter=",", skiprows=1)
    path = load_path(CONFIGS / "bezier-dolly.yaml")
    fit = build_curves(path).fits[0]
    assert np.abs(rows[:, 1] - fit.bezier(rows[:, 0])).max() < 1e-6
