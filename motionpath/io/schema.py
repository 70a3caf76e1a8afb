"""Checks shared by the YAML file readers (path files, rotations, device files): each raises
`PathFileError` at the located node, with a "did you mean" where a name is close."""

from __future__ import annotations

import difflib
import math
from typing import Any

from motionpath.errors import InputError, PathFileError, SourceLocation
from motionpath.io.yaml_source import YList, YMap
from motionpath.model.limits import KINDS, Limits
from motionpath.model.path import Interpolation
from motionpath.model.timing import MAX_RATE_HZ, MAX_SAMPLES  # noqa: F401 (re-read by the readers)
from motionpath.splines.bspline import KNOT_RULES
from motionpath.splines.families import APPROXIMATING, REST_FAMILIES
from motionpath.splines.nurbs import DEGREES, WEIGHT_RANGE
from motionpath.splines.tangents import ENDS
from motionpath.units import check_unit

#: Keyframe fields that are not channel names.
KEYFRAME_KEYS = (
    "t",
    "frame",
    "label",
    "tension",
    "continuity",
    "bias",
    "tangent",
    "in_tangent",
    "out_tangent",
    "beta1",
    "beta2",
    "handles",
    "weight",
)
INTERPOLATION_KEYS = (
    *("type", "tension", "continuity", "bias", "ends", "beta1", "beta2", "knots"),
    "handles",
    "smoothing",
    "degree",
)
#: `type: rational` is another name of `type: nurbs` (read as nurbs).
FAMILY_ALIASES = {"rational": "nurbs"}
#: Bounds of the beta-spline's bias beta1 (> 0; 1 is none) and tension beta2 (>= 0; 0 is none):
#: beyond them a segment's inner control points crowd its joint to within 1e-9 of its leg.
BETA1_RANGE = (1e-3, 1e3)
BETA2_RANGE = (0.0, 1e6)


def weight_number(m: YMap, key: str, what: str) -> float:
    """A NURBS weight m[key] within `WEIGHT_RANGE`."""
    lo, hi = WEIGHT_RANGE
    return number(m, key, f"{what} {key}", lo=lo, hi=hi)


def beta_number(m: YMap, key: str, what: str) -> float:
    """A beta-spline parameter m[key] ("beta1" or "beta2") within its range."""
    lo, hi = BETA1_RANGE if key == "beta1" else BETA2_RANGE
    return number(m, key, f"{what} {key}", lo=lo, hi=hi)


# Bounds on the numbers of path and device files: beyond them a number overflows, loses its
# precision in the conversions (cubic coefficients, time steps, device units) or asks for more
# samples than fit in memory, so the reader refuses it at its node instead.
#: Every number is within +-MAX_MAGNITUDE (float64 keeps 1e-4 of a unit at 1e12).
MAX_MAGNITUDE = 1e12
#: A quantity that must be positive (a rate, limit, speed, scale, duration) is at least this.
MIN_POSITIVE = 1e-9
#: Keyframe times (and frame / fps) and durations are within +-MAX_TIME_S (11.6 days).
MAX_TIME_S = 1e6
#: Consecutive keyframes are at least this far apart (s): at MAX_TIME_S a float64 step is 1e-10.
MIN_KEY_GAP_S = 1e-6


def suggest(word: Any, known) -> str:
    """'; did you mean X?' for a close name, else the list of known names."""
    names = [str(k) for k in known]
    close = difflib.get_close_matches(str(word), names, n=1)
    return f"; did you mean {close[0]!r}?" if close else f"; expected one of: {', '.join(names)}"


def kind_of(value: Any) -> str:
    """How a value reads in an error message (a long one cut short)."""
    if isinstance(value, YMap):
        return "a mapping"
    if isinstance(value, YList):
        return "a list"
    if value is None:
        return "nothing"
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**40:
        text = f"with {len(str(abs(value)))} digits"
    else:
        text = repr(value)
        text = text if len(text) <= 60 else text[:57] + "..."
    return f"{type(value).__name__} {text}"


def require_map(value: Any, where: SourceLocation, what: str) -> YMap:
    if not isinstance(value, YMap):
        raise PathFileError(f"{what} must be a mapping, got {kind_of(value)}", where)
    return value


def check_keys(m: YMap, allowed: tuple[str, ...], what: str) -> None:
    """Refuse any key of `m` not in `allowed`, at the key."""
    for key in m:
        if key not in allowed:
            raise PathFileError(
                f"unknown key {key!r} in {what}{suggest(key, allowed)}", m.key_locs[key]
            )


def is_finite_number(value: Any) -> bool:
    """A number (not a bool) that is finite and within +-MAX_MAGNITUDE."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    return abs(value) <= MAX_MAGNITUDE  # False for inf and nan too; exact for big ints


def magnitude_text(value: Any) -> str:
    """A number for a message: %g, or its digit count when it is too big to show."""
    if isinstance(value, int) and abs(value) >= 10**40:
        return f"a number with {len(str(abs(value)))} digits"
    return f"{value:g}"


def located_unit(spec: YMap, unit: str, what: str, key: str = "unit") -> str:
    """`unit` (the text under spec's `key:`) if it is a unit (`motionpath.units`), else a
    PathFileError at it: the unit rule of path and device files alike."""
    try:
        return check_unit(unit)
    except InputError as exc:
        raise PathFileError(f"{what}: {exc}", spec.at(key)) from None


def number(
    m: YMap,
    key: str,
    what: str,
    *,
    positive: bool = False,
    lo: float | None = None,
    hi: float | None = None,
) -> float:
    """m[key] as a finite float within +-MAX_MAGNITUDE, optionally positive (then at least
    MIN_POSITIVE) or within [lo, hi]."""
    value = m[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value != value:
        raise PathFileError(f"{what} must be a finite number, got {kind_of(value)}", m.at(key))
    if positive and value <= 0:
        raise PathFileError(f"{what} must be positive, got {magnitude_text(value)}", m.at(key))
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        if lo is None:
            bound = f"at most {hi:g}"
        elif hi is None:
            bound = f"at least {lo:g}"
        else:
            bound = f"within [{lo}, {hi}]"
        raise PathFileError(f"{what} must be {bound}, got {magnitude_text(value)}", m.at(key))
    if abs(value) > MAX_MAGNITUDE:
        if isinstance(value, float) and math.isinf(value):
            raise PathFileError(f"{what} must be a finite number, got {value}", m.at(key))
        raise PathFileError(
            f"{what} {magnitude_text(value)} is too large: numbers in path and device files are "
            f"within +-{MAX_MAGNITUDE:g} (beyond, the conversions lose their precision)",
            m.at(key),
        )
    if positive and value < MIN_POSITIVE:
        raise PathFileError(
            f"{what} {value:g} is too small: a positive quantity is at least {MIN_POSITIVE:g}",
            m.at(key),
        )
    return float(value)


def parse_limits(value: Any, where: SourceLocation, name: str, owner: str = "channel") -> Limits:
    """A `limits:` mapping (position [min, max], velocity, acceleration, jerk) of a path channel
    (`owner` "channel") or a device axis ("axis"), each number checked at its node."""
    subject = repr(name) if owner == "channel" else f"{owner} {name!r}"
    what = f"limits of {owner} {name!r}"
    m = require_map(value, where, what)
    check_keys(m, KINDS, what)
    out: dict[str, Any] = {}
    if "position" in m:
        pos = m["position"]
        if not (isinstance(pos, YList) and len(pos) == 2):
            raise PathFileError(f"position limit of {subject} must be [min, max]", m.at("position"))
        lo, hi = (number(item_map(pos, i), i, f"position limit of {subject}") for i in (0, 1))
        if not lo < hi:
            raise PathFileError(
                f"position limit of {subject}: min {lo:g} must be below max {hi:g}",
                m.at("position"),
            )
        out["position"] = (lo, hi)
    for key in KINDS[1:]:
        if key in m:
            out[key] = number(m, key, f"{key} limit of {subject}", positive=True)
    return Limits(**out)


def require_section(root: YMap, key: str, holds: str, empty: str) -> YMap:
    """The top-level mapping `root[key]`, required and not empty: `holds` says what it maps
    (when it is missing), `empty` what to put in it."""
    if key not in root:
        raise PathFileError(f"missing `{key}:` ({holds})", root.loc)
    m = require_map(root[key], root.at(key), f"`{key}`")
    if not m:
        raise PathFileError(f"`{key}` is empty: {empty}", root.at(key))
    return m


def parse_interpolation(
    owner: YMap,
    base: Interpolation,
    what: str,
    families: tuple[str, ...],
    unknown: str = "interpolation type",
    tcb_family: str | None = None,
    ends: tuple[str, ...] = ENDS,
) -> Interpolation:
    """`owner`'s `interpolation:` mapping over `base` (`base` itself when there is none): `type`
    one of `families` (else "unknown {unknown} ..."), tension/continuity/bias within [-1, 1]
    (non-zero only with `type: {tcb_family}` when that is given), `ends` one of `ends`."""
    if "interpolation" not in owner:
        return base
    m = require_map(owner["interpolation"], owner.at("interpolation"), what)
    check_keys(m, INTERPOLATION_KEYS, what)
    fields = dict(base.__dict__)
    if "type" in m:
        kind = m["type"]
        if kind not in families:
            raise PathFileError(
                f"unknown {unknown} {kind!r}{suggest(kind, families)}", m.at("type")
            )
        fields["type"] = FAMILY_ALIASES.get(kind, kind)
    for key in ("tension", "continuity", "bias"):
        if key in m:
            fields[key] = number(m, key, f"{what} {key}", lo=-1.0, hi=1.0)
            if tcb_family is not None and fields[key] != 0 and fields["type"] != tcb_family:
                raise PathFileError(
                    f"{what}: {key} needs `type: {tcb_family}`, not {fields['type']}", m.at(key)
                )
    if "ends" in m:
        if m["ends"] not in ends:
            raise PathFileError(
                f"ends must be one of {', '.join(ends)}, got {m['ends']!r}", m.at("ends")
            )
        fields["ends"] = m["ends"]
        if fields["ends"] == "rest" and fields["type"] not in REST_FAMILIES:
            raise PathFileError(
                f"{what}: `ends: rest` needs one of {', '.join(REST_FAMILIES)}, "
                f"not {fields['type']}",
                m.at("ends"),
            )
        if fields["type"] in APPROXIMATING and fields["ends"] != "clamped":
            raise PathFileError(
                f"{what}: {fields['type']} curves start at their first control point and end at "
                "their last; `ends` can only be clamped (use `closed: true` for a loop)",
                m.at("ends"),
            )
    for key in ("beta1", "beta2"):
        if key in m:
            fields[key] = beta_number(m, key, what)
            if fields["type"] != "beta-spline":
                raise PathFileError(
                    f"{what}: {key} needs `type: beta-spline`, not {fields['type']}", m.at(key)
                )
    if "knots" in m:
        fields["knots"] = _knots(m, what, fields["type"])
    if "degree" in m:
        degree = m["degree"]
        if isinstance(degree, bool) or degree not in DEGREES:
            raise PathFileError(
                f"{what}: degree must be one of {', '.join(map(str, DEGREES))}, got "
                f"{kind_of(degree)}",
                m.at("degree"),
            )
        if fields["type"] != "nurbs":
            raise PathFileError(
                f"{what}: degree needs `type: nurbs`, not {fields['type']}", m.at("degree")
            )
        fields["degree"] = int(degree)
    if "handles" in m:  # bezier: the default handle type (io/bezier_handles.py)
        from motionpath.io.bezier_handles import check_default_type

        fields["handles"] = check_default_type(m, what, fields["type"])
    if "smoothing" in m:  # bezier: Blender's F-curve auto handle smoothing
        from motionpath.splines.bezier_keys import SMOOTHINGS

        if fields["type"] != "bezier":
            raise PathFileError(
                f"{what}: smoothing needs `type: bezier`, not {fields['type']}", m.at("smoothing")
            )
        if m["smoothing"] not in SMOOTHINGS:
            raise PathFileError(
                f"{what}: smoothing must be one of {', '.join(SMOOTHINGS)}, got "
                f"{kind_of(m['smoothing'])}",
                m.at("smoothing"),
            )
        fields["smoothing"] = m["smoothing"]
    return Interpolation(**fields)


def _knots(m: YMap, what: str, family: str) -> str | tuple[float, ...]:
    """`knots:` a rule of KNOT_RULES (bspline, nurbs) or, for nurbs, a knot vector in seconds
    (its length and domain are checked against the keys later, in the path reader)."""
    value = m["knots"]
    if isinstance(value, YList):
        if family != "nurbs":
            raise PathFileError(
                f"{what}: a knot vector (a list) needs `type: nurbs`, not {family}", m.at("knots")
            )
        knots = tuple(
            number(item_map(value, i), i, f"{what} knot {i}", lo=-MAX_TIME_S, hi=MAX_TIME_S)
            for i in range(len(value))
        )
        for i in range(1, len(knots)):
            if knots[i] < knots[i - 1]:
                raise PathFileError(
                    f"{what}: knot {i} ({knots[i]:g} s) is before knot {i - 1} "
                    f"({knots[i - 1]:g} s); knots must be non-decreasing",
                    value.item_locs[i],
                )
        return knots
    if value not in KNOT_RULES:
        lists = " or, for nurbs, a list of knot times (s)" if family == "nurbs" else ""
        raise PathFileError(
            f"knots must be one of {', '.join(KNOT_RULES)}{lists}, got {kind_of(value)}",
            m.at("knots"),
        )
    if family not in ("bspline", "nurbs"):
        raise PathFileError(
            f"{what}: knots needs `type: bspline` or `type: nurbs`, not {family}", m.at("knots")
        )
    return value


def item_map(seq: YList, i: int) -> YMap:
    """View list item i as a one-key map so the number checks can name its location."""
    m = YMap({i: seq[i]})
    m.loc, m.key_locs, m.value_locs = seq.loc, {i: seq.item_locs[i]}, {i: seq.item_locs[i]}
    return m
