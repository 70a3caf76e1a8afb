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

* `curve.cc`, `BKE_nurb_handle_smooth_fcurve` and `bezier_handle_calc_smooth_fcurve`, with
  `interpolation: {type: bezier, smoothing: continuous-acceleration}` (F-curve auto handle
  smoothing "Continuous Acceleration", FCURVE_SMOOTH_CONT_ACCEL; "None" is Blender's default and
  ours): the first pass above puts every auto handle a third of its step in time (no step-ratio
  limit); keys locked by it (auto-clamped extremes, flat first and last keys) and keys that are
  not auto on both sides split the keys into runs; each run's handle heights solve a tridiagonal
  system for continuous acceleration at its keys, with zero acceleration at a free curve end or
  a vector handle and the fixed handle of a locked or non-auto neighbour (corrected when that
  handle is not a third of its step), re-solved with auto-clamped handles held within their
  neighbours' heights (`tridiagonal_solve_with_limits`); an aligned opposite handle is
  re-aligned.

Not followed: cyclic F-curves (the Cycles modifier).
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
#: F-curve auto handle smoothing (Blender's `FCurve.auto_smoothing`: NONE, CONT_ACCEL).
SMOOTHINGS = ("none", "continuous-acceleration")


def handle_positions(
    time_s: np.ndarray,
    values: np.ndarray,
    handles: BezierHandles,
    frames_per_s: float = 1.0,
    smoothing: str = "none",
) -> tuple[np.ndarray, np.ndarray]:
    """Absolute handle points (K, 2) as (time s, value), left and right, of keys time_s (K,),
    values (K,) with `handles` (types and given offsets). `frames_per_s` is the time unit in
    which aligned handles compare lengths (Blender's frames; 1 measures in seconds).
    `smoothing` is the F-curve's auto handle smoothing: "none" (Blender's default) or
    "continuous-acceleration" (`smooth_auto_handles`)."""
    if smoothing not in SMOOTHINGS:
        raise InputError(f"smoothing {smoothing!r} is not one of {', '.join(SMOOTHINGS)}")
    smooth = smoothing == "continuous-acceleration"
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
    locked = np.zeros(count, dtype=bool)
    for i in range(count):
        locked[i] = _key_handles(
            i, key, left, right, handles.left_type[i], handles.right_type[i], smooth
        )
    if smooth:
        smooth_auto_handles(key, left, right, handles.left_type, handles.right_type, locked)
    return left / scale, right / scale


def _key_handles(
    i: int, key: np.ndarray, left: np.ndarray, right: np.ndarray, h1, h2, smooth: bool = False
) -> bool:
    """One key's handles in place: BKE_fcurve_handles_recalc_ex's loop body for key i. Returns
    whether the key is locked (Blender's `auto_handle_type = HD_AUTOTYPE_LOCKED_FINAL`: an
    auto-clamped extreme, or an auto first or last key made flat), which smoothing leaves."""
    locked = False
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
        # smoothing: handles a third of each step in time (`len = 6.0f / 2.5614f`), so the
        # time of the Bezier curve is linear in its parameter; no limit of the steps' ratio
        length = 6.0 if smooth else tvec[0] * AUTO_FACTOR  # 6 also in float32
        if length != 0.0:
            left_violate = right_violate = False
            if not smooth:
                len_a = min(len_a, AUTO_STEP_RATIO * len_b)
                len_b = min(len_b, AUTO_STEP_RATIO * len_a)
            if h1 in _AUTO:
                left[i] = p2 - tvec * (len_a / length)
                if h1 == "auto-clamped" and prev is not None and nxt is not None:
                    y1, y2 = prev[1] - p2[1], nxt[1] - p2[1]
                    if (y1 <= 0 and y2 <= 0) or (y1 >= 0 and y2 >= 0):
                        left[i, 1] = p2[1]  # an extreme: keep it flat
                        locked = True
                    elif (y1 <= 0 and prev[1] > left[i, 1]) or (y1 > 0 and prev[1] < left[i, 1]):
                        left[i, 1] = prev[1]
                        left_violate = True
            if h2 in _AUTO:
                right[i] = p2 + tvec * (len_b / length)
                if h2 == "auto-clamped" and prev is not None and nxt is not None:
                    y1, y2 = prev[1] - p2[1], nxt[1] - p2[1]
                    if (y1 <= 0 and y2 <= 0) or (y1 >= 0 and y2 >= 0):
                        right[i, 1] = p2[1]
                        locked = True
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
        locked = True
    if np.isnan(left[i]).any() or np.isnan(right[i]).any():
        side = "left" if np.isnan(left[i]).any() else "right"
        kind = h1 if side == "left" else h2
        raise InputError(f"key {i}: the {side} handle ({kind}) needs an offset (dt, dv)")
    return locked


# --- "Continuous Acceleration" auto handle smoothing (curve.cc) -----------------------------


def smooth_auto_handles(key, left, right, left_type, right_type, locked) -> None:
    """Blender's second pass for F-curve auto smoothing "Continuous Acceleration"
    (`BKE_nurb_handle_smooth_fcurve`, not cyclic), in place on handle points in frames: every
    run of free auto keys (auto or auto-clamped on both sides, not locked), with the key
    before and after it as its ends, gets the handle heights that make the acceleration
    continuous at its keys (`_smooth_run`)."""
    total = key.shape[0]
    free = [
        left_type[i] in _AUTO and right_type[i] in _AUTO and not locked[i] for i in range(total)
    ]
    start, count = 0, 1
    for j in range(1, total):
        if not free[j]:  # a key that is no free auto key closes the run
            _smooth_run(key, left, right, left_type, right_type, locked, start, count + 1)
            start, count = j, 1
        else:
            count += 1
    if count > 1:
        _smooth_run(key, left, right, left_type, right_type, locked, start, count)


def _handle_adj(size: np.ndarray, dx: float) -> tuple[np.ndarray, float]:
    """`bezier_calc_handle_adj`: a fixed end handle wider than fits is scaled down; the
    correction of the equation for a handle that is not a third of its step."""
    fac = dx / (size[0] + dx / 3.0)
    if fac < 1.0:
        size = size * fac
    return size, 1.0 - 3.0 * size[0] / dx


def _smooth_run(key, left, right, left_type, right_type, locked, start, count) -> None:
    """`bezier_handle_calc_smooth_fcurve` for keys start .. start+count-1 (not cyclic).

    Unknowns h[i], the right handle's height above key i (the left one is -h[i]/l[i], l[i] =
    dx[i+1]/dx[i], for a continuous velocity). Continuous acceleration at an inner key:
    l[i]^2 h[i-1] + 2 (l[i] + 1) h[i] + h[i+1]/l[i+1] = dy[i] l[i]^2 + dy[i+1]; at an end the
    handle is fixed (a locked or non-auto key) or, at the curve's first or last key or a
    vector handle, the acceleration there is zero. Auto-clamped keys bound h so no handle
    passes its neighbour's height nor turns the key's own direction (`bezier_clamp`)."""
    total = key.shape[0]
    if count < 2:
        return
    first, last = start, start + count - 1
    solve_first = right_type[first] == "vector" or (
        first == 0 and right_type[first] in _AUTO and not locked[first]
    )
    solve_last = left_type[last] == "vector" or (
        last == total - 1 and left_type[last] in _AUTO and not locked[last]
    )
    if count == 2 and solve_first == solve_last:
        return
    x, y = key[first : last + 1, 0], key[first : last + 1, 1]
    dx = np.r_[np.nan, np.diff(x)]
    dy = np.r_[np.nan, np.diff(y)]
    el = np.ones(count)
    el[1:-1] = dx[2:] / dx[1:-1]
    hmax, hmin = np.full(count, np.inf), np.full(count, -np.inf)

    def clamp(i: int, d: float, on: bool) -> None:  # bezier_clamp, no_reverse = no_overshoot
        if not on:
            return
        if d > 0:
            hmax[i], hmin[i] = min(hmax[i], d), 0.0
        elif d < 0:
            hmax[i], hmin[i] = 0.0, max(hmin[i], d)
        else:
            hmax[i] = hmin[i] = 0.0

    clamped_cur = "auto-clamped" in (left_type[first], right_type[first])
    for i in range(1, count):
        clamped_prev = clamped_cur
        clamped_cur = "auto-clamped" in (left_type[first + i], right_type[first + i])
        clamp(i - 1, dy[i], clamped_prev)
        clamp(i, dy[i] * el[i], clamped_cur)
    a, b, c, d = (np.zeros(count) for _ in range(4))
    first_adj = last_adj = 0.0

    def lock(i: int, value: float) -> None:
        a[i] = c[i] = 0.0
        b[i], d[i] = 1.0, value

    if not solve_first:
        size, first_adj = _handle_adj(right[first] - key[first], dx[1])
        lock(0, size[1])
    else:  # zero acceleration at the start
        a[0], b[0], c[0], d[0] = 0.0, 2.0, 1.0 / el[1], dy[1]
    if not solve_last:
        size, last_adj = _handle_adj(key[last] - left[last], dx[count - 1])
        lock(count - 1, size[1])
    else:
        i = count - 1
        a[i], b[i], c[i], d[i] = el[i] ** 2, 2.0 * el[i], 0.0, dy[i] * el[i] ** 2
    for i in range(1, count - 1):
        a[i], b[i], c[i] = el[i] ** 2, 2.0 * (el[i] + 1.0), 1.0 / el[i + 1]
        d[i] = dy[i] * el[i] ** 2 + dy[i + 1]
    if count > 2 or solve_last:
        b[1] += el[1] * first_adj
    if count > 2 or solve_first:
        b[count - 2] += last_adj
    h = _solve_with_limits(a, b, c, d, hmin, hmax)
    if h is None:
        return
    for i in range(1, count - 1):
        _output_handle(key, left, right, left_type, right_type, first + i, False, -h[i] / el[i])
        _output_handle(key, left, right, left_type, right_type, first + i, True, h[i])
    if solve_first:
        _output_handle(key, left, right, left_type, right_type, first, True, h[0], first == 0)
    if solve_last:
        dy_last = -h[count - 1] / el[count - 1]
        end = last == total - 1
        _output_handle(key, left, right, left_type, right_type, last, False, dy_last, end)


def _tridiagonal(a, b, c, d) -> np.ndarray | None:
    """`BLI_tridiagonal_solve` (Thomas' algorithm in double); None where it breaks down."""
    n = b.size
    cp, dp = np.empty(n), np.empty(n)
    if b[0] == 0:
        return None
    cp[0], dp[0] = c[0] / b[0], d[0] / b[0]
    for i in range(1, n):
        den = b[i] - a[i] * cp[i - 1]
        if den == 0:
            return None
        cp[i] = c[i] / den
        dp[i] = (d[i] - a[i] * dp[i - 1]) / den
    x = np.empty(n)
    x[-1] = dp[-1]
    for i in range(n - 2, -1, -1):
        x[i] = dp[i] - cp[i] * x[i + 1]
    return x if np.all(np.isfinite(x)) else None


def _solve_with_limits(a, b, c, d, hmin, hmax) -> np.ndarray | None:
    """`tridiagonal_solve_with_limits`: solve; lock every unknown beyond its limits at the
    limit (those aiming at a non-zero limit first) and solve again; release a locked one
    (at most twice) whose equation pulls it back inside; until nothing changes."""
    a0, b0, c0, d0 = a.copy(), b.copy(), c.copy(), d.copy()
    n = b.size
    is_locked = np.zeros(n, dtype=bool)
    unlocks = np.zeros(n, dtype=int)
    while True:
        h = _tridiagonal(a, b, c, d)
        if h is None:
            return None
        everything = locked_any = overshoot = unlocked = False
        while True:
            for i in range(n):
                if hmin[i] <= h[i] <= hmax[i]:
                    continue
                overshoot = True
                target = hmax[i] if h[i] > hmax[i] else hmin[i]
                if target != 0.0 or everything:
                    is_locked[i] = True
                    a[i] = c[i] = 0.0
                    b[i], d[i] = 1.0, target
                    locked_any = True
            everything = True
            if not (overshoot and not locked_any):
                break
        if not locked_any:
            for i in range(n):
                if not is_locked[i] or unlocks[i] >= 2:
                    continue
                state = a0[i] * h[(i - 1) % n] + b0[i] * h[i] + c0[i] * h[(i + 1) % n] - d0[i]
                relax = -state * b0[i]
                if (relax > 0 and h[i] < hmax[i]) or (relax < 0 and h[i] > hmin[i]):
                    a[i], b[i], c[i], d[i] = a0[i], b0[i], c0[i], d0[i]
                    is_locked[i] = False
                    unlocks[i] += 1
                    unlocked = True
        if not (overshoot or unlocked):
            return h


def _output_handle(key, left, right, left_type, right_type, j, on_right, dy, endpoint=False):
    """`bezier_output_handle`: set the height of key j's handle on one side, if it is an auto
    or vector handle; re-align an aligned opposite handle, or mirror an automatic one at an
    end of the curve."""
    mine, other = (right, left) if on_right else (left, right)
    kind = right_type[j] if on_right else left_type[j]
    opposite = left_type[j] if on_right else right_type[j]
    if kind not in (*_AUTO, "vector"):
        return
    mine[j, 1] = key[j, 1] + dy
    if opposite == "aligned":
        hlen = float(np.hypot(*(key[j] - other[j])))
        h2len = float(np.hypot(*(key[j] - mine[j])))
        other[j] = key[j] + (key[j] - mine[j]) * (hlen / h2len)
    elif endpoint and opposite in (*_AUTO, "vector"):
        other[j] = 2.0 * key[j] - mine[j]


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
        smoothing: str = "none",
    ) -> BezierChannel:
        left, right = handle_positions(time_s, values, handles, frames_per_s, smoothing)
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
