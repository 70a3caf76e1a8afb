"""The `rotations:` and `look_at:` parts of a path file -> `RotationGroup`s and `LookAt`s.

Called from `motionpath.io.pathfile.path_from_data` in two steps: `declare` (before the keyframes
are read: which keyframe keys are rotations, which channels are produced, not keyed) and
`OrientationDecl.build` (after: the rotation keys). Every error is a `PathFileError` with
file:line:col. Format: docs/path-format.md, "Rotations and look-at".
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from motionpath.errors import MotionPathError, PathFileError, SourceLocation
from motionpath.io.schema import (
    KEYFRAME_KEYS,
    MAX_MAGNITUDE,
    check_keys,
    is_finite_number,
    kind_of,
    number,
    parse_interpolation,
    require_map,
    suggest,
)
from motionpath.io.yaml_source import YList, YMap
from motionpath.model.limits import Limits
from motionpath.model.path import Interpolation
from motionpath.model.rotation import (
    LookAt,
    ProducedChannel,
    RotationForm,
    RotationGroup,
    RotationKeys,
    RotationLimits,
)
from motionpath.orientation import (
    ROTATION_FAMILIES,
    quat_from_euler,
    quat_from_pan_tilt_roll,
    quat_from_rotvec,
)
from motionpath.orientation.conversions import check_euler_seq
from motionpath.orientation.rotation_curve import key_curve
from motionpath.splines.tangents import TANGENT_ENDS
from motionpath.units import canonical

ROTATION_KEYS = ("form", "degrees", "interpolation", "output", "limits")
LOOK_AT_KEYS = ("camera", "target", "point", "pan", "tilt", "roll", "roll_lock", "over_the_top")
FORM_NAMES = ("quaternion", "rotvec", "euler:SEQ", "pan-tilt-roll")
DEFAULT_INTERPOLATION = Interpolation(type="catmull-rom", ends="clamped")


def _vector(value: Any, where: SourceLocation, width: int, what: str) -> np.ndarray:
    if not isinstance(value, YList) or len(value) != width:
        n = len(value) if isinstance(value, YList) else None
        got = f"{n} values" if n is not None else kind_of(value)
        raise PathFileError(f"{what} must be a list of {width} numbers, got {got}", where)
    for j, v in enumerate(value):
        if not is_finite_number(v):
            within = "" if isinstance(v, str) else f" within +-{MAX_MAGNITUDE:g}"
            raise PathFileError(
                f"{what}: item {j + 1} must be a finite number{within}, got {kind_of(v)}",
                value.item_locs[j],
            )
    return np.array(value, dtype=float)


def parse_form(text: Any, where: SourceLocation, what: str) -> RotationForm:
    """'quaternion' | 'rotvec' | 'pan-tilt-roll' | 'euler:SEQ' (scipy's 12 orders)."""
    if not isinstance(text, str):
        raise PathFileError(f"{what} must be text, one of {', '.join(FORM_NAMES)}", where)
    if text.startswith("euler"):
        seq = text[len("euler") :].lstrip(":")
        if not seq:
            raise PathFileError(
                f"{what} {text!r} needs an order, e.g. euler:ZYX (intrinsic, upper case) or "
                "euler:zyx (extrinsic, lower case)",
                where,
            )
        try:
            check_euler_seq(seq)
        except MotionPathError as exc:
            raise PathFileError(f"{what}: {exc}", where) from exc
        return RotationForm("euler", seq)
    if text not in ("quaternion", "rotvec", "pan-tilt-roll"):
        raise PathFileError(
            f"unknown {what} {text!r}{suggest(text, ('quaternion', 'rotvec', 'pan-tilt-roll'))}"
            " (or euler:SEQ)",
            where,
        )
    return RotationForm(text)


def quats_from_written(form: RotationForm, degrees: bool, values: np.ndarray) -> np.ndarray:
    """Keys as written (K, width) -> unit quaternions (K, 4) scalar-last."""
    if form.kind == "quaternion":
        return values / np.linalg.norm(values, axis=1, keepdims=True)
    if form.kind == "rotvec":
        return quat_from_rotvec(np.radians(values) if degrees else values)
    if form.kind == "euler":
        return quat_from_euler(form.seq, values, degrees=degrees)
    return quat_from_pan_tilt_roll(values if degrees else np.degrees(values))


@dataclass
class _GroupHead:
    name: str
    where: SourceLocation
    form: RotationForm
    degrees: bool
    interpolation: Interpolation
    output: RotationForm
    limits: RotationLimits


@dataclass
class OrientationDecl:
    """What `declare` found: rotation heads by name, produced channels, look-at specs."""

    heads: dict[str, _GroupHead] = field(default_factory=dict)
    produced: dict[str, ProducedChannel] = field(default_factory=dict)
    look_at: tuple[LookAt, ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        """Rotation group names (allowed as keyframe keys)."""
        return tuple(self.heads)

    def keyed_in(self, kf: YMap) -> bool:
        return any(n in kf for n in self.heads)

    def build(self, kfs: YList, times: list[float], closed: bool) -> tuple[RotationGroup, ...]:
        """The rotation groups with their keys from the (already validated) keyframes."""
        return tuple(_build_group(h, kfs, times, closed) for h in self.heads.values())


def declare(root: YMap, channels: list[tuple]) -> OrientationDecl:
    """Validate `rotations:` and `look_at:` against the parsed `channels` (name, unit, limits,
    interpolation, wrap) tuples of pathfile."""
    decl = OrientationDecl()
    chan = {c[0]: c for c in channels}
    chan_locs = root["channels"].key_locs if isinstance(root.get("channels"), YMap) else {}
    if "look_at" in root:
        spec = _look_at(root, chan, chan_locs)
        decl.look_at = (spec,)
        decl.produced = {p.name: p for p in spec.produced}
        refuse_keyed_produced(root, decl.produced)
    if "rotations" in root:
        rots = require_map(root["rotations"], root.at("rotations"), "`rotations`")
        if not rots:
            raise PathFileError("`rotations` is empty", root.at("rotations"))
        for name, spec in rots.items():
            where = rots.key_locs[name]
            if not isinstance(name, str) or not name or "." in name or name in KEYFRAME_KEYS:
                raise PathFileError(
                    f"invalid rotation name {name!r} (reserved, not text, or with a '.')", where
                )
            if name in chan:
                raise PathFileError(
                    f"rotation {name!r} has the name of a channel (line {chan_locs[name].line});"
                    " rename one of them",
                    where,
                )
            decl.heads[name] = _head(name, spec, rots.at(name), where)
    return decl


def _head(name: str, spec: Any, at: SourceLocation, where: SourceLocation) -> _GroupHead:
    what = f"rotation {name!r}"
    m = require_map(spec, at, what)
    check_keys(m, ROTATION_KEYS, what)
    if "form" not in m:
        raise PathFileError(
            f"{what} needs `form:` (how its keys are written: {', '.join(FORM_NAMES)})", m.loc
        )
    form = parse_form(m["form"], m.at("form"), f"{what} form")
    output = parse_form(m["output"], m.at("output"), f"{what} output") if "output" in m else form
    angles = form if form.kind != "quaternion" else output
    degrees = angles.kind in ("euler", "pan-tilt-roll")
    if "degrees" in m:
        if not isinstance(m["degrees"], bool):
            raise PathFileError(
                f"{what} degrees must be true or false, got {kind_of(m['degrees'])}",
                m.at("degrees"),
            )
        degrees = m["degrees"]
    interp = parse_interpolation(
        m,
        DEFAULT_INTERPOLATION,
        f"{what} interpolation",
        ROTATION_FAMILIES,
        unknown="rotation interpolation",
        tcb_family="kochanek-bartels",
        ends=TANGENT_ENDS,
    )
    limits = RotationLimits()
    if "limits" in m:
        lm = require_map(m["limits"], m.at("limits"), f"{what} limits")
        check_keys(lm, ("angular_velocity", "angular_acceleration"), f"{what} limits")
        limits = RotationLimits(
            **{k: number(lm, k, f"{what} {k} limit", positive=True) for k in lm}
        )
    if interp.type == "hermite" and form.kind != "quaternion":
        raise PathFileError(
            f"{what}: `type: hermite` interpolates the quaternion's components (glTF's "
            f"CUBICSPLINE) and needs `form: quaternion`, not {form}",
            m.at("interpolation"),
        )
    return _GroupHead(name, where, form, degrees, interp, output, limits)


#: The keys of a rotation key written as a mapping (family hermite): the quaternion and its
#: component tangents per second, arriving (`in`), leaving (`out`) or both (`tangent`).
HERMITE_KEY_KEYS = ("value", "in", "out", "tangent")


def _hermite_key(h: _GroupHead, kf: YMap, what: str) -> tuple[Any, SourceLocation, list]:
    """A key of a hermite rotation: a list (the quaternion; Catmull-Rom tangents) or a mapping
    {value: [x, y, z, w], in: [...], out: [...]} / {value, tangent}. -> (value, where, tangents)"""
    spec = kf[h.name]
    nan = np.full(4, np.nan)
    if not isinstance(spec, YMap):
        return spec, kf.at(h.name), [nan, nan]
    if h.interpolation.type != "hermite":
        raise PathFileError(
            f"{what}: a key with tangents needs `interpolation: {{type: hermite}}`", kf.at(h.name)
        )
    check_keys(spec, HERMITE_KEY_KEYS, what)
    if "value" not in spec:
        raise PathFileError(f"{what} needs `value: [x, y, z, w]`", spec.loc)
    if "tangent" in spec and ("in" in spec or "out" in spec):
        raise PathFileError(
            f"{what}: give `tangent:` or `in:`/`out:`, not both", spec.at("tangent")
        )
    tangents = [nan, nan]
    for side, key in ((0, "in"), (1, "out"), (0, "tangent"), (1, "tangent")):
        if key in spec:
            tangents[side] = _vector(spec[key], spec.at(key), 4, f"{what} {key}")
    return spec["value"], spec.at("value"), tangents


def _build_group(h: _GroupHead, kfs: YList, times: list[float], closed: bool) -> RotationGroup:
    width = h.form.width
    rows = []
    for i, kf in enumerate(kfs):
        if h.name not in kf:
            continue
        what = f"keyframe {i} {h.name!r} ({h.form})"
        spec, at, tangents = _hermite_key(h, kf, what)
        values = _vector(spec, at, width, what)
        if h.form.kind == "quaternion" and np.linalg.norm(values) < 1e-9:
            raise PathFileError(f"{what}: a zero quaternion is no rotation", at)
        kb = h.interpolation.type == "kochanek-bartels"  # per-key t/c/b only apply to KB
        tcb = [
            float(kf[k]) if kb and k in kf else getattr(h.interpolation, k)
            for k in ("tension", "continuity", "bias")
        ]
        rows.append((times[i], values, *tcb, i, *tangents))
    if not rows:
        raise PathFileError(f"rotation {h.name!r} is never keyed", h.where)
    written = np.array([r[1] for r in rows])
    quats = quats_from_written(h.form, h.degrees, written)
    keys = RotationKeys(
        time_s=np.array([r[0] for r in rows]),
        quats=quats,
        tension=np.array([r[2] for r in rows]),
        continuity=np.array([r[3] for r in rows]),
        bias=np.array([r[4] for r in rows]),
        keyframe=np.array([r[5] for r in rows], dtype=int),
        written=written,
        **(
            {
                "velocity_in": np.array([r[6] for r in rows]),
                "velocity_out": np.array([r[7] for r in rows]),
            }
            if h.interpolation.type == "hermite"
            else {}
        ),
    )
    last_loc = kfs.item_locs[rows[-1][5]]
    if closed:
        if rows[0][5] != 0 or rows[-1][5] != len(kfs) - 1:
            raise PathFileError(
                f"closed path: rotation {h.name!r} must be keyed in the first and the last "
                "keyframe (the last one closes the loop)",
                last_loc,
            )
        if len(rows) < 3:
            raise PathFileError(f"closed path: rotation {h.name!r} needs at least 3 keys", last_loc)
    group = RotationGroup(h.name, h.form, h.degrees, h.interpolation, h.output, h.limits, keys)
    if len(rows) >= 2:
        try:  # the curve's own checks (closed loop ends on its start, ...) at load time
            key_curve(group, closed)
        except MotionPathError as exc:
            raise PathFileError(f"rotation {h.name!r}: {exc}", last_loc) from exc
    return group


def _names(m: YMap, key: str, chan: dict, what: str) -> tuple[str, str, str]:
    value = m[key]
    if not isinstance(value, YList) or len(value) != 3:
        raise PathFileError(f"{what} must be a list of 3 channel names [x, y, z]", m.at(key))
    for j, name in enumerate(value):
        if name not in chan:
            raise PathFileError(
                f"{what}: {name!r} is not a channel{suggest(name, list(chan))}",
                value.item_locs[j],
            )
    return tuple(value)


def _look_at(root: YMap, chan: dict, chan_locs: dict) -> LookAt:
    what = "`look_at`"
    m = require_map(root["look_at"], root.at("look_at"), what)
    check_keys(m, LOOK_AT_KEYS, what)
    for key in ("camera", "pan", "tilt"):
        if key not in m:
            raise PathFileError(f"{what} needs `{key}:`", m.loc)
    if ("target" in m) == ("point" in m):
        raise PathFileError(
            f"{what} needs exactly one of `target:` (3 channels) or `point:` [x, y, z]", m.loc
        )
    produced_names = [m[k] for k in ("pan", "tilt", "roll") if k in m]
    camera = _names(m, "camera", chan, "look_at camera")
    target = point = None
    if "target" in m:
        target = _names(m, "target", chan, "look_at target")
    else:
        point = tuple(_vector(m["point"], m.at("point"), 3, "look_at point"))
    for name in camera + (target or ()):
        if name in produced_names:
            raise PathFileError(f"look_at: {name!r} is both an input and produced", m.loc)
    produced = {}
    for key in ("pan", "tilt", "roll"):
        if key not in m:
            continue
        name = m[key]
        if name not in chan:
            raise PathFileError(
                f"look_at {key}: declare the produced channel {name!r} in `channels:` "
                f"(unit deg, limits), e.g. `{name}: {{unit: deg}}`",
                m.at(key),
            )
        if name in produced.values() or name in [p.name for p in produced.values()]:
            raise PathFileError(f"look_at {key}: {name!r} is produced twice", m.at(key))
        _, unit, limits, interp, wrap = chan[name]
        if canonical(unit) != "deg":
            raise PathFileError(
                f"look_at {key}: channel {name!r} must have unit deg, got {unit!r}",
                chan_locs.get(name, m.at(key)),
            )
        spec = root["channels"][name]
        if isinstance(spec, YMap):
            for bad in ("interpolation", "wrap"):
                if bad in spec:
                    raise PathFileError(
                        f"channel {name!r} is produced by look_at, so `{bad}:` does not apply",
                        spec.key_locs[bad],
                    )
        produced[key] = ProducedChannel(str(name), unit, limits if limits else Limits())
    roll_lock = 0.0
    if "roll_lock" in m:
        if "roll" not in m:
            raise PathFileError(
                "look_at roll_lock needs `roll:` (a channel name)", m.at("roll_lock")
            )
        roll_lock = number(m, "roll_lock", "look_at roll_lock (deg)")
    over = m.get("over_the_top", True)
    if not isinstance(over, bool):
        raise PathFileError(
            f"look_at over_the_top must be true or false, got {kind_of(over)}", m.at("over_the_top")
        )
    return LookAt(
        camera,
        target,
        point,
        produced["pan"],
        produced["tilt"],
        produced.get("roll"),
        roll_lock,
        over,
    )


def refuse_keyed_produced(
    root: YMap, produced, why: str = "is produced by look_at", hint: str = ""
) -> None:
    """A produced channel (look-at's, a rig's joints) keyed in a keyframe: an error at the key,
    `channel 'pan' {why} and cannot be keyed ({hint})`."""
    kfs = root.get("keyframes")
    if not isinstance(kfs, YList):
        return
    for i, kf in enumerate(kfs):
        if isinstance(kf, YMap):
            for name in produced:
                if name in kf:
                    raise PathFileError(
                        f"keyframe {i}: channel {name!r} {why} and cannot be keyed"
                        + (f" ({hint})" if hint else ""),
                        kf.key_locs[name],
                    )
