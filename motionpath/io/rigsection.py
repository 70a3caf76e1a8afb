"""The `rig:` section of a path file (`space: world`) -> a `WorldRig` with its kinematics model.

    space: world
    rig:
      model: slider-head            # head | slider-head | jib | serial
      mount: {position: [0, 0, 0], pan_tilt_roll: [0, 0, 0]}   # or quat: [x, y, z, w]
      axes: [[1, 0, 0]]             # slider-head: 1 or 2 axes in the slider frame
      head: {tilt_height: 150, nodal_offset: [0, 0, 0], roll: false}
      camera: [x, y, z]             # position channels (the rig's length unit)
      point: [500, 1500, 0]         # or target: [tx, ty, tz] channels, or orientation: GROUP
      roll: camroll                 # optional (look-at form): a keyed channel in deg
      joints: {slide: slide, pan: pan, tilt: tilt}   # rig joint -> produced channel
      seed: {pan: 0}                # optional: joints the first sample's branch is nearest

Called from `motionpath.io.pathfile.path_from_data` right after the look-at and rotations are
declared (`declare`), so the joint channels are produced, never keyed. Every error is a
`PathFileError` at file:line:col; the kinematic problems along the path (unreachable, singular,
target at the camera) are found by the curve (`motionpath.curves.rig_curve`). Format:
docs/kinematics.md, "The rig: section".
"""

from __future__ import annotations

from typing import Any

import numpy as np

from motionpath.errors import InputError, PathFileError, SourceLocation
from motionpath.io.rotationfile import refuse_keyed_produced
from motionpath.io.schema import (
    check_keys,
    is_finite_number,
    kind_of,
    number,
    require_map,
    suggest,
)
from motionpath.io.yaml_source import YList, YMap
from motionpath.kinematics import UR5E_DH, Frame, Jib, PanTiltHead, SerialChain, SliderHead
from motionpath.model.limits import Limits
from motionpath.model.rotation import ProducedChannel
from motionpath.model.world import RIG_MODELS, WorldRig
from motionpath.units import canonical

SPACES = ("joints", "world")
COMMON_KEYS = (
    "model", "camera", "target", "point", "roll", "orientation", "joints", "seed",
    "min_distance",
)  # fmt: skip
HEAD_KEYS = ("mount", "tilt_height", "nodal_offset", "roll", "over_the_top", "singular_margin")
MODEL_KEYS = {
    "head": (
        "mount",
        "tilt_height",
        "nodal_offset",
        "roll_axis",
        "over_the_top",
        "singular_margin",
    ),
    "slider-head": ("mount", "axes", "head"),
    "jib": ("mount", "pivot", "arm_length", "telescopic", "level", "head"),
    "serial": ("mount", "tool", "dh", "prismatic", "singular_margin", "stride"),
}
FRAME_KEYS = ("position", "pan_tilt_roll", "quat")


def declare(root: YMap, channels: list[tuple], rotation_names: tuple[str, ...]) -> WorldRig | None:
    """The `rig:` section (with `space: world`) validated against the parsed `channels` (name,
    unit, limits, interpolation, wrap) and the rotation group names; None without one."""
    space = root.get("space", "joints")
    if "space" in root and space not in SPACES:
        raise PathFileError(
            f"space must be one of {', '.join(SPACES)}, got {kind_of(space)}", root.at("space")
        )
    if "rig" not in root:
        if space == "world":
            raise PathFileError(
                "space: world needs a `rig:` section (the model that plays the camera move; "
                "docs/kinematics.md)",
                root.at("space"),
            )
        return None
    if space != "world":
        raise PathFileError(
            "a `rig:` section plays a camera move in world space: add `space: world`",
            root.key_locs["rig"],
        )
    if "look_at" in root:
        raise PathFileError(
            "`look_at:` and `rig:` both produce the camera's joints; in world space give the "
            "target under `rig:` (target: or point:)",
            root.key_locs["look_at"],
        )
    m = require_map(root["rig"], root.at("rig"), "`rig`")
    if "model" not in m:
        raise PathFileError(f"`rig` needs `model:` (one of {', '.join(RIG_MODELS)})", m.loc)
    model = m["model"]
    if model not in RIG_MODELS:
        raise PathFileError(
            f"unknown rig model {model!r}{suggest(model, RIG_MODELS)}", m.at("model")
        )
    check_keys(m, COMMON_KEYS + MODEL_KEYS[model], f"`rig` (model {model})")
    chan = {c[0]: c for c in channels}
    if "camera" not in m:
        raise PathFileError(
            "`rig` needs `camera:` [x, y, z] (the camera's position channels)", m.loc
        )
    camera = _names(m, "camera", chan, "rig camera")
    chan_map = root["channels"]  # a mapping: the camera's channels are in it
    length = _length_unit(m, camera, chan, chan_map)
    given = [k for k in ("target", "point", "orientation") if k in m]
    if len(given) != 1:
        raise PathFileError(
            "`rig` needs exactly one of `target:` (3 channels), `point:` [x, y, z] or "
            f"`orientation:` (a rotation group){'; got ' + ', '.join(given) if given else ''}",
            m.at(given[1]) if len(given) > 1 else m.loc,
        )
    target = point = orientation = roll = None
    if "target" in m:
        target = _names(m, "target", chan, "rig target")
    elif "point" in m:
        point = tuple(float(x) for x in _vector(m["point"], m.at("point"), 3, "rig point"))
    else:
        orientation = m["orientation"]
        if orientation not in rotation_names:
            known = list(rotation_names) or ["(no `rotations:` in the file)"]
            raise PathFileError(
                f"rig orientation: {orientation!r} is not a rotation group"
                f"{suggest(orientation, known)}",
                m.at("orientation"),
            )
    if "roll" in m:
        if orientation is not None:
            raise PathFileError(
                "rig roll: with `orientation:` the rotation group gives the roll", m.at("roll")
            )
        roll = m["roll"]
        if roll not in chan:
            raise PathFileError(
                f"rig roll: {roll!r} is not a channel{suggest(roll, list(chan))}", m.at("roll")
            )
        if canonical(chan[roll][1]) != "deg":
            raise PathFileError(
                f"rig roll: channel {roll!r} must have unit deg, got {chan[roll][1]!r}",
                m.at("roll"),
            )
    min_distance = (
        number(m, "min_distance", "rig min_distance", positive=True) if "min_distance" in m else 1.0
    )
    rig = _model(model, m)
    joints = _joints(
        m, rig, chan, chan_map, length, camera + (target or ()) + ((roll,) if roll else ())
    )
    seed = _seed(m, rig)
    if roll is not None and not _has_roll(rig):
        raise PathFileError(
            f"rig roll: the {rig.kind} has no roll axis, so it cannot roll the camera "
            "(give the head `roll: true`)",
            m.at("roll"),
        )
    spec = WorldRig(
        model, rig, camera, length, joints, target, point, roll, orientation, seed, min_distance
    )
    refuse_keyed_produced(
        root, [p.name for p in spec.produced],
        "is a joint produced by the rig", "key the camera in world space",
    )  # fmt: skip
    return spec


def _has_roll(rig) -> bool:
    head = getattr(rig, "head", rig)
    return bool(getattr(head, "roll", True))


def _vector(value: Any, where: SourceLocation, width: int, what: str) -> np.ndarray:
    if not isinstance(value, YList) or len(value) != width:
        got = f"{len(value)} values" if isinstance(value, YList) else kind_of(value)
        raise PathFileError(f"{what} must be a list of {width} numbers, got {got}", where)
    for j, v in enumerate(value):
        if not is_finite_number(v):
            raise PathFileError(
                f"{what}: item {j + 1} must be a finite number, got {kind_of(v)}",
                value.item_locs[j],
            )
    return np.array(value, dtype=float)


def _names(m: YMap, key: str, chan: dict, what: str) -> tuple[str, str, str]:
    value = m[key]
    if not isinstance(value, YList) or len(value) != 3:
        raise PathFileError(f"{what} must be a list of 3 channel names [x, y, z]", m.at(key))
    for j, name in enumerate(value):
        if name not in chan:
            raise PathFileError(
                f"{what}: {name!r} is not a channel{suggest(name, list(chan))}", value.item_locs[j]
            )
    return tuple(value)


def _length_unit(m: YMap, camera: tuple, chan: dict, chan_map: YMap) -> str:
    units = [canonical(chan[n][1]) for n in camera]
    for n, u in zip(camera, units, strict=True):
        if u != units[0]:
            raise PathFileError(
                f"rig camera: channel {n!r} is in {u!r} but {camera[0]!r} in {units[0]!r}; "
                "the camera's position channels share one length unit (the rig's)",
                chan_map.key_locs.get(n, m.at("camera")),
            )
    try:
        from motionpath.units import unit_factor

        unit_factor(units[0], "mm")
    except InputError:
        raise PathFileError(
            f"rig camera: the position channels must be in a length unit, got {units[0]!r}",
            m.at("camera"),
        ) from None
    return units[0]


def _frame(m: YMap, key: str, what: str) -> Frame:
    if key not in m:
        return Frame()
    f = require_map(m[key], m.at(key), what)
    check_keys(f, FRAME_KEYS, what)
    if "pan_tilt_roll" in f and "quat" in f:
        raise PathFileError(f"{what}: give `pan_tilt_roll:` or `quat:`, not both", f.at("quat"))
    p = (
        _vector(f["position"], f.at("position"), 3, f"{what} position")
        if "position" in f
        else [0, 0, 0]
    )
    try:
        if "quat" in f:
            q = _vector(f["quat"], f.at("quat"), 4, f"{what} quat")
            return Frame(tuple(p), tuple(q))
        ptr = (
            _vector(f["pan_tilt_roll"], f.at("pan_tilt_roll"), 3, f"{what} pan_tilt_roll")
            if "pan_tilt_roll" in f
            else (0, 0, 0)
        )
        return Frame.from_pan_tilt_roll(tuple(p), tuple(ptr))
    except InputError as exc:
        raise PathFileError(f"{what}: {exc}", f.loc) from None


def _flag(m: YMap, key: str, what: str, default: bool) -> bool:
    value = m.get(key, default)
    if not isinstance(value, bool):
        raise PathFileError(f"{what} {key} must be true or false, got {kind_of(value)}", m.at(key))
    return value


def _head(m: YMap, what: str, roll_key: str = "roll") -> PanTiltHead:
    margin = (
        number(m, "singular_margin", f"{what} singular_margin (deg)", lo=0)
        if "singular_margin" in m
        else 1.0
    )
    n = (
        _vector(m["nodal_offset"], m.at("nodal_offset"), 3, f"{what} nodal_offset")
        if "nodal_offset" in m
        else (0, 0, 0)
    )
    try:
        return PanTiltHead(
            mount=_frame(m, "mount", f"{what} mount"),
            tilt_height=number(m, "tilt_height", f"{what} tilt_height")
            if "tilt_height" in m
            else 0.0,
            nodal_offset=tuple(n),
            roll=_flag(m, roll_key, what, False),
            over_the_top=_flag(m, "over_the_top", what, True),
            singular_margin_deg=margin,
        )
    except InputError as exc:
        raise PathFileError(f"{what}: {exc}", m.loc) from None


def _model(model: str, m: YMap):
    """The kinematics model of a `rig:` mapping, each number at its node."""
    if model == "head":
        return _head(m, "rig", "roll_axis")
    if model in ("slider-head", "jib"):
        if "head" not in m:
            raise PathFileError(
                f"a {model} rig needs `head:` (tilt_height, nodal_offset, roll)", m.loc
            )
        hm = require_map(m["head"], m.at("head"), "rig head")
        check_keys(hm, HEAD_KEYS, "rig head")
        head = _head(hm, "rig head")
    try:
        if model == "slider-head":
            axes = m.get("axes")
            if axes is None:
                rows = ((1.0, 0.0, 0.0),)
            else:
                if not isinstance(axes, YList) or len(axes) not in (1, 2):
                    raise PathFileError(
                        "rig axes must be a list of 1 or 2 vectors [x, y, z]", m.at("axes")
                    )
                rows = tuple(
                    tuple(_vector(a, axes.item_locs[i], 3, f"rig axes item {i + 1}"))
                    for i, a in enumerate(axes)
                )
            return SliderHead(head=head, mount=_frame(m, "mount", "rig mount"), axes=rows)
        if model == "jib":
            return Jib(
                head=head,
                mount=_frame(m, "mount", "rig mount"),
                pivot=tuple(_vector(m["pivot"], m.at("pivot"), 3, "rig pivot"))
                if "pivot" in m
                else (0.0, 0.0, 0.0),
                arm_length=number(m, "arm_length", "rig arm_length", positive=True)
                if "arm_length" in m
                else 1000.0,
                telescopic=_flag(m, "telescopic", "rig", False),
                level=_flag(m, "level", "rig", True),
            )
        dh = m.get("dh", "ur5e")
        if dh == "ur5e":
            table = UR5E_DH
        elif isinstance(dh, YList) and dh:
            table = tuple(
                tuple(
                    _vector(
                        r,
                        dh.item_locs[i],
                        4,
                        f"rig dh row {i + 1} [d, theta_offset_deg, a, alpha_deg]",
                    )
                )
                for i, r in enumerate(dh)
            )
        else:
            raise PathFileError(
                "rig dh must be `ur5e` or a list of rows [d, theta_offset_deg, a, alpha_deg]",
                m.at("dh"),
            )
        prismatic = ()
        if "prismatic" in m:
            pr = m["prismatic"]
            if not isinstance(pr, YList) or not all(isinstance(x, bool) for x in pr):
                raise PathFileError(
                    "rig prismatic must be a list of true/false, one per joint", m.at("prismatic")
                )
            prismatic = tuple(pr)
        return SerialChain(
            dh=table,
            prismatic=prismatic,
            mount=_frame(m, "mount", "rig mount"),
            tool=_frame(m, "tool", "rig tool"),
            singular_margin_deg=number(m, "singular_margin", "rig singular_margin (deg)", lo=0)
            if "singular_margin" in m
            else 1.0,
            stride=int(number(m, "stride", "rig stride", lo=1, hi=10_000)) if "stride" in m else 16,
        )
    except InputError as exc:
        raise PathFileError(f"rig: {exc}", m.loc) from None


def _joints(m: YMap, rig, chan: dict, chan_map: YMap, length: str, inputs: tuple) -> tuple:
    names = rig.joint_names
    example = ", ".join(f"{n}: {n}" for n in names)
    if "joints" not in m:
        raise PathFileError(
            f"`rig` needs `joints:` mapping each joint of the {rig.kind} to a channel: "
            f"{{{example}}}",
            m.loc,
        )
    jm = require_map(m["joints"], m.at("joints"), "rig joints")
    for key in jm:
        if key not in names:
            raise PathFileError(
                f"rig joints: the {rig.kind} has no joint {key!r}{suggest(key, names)}",
                jm.key_locs[key],
            )
    missing = [n for n in names if n not in jm]
    if missing:
        raise PathFileError(
            f"rig joints: joint {missing[0]!r} of the {rig.kind} is not mapped to a channel "
            f"(joints: {', '.join(names)}; e.g. {{{example}}})",
            jm.loc,
        )
    out, seen = [], {}
    for name, angular in zip(names, rig.angular, strict=True):
        ch = jm[name]
        where = jm.at(name)
        if ch not in chan:
            unit = "deg" if angular else length
            raise PathFileError(
                f"rig joints {name}: declare the produced channel {ch!r} in `channels:` "
                f"(unit {unit}, limits), e.g. `{ch}: {{unit: {unit}}}`",
                where,
            )
        if ch in seen:
            raise PathFileError(
                f"rig joints {name}: channel {ch!r} is already joint {seen[ch]!r}", where
            )
        if ch in inputs:
            raise PathFileError(
                f"rig joints {name}: {ch!r} is both a camera input and produced", where
            )
        seen[ch] = name
        _, unit, limits, _, _ = chan[ch]
        want = "deg" if angular else length
        if canonical(unit) != want:
            raise PathFileError(
                f"rig joints {name}: channel {ch!r} must have unit {want} "
                f"({'an angle' if angular else 'the camera channels length unit'}), got {unit!r}",
                chan_map.key_locs.get(ch, where),
            )
        spec = chan_map.get(ch)
        if isinstance(spec, YMap):
            for bad in ("interpolation", "wrap"):
                if bad in spec:
                    raise PathFileError(
                        f"channel {ch!r} is produced by the rig, so `{bad}:` does not apply",
                        spec.key_locs[bad],
                    )
        out.append(ProducedChannel(str(ch), unit, limits if limits else Limits()))
    return tuple(out)


def _seed(m: YMap, rig) -> tuple[float, ...] | None:
    if "seed" not in m:
        return None
    sm = require_map(m["seed"], m.at("seed"), "rig seed")
    names = rig.joint_names
    for key in sm:
        if key not in names:
            raise PathFileError(
                f"rig seed: the {rig.kind} has no joint {key!r}{suggest(key, names)}",
                sm.key_locs[key],
            )
    return tuple(number(sm, n, f"rig seed {n}") if n in sm else 0.0 for n in names)
