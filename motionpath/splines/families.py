"""The interpolation families by name: one table from each name to its tangent rule.

As in Matthias Geier's `splines`, a family is nothing but the rule that computes the velocities
(tangents, unit/s) at the keys; the one Hermite core, `hermite_curve`, turns them into a
`PiecewiseCubic`. A rule takes the checked keys time_s (K,), values (K, axes) and the
`FamilyOptions` and returns (velocity_out, velocity_in), each (K, axes), as `hermite_curve`
takes them. The natural cubic is a tangent rule too: its key velocities come from one
tridiagonal solve (so the curve is C2) and are the same on both sides of a key. `linear` and
`step` are no tangent rules (a step jumps, a polyline has no tangent at its keys): they build
their `PiecewiseCubic` directly and stand in the same table as such; so do the approximating
`bspline` and `beta-spline` (`shaped`: a direct build that reads the options; their keys are
control points, see `splines.bspline` and `splines.beta`), and `nurbs` (alias `rational`), whose
curve is a `RationalCurve` (`splines.nurbs`): the one family that is no piecewise polynomial.
Adding a family is adding a row to `FAMILY_RULES`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from motionpath.errors import InputError
from motionpath.splines.beta import beta_spline_curve
from motionpath.splines.bezier_fit import fit_bezier, merge_axes
from motionpath.splines.bspline import bspline_curve
from motionpath.splines.hermite import hermite_curve
from motionpath.splines.nurbs import nurbs_curve
from motionpath.splines.piecewise import PiecewiseCubic
from motionpath.splines.rest_ends import with_rest_ends
from motionpath.splines.tangents import (
    check_keys,
    kochanek_bartels_velocities,
    natural_velocities,
)

#: Fraction of the last step that a `step` curve keeps for its final key's value.
_STEP_FINAL_HOLD = 1e-9


@dataclass(frozen=True, eq=False)
class FamilyOptions:
    """What a tangent rule may use besides the keys; each rule reads only its own fields.

    tension/continuity/bias: per key (K,) or scalars; velocity_in/velocity_out: (K, axes) in
    unit/s with NaN where not given, or None; closed: the keys wrap round; ends: the rule at
    open ends, one of `motionpath.splines.tangents.ENDS`.
    """

    tension: np.ndarray | float = 0.0
    continuity: np.ndarray | float = 0.0
    bias: np.ndarray | float = 0.0
    velocity_in: np.ndarray | None = None
    velocity_out: np.ndarray | None = None
    closed: bool = False
    ends: str = "clamped"
    # approximating families (their keys are control points): beta-spline bias beta1 > 0 and
    # tension beta2 >= 0, per key (K,) or scalars; B-spline knot rule (`bspline.KNOT_RULES`)
    beta1: np.ndarray | float = 1.0
    beta2: np.ndarray | float = 0.0
    knots: str | tuple = "keyframes"
    # bezier: `model.bezier.BezierHandles` of the keys (None: auto-clamped everywhere), one per
    # axis in a list when there are several axes; the frame rate aligned handles measure in
    handles: object | None = None
    frames_per_s: float = 1.0
    smoothing: str = "none"  # bezier: Blender's auto handle smoothing (`bezier_keys.SMOOTHINGS`)
    # nurbs: weights per key (K,) or a scalar, the degree (1..3); `knots` may then also be an
    # explicit knot vector in seconds
    weights: np.ndarray | float = 1.0
    degree: int = 3


#: A tangent rule: (time_s (K,), values (K, axes), options) -> (velocity_out, velocity_in).
TangentRule = Callable[[np.ndarray, np.ndarray, FamilyOptions], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class Family:
    """One row of the table: a tangent rule for the Hermite core, or else a direct build
    (time_s, values) -> `PiecewiseCubic` for the families that are no Hermite curve."""

    tangents: TangentRule | None = None
    direct: Callable[[np.ndarray, np.ndarray], PiecewiseCubic] | None = None
    #: a direct build that reads the options too (the approximating B- and beta-splines)
    shaped: Callable[[np.ndarray, np.ndarray, FamilyOptions], PiecewiseCubic] | None = None

    def build(self, time_s: np.ndarray, values: np.ndarray, options: FamilyOptions):
        """The curve through checked keys time_s (K,), values (K, axes)."""
        if self.shaped is not None:
            return self.shaped(time_s, values, options)
        if self.tangents is None:
            return self.direct(time_s, values)
        velocity_out, velocity_in = self.tangents(time_s, values, options)
        return hermite_curve(time_s, values, velocity_out, velocity_in)


def _natural(t: np.ndarray, p: np.ndarray, o: FamilyOptions) -> tuple[np.ndarray, np.ndarray]:
    v = natural_velocities(t, p, o.closed, o.ends)
    return v, v


def _catmull_rom(t: np.ndarray, p: np.ndarray, o: FamilyOptions):
    return kochanek_bartels_velocities(t, p, 0.0, 0.0, 0.0, o.closed, o.ends)


def _cardinal(t: np.ndarray, p: np.ndarray, o: FamilyOptions):
    return kochanek_bartels_velocities(t, p, o.tension, 0.0, 0.0, o.closed, o.ends)


def _kochanek_bartels(t: np.ndarray, p: np.ndarray, o: FamilyOptions):
    return kochanek_bartels_velocities(t, p, o.tension, o.continuity, o.bias, o.closed, o.ends)


def _hermite(t: np.ndarray, p: np.ndarray, o: FamilyOptions):
    """The given velocities; the Catmull-Rom ones where not given (NaN or None)."""
    v_out, v_in = _catmull_rom(t, p, o)
    return _given_or(o.velocity_out, v_out), _given_or(o.velocity_in, v_in)


def _given_or(given: np.ndarray | None, default: np.ndarray) -> np.ndarray:
    if given is None:
        return default
    g = np.asarray(given, dtype=float).reshape(default.shape)
    return np.where(np.isnan(g), default, g)


def _linear(t: np.ndarray, p: np.ndarray) -> PiecewiseCubic:
    slope = np.diff(p, axis=0) / np.diff(t)[:, None]
    zeros = np.zeros_like(slope)
    return PiecewiseCubic(t, np.stack([zeros, zeros, slope, p[:-1]]))


def _step(t: np.ndarray, p: np.ndarray) -> PiecewiseCubic:
    """Hold each key until the next; the final key's value holds at the final time itself."""
    hold = _STEP_FINAL_HOLD * (t[-1] - t[-2])
    bp = np.concatenate([t[:-1], [t[-1] - hold, t[-1]]])
    zeros = np.zeros_like(p)  # segment k holds p_k; the last, short one holds p_n
    return PiecewiseCubic(bp, np.stack([zeros, zeros, zeros, p]))


def _bspline(t: np.ndarray, p: np.ndarray, o: FamilyOptions) -> PiecewiseCubic:
    """Keys are control points; knots from their times (`bspline.keyframe_knots`)."""
    return bspline_curve(t, p, o.closed, o.knots)


def _beta_spline(t: np.ndarray, p: np.ndarray, o: FamilyOptions) -> PiecewiseCubic:
    """Keys are control points; segment i over [t_i, t_i+1] (`beta.beta_spline_curve`)."""
    return beta_spline_curve(t, p, o.beta1, o.beta2, o.closed)


def _nurbs(t: np.ndarray, p: np.ndarray, o: FamilyOptions):
    """Keys are weighted control points (`nurbs.nurbs_curve`): a `RationalCurve`."""
    return nurbs_curve(t, p, o.weights, o.degree, o.closed, o.knots)


def _bezier(t: np.ndarray, p: np.ndarray, o: FamilyOptions) -> PiecewiseCubic:
    """Blender-style Bezier keys with handles, as Hermite pieces (`bezier_fit.fit_bezier`)."""
    if o.closed:
        raise InputError("bezier interpolation makes open curves only")
    handles = o.handles if isinstance(o.handles, list) else [o.handles] * p.shape[1]
    fits = [
        fit_bezier(t, p[:, a], handles[a], o.frames_per_s, o.smoothing) for a in range(p.shape[1])
    ]
    return merge_axes([f.curve for f in fits])


#: Family name -> its row (do not modify at run time). The order is that of `FAMILIES`.
FAMILY_RULES: dict[str, Family] = {
    "natural": Family(tangents=_natural),
    "hermite": Family(tangents=_hermite),
    "cardinal": Family(tangents=_cardinal),
    "catmull-rom": Family(tangents=_catmull_rom),
    "kochanek-bartels": Family(tangents=_kochanek_bartels),
    "linear": Family(direct=_linear),
    "step": Family(direct=_step),
    "bspline": Family(shaped=_bspline),
    "beta-spline": Family(shaped=_beta_spline),
    "bezier": Family(shaped=_bezier),
    "nurbs": Family(shaped=_nurbs),
    "rational": Family(shaped=_nurbs),
}

FAMILIES = tuple(FAMILY_RULES)
#: The approximating families: their keys are control points the curve need not pass through;
#: they start and end on their first and last key (`ends` can only be "clamped") or loop.
APPROXIMATING = ("bspline", "beta-spline", "nurbs", "rational")
#: The families `ends: rest` applies to (a Hermite curve whose end segments can be replaced).
REST_FAMILIES = ("natural", "hermite", "cardinal", "catmull-rom", "kochanek-bartels")
#: The families whose curve is a `RationalCurve`, not a `PiecewiseCubic`.
RATIONAL = ("nurbs", "rational")


def build_curve(
    family: str,
    time_s: np.ndarray,
    values: np.ndarray,
    *,
    tension: np.ndarray | float = 0.0,
    continuity: np.ndarray | float = 0.0,
    bias: np.ndarray | float = 0.0,
    velocity_in: np.ndarray | None = None,
    velocity_out: np.ndarray | None = None,
    closed: bool = False,
    ends: str = "clamped",
    beta1: np.ndarray | float = 1.0,
    beta2: np.ndarray | float = 0.0,
    knots: str | tuple = "keyframes",
    handles: object | None = None,
    frames_per_s: float = 1.0,
    weights: np.ndarray | float = 1.0,
    degree: int = 3,
    smoothing: str = "none",
) -> PiecewiseCubic:
    """Interpolate keys time_s (K,), values (K, axes) with one family.

    tension/continuity/bias are per key (K,) or scalars; cardinal uses tension only and
    Catmull-Rom none. Hermite takes velocity_in/velocity_out (K, axes) in unit/s, NaN where
    not given (those fall back to the Catmull-Rom velocity). At least 2 keys (3 if closed);
    a single key is the caller's to hold constant. `bspline` and `beta-spline` approximate:
    their keys are control points (at least 4 for a B-spline, 3 for a beta-spline; one more
    when closed); beta1/beta2 per key or scalars, knots one of `bspline.KNOT_RULES`.
    `bezier` takes `handles` (`model.bezier.BezierHandles`, or a list of them per axis; None:
    auto-clamped), `frames_per_s` and `smoothing` (see `bezier_keys.handle_positions`); open
    curves only.
    `nurbs` (or `rational`) takes `weights` per key (K,) or a scalar and `degree` 1..3, knots a
    rule or an explicit knot vector (s), and returns a `RationalCurve`.
    """
    if family not in FAMILIES:
        raise InputError(f"unknown interpolation {family!r}; known: {', '.join(FAMILIES)}")
    t, p = check_keys(time_s, values, closed)
    if family in APPROXIMATING and ends != "clamped":
        raise InputError(
            f"{family} curves start and end on their first and last control point: "
            f"`ends` can only be 'clamped', got {ends!r}"
        )
    if ends == "rest" and family not in REST_FAMILIES:
        raise InputError(
            f"`ends: rest` needs a cubic family with tangents ({', '.join(REST_FAMILIES)}), "
            f"not {family}"
        )
    options = FamilyOptions(
        tension, continuity, bias, velocity_in, velocity_out, closed, ends, beta1, beta2, knots,
        handles=handles, frames_per_s=frames_per_s, weights=weights, degree=degree,
        smoothing=smoothing,
    )  # fmt: skip
    curve = FAMILY_RULES[family].build(t, p, options)
    return with_rest_ends(curve) if ends == "rest" and not closed else curve
