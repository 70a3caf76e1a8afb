"""Blender's F-curve auto handle smoothing "Continuous Acceleration" (FCURVE_SMOOTH_CONT_ACCEL):
`interpolation: {type: bezier, smoothing: continuous-acceleration}`
(motionpath.splines.bezier_keys.smooth_auto_handles).

The reference is Blender itself: tests/data/blender_bezier_cont_accel.json was written by
Blender 5.0.1 (`tests/fixtures/blender_bezier_fixture.py --cont-accel`, run by hand with `bpy`
in a separate virtual environment): F-curves keyed with that smoothing, Blender's handle
positions and `FCurve.evaluate` at every frame and 7 points between frames.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from motionpath.curves.build import build_curves
from motionpath.errors import PathFileError
from motionpath.io.pathfile import parse_path
from motionpath.model.bezier import BezierHandles
from motionpath.splines.bezier_fit import fit_bezier
from motionpath.splines.bezier_keys import BezierChannel, correct_segments
from tests.helpers import REPO

FIXTURE = json.loads((REPO / "tests" / "data" / "blender_bezier_cont_accel.json").read_text())
CASES = sorted(FIXTURE["cases"])
FPS = 24.0
SMOOTH = "continuous-acceleration"


def _keys(case: dict):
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


def test_the_fixture_is_smoothed():
    assert FIXTURE["auto_smoothing"] == "CONT_ACCEL" and FIXTURE["blender"].startswith("5.")
    t, v, handles = _keys(FIXTURE["cases"]["auto"])
    plain = BezierChannel.from_keys(t, v, handles, FPS)  # smoothing "none" is not Blender's here
    assert np.abs(plain.right * [FPS, 1] - FIXTURE["cases"]["auto"]["blender_right"]).max() > 0.1


@pytest.mark.parametrize("name", CASES)
def test_smoothed_handles_are_blenders(name):
    """To float32: Blender stores handles as floats (1 ulp at frame 64 is 3.8e-6)."""
    case = FIXTURE["cases"][name]
    t, v, handles = _keys(case)
    bez = BezierChannel.from_keys(t, v, handles, FPS, SMOOTH)
    for ours, blender in ((bez.left, case["blender_left"]), (bez.right, case["blender_right"])):
        err = np.abs(ours * [FPS, 1.0] - np.array(blender))
        assert err[:, 0].max() < 4e-6  # frames
        assert err[:, 1].max() < 1e-6  # values (keys within [-3, 4])


@pytest.mark.parametrize("name", CASES)
def test_smoothed_evaluation_matches_blender_at_and_between_frames(name):
    """Our float64 curve is within 1e-6 of the span of Blender's `FCurve.evaluate` at every
    sample, beyond the noise of Blender's own float32 evaluation: the exact curve of Blender's
    own handles misses Blender's samples by that much (6.9e-6 in `uneven-auto`, whose 26-frame
    segment with third handles makes the float32 time cubic nearly degenerate; 0 to 1e-6 in the
    others)."""
    case = FIXTURE["cases"][name]
    t, v, handles = _keys(case)
    fit = fit_bezier(t, v, handles, FPS, SMOOTH)
    samples = np.array(case["samples"])
    time_s, blender = samples[:, 0] / FPS, samples[:, 1]
    key = np.stack([t, v], axis=1)
    left = np.array(case["blender_left"]) / [FPS, 1.0]
    right = np.array(case["blender_right"]) / [FPS, 1.0]
    own = BezierChannel(key, left, right, correct_segments(key, left, right))
    float32_noise = np.abs(own(time_s) - blender).max()
    ours = fit.curve(time_s)[:, 0]
    assert np.abs(ours - blender).max() <= 1e-6 * np.ptp(v) + float32_noise
    assert np.abs(ours - fit.bezier(time_s)).max() <= fit.bound


@pytest.mark.parametrize("name", ["auto", "uneven-auto"])
def test_acceleration_is_continuous_at_smoothed_keys(name):
    """The point of the option: at every key whose both handles were solved (free auto keys),
    the acceleration's one-sided limits agree; without smoothing they do not. (Not where a
    fixed neighbour's handle is wider in time than fits, as in `fixed-ends`: Blender scales it
    down in the equations only, so its curve, and ours, keeps a step there.)"""
    case = FIXTURE["cases"][name]
    t, v, handles = _keys(case)
    free = [
        i
        for i in range(1, t.size - 1)
        if handles.left_type[i] in ("auto", "auto-clamped")
        and handles.right_type[i] in ("auto", "auto-clamped")
        and not _locked(v, i, handles)
    ]
    assert free
    eps = 1e-7
    for smoothing, continuous in ((SMOOTH, True), ("none", False)):
        bez = BezierChannel.from_keys(t, v, handles, FPS, smoothing)
        jumps = []
        for i in free:
            lo, hi = bez(np.array([t[i] - eps]), nu=2), bez(np.array([t[i] + eps]), nu=2)
            scale = max(abs(lo[0]), abs(hi[0]), 1e-9)
            jumps.append(abs(hi[0] - lo[0]) / scale)
        if continuous:
            assert max(jumps) < 1e-4, jumps
        else:
            assert max(jumps) > 1e-2, jumps


def _locked(v, i, handles) -> bool:
    clamped = "auto-clamped" in (handles.left_type[i], handles.right_type[i])
    return clamped and (v[i - 1] - v[i]) * (v[i + 1] - v[i]) >= 0


PATH = """\
name: smoothed
fps: 24
channels:
  dolly: {{unit: mm, interpolation: {{type: bezier, handles: auto{extra}}}}}
keyframes:
{keys}
"""


def _path_text(case: dict, extra: str) -> str:
    keys = "\n".join(f"  - {{frame: {k['frame']}, dolly: {k['value']}}}" for k in case["keys"])
    return PATH.format(extra=extra, keys=keys)


def test_the_path_file_option_gives_blenders_curve():
    case = FIXTURE["cases"]["uneven-auto"]
    path = parse_path(_path_text(case, ", smoothing: continuous-acceleration"), "p.yaml")
    assert path.channel("dolly").interpolation.smoothing == SMOOTH
    curve = build_curves(path).evaluate
    samples = np.array(case["samples"])
    got = curve(samples[:, 0] / FPS)[:, 0]
    assert np.abs(got - samples[:, 1]).max() < 1e-5
    plain = parse_path(_path_text(case, ""), "p.yaml")  # default: none, as Blender's
    assert plain.channel("dolly").interpolation.smoothing == "none"
    assert np.abs(build_curves(plain).evaluate(samples[:, 0] / FPS)[:, 0] - got).max() > 0.01


@pytest.mark.parametrize(
    "spec, message",
    [
        ("{type: bezier, smoothing: cont-accel}", "smoothing must be one of none, continuous"),
        ("{type: natural, smoothing: continuous-acceleration}", "smoothing needs `type: bezier`"),
    ],
)
def test_bad_smoothing_names_line_and_column(spec, message):
    text = f"name: x\nchannels:\n  a: {{interpolation: {spec}}}\nkeyframes:\n"
    text += "  - {t: 0, a: 0}\n  - {t: 1, a: 1}\n  - {t: 2, a: 0}\n"
    with pytest.raises(PathFileError) as info:
        parse_path(text, "bad.yaml")
    assert message in str(info.value)
    assert info.value.location.line == 3, info.value.location
