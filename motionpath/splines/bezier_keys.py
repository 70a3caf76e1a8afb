"""Bezier keys with handles, as Blender's F-curves define them: handle positions and evaluation.

Each segment between two keys is a 2-D cubic Bezier curve in (time, value) with the control
points key, right handle of the key, left handle of the next key, next key (the chapter's
section 8, Eq. 8-38 with n = 3). Evaluating it at a time solves the time cubic for the curve
parameter u; derivatives in time follow by the chain rule. Read from Blender's source
(`source/blender/blenkernel/intern/`, 4.x/5.x), re-written here, not copied:

* `curve.cc`, `calchandleNurb_intern` (through `BKE_nurb_handle_calc_ex`, `is_fcurve` true,
  F-curve auto smoothing "None"): auto and auto-clamped handles point along
  ``tvec = (p2 - p1)/dx_a + (p3 - p2)/dx_b`` (dx the time steps to the neighbours; a missing
  neighbour is the mirror image of the other one), with time lengths dx_a/2.5614 and
  dx_b/2.5614 once each step is limited to 5 times the other; auto-clamped (HD_AUTO_ANIM)
  makes a key that is an extreme of its neighbours flat and keeps a handle's value within the
  neighbour's, re-aligning the other handle then; vector handles point a third of the way to
  the neighbour; aligned handles take the direction of the opposite handle and keep their own
  length (measured in frames and values, so the file's fps matters), the right handle leading
  (the order Blender uses when the left handle is not selected).
* `fcurve.cc`, `BKE_fcurve_handles_recalc_ex`: handle times are first clamped to their side of
  the key; a first or last key whose two handles are auto or auto-clamped gets flat handles
  (constant extrapolation, the way a path holds still outside its keys).
* `fcurve.cc`, `BKE_fcurve_correct_bezpart`, applied per segment at evaluation: a handle longer
  in time than the segment is shortened, along itself, to the segment's length, so the time
  cubic never runs backwards; `fcurve_eval_keyframes_interpolate` then finds u with
  `findzero` (a cubic solve) and the value with `berekeny`.

Not followed: Blender's "Continuous Acceleration" auto smoothing (`BKE_nurb_handle_smooth_fcurve`,
the default for new F-curves in the user preferences): here auto handles are always the per-key
rule above (smoothing "None"); cyclic F-curves (the Cycles modifier).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionpath.errors import InputError
from motionpath.model.bezier import HANDLE_TYPES, BezierHandles
from motionpath.splines.interval import check_in_interval

#: Blender's auto-handle length factor (curve.cc: `len *= 2.5614f`).
AUTO_FACTOR = 2.5614
#: Blender's limit of the ratio of the two time steps seen by an auto handle.
AUTO_STEP_RATIO = 5.0
#: Blender's threshold on handle lengths in the aligned step (`const float eps = 1e-5`).
ALIGN_EPS = 1e-5

_AUTO = ("auto", "auto-clamped")


def handle_positions(
    time_s: np.ndarray,
    values: np.ndarray,
    handles: BezierHandles,
    frames_per_s: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Absolute handle points (K, 2) as (time s, value), left and right, of keys time_s (K,),
    values (K,) with `handles` (types and given offsets). `frames_per_s` is the time unit in
    which aligned handles compare lengths (Blender's frames; 1 measures in seconds)."""
    t = np.asarray(time_s, dtype=float)
    v = np.asarray(values, dtype=float)
    count = t.size
    if v.shape != (count,) or count < 2:
        raise InputError(f"Bezier keys need time_s (K,) and values (K,), K >= 2; got {v.shape}")
    for side in (handles.left_type, handles.right_type):
        if side.shape != (count,):
            raise InputError(f"handle types must have shape ({count},), got {side.shape}")
        bad = [k for k in side if k not in HANDLE_TYPES]
        if bad:
            raise InputError(f"unknown handle type {bad[0]!r}; known: {', '.join(HANDLE_TYPES)}")
    if not np.all(np.diff(t) > 0):
        raise InputError("`time_s` must be strictly increasing")
    key = np.stack([t * frames_per_s, v], axis=1)  # Blender works in frames
    scale = np.array([frames_per_s, 1.0])
    left = key + np.asarray(handles.left, dtype=float) * scale
    right = key + np.asarray(handles.right, dtype=float) * scale
    for i in range(count):
        _key_handles(i, key, left, right, handles.left_type[i], handles.right_type[i])
    return left / scale, right / scale


def _key_handles(i: int, key: np.ndarray, left: np.ndarray, right: np.ndarray, h1, h2) -> None:
    """One key's handles in place: BKE_fcurve_handles_recalc_ex's loop body for key i."""
    count = key.shape[0]
    p2 = key[i]
    # clamp timing of handles to be on either side of the key
    if left[i, 0] > p2[0]:
        left[i, 0] = p2[0]
    if right[i, 0] < p2[0]:
        right[i, 0] = p2[0]
    prev = key[i - 1] if i > 0 else None
    nxt = key[i + 1] if i + 1 < count else None
    p1 = prev if prev is not None else 2 * p2 - nxt
    p3 = nxt if nxt is not None else 2 * p2 - p1
    dvec_a, dvec_b = p2 - p1, p3 - p2
    len_a = dvec_a[0] or 1.0
    len_b = dvec_b[0] or 1.0
    if h1 in _AUTO or h2 in _AUTO:
        tvec = dvec_b / len_b + dvec_a / len_a
        length = tvec[0] * AUTO_FACTOR
        if length != 0.0:
            left_violate = right_violate = False
            len_a = min(len_a, AUTO_STEP_RATIO * len_b)
            len_b = min(len_b, AUTO_STEP_RATIO * len_a)
            if h1 in _AUTO:
                left[i] = p2 - tvec * (len_a / length)
                if h1 == "auto-clamped" and prev is not None and nxt is not None:
                    y1, y2 = prev[1] - p2[1], nxt[1] - p2[1]
                    if (y1 <= 0 and y2 <= 0) or (y1 >= 0 and y2 >= 0):
                        left[i, 1] = p2[1]  # an extreme: keep it flat
                    elif (y1 <= 0 and prev[1] > left[i, 1]) or (y1 > 0 and prev[1] < left[i, 1]):
                        left[i, 1] = prev[1]
                        left_violate = True
            if h2 in _AUTO:
                right[i] = p2 + tvec * (len_b / length)
                if h2 == "auto-clamped" and prev is not None and nxt is not None:
                    y1, y2 = prev[1] - p2[1], nxt[1] - p2[1]
                    if (y1 <= 0 and y2 <= 0) or (y1 >= 0 and y2 >= 0):
                        right[i, 1] = p2[1]
                    elif (y1 <= 0 and nxt[1] < right[i, 1]) or (y1 > 0 and nxt[1] > right[i, 1]):
                        right[i, 1] = nxt[1]
                        right_violate = True
            if left_violate or right_violate:  # re-align the other handle (2-D)
                h1_x, h2_x = left[i, 0] - p2[0], p2[0] - right[i, 0]
                if left_violate:
                    right[i, 1] = p2[1] + ((p2[1] - left[i, 1]) / h1_x) * h2_x
                else:
                    left[i, 1] = p2[1] + ((p2[1] - right[i, 1]) / h2_x) * h1_x
    if h1 == "vector":
        left[i] = p2 - dvec_a / 3.0
    if h2 == "vector":
        right[i] = p2 + dvec_b / 3.0
    if "aligned" in (h1, h2) and "free" not in (h1, h2):
        # an aligned handle given no offset takes the opposite handle's length
        if np.isnan(left[i]).any() and not np.isnan(right[i]).any():
            left[i] = 2 * p2 - right[i]
        if np.isnan(right[i]).any() and not np.isnan(left[i]).any():
            right[i] = 2 * p2 - left[i]
        la = float(np.hypot(*(p2 - left[i]))) or 1.0
        lb = float(np.hypot(*(p2 - right[i]))) or 1.0
        ratio = la / lb
        if h1 == "aligned" and lb > ALIGN_EPS:  # the left handle is not selected: it follows
            left[i] = p2 + ratio * (p2 - right[i])
        if h2 == "aligned" and la > ALIGN_EPS:
            right[i] = p2 + (1.0 / ratio) * (p2 - left[i])
    if h1 in _AUTO and h2 in _AUTO and i in (0, count - 1):
        left[i, 1] = right[i, 1] = p2[1]  # ease in and out at the ends (constant extrapolation)
    if np.isnan(left[i]).any() or np.isnan(right[i]).any():
        side = "left" if np.isnan(left[i]).any() else "right"
        kind = h1 if side == "left" else h2
        raise InputError(f"key {i}: the {side} handle ({kind}) needs an offset (dt, dv)")


def correct_segments(key: np.ndarray, left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Control points (S, 4, 2) of the segments, each handle limited as
    BKE_fcurve_correct_bezpart does: no longer in time than its segment."""
    v1, v2 = key[:-1], right[:-1].copy()
    v3, v4 = left[1:].copy(), key[1:]
    h1, h2 = v1 - v2, v4 - v3
    span = v4[:, 0] - v1[:, 0]
    len1, len2 = np.abs(h1[:, 0]), np.abs(h2[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        fac1 = np.where(len1 > span, span / len1, 1.0)
        fac2 = np.where(len2 > span, span / len2, 1.0)
    v2 = np.where((len1 > span)[:, None], v1 - fac1[:, None] * h1, v2)
    v3 = np.where((len2 > span)[:, None], v4 - fac2[:, None] * h2, v3)
    return np.stack([v1, v2, v3, v4], axis=1)


def power_rows(control: np.ndarray) -> np.ndarray:
    """Power coefficients (..., 4) in u, ascending (1, u, u^2, u^3), of cubic Bezier control
    values (..., 4) (the chapter's Eq. 8-38 expanded; Blender's `berekeny`)."""
    p0, p1, p2, p3 = np.moveaxis(control, -1, 0)
    return np.stack([p0, 3 * (p1 - p0), 3 * (p0 - 2 * p1 + p2), p3 - p0 + 3 * (p1 - p2)], axis=-1)


@dataclass(frozen=True, eq=False)
class BezierChannel:
    """One channel's Bezier keys, ready to evaluate: `control` (S, 4, 2) are the corrected
    control points (time s, value) per segment; `left`, `right` (K, 2) the handle points."""

    key: np.ndarray
    left: np.ndarray
    right: np.ndarray
    control: np.ndarray

    @classmethod
    def from_keys(
        cls,
        time_s: np.ndarray,
        values: np.ndarray,
        handles: BezierHandles,
        frames_per_s: float = 1.0,
    ) -> BezierChannel:
        left, right = handle_positions(time_s, values, handles, frames_per_s)
        key = np.stack([np.asarray(time_s, float), np.asarray(values, float)], axis=1)
        return cls(key, left, right, correct_segments(key, left, right))

    @property
    def interval(self) -> tuple[float, float]:
        return float(self.key[0, 0]), float(self.key[-1, 0])

    def parameter(self, time_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Segment index (N,) and curve parameter u (N,) in [0, 1] where the time cubic equals
        time_s (N,): bisection on the monotone time cubic, then Newton steps, in float64."""
        t = np.atleast_1d(np.asarray(time_s, dtype=float))
        check_in_interval(t, self.interval)
        k = np.clip(np.searchsorted(self.key[:, 0], t, side="right") - 1, 0, len(self.key) - 2)
        cx = power_rows(self.control[k, :, 0])
        lo, hi = np.zeros_like(t), np.ones_like(t)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            below = _horner(cx, mid) < t
            lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
        u = 0.5 * (lo + hi)
        for _ in range(2):  # polish where the slope allows, staying inside the bracket
            d = _horner(_deriv(cx), u)
            with np.errstate(divide="ignore", invalid="ignore"):
                step = np.where(d > 0, (_horner(cx, u) - t) / d, 0.0)
            u = np.clip(u - step, lo, hi)
        return k, u

    def __call__(self, time_s: np.ndarray | float, nu: int = 0) -> np.ndarray:
        """The nu-th time derivative (N,) (0..3) at time_s, by the chain rule where the time
        cubic's slope is positive (inf where a vertical tangent makes it infinite)."""
        k, u = self.parameter(time_s)
        cx = power_rows(self.control[k, :, 0])
        cy = power_rows(self.control[k, :, 1])
        y = _horner(cy, u)
        if nu == 0:
            return y
        x1, x2, x3 = (_horner(_deriv(cx, n), u) for n in (1, 2, 3))
        y1, y2, y3 = (_horner(_deriv(cy, n), u) for n in (1, 2, 3))
        with np.errstate(divide="ignore", invalid="ignore"):
            if nu == 1:
                return y1 / x1
            if nu == 2:
                return (y2 * x1 - y1 * x2) / x1**3
            if nu == 3:
                # d/dt [(y2 x1 - y1 x2) / x1^3] = d/du[...] / x1
                num = (y3 * x1 - y1 * x3) * x1 - 3 * x2 * (y2 * x1 - y1 * x2)
                return num / x1**5
        raise InputError(f"`nu` must be 0, 1, 2 or 3, got {nu!r}")


def _horner(rows: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Evaluate ascending power rows (N, 4) at u (N,)."""
    out = rows[..., -1] * np.ones_like(u)
    for j in range(rows.shape[-1] - 2, -1, -1):
        out = out * u + rows[..., j]
    return out


def _deriv(rows: np.ndarray, n: int = 1) -> np.ndarray:
    """The n-th derivative of ascending power rows (..., 4), padded back to 4 columns."""
    out = rows
    for _ in range(n):
        out = out[..., 1:] * np.arange(1, out.shape[-1])
    pad = np.zeros((*out.shape[:-1], 4 - out.shape[-1]))
    return np.concatenate([out, pad], axis=-1)
