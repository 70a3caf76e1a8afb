"""Continuity classes at knots and exact limit peaks."""

import numpy as np
import pytest

from motionpath.checks.continuity import analyze_channels, analyze_groups, end_steps
from motionpath.checks.limits import check_limits, segment_extrema
from motionpath.curves.build import build_curves
from motionpath.io.pathfile import parse_path
from motionpath.sampling.samples import sample


def path_with(kind, extra_key="", limits="", closed=False, ends="clamped"):
    ends_key = "" if closed else f", ends: {ends}"  # a loop has no ends (refused there)
    return parse_path(
        f"""
closed: {str(closed).lower()}
interpolation: {{type: {kind}{ends_key}}}
channels:
  x: {{unit: mm{", limits: {" + limits + "}" if limits else ""}}}
  y: {{unit: mm}}
groups: {{p: [x, y]}}
keyframes:
  - {{t: 0, x: 0, y: 0}}
  - {{t: 1.3, x: 10, y: 4{extra_key}}}
  - {{t: 2, x: 12, y: 9}}
  - {{t: 3.5, x: 4, y: 12}}
  - {{t: 5, x: {0 if closed else 1}, y: {0 if closed else 20}}}
""",
        "t.yaml",
    )


def classes(path):
    return [k.cls for k in analyze_channels(build_curves(path)) if k.channel == "x"]


def test_natural_is_c2_everywhere():
    assert classes(path_with("natural")) == ["C2"] * 3


def test_catmull_rom_is_c1_with_acceleration_jumps_reported():
    path = path_with("catmull-rom")
    curves = build_curves(path)
    knots = [k for k in analyze_channels(curves) if k.channel == "x"]
    assert [k.cls for k in knots] == ["C1"] * 3
    c = curves.channels[0]
    for k in knots:
        expected = c.one_sided(k.index, 2, "right")[0] - c.one_sided(k.index, 2, "left")[0]
        assert k.jumps["acceleration"] == pytest.approx(expected)
        assert abs(k.jumps["acceleration"]) > 1e-3
        assert abs(k.jumps["velocity"]) < 1e-9
    assert [k.keyframe for k in knots] == [1, 2, 3]


def test_kb_continuity_breaks_c1_linear_is_c0_step_is_none():
    kb = classes(path_with("kochanek-bartels", extra_key=", continuity: 0.5"))
    assert kb[0] == "C0" and kb[1:] == ["C1", "C1"]
    assert classes(path_with("linear")) == ["C0"] * 3
    assert set(classes(path_with("step"))) == {"none"}


def test_closed_natural_is_c2_at_the_seam_too():
    path = path_with("natural", closed=True)
    knots = [k for k in analyze_channels(build_curves(path)) if k.channel == "x"]
    assert [k.index for k in knots] == [0, 1, 2, 3] and {k.cls for k in knots} == {"C2"}


def test_group_geometric_classes():
    groups = analyze_groups(build_curves(path_with("natural")))
    assert {(g.parametric, g.geometric) for g in groups} == {("C2", "G2")}
    kinked = analyze_groups(build_curves(path_with("kochanek-bartels", ", continuity: 0.5")))
    assert kinked[0].geometric in ("G0", "G1")
    cr = analyze_groups(build_curves(path_with("catmull-rom")))
    assert {g.parametric for g in cr} == {"C1"} and {g.geometric for g in cr} <= {"G1", "G2"}


def test_segment_extrema_contain_the_true_peaks():
    curves = build_curves(path_with("kochanek-bartels", ", tension: -0.5, bias: 0.4"))
    c = curves.channels[0]
    t = np.linspace(*c.interval, 200_001)
    for nu in range(4):
        _, vals = segment_extrema(c, nu)
        dense = c(t, nu)[:, 0]
        assert vals.max() >= dense.max() - 1e-9 and vals.min() <= dense.min() + 1e-9
        assert vals.max() <= dense.max() + 1e-6 * (1 + abs(dense.max())) or nu == 3


def test_limits_report_the_exact_worst_case_between_samples():
    path = path_with("natural", limits="velocity: 100, position: [0, 11.9]")
    curves = build_curves(path)
    reports = {r.kind: r for r in check_limits(path, curves, rate_hz=2.0)}
    # the position peak lies between the 2 Hz samples; the check finds it anyway
    s = sample(curves, path.channel_names, 2.0)
    assert s.position[:, 0].max() < reports["position"].value
    assert not reports["position"].ok
    t = np.linspace(0, 5, 500_001)
    assert reports["position"].value == pytest.approx(curves.evaluate(t)[:, 0].max(), abs=1e-6)
    assert reports["velocity"].ok


@pytest.mark.parametrize("rate_hz", [25.0, 100.0, 1000.0])
def test_a_velocity_step_is_refused_as_a_step_whatever_the_rate(rate_hz):
    path = path_with("linear", limits="acceleration: 500")
    report = next(r for r in check_limits(path, build_curves(path), rate_hz=rate_hz))
    # chord slopes; the rig starts and ends at rest: each corner is a step of velocity
    slopes = np.array([0, 10 / 1.3, 2 / 0.7, -8 / 1.5, -3 / 1.5, 0])
    jumps = np.diff(slopes)
    worst = int(np.argmax(np.abs(jumps)))
    assert report.time_s == [0, 1.3, 2, 3.5, 5][worst] == 2.0
    assert report.step == pytest.approx(jumps[worst]) and report.key == 2
    assert report.ratio == np.inf and not report.ok
    assert report.describe().startswith(f"x velocity step {jumps[worst]:+.6g} mm/s at t=2.0000 s")
    assert "acceleration there is unbounded, whatever the rate" in report.describe()
    assert report.as_dict()["value"] is None and report.as_dict()["step_kind"] == "velocity"


def test_a_clamped_natural_spline_steps_its_acceleration_from_rest_and_rest_ends_do_not():
    clamped = path_with("natural", limits="jerk: 1e6")
    r = check_limits(clamped, build_curves(clamped), 1000.0)[0]
    a0 = build_curves(clamped).channels[0](0.0, 2)[0, 0]
    assert r.time_s == 0.0 and r.step == pytest.approx(a0) and r.key == 0 and not r.ok
    assert "`ends: rest`" in r.note and "jerk there is unbounded" in r.describe()
    rest = path_with("natural", limits="jerk: 1e6", ends="rest")
    curves = build_curves(rest)
    r = check_limits(rest, curves, 1000.0)[0]
    assert r.ok and r.step == 0.0
    x = curves.channels[0]
    for t in (0.0, 5.0):
        assert abs(x(t, 1)[0, 0]) < 1e-12 and abs(x(t, 2)[0, 0]) < 1e-12
    assert end_steps(curves) == [] and len(end_steps(build_curves(clamped))) == 4
    # C2 inside: the added breakpoints are no knots, the keys' classes are unchanged
    assert classes(rest) == ["C2"] * 3


def test_rounding_at_a_knot_is_no_step():
    # a C1 family: its velocity is continuous, to rounding, at every knot
    path = path_with("catmull-rom", limits="acceleration: 1e6")
    report = check_limits(path, build_curves(path), 100.0)[0]
    assert report.step == 0.0 and report.ok and np.isfinite(report.value)


def test_natural_ends_start_moving_which_counts_from_rest():
    path = path_with("natural", limits="acceleration: 50", ends="natural")
    r = check_limits(path, build_curves(path), 100.0)[0]
    v0 = build_curves(path).channels[0](0.0, 1)[0, 0]
    assert r.time_s == 0.0 and r.step == pytest.approx(v0) and not r.ok
    assert "starts moving where the machine is at rest" in r.note
    clamped = path_with("natural", limits="acceleration: 50")
    assert check_limits(clamped, build_curves(clamped), 100.0)[0].ok
