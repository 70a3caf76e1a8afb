"""A fitted spline as keyframes a person can edit: natural keys, or Hermite keys with tangents.

A cubic spline is determined by its knots, its values there and its two end velocities: the C2
cubic through those values with those end velocities is unique ("Spline Representations",
section 7: the tridiagonal system of the natural cubic). So

* a fit at rest (zero velocity and acceleration at both ends) is exactly the path of its knot
  values with `interpolation: {type: natural, ends: rest}`: the natural family solves for the
  C2 spline through the keys with zero end velocities (that is the fit, whose end velocities are
  zero), and `ends: rest` then replaces the end segments by C2 pieces of zero end acceleration,
  which for a segment that has it already is the segment itself (its pieces are the unique
  solution of their four equations). The keys are values only: editing one keeps the move C2
  and at rest at its ends;
* a fit with free ends is, on each knot span, the cubic Hermite segment of its values and first
  derivatives at the span's knots (Eq. 9-16): `interpolation: {type: hermite}` with every key's
  `tangent:` (written to every digit: rounded tangents would leave acceleration steps at the
  keys).

Natural keys are written rounded to `decimals_for(tolerance)` decimals (a ten-thousandth of the
tolerance or finer), so a key reads `pan: 12.34567`, not 17 digits; the spline through rounded
values moves by at most a few times that rounding, far inside the margin the fit leaves, and the
fit verifies the file as loaded in any case (`motionpath.fitting.fit`).
"""

from __future__ import annotations

import math

import numpy as np

from motionpath.splines.piecewise import PiecewiseCubic

#: Keys are written to this fraction of the channel's tolerance (or finer).
ROUNDING = 1e-4


def decimals_for(tolerance: float) -> int:
    """Decimal places that resolve ROUNDING of `tolerance` (0.5 -> 5: 0.00001)."""
    return int(max(0, min(15, -math.floor(math.log10(tolerance * ROUNDING)))))


def natural_keys(
    curve: PiecewiseCubic, channels: tuple[str, ...], decimals: list[int] | None
) -> list[dict]:
    """One keyframe per breakpoint of `curve` (axes = channels): its time and each channel's
    value, rounded to `decimals` per channel (None: every digit)."""
    value = curve(curve.breakpoints, 0)
    keys = []
    for k, t in enumerate(curve.breakpoints.tolist()):
        key: dict = {"t": t}
        for c, name in enumerate(channels):
            v = float(value[k, c])
            key[name] = _clean(round(v, decimals[c]) if decimals is not None else v)
        keys.append(key)
    return keys


def hermite_keys(curve: PiecewiseCubic, channels: tuple[str, ...]) -> list[dict]:
    """One keyframe per breakpoint of `curve` (axes = channels): its time, each channel's value
    and its `tangent:` (the first derivative, unit/s), to every digit."""
    bp = curve.breakpoints
    value = curve(bp, 0)
    slope = curve(bp, 1)
    keys = []
    for k, t in enumerate(bp.tolist()):
        key: dict = {"t": t}
        for c, name in enumerate(channels):
            key[name] = _clean(float(value[k, c]))
        key["tangent"] = {name: _clean(float(slope[k, c])) for c, name in enumerate(channels)}
        keys.append(key)
    return keys


def _clean(x: float) -> float:
    """-0.0 as 0.0 (it reads the same, but writes as 0)."""
    return x + 0.0


def key_arrays(keys: list[dict], channels: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(times (K,), values (K, C)) of keyframes, for plots and reports."""
    t = np.array([k["t"] for k in keys], dtype=float)
    v = np.array([[k[c] for c in channels] for k in keys], dtype=float)
    return t, v
