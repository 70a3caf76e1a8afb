"""Figures: produced for every example without warnings, and drawing exactly the sampled data."""

from __future__ import annotations

import io
import subprocess
import sys
import warnings
from pathlib import Path as FsPath

import numpy as np
import pytest

from motionpath.checks.limits import check_limits
from motionpath.checks.preflight import preflight
from motionpath.curves.build import PathCurves, build_curves
from motionpath.curves.hulls import segment_hulls
from motionpath.errors import InputError
from motionpath.io.pathfile import load_path, parse_path
from motionpath.plotting import convex_hull, profile_figure, save_figure
from motionpath.plotting.pathview import control_points, path_view_figure
from motionpath.plotting.streamlog import log_figure
from motionpath.sampling.samples import sample
from motionpath.splines.basis import segment_geometry
from tests.helpers import CONFIGS, REPO

EXAMPLES = sorted(CONFIGS.glob("*.yaml"))
KINDS = ("position", "velocity", "acceleration", "jerk")

TIGHT = """
name: Tight limits
rate: 100
interpolation: {type: kochanek-bartels, ends: clamped}
channels:
  x: {unit: mm, limits: {position: [0, 90], velocity: 40, acceleration: 500, jerk: 50}}
  y: {unit: mm, limits: {velocity: 1000}}
  z: {unit: mm}
groups:
  xyz: [x, y, z]
keyframes:
  - {t: 0, label: a, x: 0, y: 0, z: 0}
  - {t: 1, label: b, x: 50, y: 20, z: 5}
  - {t: 2, label: c, x: 100, y: 0, z: 10, tension: 0.5}
  - {t: 3, label: d, x: 80, y: -20, z: 0}
"""


def profile(path, curve, rate_hz, channels=None, **kw):
    """The profile figure with the pre-flight's knots and limits, as `motionpath plot` draws it
    (a time curve of a test's own gets its limits on the samples and no knots)."""
    if isinstance(curve, PathCurves):
        report = preflight(path, rate_hz=rate_hz, curves=curve)
        knots, limits = report.knots, report.limits
        kw.setdefault("ends", report.ends)
    else:
        knots, limits = [], check_limits(path, curve, rate_hz)
    return profile_figure(path, curve, rate_hz, channels, knots=knots, limits=limits, **kw)


def _by_gid(fig, gid: str) -> list:
    """The artists of `fig` with this gid, in tree order. One walk of the tree per figure (each
    walk is slow: every axis makes its ticks on the way), kept on the figure: the tests look
    into a figure only once it is complete."""
    index = getattr(fig, "_artists_by_gid", None)
    if index is None:
        index = {}
        for artist in fig.findobj(lambda a: a.get_gid() is not None):
            index.setdefault(artist.get_gid(), []).append(artist)
        fig._artists_by_gid = index
    return list(index.get(gid, ()))


def _render(fig, fmt: str = "png") -> bytes:
    buf = io.BytesIO()
    save_figure(fig, buf, fmt)
    return buf.getvalue()


def _check_profile_data(fig, path, curve, rate_hz, channels=None) -> None:
    s = sample(curve, path.channel_names, rate_hz, derivatives=3)
    names = channels or path.channel_names
    for name in names:
        i = path.index_of(name)
        for nu, kind in enumerate(KINDS):
            (line,) = _by_gid(fig, f"{name}:{kind}")
            xy = line.get_xydata()
            np.testing.assert_array_equal(xy[:, 0], s.time_s)
            np.testing.assert_allclose(xy[:, 1], s.values[nu][:, i], rtol=0, atol=0)
        (keys,) = _by_gid(fig, f"keys:{name}")
        ch = path.channels[i]
        np.testing.assert_array_equal(keys.get_xydata()[:, 1], ch.keys.values)
    for name in set(path.channel_names) - set(names):
        assert not _by_gid(fig, f"{name}:position")


#: The example plotted in the fast run (the orientation view has a fast test of its own); the
#: slow run plots every one (each takes 1-8 s to render).
FAST_PLOTS = ("pan-tilt-head",)


@pytest.mark.skipif(not EXAMPLES, reason="no example paths in configs/ yet")
@pytest.mark.parametrize(
    "config",
    [pytest.param(c, marks=() if c.stem in FAST_PLOTS else pytest.mark.slow) for c in EXAMPLES],
    ids=[c.stem for c in EXAMPLES],
)
def test_every_example_plots_without_warnings(config):
    from motionpath.checks.continuity import analyze_channels

    path = load_path(config)
    curves = build_curves(path)
    rate = path.rate_hz or 100.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = profile(path, curves, rate)
        assert _render(fig).startswith(b"\x89PNG")
        views = []
        for group in path.groups:
            views.append(path_view_figure(path, curves, group, hull=True))
        if len(path.channels) >= 2:  # an ad-hoc pair works on every file
            views.append(path_view_figure(path, curves, tuple(path.channel_names[:2])))
        for view in views:
            assert _render(view).startswith(b"\x89PNG")
    _check_profile_data(fig, path, curves, rate)
    for ch in path.channels:
        for kind, limit in ch.limits.by_kind().items():
            bands = _by_gid(fig, f"limit:{ch.name}:{kind}")
            assert len(bands) == (0 if limit is None else 1), (ch.name, kind)
    for k in analyze_channels(curves):
        marks = _by_gid(fig, f"knot:{k.channel}:{k.cls}")
        if k.cls == "C2":
            assert not marks
        else:  # one line per panel of the channel's row at the knot's time
            assert sum(np.allclose(m.get_xdata(), k.time_s) for m in marks) == 4
    assert path.name in fig.get_suptitle()


@pytest.mark.slow  # renders whole figures: the slow run
def test_violations_are_highlighted():
    path = parse_path(TIGHT)
    curves = build_curves(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = profile(path, curves, 100.0)
        _render(fig)
    _check_profile_data(fig, path, curves, 100.0)
    # x leaves [0, 90] and exceeds 40 mm/s; y's velocity limit is far away and not exceeded
    for kind in ("position", "velocity"):
        (fill,) = _by_gid(fig, f"violation:x:{kind}")
        assert fill.get_paths()
    assert not _by_gid(fig, "violation:y:velocity")
    assert _by_gid(fig, "limit:y:velocity")
    assert not _by_gid(fig, "limit:z:velocity")
    texts = [t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text"))]
    # named above the panel, off the traces: value, unit, time, limit
    assert any(" mm/s at " in t and "> limit ±40" in t for t in texts)
    titles = [ax.get_title("right") for ax in fig.axes]
    assert any("> limit ±40" in t for t in titles)
    assert any("C1" in t for t in texts)  # the tension key makes no C1 knot, KB ones do


def test_end_steps_are_flagged_and_rest_ends_have_none():
    text = (
        "interpolation: {type: natural, ends: clamped}\n"
        "channels: {x: {unit: mm, limits: {acceleration: 500}}}\n"
        "keyframes:\n  - {t: 0, x: 0}\n  - {t: 1, x: 50}\n  - {t: 2, x: 20}\n"
    )
    clamped = parse_path(text)
    fig = profile(clamped, build_curves(clamped), 100.0)
    bars = _by_gid(fig, "end-step:x:acceleration")
    assert len(bars) == 2  # the start and the end
    x = build_curves(clamped).channels[0]
    start = [b for b in bars if b.get_xdata()[0] == 0.0][0]
    assert start.get_ydata()[1] == pytest.approx(x(0.0, 2)[0, 0])  # from zero to the step
    assert not _by_gid(fig, "end-step:x:velocity")  # clamped: it starts at rest
    rest = parse_path(text.replace("ends: clamped", "ends: rest"))
    fig = profile(rest, build_curves(rest), 100.0)
    assert not _by_gid(fig, "end-step:x:acceleration")


@pytest.mark.slow  # over half a second: the slow run
def test_the_orientation_view_gives_each_angle_its_scale_and_marks_c1_keys():
    from motionpath.checks.preflight import preflight as run_preflight
    from motionpath.io.pathfile import load_path
    from motionpath.plotting.orientation import orientation_figure
    from tests.helpers import CONFIGS

    path = load_path(CONFIGS / "head-rotation.yaml")
    report = run_preflight(path)
    fig = orientation_figure(path, report.oriented, 50.0, limits=report.limits,
                             rotation_knots=report.rotation_knots)  # fmt: skip
    _render(fig)
    axes_of = {n: _by_gid(fig, f"head.{n}:output")[0].axes for n in ("pan", "tilt", "roll")}
    assert len({id(a) for a in axes_of.values()}) == 3  # pan 350-460 deg apart from tilt
    assert all(ax.get_visible() for ax in fig.axes)  # no blank panel
    assert _by_gid(fig, "head:angular_speed") and _by_gid(fig, "head:angular_acceleration")
    assert _by_gid(fig, "limit:head:angular_velocity")  # the profile view's band
    c1 = [k for k in report.rotation_knots if k.cls == "C1"]
    assert c1 and len(_by_gid(fig, "knot:head:C1")) >= len(c1)
    assert not [ax for ax in fig.axes if ax.get_legend() is not None]  # none over a curve
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "ωx (world)" in labels and "|.|" not in " ".join(labels)


def test_the_speed_colours_start_at_zero():
    from motionpath.plotting.pathview import _speed_norm

    norm = _speed_norm(np.array([40.0, 55.0, 60.0]))
    assert (norm.vmin, norm.vmax) == (0.0, 60.0)


def test_channels_select_and_order():
    path = parse_path(TIGHT)
    curves = build_curves(path)
    fig = profile(path, curves, 50.0, channels=["z", "x"])
    _check_profile_data(fig, path, curves, 50.0, channels=["z", "x"])
    assert fig.axes[0].get_ylabel().startswith("z ")
    with pytest.raises(InputError, match="did you mean 'x'"):
        profile(path, curves, 50.0, channels=["xx"])


class HalfSpeed:
    """A real time law: the path played at half speed (a TimeCurve that is not PathCurves)."""

    def __init__(self, curves):
        self.curves = curves
        lo, hi = curves.interval
        self.interval = (lo, lo + 2 * (hi - lo))

    def evaluate(self, time_s, nu=0):
        lo = self.interval[0]
        return self.curves.evaluate(lo + (np.asarray(time_s) - lo) / 2, nu) / 2.0**nu


@pytest.mark.slow  # renders whole figures: the slow run
def test_any_time_curve_is_plotted_as_sampled():
    path = parse_path(TIGHT)
    timed = HalfSpeed(build_curves(path))
    key_t = path.keyframe_time_s * 2
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = profile(path, timed, 40.0, keyframe_time_s=key_t)
        view = path_view_figure(path, timed, "xyz", rate_hz=40.0, keyframe_time_s=key_t)
        _render(fig), _render(view)
    _check_profile_data(fig, path, timed, 40.0)
    assert not any(a.get_gid() and a.get_gid().startswith("knot:") for a in fig.findobj())
    (keys,) = _by_gid(fig, "keys:x")
    np.testing.assert_array_equal(keys.get_xdata(), key_t)


def test_path_view_draws_the_sampled_curve_and_its_control_graph():
    path = parse_path(TIGHT)
    curves = build_curves(path)
    fig = path_view_figure(path, curves, "xyz", hull=True, rate_hz=100.0)
    s = sample(curves, path.channel_names, 100.0, derivatives=1)
    speed = np.linalg.norm(s.values[1], axis=1)
    pairs = [("x", "y"), ("x", "z"), ("y", "z")]
    for a, b in pairs:
        (lc,) = _by_gid(fig, f"speed:{a}:{b}")
        segs = np.asarray(lc.get_segments())
        ia, ib = path.index_of(a), path.index_of(b)
        pts = s.values[0][:, [ia, ib]]
        np.testing.assert_array_equal(segs[:, 0], pts[:-1])
        np.testing.assert_array_equal(segs[:, 1], pts[1:])
        np.testing.assert_allclose(lc.get_array(), 0.5 * (speed[:-1] + speed[1:]))
    graphs = _by_gid(fig, "control-graph")
    assert len(graphs) == 3
    keys = np.column_stack([path.channel(n).keys.values for n in ("x", "y")])
    np.testing.assert_array_equal(graphs[0].get_xydata(), keys)
    hulls = _by_gid(fig, "convex-hull")
    assert len(hulls) == 3 * 3  # one per segment and panel: each segment's Bezier points
    bezier = segment_geometry(curves.group("xyz"), "bezier")
    for k in range(3):  # the first panel, x-y
        hull_xy = hulls[k].get_xy()[:-1]  # the patch repeats its first vertex
        np.testing.assert_array_equal(hull_xy, convex_hull(bezier[:, k, :2]))
    labels = {t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text"))}
    assert {"a", "b", "c", "d"} <= labels
    assert any("speed [mm/s]" in ax.get_ylabel() for ax in fig.axes)


def test_path_view_of_one_channel_is_against_time_and_groups_stack():
    path = parse_path(TIGHT)
    curves = build_curves(path)
    fig = path_view_figure(path, curves, ["x", "y,z"], rate_hz=20.0)
    (lc,) = _by_gid(fig, "speed:t:x")
    s = sample(curves, path.channel_names, 20.0)
    np.testing.assert_array_equal(np.asarray(lc.get_segments())[:, 0, 0], s.time_s[:-1])
    assert _by_gid(fig, "speed:y:z")
    with pytest.raises(InputError, match="neither a group"):
        path_view_figure(path, curves, "nope")


def test_control_points_of_an_ad_hoc_group_fill_unkeyed_channels_from_the_curve():
    path = parse_path(
        """
channels: {a: {unit: m}, b: {unit: m}}
keyframes:
  - {t: 0, a: 0, b: 0}
  - {t: 1, a: 1}
  - {t: 2, a: 0, b: 2}
"""
    )
    curves = build_curves(path)
    t, pts, frames = control_points(path, curves, ("a", "b"), path.keyframe_time_s)
    assert frames == [0, 1, 2]
    np.testing.assert_array_equal(pts[:, 0], [0, 1, 0])
    assert pts[1, 1] == pytest.approx(curves.evaluate(np.array([1.0]))[0, 1])


def test_convex_hull_matches_scipy():
    spatial = pytest.importorskip("scipy.spatial")
    rng = np.random.default_rng(4)
    for n in (3, 5, 20, 200):
        pts = rng.normal(size=(n, 2))
        ours = convex_hull(pts)
        ref = pts[spatial.ConvexHull(pts).vertices]
        assert {tuple(p) for p in ours} == {tuple(p) for p in ref}
        # counter-clockwise: positive signed area
        x, y = ours[:, 0], ours[:, 1]
        assert np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)) > 0
    square = [[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0], [0.5, 0.5], [0, 0]]
    np.testing.assert_array_equal(convex_hull(square), [[0, 0], [1, 0], [1, 1], [0, 1]])
    assert len(convex_hull([[1, 1], [1, 1]])) == 1
    with pytest.raises(InputError):
        convex_hull(np.zeros((3, 3)))


def _write_log(file: FsPath, errors: bool = True, meta=None) -> tuple[np.ndarray, np.ndarray]:
    """A real log written by the streamer's writer: an approach (sample -1), then 40 samples,
    each measured 3 ms later, with the following error the streamer logs (measured minus the
    goal commanded one cycle before the read) unless `errors` is False (an older log)."""
    from motionpath.devices.log import StreamLog, following_error

    t = 0.5 + np.arange(40) / 100.0
    cmd = np.column_stack([np.sin(t * 5) * 10, t * 3])
    meas = cmd * 0.9
    log = StreamLog(file, ("pan", "tilt"), ("deg", "deg"), 100.0, device="sim:dynamixel",
                    meta=meta or {"following_limit": "0.5,"})  # fmt: skip
    log.command(0.0, -1, np.zeros(2))
    log.measure(0.2, -1, np.array([0.5, -0.25]))
    log.event("approach done")
    before = np.zeros(2)
    for k in range(t.size):
        log.command(t[k], k, cmd[k])
        log.measure(t[k] + 0.003, k, meas[k])
        if errors:
            log.following(t[k] + 0.003, k, following_error(meas[k], before))
        before = cmd[k]
    log.event("t=0.81 stall: the process did not run")
    log.close("completed")
    return cmd, meas


def test_stream_log_following_error_and_figure(tmp_path):
    from motionpath.devices.log import read_log
    from motionpath.plotting.streamlog import following_error

    file = tmp_path / "stream.csv"
    cmd, meas = _write_log(file)
    log = read_log(file)
    err_t, error = following_error(log)
    # the streamer's own figures: each read against the goal commanded one cycle before it
    np.testing.assert_allclose(error[0], meas[0])
    np.testing.assert_allclose(error[1:], meas[1:] - cmd[:-1], atol=1e-8)
    np.testing.assert_allclose(err_t, log.measured[0][1:])
    np.testing.assert_array_equal(log.following_limits[0], 0.5)
    assert np.isnan(log.following_limits[1])
    np.testing.assert_allclose(log.event_times_s, [0.2, log.measured[0][-1]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = log_figure(log)
        _render(fig)
    assert "sim:dynamixel" in fig.get_suptitle() and "completed" in fig.get_suptitle()
    (line,) = _by_gid(fig, "meas:tilt")
    np.testing.assert_allclose(line.get_xydata()[1:, 1], meas[:, 1], atol=1e-8)
    (err,) = _by_gid(fig, "error:pan")
    np.testing.assert_array_equal(err.get_ydata(), error[:, 0])
    (c,) = _by_gid(fig, "cmd:pan")
    np.testing.assert_array_equal(c.get_xdata(), log.commanded[0])
    # the trip threshold of pan is drawn (on scale), tilt has none; the approach is shaded
    assert _by_gid(fig, "trip:pan") and not _by_gid(fig, "trip:tilt")
    assert _by_gid(fig, "approach")
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert "stall: the process did not run " in texts  # its time is where its line is
    titles = [ax.get_title("left") for ax in fig.axes]
    assert any("trips at ±0.5 deg" in t for t in titles)
    with pytest.raises(InputError, match="not in the log"):
        log_figure(log, ["zoom"])


def test_an_older_log_gets_the_same_following_error_rule(tmp_path):
    from motionpath.devices.log import read_log
    from motionpath.plotting.streamlog import following_error

    file = tmp_path / "old.csv"
    cmd, meas = _write_log(file, errors=False)
    _, error = following_error(read_log(file))
    np.testing.assert_allclose(error[2:], meas[1:] - cmd[:-1], atol=1e-8)


def test_a_device_without_feedback_gets_no_error_panels_and_a_fault_title_wraps(tmp_path):
    from motionpath.devices.log import StreamLog, read_log

    file = tmp_path / "freed.csv"
    log = StreamLog(file, ("pan",), ("deg",), 50.0, device="freed")
    for k in range(20):
        log.command(k / 50, k, np.array([k * 0.1]))
    fault = "fault: " + "a long reason why the device stopped " * 6
    log.close(fault)
    fig = log_figure(read_log(file))
    _render(fig)
    assert len(fig.axes) == 1 and not _by_gid(fig, "error:pan")
    title = fig.get_suptitle()
    assert "\n" in title and title.replace("\n", " ").split() == (
        f"Stream log — freed — {fault}".split()
    )


@pytest.fixture
def tight_file(tmp_path) -> FsPath:
    file = tmp_path / "tight.yaml"
    file.write_text(TIGHT)
    return file


@pytest.mark.parametrize(
    "fmt, magic",
    [
        pytest.param("png", b"\x89PNG", marks=pytest.mark.slow),  # 2-3 s each: the slow run
        pytest.param("svg", b"<?xml", marks=pytest.mark.slow),
        pytest.param("pdf", b"%PDF", marks=pytest.mark.slow),
    ],
)
def test_cli_writes_each_format(tmp_path, tight_file, fmt, magic):
    from motionpath_cli.main import main

    out = tmp_path / f"fig.{fmt}"
    assert main(["plot", str(tight_file), "-o", str(out)]) == 0
    assert out.read_bytes().startswith(magic)
    assert not list(tmp_path.glob(".*.part"))
    view = tmp_path / f"view.{fmt}"
    assert main(["plot", str(tight_file), "--view", "path", "--hull", "-o", str(view)]) == 0
    assert view.read_bytes().startswith(magic)


@pytest.mark.slow  # renders whole figures: the slow run
def test_cli_defaults_log_and_errors(tmp_path, tight_file, monkeypatch, capsys):
    from motionpath_cli.main import main

    monkeypatch.chdir(tmp_path)
    assert main(["plot", str(tight_file)]) == 0
    assert (tmp_path / "tight-profile.png").read_bytes().startswith(b"\x89PNG")
    assert main(["plot", str(tight_file), "--group", "x,z"]) == 0
    assert (tmp_path / "tight-path.png").exists()
    _write_log(tmp_path / "run.csv")
    assert main(["plot", "--log", "run.csv", "--format", "svg"]) == 0
    assert (tmp_path / "run-log.svg").read_bytes().startswith(b"<?xml")
    (tmp_path / "bad.csv").write_text("time_s,kind\n")
    assert main(["plot", "--log", "bad.csv"]) == 2
    capsys.readouterr()
    assert main(["plot", str(tight_file), "--channels", "q"]) == 2
    assert f"unknown channel 'q' in {tight_file}" in capsys.readouterr().err
    assert main(["plot", str(tight_file), "-o", "x.jpg"]) == 2
    assert main(["plot"]) == 2
    no_groups = tmp_path / "plain.yaml"
    no_groups.write_text(TIGHT.replace("groups:\n  xyz: [x, y, z]\n", ""))
    assert main(["plot", str(no_groups), "--view", "path"]) == 2
    assert "--group" in capsys.readouterr().err


@pytest.mark.slow
def test_help_does_not_import_matplotlib():  # a fresh interpreter: a subprocess
    code = (
        "import sys\n"
        "from motionpath_cli.main import main\n"
        "for argv in (['--help'], ['plot', '--help']):\n"
        "    try:\n"
        "        main(argv)\n"
        "    except SystemExit:\n"
        "        pass\n"
        "print('MPL', 'matplotlib' in sys.modules)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=30, cwd=REPO
    )
    assert done.returncode == 0, done.stderr
    assert "plot" in done.stdout and "MPL False" in done.stdout


@pytest.mark.parametrize("config", ["crane-bspline", "beta-spline-path", "orbit-nurbs"])
def test_each_segment_lies_in_the_hull_drawn_for_it(config):
    """--hull draws per segment the convex hull of its control points (B-spline: 4; NURBS
    orbit: 3 with weights; beta-spline: 4 and the Bezier points of the end segments); every
    sample of a segment lies in its own hull, in every panel."""
    path = load_path(CONFIGS / f"{config}.yaml")
    curves = build_curves(path)
    group = next(iter(path.groups))
    names = path.groups[group]
    intervals, points = segment_hulls(curves, names)
    assert len(points) >= 2
    if config == "crane-bspline":
        assert all(p.shape == (4, 3) for p in points)
    if config == "orbit-nurbs":
        assert len(points) == 4 and all(p.shape == (3, 3) for p in points)
    curve = curves.group(group)
    pairs = [(0, 1), (0, 2), (1, 2)][: len(names) * (len(names) - 1) // 2]
    for (t0, t1), pts in zip(intervals, points, strict=True):
        xyz = curve(np.linspace(t0, t1, 201))
        for a, b in pairs:
            hull = convex_hull(pts[:, [a, b]])
            if len(hull) < 3:
                continue
            edges = np.roll(hull, -1, axis=0) - hull
            rel = xyz[:, None, [a, b]] - hull[None]
            cross = edges[None, :, 0] * rel[..., 1] - edges[None, :, 1] * rel[..., 0]
            size = np.max(np.abs(pts)) + 1
            assert np.all(cross >= -1e-9 * size**2)  # counter-clockwise: left of every edge
    fig = path_view_figure(path, curves, group, hull=True, rate_hz=20.0)
    drawn = _by_gid(fig, "convex-hull")
    assert 0 < len(drawn) <= len(points) * len(pairs)


def test_hull_against_time_is_a_band_per_segment():
    path = load_path(CONFIGS / "crane-bspline.yaml")
    curves = build_curves(path)
    fig = path_view_figure(path, curves, "z", hull=True, rate_hz=20.0)
    bands = _by_gid(fig, "convex-hull")
    intervals, points = segment_hulls(curves, ("z",))
    assert len(bands) == sum(np.ptp(p[:, 0]) > 0 for p in points)
    for band in bands:
        x0, y0 = band.get_xy()
        t = np.linspace(x0, x0 + band.get_width(), 101)
        z = curves.channels[path.index_of("z")](t)[:, 0]
        assert np.all(z >= y0 - 1e-12) and np.all(z <= y0 + band.get_height() + 1e-12)
