"""The convex hull property per segment: for each segment of a channel group's curve, the points
whose convex hull contains that segment (the path view's `--hull`).

* `bspline` and `nurbs`: the p+1 control points of each knot span (4 for a cubic B-spline). A
  B-spline segment is a convex combination of them (its blending functions are non-negative and
  sum to 1); so is a NURBS span for positive weights (Piegl and Tiller, property P4.5).
* `beta-spline`: the 4 control points V_i-1..V_i+2 of segment i (beta1 > 0, beta2 >= 0 keep
  the weights non-negative), with the segment's own Bezier points added, which stand in for
  the missing neighbours of the two end segments of an open curve.
* every other (polynomial) family: the 4 Bezier points of each segment (`splines.basis`):
  a cubic Bezier segment lies in their hull, which for an interpolating spline is the only hull
  its keys give (the curve may leave the keys' own hull: Catmull-Rom overshoots).

A projection of a hull onto two channels is the hull of the projected points, so the path view
draws `convex_hull` of each segment's points, panel by panel.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from motionpath.curves.build import PathCurves
from motionpath.splines.basis import segment_geometry
from motionpath.splines.beta import beta_bezier
from motionpath.splines.bezier_fit import merge_axes
from motionpath.splines.nurbs import span_control_points
from motionpath.splines.piecewise import PiecewiseCubic, stack_axes


def segment_hulls(curves: PathCurves, names: Sequence[str]) -> tuple[np.ndarray, list[np.ndarray]]:
    """(intervals (S, 2) in keyframe time, points): per segment, in time order, its interval and
    the points (M_k, len(names)) whose convex hull contains it over that interval."""
    path = curves.path
    chans = [path.channel(n) for n in names]
    first = chans[0]
    family = first.interpolation.type
    shared = all(
        c.interpolation == first.interpolation
        and np.array_equal(c.keys.keyframe, first.keys.keyframe)
        for c in chans
    )
    t = first.keys.time_s
    if shared and t.size >= 2 and family in ("bspline", "nurbs", "beta-spline"):
        values = np.stack([c.keys.values for c in chans], axis=1)
        interp = first.interpolation
        if family == "bspline":
            return span_control_points(t, values, 3, path.closed, interp.knots)
        if family == "nurbs":
            return span_control_points(t, values, interp.degree, path.closed, interp.knots)
        intervals = np.column_stack([t[:-1], t[1:]])
        return intervals, _beta_hulls(values, first.keys.beta1, first.keys.beta2, path.closed)
    parts = [curves.channels[path.index_of(n)] for n in names]
    if not all(isinstance(c, PiecewiseCubic) for c in parts):
        return np.zeros((0, 2)), []  # a NURBS channel among others of other families: no hull
    same = all(np.array_equal(c.breakpoints, parts[0].breakpoints) for c in parts)
    curve = stack_axes(parts) if same else merge_axes(parts)
    bezier = segment_geometry(curve, "bezier")  # (4, S, axes)
    bp = curve.breakpoints
    return np.column_stack([bp[:-1], bp[1:]]), [bezier[:, k] for k in range(curve.segments)]


def _beta_hulls(values: np.ndarray, beta1, beta2, closed: bool) -> list[np.ndarray]:
    bez = beta_bezier(values, beta1, beta2, closed)  # (4, S, axes)
    n = values.shape[0] - 1
    if closed:
        offset = values[n] - values[0]
        v = np.concatenate([values[n - 1 : n] - offset, values[:n], values[:2] + offset])
        return [np.concatenate([v[i : i + 4], bez[:, i]]) for i in range(n)]
    out = []
    for i in range(n):
        lo, hi = max(i - 1, 0), min(i + 3, n + 1)
        out.append(np.concatenate([values[lo:hi], bez[:, i]]))
    return out
