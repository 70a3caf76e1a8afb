"""Evaluation of a `PiecewiseCubic` on uniform time steps by forward differences
("Spline Representations", section 15, "Forward-difference calculations").

For a cubic x(u) = a u^3 + b u^2 + c u + d sampled at u_k+1 = u_k + delta, the chapter replaces
each evaluation by three additions:

    x_k+1 = x_k + D1_k,   D1_k+1 = D1_k + D2_k,   D2_k+1 = D2_k + D3,

    D1_0 = a delta^3 + b delta^2 + c delta   (at u_0 = 0; `_differences` gives them at any x)
    D2_0 = 6 a delta^3 + 2 b delta^2,        D3 = 6 a delta^3.

Rounding in the additions accumulates: an error e in D3 grows like e k^3 / 6 in x after k steps,
and the rounding of each addition like k eps |x| (D1) and k^2 eps |D2| ... (measured numbers in
docs/splines.md and bench/bench_forward_difference.py). So the state (x, D1, D2, D3) is
re-anchored, computed afresh from the segment's coefficients, at the first sample of every
segment and then every `anchor_every` steps; between anchors at most `anchor_every` additions
accumulate. The three additions run as `np.cumsum` along blocks of `anchor_every` samples (the
same sequential additions, vectorized over blocks and axes).
"""

from __future__ import annotations

import numpy as np

from motionpath.errors import InputError
from motionpath.splines.interval import check_in_interval
from motionpath.splines.piecewise import PiecewiseCubic

#: Default steps between re-anchors: the error stays within 1e-12 of Horner (relative to the
#: curve's scale) at 1e6 steps (tests/test_forward_difference.py).
ANCHOR_EVERY = 256


def _differences(coeffs: np.ndarray, x: np.ndarray, step: float) -> tuple[np.ndarray, ...]:
    """(x(x0), D1, D2, D3) at local times x (B,) of the segments' coefficients (4, B, axes)."""
    a, b, c, d = coeffs
    x = x[:, None]
    h = step
    value = ((a * x + b) * x + c) * x + d
    d1 = a * (3 * x * x * h + 3 * x * h * h + h**3) + b * (2 * x * h + h * h) + c * h
    d2 = a * (6 * x * h * h + 6 * h**3) + 2 * b * h * h
    d3 = 6 * a * h**3
    return value, d1, d2, d3


def forward_difference(
    curve: PiecewiseCubic,
    start_s: float,
    step_s: float,
    count: int,
    anchor_every: int | None = ANCHOR_EVERY,
) -> np.ndarray:
    """Positions (count, axes) of `curve` at start_s + i * step_s, i = 0..count-1, by forward
    differences re-anchored at every segment's first sample and every `anchor_every` steps
    (None: at segment starts only, the chapter's plain method, for measuring its drift).

    The times must lie within the curve (no extrapolation); step_s > 0 seconds."""
    if not (np.isfinite(step_s) and step_s > 0):
        raise InputError(f"`step_s` must be a positive number of seconds, got {step_s!r}")
    if count < 1:
        raise InputError(f"`count` must be at least 1, got {count!r}")
    if anchor_every is not None and anchor_every < 1:
        raise InputError(f"`anchor_every` must be at least 1 or None, got {anchor_every!r}")
    last = start_s + (count - 1) * step_s
    check_in_interval(np.array([start_s, last]), curve.interval)
    bp = curve.breakpoints
    # first sample index of every segment (a segment with no sample gets an empty range)
    first = np.ceil((bp[1:-1] - start_s) / step_s - 1e-9).astype(np.int64).clip(0, count)
    seg_start = np.concatenate([[0], first])
    seg_stop = np.concatenate([first, [count]])
    block = count if anchor_every is None else anchor_every
    lengths = seg_stop - seg_start
    blocks_per_seg = -(-lengths // block)  # ceil; 0 for an empty segment
    seg_of_block = np.repeat(np.arange(curve.segments), blocks_per_seg)
    block_rank = np.arange(seg_of_block.size) - np.repeat(
        np.cumsum(blocks_per_seg) - blocks_per_seg, blocks_per_seg
    )
    anchor = seg_start[seg_of_block] + block_rank * block  # sample index of each block's anchor
    stop = np.minimum(anchor + block, seg_stop[seg_of_block])
    width = int((stop - anchor).max())
    x0 = start_s + anchor * step_s - bp[seg_of_block]
    value, d1, d2, d3 = _differences(curve.coeffs[:, seg_of_block, :], x0, step_s)
    axes = curve.axes
    one = np.empty((anchor.size, width, axes))  # two buffers: each cumsum writes the other's
    two = np.empty_like(one)  # input shifted by one step (x_k = x_k-1 + D1_k-1, ...)
    one[:, 0], one[:, 1:] = d2, d3[:, None]
    np.cumsum(one, axis=1, out=one)  # D2_k = D2_k-1 + D3
    two[:, 0], two[:, 1:] = d1, one[:, :-1]
    np.cumsum(two, axis=1, out=two)  # D1_k = D1_k-1 + D2_k-1
    one[:, 0], one[:, 1:] = value, two[:, :-1]
    inc = np.cumsum(one, axis=1, out=one)  # x_k = x_k-1 + D1_k-1
    if width * anchor.size == count:
        return inc.reshape(count, axes)
    keep = np.arange(width)[None, :] < (stop - anchor)[:, None]
    return inc[keep]


def uniform_samples(curve: PiecewiseCubic, rate_hz: float, count: int) -> np.ndarray:
    """Positions (count, axes) at t_0 + i / rate_hz by forward differences; the times are the
    same as `motionpath.sampling` uses up to its clipped last sample."""
    return forward_difference(curve, curve.interval[0], 1.0 / rate_hz, count)
