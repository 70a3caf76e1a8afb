"""Sorted evaluation: the per-segment passes and the gather give the same values, whichever
the density of segments picks."""

from __future__ import annotations

import numpy as np
import pytest

import motionpath.splines.piecewise as pw
from motionpath.splines.piecewise import PiecewiseCubic


@pytest.mark.parametrize("segments", [3, 400, 5000, 30_000])
@pytest.mark.parametrize("nu", [0, 1, 2, 3])
def test_blocks_and_gather_agree_at_any_density(segments, nu, monkeypatch):
    rng = np.random.default_rng(segments)
    bp = np.concatenate([[0.0], np.cumsum(rng.uniform(0.1, 2.0, segments))])
    curve = PiecewiseCubic(bp, rng.normal(size=(4, segments, 2)))
    t = np.concatenate([np.linspace(0.0, bp[-1], 20_000), bp])  # every breakpoint too
    t.sort()
    results = []
    for threshold in (0, 10**12):  # always passes per segment, always the gather
        monkeypatch.setattr(pw, "_BLOCK_MIN_TIMES", threshold)
        results.append(np.ascontiguousarray(curve(t, nu)))
    monkeypatch.undo()
    scale = np.max(np.abs(results[1])) + 1.0
    np.testing.assert_allclose(results[0], results[1], rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(curve(t, nu), results[1], rtol=0, atol=1e-13 * scale)
    # the last breakpoint belongs to the last segment on both paths
    last = curve.coeffs[:, -1, :]
    x = bp[-1] - bp[-2]
    end = np.polyval(np.polyder(last[:, 0], nu) if nu else last[:, 0], x)
    assert abs(results[0][-1, 0] - end) <= 1e-12 * scale
