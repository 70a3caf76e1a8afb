"""Path files with `type: bspline` and `type: beta-spline`: what they read, and every error at
file:line:col (exit status 2 in the CLI)."""

import numpy as np
import pytest

from motionpath.errors import PathFileError
from motionpath.io.pathfile import parse_path
from tests.helpers import main_cli

KEYS = """\
keyframes:
  - {t: 0, a: 0}
  - {t: 1, a: 1}
  - {t: 2, a: 3}
  - {t: 3, a: 2}
  - {t: 4, a: 5}
"""


def test_defaults_and_overrides_are_read():
    path = parse_path("interpolation: {type: bspline, knots: uniform}\nchannels: {a: {}}\n" + KEYS)
    interp = path.channel("a").interpolation
    assert (interp.type, interp.knots, interp.ends) == ("bspline", "uniform", "clamped")
    path = parse_path(
        "interpolation: {type: beta-spline, beta1: 2, beta2: 0.5}\nchannels: {a: {}}\n"
        + KEYS.replace("{t: 2, a: 3}", "{t: 2, a: 3, beta1: 0.5, beta2: 7}")
    )
    keys = path.channel("a").keys
    np.testing.assert_array_equal(keys.beta1, [2, 2, 0.5, 2, 2])
    np.testing.assert_array_equal(keys.beta2, [0.5, 0.5, 7, 0.5, 0.5])
    plain = parse_path("channels: {a: {}}\n" + KEYS).channel("a").keys  # no betas given
    np.testing.assert_array_equal(plain.beta1, np.ones(5))
    np.testing.assert_array_equal(plain.beta2, np.zeros(5))


BETA = "interpolation: {type: beta-spline}\nchannels: {a: {}}\n"
CASES = [
    # (text, line, col, message)
    (
        "channels: {a: {interpolation: {type: beta-spline, beta2: -1}}}\n" + KEYS,
        1,
        58,
        "interpolation of channel 'a' beta2 must be within [0.0, 1000000.0], got -1",
    ),
    (
        "interpolation: {type: beta-spline, beta1: 0}\nchannels: {a: {}}\n" + KEYS,
        1,
        43,
        "`interpolation` beta1 must be within [0.001, 1000.0], got 0",
    ),
    (
        BETA + KEYS.replace("{t: 2, a: 3}", "{t: 2, a: 3, beta1: -2}"),
        6,
        25,
        "keyframe 2 beta1 must be within [0.001, 1000.0], got -2",
    ),
    (
        "interpolation: {type: natural, beta1: 2}\nchannels: {a: {}}\n" + KEYS,
        1,
        39,
        "beta1 needs `type: beta-spline`, not natural",
    ),
    (
        "channels: {a: {}}\n" + KEYS.replace("{t: 1, a: 1}", "{t: 1, a: 1, beta2: 3}"),
        4,
        18,
        "keyframe 1 beta2: no channel keyed here uses beta-spline interpolation ('a' is natural)",
    ),
    (
        "interpolation: {type: catmull-rom, knots: uniform}\nchannels: {a: {}}\n" + KEYS,
        1,
        43,
        "knots needs `type: bspline` or `type: nurbs`, not catmull-rom",
    ),
    (
        "interpolation: {type: bspline, knots: even}\nchannels: {a: {}}\n" + KEYS,
        1,
        39,
        "knots must be one of keyframes, uniform, got str 'even'",
    ),
    (
        "interpolation: {type: bspline, ends: natural}\nchannels: {a: {}}\n" + KEYS,
        1,
        38,
        "bspline curves start at their first control point",
    ),
    (
        "interpolation: {type: bspline}\nchannels: {a: {}}\n"
        "keyframes:\n  - {t: 0, a: 0}\n  - {t: 1, a: 1}\n  - {t: 2, a: 3}\n",
        2,
        12,
        "channel 'a': a clamped cubic bspline needs at least 4 control points (keyframes keying "
        "it), got 3",
    ),
    (
        "closed: true\ninterpolation: {type: bspline}\nchannels: {a: {}}\n"
        "keyframes:\n  - {t: 0, a: 0}\n  - {t: 1, a: 1}\n  - {t: 2, a: 0}\n",
        3,
        12,
        "a closed cubic bspline needs at least 4 control points",
    ),
    (
        "interpolation: {type: bspline}\n"
        "channels: {a: {}, b: {interpolation: {type: bspline, knots: uniform}}}\n"
        "groups: {g: [a, b]}\n" + KEYS.replace("}", ", b: 0}"),
        3,
        17,
        "group 'g': 'b' has knots uniform but 'a' has keyframes; one curve needs one knot vector",
    ),
    (
        "channels: {a: {interpolation: {type: linear, ends: rest}}}\n" + KEYS,
        1,
        52,
        "`ends: rest` needs one of natural, hermite, cardinal, catmull-rom, kochanek-bartels, "
        "not linear",
    ),
    (
        "channels: {a: {}}\nrotations:\n  r: {form: quaternion, interpolation: {ends: rest}}\n"
        + KEYS,
        3,
        47,
        "ends must be one of natural, clamped, got 'rest'",
    ),
]


@pytest.mark.parametrize("text,line,col,message", CASES)
def test_errors_name_line_and_column(text, line, col, message):
    with pytest.raises(PathFileError) as info:
        parse_path(text, "bad.yaml")
    err = info.value
    assert message in err.message
    assert (err.location.file, err.location.line, err.location.col) == ("bad.yaml", line, col)


def test_cli_exits_2_with_the_location(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(CASES[0][0])
    status, out, err = main_cli("check", bad)
    assert status == 2
    assert f"{bad}:1:58:" in err and "beta2 must be within" in err
