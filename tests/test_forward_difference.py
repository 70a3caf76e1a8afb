"""Forward differences (section 15) against Horner's rule (`PiecewiseCubic.evaluate_sorted`)."""

import numpy as np
import pytest

from motionpath.errors import InputError, OutOfRangeError
from motionpath.splines import PiecewiseCubic, build_curve
from motionpath.splines.forward_difference import forward_difference, uniform_samples


def horner(curve, start, step, count):
    return curve.evaluate_sorted(start + np.arange(count) * step)


def test_a_million_steps_within_1e12_of_horner():
    rng = np.random.default_rng(1)
    t = np.arange(100, dtype=float)
    curve = build_curve("natural", t, rng.normal(size=(100, 3)) * 100.0)
    count = 1_000_000
    step = (t[-1] - t[0]) / (count - 1)
    ref = horner(curve, t[0], step, count)
    ours = forward_difference(curve, t[0], step, count)
    assert ours.shape == (count, 3)
    assert np.max(np.abs(ours - ref)) <= 1e-12 * np.max(np.abs(ref))


def test_reanchoring_bounds_the_drift_of_one_long_segment():
    """One cubic over 1e6 steps: without re-anchoring the additions drift (measured ~1e-11
    here), re-anchored every 256 steps they stay at rounding level."""
    curve = PiecewiseCubic([0.0, 1.0], np.array([[1.0], [-1.5], [0.6], [0.2]])[:, None, :])
    count = 1_000_000
    step = 1.0 / (count - 1)
    ref = horner(curve, 0.0, step, count)
    plain = np.max(np.abs(forward_difference(curve, 0.0, step, count, anchor_every=None) - ref))
    anchored = np.max(np.abs(forward_difference(curve, 0.0, step, count) - ref))
    assert anchored <= 1e-14
    assert plain > 10 * anchored  # the drift that re-anchoring removes


def test_segments_with_no_sample_and_steps_not_on_the_knots():
    rng = np.random.default_rng(2)
    t = np.r_[0.0, 0.01, 0.015, 1.0, 2.7, 3.0]  # short segments a step skips over
    curve = build_curve("catmull-rom", t, rng.normal(size=(6, 2)))
    step, count = 0.02, 150
    ours = forward_difference(curve, 0.0, step, count, anchor_every=7)
    np.testing.assert_allclose(ours, horner(curve, 0.0, step, count), atol=1e-12)
    np.testing.assert_allclose(uniform_samples(curve, 50.0, 150), ours, atol=1e-12)


def test_refuses_bad_steps_and_times_outside():
    curve = build_curve("linear", np.array([0.0, 1.0]), np.array([[0.0], [1.0]]))
    with pytest.raises(OutOfRangeError):
        forward_difference(curve, 0.0, 0.1, 12)
    with pytest.raises(InputError, match="step_s"):
        forward_difference(curve, 0.0, 0.0, 5)
    with pytest.raises(InputError, match="anchor_every"):
        forward_difference(curve, 0.0, 0.1, 5, anchor_every=0)
