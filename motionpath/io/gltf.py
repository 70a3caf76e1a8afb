"""glTF 2.0 (.gltf, .glb) animations <-> path files, with `pygltflib` (imported lazily).

Import (`gltf_path_text`): one node's animation (translation, rotation, and its camera's yfov)
becomes a path file whose curves equal the glTF's at every time (glTF 2.0 Appendix C):

* samplers: LINEAR -> `linear` channels / `slerp` rotation (the spec's slerp takes the shorter
  way, as ours); STEP -> `step`; CUBICSPLINE -> `hermite` channels with the key's in/out
  tangents (the spec stores (in-tangent, value, out-tangent) per key, in units per second, and
  multiplies them by the segment's duration: exactly our Hermite velocities) and a `hermite`
  rotation group (component-wise Hermite, normalized: `motionpath.orientation.quat_hermite`);
* the node's world transform through its parents: static parents keep the import exact;
  through animated parents the world motion is resampled as Hermite keys with exact
  derivatives within a stated bound (`motionpath.io.gltf_world`); a non-uniform scale above a
  rotation is refused;
* axes and units: glTF is metres, right-handed, +Y up, a camera looking down its local -Z.
  ``up="z"`` (default) converts to Z up as Blender's exporter does ((x, y, z) -> (x, -z, y)),
  rotations as R -> W R W^-1 so a camera's local axes turn with the world's (our camera then
  looks along +Y with +Z up, docs/orientation.md); `units` scales lengths (m, cm, mm, in, ft).
  Every map is linear in values and tangents, so the import stays exact;
* yfov: a camera's `perspective.yfov` (rad) becomes a `vfov` channel (deg), animated through
  the KHR_animation_pointer extension (``/cameras/N/perspective/yfov``) or constant.

Accessor data are float32 by the specification. A file written by `motionpath export` also
carries each sampler's float64 input/output in the sampler's ``extras.motionpath`` (other
readers ignore it); the import uses it when it agrees with the float32 accessor to float32
rounding, so our own round trip is exact to float64 rounding (docs/interop.md).

Errors name the failing element by its JSON path (``animations[0].samplers[2]: input accessor
has 3 times but output has 8 values``) as `PathFileError`s (glTF has no useful lines).
"""

from __future__ import annotations

import base64
import math
from dataclasses import dataclass
from pathlib import Path as FsPath

import numpy as np

from motionpath.errors import InputError, PathFileError
from motionpath.io.frametable import PathText
from motionpath.io.yaml_source import read_text_file
from motionpath.orientation import quaternion as qt
from motionpath.orientation.conversions import matrix_from_quat, quat_from_matrix
from motionpath.units import unit_factor

#: Extensions we read: the only one that matters to a camera move.
SUPPORTED_EXTENSIONS = ("KHR_animation_pointer",)
YFOV_POINTER = "/cameras/{}/perspective/yfov"
#: Metres per unit.


def metres_per(units: str) -> float:
    """Metres in one `units` (a length unit of `motionpath.units`: m, cm, mm, in, ft, ...)."""
    try:
        return unit_factor(units, "m")
    except InputError as exc:
        raise InputError(f"--units must be a length unit (m, cm, mm, in, ft): {exc}") from None


#: Z-up (Blender, ours) from glTF's Y-up: (x, y, z)_gltf -> (x, -z, y).
Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
#: componentType -> (numpy dtype, divisor of a normalized integer)
COMPONENT_TYPES = {
    5126: ("<f4", None),
    5120: ("<i1", 127.0),
    5121: ("<u1", 255.0),
    5122: ("<i2", 32767.0),
    5123: ("<u2", 65535.0),
}
INTERPOLATIONS = ("LINEAR", "STEP", "CUBICSPLINE")


class GltfError(PathFileError):
    """A glTF file we cannot import, with the JSON path of the failing element."""

    def __init__(self, file: str, where: str, message: str):
        super().__init__(f"{file}: {where + ': ' if where else ''}{message}")
        self.json_path = where


@dataclass(frozen=True, eq=False)
class Track:
    """One animated property: times (K,), values (K, w), and for CUBICSPLINE the in/out
    tangents (K, w) per second; `where` is the sampler's JSON path."""

    target: str  # translation | rotation | yfov
    interpolation: str
    times: np.ndarray
    values: np.ndarray
    in_tangents: np.ndarray | None
    out_tangents: np.ndarray | None
    where: str


def _pygltflib():
    try:
        import pygltflib
    except ImportError as exc:  # pragma: no cover - a dependency of ours
        raise PathFileError("glTF needs the package pygltflib: pip install pygltflib") from exc
    return pygltflib


def load_gltf(file: str):
    """The parsed file (pygltflib.GLTF2); a .glb or a .gltf, checked for required extensions."""
    lib = _pygltflib()
    data = read_text_file(file)  # a regular file of bounded size, as every reader of ours
    try:
        if data[:4] == b"glTF":
            gltf = lib.GLTF2.load_from_bytes(data)
        else:
            gltf = lib.GLTF2.from_json(data.decode("utf-8"))
    except Exception as exc:  # pygltflib raises what json/struct/dataclasses raise
        raise GltfError(file, "", f"not a glTF 2.0 file: {type(exc).__name__}: {exc}") from exc
    version = getattr(gltf.asset, "version", None) if gltf.asset else None
    if not version or not str(version).startswith("2"):
        raise GltfError(file, "asset.version", f"is {version!r}; only glTF 2.0 is read")
    for i, ext in enumerate(gltf.extensionsRequired or []):
        if ext not in SUPPORTED_EXTENSIONS:
            raise GltfError(
                file,
                f"extensionsRequired[{i}]",
                f"unsupported extension {ext!r} (supported: {', '.join(SUPPORTED_EXTENSIONS)})",
            )
    return gltf


class _Reader:
    """Accessor data of one file, checked against the buffers' bounds."""

    def __init__(self, gltf, file: str):
        self.gltf, self.file = gltf, file
        self._buffers: dict[int, bytes] = {}

    def error(self, where: str, message: str) -> GltfError:
        return GltfError(self.file, where, message)

    def buffer(self, index: int) -> bytes:
        if index in self._buffers:
            return self._buffers[index]
        buffers = self.gltf.buffers or []
        if not 0 <= index < len(buffers):
            raise self.error(f"buffers[{index}]", "does not exist")
        buf = buffers[index]
        uri = buf.uri
        where = f"buffers[{index}]"
        if uri is None:
            data = self.gltf.binary_blob()
            if data is None:
                raise self.error(where, "has no uri and the file has no binary chunk")
        elif uri.startswith("data:"):
            head, _, payload = uri.partition(",")
            if not head.endswith(";base64"):
                raise self.error(where, "a data: uri must be base64")
            try:
                data = base64.b64decode(payload, validate=True)
            except ValueError as exc:
                raise self.error(where, f"bad base64 data: {exc}") from exc
        else:
            from urllib.parse import unquote

            target = FsPath(self.file).parent / unquote(uri)
            try:
                data = read_text_file(str(target))
            except PathFileError as exc:
                raise self.error(where, f"cannot read {uri!r}: {exc}") from exc
        if buf.byteLength is not None and len(data) < buf.byteLength:
            raise self.error(where, f"has {len(data)} bytes, byteLength says {buf.byteLength}")
        self._buffers[index] = data
        return data

    def accessor(self, index: int, where: str, normalized_ok: bool = False) -> np.ndarray:
        """Accessor `index` as float64 (count, components)."""
        accessors = self.gltf.accessors or []
        if index is None or not 0 <= index < len(accessors):
            raise self.error(where, f"accessor {index} does not exist")
        acc = accessors[index]
        aw = f"accessors[{index}]"
        if acc.sparse is not None:
            raise self.error(aw, "sparse accessors are not supported (write the full data)")
        if acc.type not in COMPONENTS:
            raise self.error(aw, f"type {acc.type!r} is not a glTF accessor type")
        if acc.componentType not in COMPONENT_TYPES:
            raise self.error(aw, f"componentType {acc.componentType} is not read in animations")
        dtype, divisor = COMPONENT_TYPES[acc.componentType]
        if divisor is not None and not (normalized_ok and acc.normalized):
            raise self.error(
                aw, "animation data must be FLOAT (or normalized integers for rotations)"
            )
        comps = COMPONENTS[acc.type]
        count = int(acc.count or 0)
        if count < 1:
            raise self.error(aw, "count must be at least 1")
        if acc.bufferView is None:
            return np.zeros((count, comps))  # the spec: all zeros
        views = self.gltf.bufferViews or []
        if not 0 <= acc.bufferView < len(views):
            raise self.error(aw, f"bufferView {acc.bufferView} does not exist")
        view = views[acc.bufferView]
        vw = f"bufferViews[{acc.bufferView}]"
        data = self.buffer(view.buffer)
        start = int(view.byteOffset or 0)
        length = int(view.byteLength or 0)
        if start + length > len(data):
            raise self.error(
                vw, f"bytes {start}..{start + length} lie beyond its buffer's {len(data)}"
            )
        item = np.dtype(dtype).itemsize * comps
        stride = int(view.byteStride or item)
        offset = int(acc.byteOffset or 0)
        need = offset + (count - 1) * stride + item
        if need > length:
            raise self.error(aw, f"needs {need} bytes of its bufferView, which has {length}")
        raw = np.frombuffer(data, dtype=np.uint8, count=need, offset=start)
        rows = np.lib.stride_tricks.as_strided(
            raw[offset:], shape=(count, item), strides=(stride, 1)
        )
        values = np.ascontiguousarray(rows).view(dtype).reshape(count, comps).astype(float)
        if divisor is not None:
            values = np.maximum(values / divisor, -1.0)
        if not np.all(np.isfinite(values)):
            raise self.error(aw, "holds a value that is not finite")
        return values


def _sampler_track(reader: _Reader, anim, a: int, s: int, target: str) -> Track:
    samplers = anim.samplers or []
    where = f"animations[{a}].samplers[{s}]"
    if not 0 <= s < len(samplers):
        raise reader.error(where, "does not exist")
    smp = samplers[s]
    kind = smp.interpolation or "LINEAR"
    if kind not in INTERPOLATIONS:
        raise reader.error(
            where, f"interpolation {kind!r} is not one of {', '.join(INTERPOLATIONS)}"
        )
    times = reader.accessor(smp.input, f"{where}.input")
    if times.shape[1] != 1:
        raise reader.error(where, "the input accessor must be SCALAR times")
    times = times[:, 0]
    out = reader.accessor(smp.output, f"{where}.output", normalized_ok=target == "rotation")
    width = {"translation": 3, "rotation": 4, "yfov": 1}[target]
    if out.shape[1] != width:
        raise reader.error(
            where, f"{target} output must have {width} components, has {out.shape[1]}"
        )
    per_key = 3 if kind == "CUBICSPLINE" else 1
    if out.shape[0] != per_key * times.size:
        raise reader.error(
            where,
            f"input accessor has {times.size} times but output has {out.shape[0]} values"
            + (
                " (CUBICSPLINE stores 3 per time: in-tangent, value, out-tangent)"
                if per_key == 3
                else ""
            ),
        )
    if times.size < 1 or not np.all(np.diff(times) > 0):
        bad = int(np.flatnonzero(~(np.diff(times) > 0))[0]) + 1 if times.size > 1 else 0
        raise reader.error(f"{where}.input", f"times must increase strictly (time {bad})")
    times, out = _float64_extras(smp, times, out)
    if kind == "CUBICSPLINE":
        a_in, values, b_out = out[0::3], out[1::3], out[2::3]
        return Track(target, kind, times, values, a_in, b_out, where)
    return Track(target, kind, times, out, None, None, where)


def _float64_extras(smp, times: np.ndarray, out: np.ndarray):
    """The float64 copy `motionpath export` leaves in extras, where it rounds to the data."""
    extras = smp.extras if isinstance(smp.extras, dict) else {}
    ours = extras.get("motionpath")
    if not isinstance(ours, dict):
        return times, out
    try:
        t64 = np.array(ours["input"], dtype=float)
        o64 = np.array(ours["output"], dtype=float).reshape(out.shape)
    except (KeyError, TypeError, ValueError):
        return times, out
    if (
        t64.shape == times.shape
        and np.array_equal(t64.astype(np.float32), times.astype(np.float32))
        and np.array_equal(o64.astype(np.float32), out.astype(np.float32))
        and np.all(np.diff(t64) > 0)
    ):
        return t64, o64
    return times, out


def _pick_animation(reader: _Reader, name: str | None) -> int:
    anims = reader.gltf.animations or []
    if not anims:
        raise reader.error("animations", "the file has no animation")
    if name is None:
        if len(anims) > 1:
            names = ", ".join(repr(a.name or f"#{i}") for i, a in enumerate(anims))
            raise reader.error(
                "animations",
                f"{len(anims)} animations ({names}): name one with --animation (or several, "
                "comma-separated, played together: a rig's and its camera's)",
            )
        return 0
    for i, a in enumerate(anims):
        if a.name == name:
            return i
    if name.isdigit() and int(name) < len(anims):
        return int(name)
    known = ", ".join(repr(a.name or f"#{i}") for i, a in enumerate(anims))
    raise reader.error("animations", f"no animation {name!r} (animations: {known})")


def _pick_animations(reader: _Reader, names: str | None) -> list[int]:
    """The animations to read: one (`_pick_animation`), or several named comma-separated,
    played together (Blender writes one animation per object's action)."""
    if names is None or "," not in names:
        return [_pick_animation(reader, names)]
    picks = [_pick_animation(reader, part.strip()) for part in names.split(",")]
    if len(set(picks)) < len(picks):
        raise reader.error("animations", f"--animation {names!r} names one animation twice")
    return picks


def _channels(reader: _Reader, picks: list[int]):
    """(animation index, animation, channel index, channel, node, property) of every channel
    of the picked animations (`_channel_target`)."""
    for a in picks:
        anim = reader.gltf.animations[a]
        for c, ch in enumerate(anim.channels or []):
            yield (a, anim, c, ch, *_channel_target(reader, ch, a, c))


def _channel_target(reader: _Reader, ch, a: int, c: int) -> tuple[int | None, str | None]:
    """(node index, translation|rotation|yfov) of a channel, or (None, None) when ignored."""
    where = f"animations[{a}].channels[{c}].target"
    tgt = ch.target
    path = getattr(tgt, "path", None)
    if path in ("translation", "rotation"):
        return tgt.node, path
    if path in ("scale", "weights"):
        return tgt.node, None  # scale moves no camera; weights are morph targets
    if path == "pointer":
        ext = (tgt.extensions or {}).get("KHR_animation_pointer") or {}
        pointer = ext.get("pointer", "")
        cameras = reader.gltf.cameras or []
        for i in range(len(cameras)):
            if pointer == YFOV_POINTER.format(i):
                return -1 - i, "yfov"  # camera i, found through its node below
        raise reader.error(where, f"animation pointer {pointer!r} is not supported (only yfov)")
    raise reader.error(where, f"path {path!r} is not a glTF animation target")


def _pick_node(reader: _Reader, picks: list[int], name: str | None) -> int:
    nodes = reader.gltf.nodes or []
    if name is not None:
        for i, n in enumerate(nodes):
            if n.name == name:
                return i
        if name.isdigit() and int(name) < len(nodes):
            return int(name)
        known = ", ".join(repr(n.name or f"#{i}") for i, n in enumerate(nodes))
        raise reader.error("nodes", f"no node {name!r} (nodes: {known})")
    animated = []
    for _a, _anim, _c, _ch, node, prop in _channels(reader, picks):
        if prop in ("translation", "rotation") and node not in animated:
            animated.append(node)
    where = f"animations[{picks[0]}]" if len(picks) == 1 else "animations"
    if not animated:
        raise reader.error(where, "animates no node's translation or rotation")
    cams = [i for i in animated if nodes[i].camera is not None]
    if not cams:  # a still camera on an animated rig moves with it
        parents = _parents(reader.gltf)

        def moved(i: int, seen: int = 0) -> bool:
            return (
                i in parents
                and seen < len(nodes)
                and (parents[i] in animated or moved(parents[i], seen + 1))
            )

        cams = [i for i, nd in enumerate(nodes) if nd.camera is not None and moved(i)]
    pick = cams if cams else animated
    if len(pick) > 1:
        names = ", ".join(repr(nodes[i].name or f"#{i}") for i in pick)
        raise reader.error(where, f"animates several nodes ({names}): name one with --node")
    return pick[0]


def _parents(gltf) -> dict[int, int]:
    out = {}
    for i, n in enumerate(gltf.nodes or []):
        for child in n.children or []:
            out[child] = i
    return out


def _local_matrix(reader: _Reader, i: int) -> np.ndarray:
    n = reader.gltf.nodes[i]
    if n.matrix is not None and list(n.matrix) != [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]:
        return np.array(n.matrix, dtype=float).reshape(4, 4).T  # column-major
    m = np.eye(4)
    q = np.array(n.rotation if n.rotation is not None else [0, 0, 0, 1], dtype=float)
    if np.linalg.norm(q) < 1e-9:
        raise reader.error(f"nodes[{i}].rotation", "is a zero quaternion")
    s = np.array(n.scale if n.scale is not None else [1, 1, 1], dtype=float)
    m[:3, :3] = matrix_from_quat((q / np.linalg.norm(q))[None])[0] * s[None, :]
    m[:3, 3] = n.translation if n.translation is not None else [0, 0, 0]
    return m


def _parent_transform(reader: _Reader, node: int, animated: set[int]):
    """(rotation (4,) quaternion, uniform scale, translation (3,)) of the parents' world
    transform; refuses animated parents and non-uniform or mirroring scales."""
    parents = _parents(reader.gltf)
    m = np.eye(4)
    i = node
    while i in parents:
        i = parents[i]
        if i in animated:
            raise reader.error(
                f"nodes[{i}]",
                f"the parent {reader.gltf.nodes[i].name or i!r} of the node is animated too; "
                "its world motion is no exact path: import the parent, or bake the child in the "
                "3-D program",
            )
        m = _local_matrix(reader, i) @ m
    lin = m[:3, :3]
    scales = np.linalg.norm(lin, axis=0)
    s = float(scales.mean())
    if s <= 0 or np.max(np.abs(scales - s)) > 1e-6 * s or np.linalg.det(lin) <= 0:
        raise reader.error(
            f"nodes[{node}]",
            "its parents scale non-uniformly (or mirror): no rotation survives that",
        )
    rot = lin / s
    return quat_from_matrix(rot[None])[0], s, m[:3, 3].copy()


def _node_static(reader: _Reader, i: int) -> tuple[np.ndarray, np.ndarray]:
    n = reader.gltf.nodes[i]
    if n.matrix is not None and list(n.matrix) != [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]:
        m = _local_matrix(reader, i)
        lin = m[:3, :3] / np.linalg.norm(m[:3, :3], axis=0)[None, :]
        return m[:3, 3].copy(), quat_from_matrix(lin[None])[0]
    t = np.array(n.translation if n.translation is not None else [0, 0, 0], dtype=float)
    q = np.array(n.rotation if n.rotation is not None else [0, 0, 0, 1], dtype=float)
    return t, q


@dataclass(frozen=True, eq=False)
class GltfMove:
    """A node's animation in the path's frame: tracks keyed by target, static values where a
    property is not animated, and what was read (for the comments)."""

    node_name: str
    animation_name: str
    tracks: dict[str, Track]
    static_position: np.ndarray
    static_quat: np.ndarray
    static_vfov_deg: float | None
    #: how the world motion was resampled through animated parents (None: exact)
    world: object = None


def read_gltf_move(
    file: str,
    node: str | None = None,
    animation: str | None = None,
    up: str = "z",
    units: str = "m",
) -> GltfMove:
    """Read one node's animation and convert it to the path's frame (module docstring)."""
    if up not in ("y", "z"):
        raise PathFileError(f"--up must be y or z, got {up!r}")
    metres_per(units)
    gltf = load_gltf(file)
    reader = _Reader(gltf, file)
    picks = _pick_animations(reader, animation)
    n = _pick_node(reader, picks, node)
    nodes = gltf.nodes
    cam = nodes[n].camera
    tracks: dict[str, Track] = {}
    animated: set[int] = set()
    parents = _parents(gltf)
    ancestors: list[int] = []  # the node's parent first, the root last
    i = n
    while i in parents:
        i = parents[i]
        if i in ancestors or i == n:
            raise reader.error(f"nodes[{i}]", "is its own ancestor (the node tree has a cycle)")
        ancestors.append(i)
    parent_tracks: dict[int, dict[str, Track]] = {i: {} for i in ancestors}
    for a, anim, c, ch, target_node, prop in _channels(reader, picks):
        if target_node is not None and target_node >= 0 and prop is not None:
            animated.add(target_node)
        if getattr(ch.target, "path", None) == "scale" and ch.target.node in parent_tracks:
            i = ch.target.node
            raise reader.error(
                f"animations[{a}].channels[{c}]",
                f"animates the scale of {nodes[i].name or i!r}, a parent of the node: an "
                "animated scale above a camera is not read (bake it in the 3-D program)",
            )
        if prop is None:
            continue
        if prop in ("translation", "rotation") and target_node in parent_tracks:
            if prop in parent_tracks[target_node]:
                raise reader.error(
                    f"animations[{a}].channels[{c}]",
                    f"animates the {prop} of {nodes[target_node].name or target_node!r}, a "
                    "parent of the node, a second time",
                )
            parent_tracks[target_node][prop] = _sampler_track(reader, anim, a, ch.sampler, prop)
            continue
        if prop == "yfov":
            if cam is None or target_node != -1 - cam:
                continue
        elif target_node != n:
            continue
        if prop in tracks:
            raise reader.error(
                f"animations[{a}].channels[{c}]", f"animates the node's {prop} twice"
            )
        tracks[prop] = _sampler_track(reader, anim, a, ch.sampler, prop)
    if not tracks and not any(parent_tracks.values()):
        where = f"animations[{picks[0]}]" if len(picks) == 1 else "animations"
        raise reader.error(where, f"does not animate node {nodes[n].name or n!r}")
    resampling = None
    if any(parent_tracks.values()):
        tracks, resampling = _compose_world(reader, n, ancestors[::-1], parent_tracks, tracks)
        pq, ps, pt = np.array([0.0, 0.0, 0.0, 1.0]), 1.0, np.zeros(3)
    else:
        pq, ps, pt = _parent_transform(reader, n, animated)
    world = Z_UP if up == "z" else np.eye(3)
    qw = quat_from_matrix(world[None])[0]
    scale = 1.0 / metres_per(units)
    lin = scale * world @ matrix_from_quat(pq[None])[0] * ps  # p_path = lin p + off
    off = scale * world @ pt
    left = qt.multiply(qw, pq)  # q_path = qw pq q qw*
    right = qt.conjugate(qw)

    def to_position(v: np.ndarray, affine: bool) -> np.ndarray:
        return v @ lin.T + (off if affine else 0.0)

    def to_quat(v: np.ndarray) -> np.ndarray:  # linear in the components: tangents too
        left_b = np.broadcast_to(left, v.shape)
        return qt.multiply(qt.multiply(left_b, v), np.broadcast_to(right, v.shape))

    converted = {}
    for prop, tr in tracks.items():
        if prop == "translation":
            f, g = (lambda v: to_position(v, True)), (lambda v: to_position(v, False))
        elif prop == "rotation":
            f = g = to_quat
        else:
            f = g = np.degrees
        converted[prop] = Track(
            prop,
            tr.interpolation,
            tr.times,
            f(tr.values),
            None if tr.in_tangents is None else g(tr.in_tangents),
            None if tr.out_tangents is None else g(tr.out_tangents),
            tr.where,
        )
    t0, q0 = _node_static(reader, n)
    vfov = None
    if cam is not None:
        cams = gltf.cameras or []
        if not 0 <= cam < len(cams):
            raise reader.error(f"nodes[{n}].camera", f"camera {cam} does not exist")
        persp = cams[cam].perspective
        if persp is not None and persp.yfov is not None:
            vfov = math.degrees(float(persp.yfov))
    return GltfMove(
        node_name=nodes[n].name or f"node {n}",
        animation_name=", ".join(gltf.animations[a].name or f"animation {a}" for a in picks),
        tracks=converted,
        static_position=to_position(t0[None], True)[0],
        static_quat=to_quat((q0 / np.linalg.norm(q0))[None])[0],
        static_vfov_deg=vfov,
        world=resampling,
    )


def _compose_world(reader: _Reader, n: int, chain: list[int], parent_tracks, tracks):
    """The node's translation and rotation tracks replaced by its world motion through its
    animated parents (`chain`: root first), resampled by `gltf_world.resample_world`."""
    from motionpath.io.gltf_world import LocalMotion, resample_world

    nodes = reader.gltf.nodes
    motions = []
    for i in [*chain, n]:
        own = tracks if i == n else parent_tracks[i]
        for tr in own.values():
            if tr.target in ("translation", "rotation") and tr.interpolation == "STEP":
                raise reader.error(
                    tr.where,
                    "a STEP sampler in a chain with an animated parent: the world jumps and "
                    "has no Hermite form (use LINEAR or CUBICSPLINE, or bake in the 3-D program)",
                )
        t0, q0 = _node_static(reader, i)
        scale = 1.0
        if i != n:  # the node's own scale moves no camera; a parent's scales its children
            lin = _local_matrix(reader, i)[:3, :3]
            scales = np.linalg.norm(lin, axis=0)
            scale = float(scales.mean())
            if (
                scale <= 0
                or np.max(np.abs(scales - scale)) > 1e-6 * scale
                or (np.linalg.det(lin) <= 0)
            ):
                raise reader.error(
                    f"nodes[{i}]",
                    "scales non-uniformly (or mirrors), above the node: no rotation survives that",
                )
        motions.append(
            LocalMotion(
                name=nodes[i].name or f"node {i}",
                translation=own.get("translation"),
                rotation=own.get("rotation"),
                static_translation=t0,
                static_rotation=q0 / np.linalg.norm(q0),
                scale=scale,
            )
        )
    times, keys, report = resample_world(motions)
    if report.position_error > report.position_bound or (
        report.angle_error_rad > report.angle_bound_rad
    ):
        raise reader.error(
            f"nodes[{n}]",
            f"its world motion through animated parents could not be resampled within the "
            f"bound ({report.describe()})",
        )
    p, dp_in, dp_out, q, dq_in, dq_out = keys
    where = f"nodes[{n}] (world)"
    out = {k: v for k, v in tracks.items() if k not in ("translation", "rotation")}
    out["translation"] = Track("translation", "CUBICSPLINE", times, p, dp_in, dp_out, where)
    out["rotation"] = Track("rotation", "CUBICSPLINE", times, q, dq_in, dq_out, where)
    return out, report


CHANNEL_FAMILY = {"LINEAR": "linear", "STEP": "step", "CUBICSPLINE": "hermite"}
ROTATION_FAMILY = {"LINEAR": "slerp", "STEP": "step", "CUBICSPLINE": "hermite"}


def gltf_path_text(
    file: str,
    node: str | None = None,
    animation: str | None = None,
    up: str = "z",
    units: str = "m",
    name: str | None = None,
    fps: float | None = None,
) -> PathText:
    """The path file of a glTF node's animation (module docstring). With `fps`, key times that
    are whole frames to float32 rounding (|t fps - n| <= 1e-6 max(1, n)) are written as
    `frame: n` with `fps:` (exactly n / fps, as the 3-D program meant); if any is not, none."""
    move = read_gltf_move(file, node, animation, up, units)
    keyed: dict[float, dict] = {}

    def key_at(t: float) -> dict:
        return keyed.setdefault(float(t), {"t": float(t)})

    channels: dict[str, dict] = {}
    pos = ("x", "y", "z")
    tr = move.tracks.get("translation")
    interp_of = {}
    for ch in pos:
        spec = {"unit": units}
        if tr is not None:
            spec["interpolation"] = {"type": CHANNEL_FAMILY[tr.interpolation]}
            interp_of[ch] = tr.interpolation
        channels[ch] = spec
    rot = move.tracks.get("rotation")
    fov = move.tracks.get("yfov")
    if move.static_vfov_deg is not None or fov is not None:
        channels["vfov"] = {"unit": "deg"}
        if fov is not None:
            channels["vfov"]["interpolation"] = {"type": CHANNEL_FAMILY[fov.interpolation]}
    for track, names in ((tr, pos), (fov, ("vfov",))):
        if track is None:
            continue
        for k, t in enumerate(track.times):
            kf = key_at(t)
            for j, ch in enumerate(names):
                kf[ch] = float(track.values[k, j])
                if track.interpolation == "CUBICSPLINE":
                    kf.setdefault("in_tangent", {})[ch] = float(track.in_tangents[k, j])
                    kf.setdefault("out_tangent", {})[ch] = float(track.out_tangents[k, j])
    if rot is not None:
        for k, t in enumerate(rot.times):
            value = [float(v) for v in rot.values[k]]
            if rot.interpolation == "CUBICSPLINE":
                key_at(t)["camera"] = {
                    "value": value,
                    "in": [float(v) for v in rot.in_tangents[k]],
                    "out": [float(v) for v in rot.out_tangents[k]],
                }
            else:
                key_at(t)["camera"] = value
    times = sorted(keyed)
    if len(times) < 2:  # a single key: hold it for one second so the path has an interval
        key_at(times[0] + 1.0)
        times = sorted(keyed)
    first = keyed[times[0]]
    if tr is None:
        first.update({ch: float(v) for ch, v in zip(pos, move.static_position, strict=True)})
    if rot is None:
        first["camera"] = [float(v) for v in move.static_quat]
    if fov is None and move.static_vfov_deg is not None:
        first["vfov"] = move.static_vfov_deg
    rotations = {
        "camera": {
            "form": "quaternion",
            "output": "pan-tilt-roll" if up == "z" else "quaternion",
            "degrees": True,
            "interpolation": {"type": ROTATION_FAMILY[rot.interpolation] if rot else "slerp"},
        }
    }
    kinds = ", ".join(f"{p} {t.interpolation}" for p, t in move.tracks.items())
    comments = [
        f"Imported from {file} by `motionpath import`: node {move.node_name!r} of animation "
        f"{move.animation_name!r} ({kinds}).",
        f"Frame: {'Z' if up == 'z' else 'Y'} up, right-handed, lengths in {units}; the camera "
        + (
            "looks along +Y, +Z up (glTF's -Z view turned with the world)."
            if up == "z"
            else "looks down -Z, +Y up (glTF's)."
        ),
        "The curves equal the glTF animation's at every time (docs/interop.md)."
        if move.world is None
        else "Resampled: the " + move.world.describe(units, 1.0 / metres_per(units)) + ".",
    ]
    fps_out = None
    if fps is not None:
        n = np.array(times) * fps
        if np.all(np.abs(n - np.round(n)) <= 1e-6 * np.maximum(1.0, np.abs(n))):
            fps_out = fps
            for t in times:
                kf = keyed[t]
                del kf["t"]
                keyed[t] = {"frame": float(np.round(t * fps)), **kf}
            comments.append(
                f"Key times are whole frames at {fps:g} fps (float32 in the file), written as "
                "frames."
            )
        else:
            comments.append(f"Key times are not whole frames at {fps:g} fps: written in seconds.")
    return PathText(
        name=name or move.node_name,
        comments=comments,
        fps=fps_out,
        channels=channels,
        groups={"position": list(pos)},
        rotations=rotations,
        keyframes=[keyed[t] for t in times],
        interpolation={"type": "linear"},
        frame={"up": up, "units": units},
        notes=None if move.world is None else [move.world.describe(units, 1 / metres_per(units))],
    )


# --- writing ------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SamplerData:
    """What to write for one animated property (in glTF's frame and units)."""

    target: str  # translation | rotation | yfov
    interpolation: str
    times: np.ndarray  # (K,)
    values: np.ndarray  # (K, w)
    in_tangents: np.ndarray | None = None  # (K, w) per second, CUBICSPLINE
    out_tangents: np.ndarray | None = None


def gltf_bytes(
    samplers: list[SamplerData],
    *,
    node_name: str,
    animation_name: str,
    static_translation: np.ndarray,
    static_rotation: np.ndarray,
    yfov_rad: float,
    binary: bool,
    generator: str = "motionpath",
) -> bytes:
    """A glTF 2.0 file (JSON with an embedded buffer, or a .glb) with one camera node and one
    animation; float64 copies of every sampler in its extras (module docstring)."""
    lib = _pygltflib()
    blob = bytearray()
    accessors, views = [], []

    def add(array: np.ndarray, kind: str, with_bounds: bool) -> int:
        data = np.ascontiguousarray(array, dtype="<f4")
        while len(blob) % 4:
            blob.append(0)
        views.append(lib.BufferView(buffer=0, byteOffset=len(blob), byteLength=data.nbytes))
        blob.extend(data.tobytes())
        flat = data.reshape(data.shape[0], -1)
        acc = lib.Accessor(
            bufferView=len(views) - 1,
            componentType=lib.FLOAT,
            count=int(data.shape[0]),
            type=kind,
        )
        if with_bounds:
            acc.min = [float(v) for v in flat.min(axis=0)]
            acc.max = [float(v) for v in flat.max(axis=0)]
        accessors.append(acc)
        return len(accessors) - 1

    anim_samplers, anim_channels = [], []
    uses_pointer = False
    for s in samplers:
        kind = {3: "VEC3", 4: "VEC4", 1: "SCALAR"}[s.values.shape[1]]
        if s.interpolation == "CUBICSPLINE":
            out = np.stack([s.in_tangents, s.values, s.out_tangents], axis=1).reshape(
                -1, s.values.shape[1]
            )
        else:
            out = s.values
        i_in = add(s.times, "SCALAR", True)
        i_out = add(out, kind, False)
        extras = {"motionpath": {"input": s.times.tolist(), "output": out.ravel().tolist()}}
        anim_samplers.append(
            lib.AnimationSampler(
                input=i_in, output=i_out, interpolation=s.interpolation, extras=extras
            )
        )
        if s.target == "yfov":
            uses_pointer = True
            target = lib.AnimationChannelTarget(
                path="pointer",
                extensions={"KHR_animation_pointer": {"pointer": YFOV_POINTER.format(0)}},
            )
        else:
            target = lib.AnimationChannelTarget(node=0, path=s.target)
        anim_channels.append(lib.AnimationChannel(sampler=len(anim_samplers) - 1, target=target))
    buffer = lib.Buffer(byteLength=len(blob))
    if not binary:
        buffer.uri = (
            "data:application/octet-stream;base64," + base64.b64encode(bytes(blob)).decode()
        )
    gltf = lib.GLTF2(
        asset=lib.Asset(version="2.0", generator=generator),
        scene=0,
        scenes=[lib.Scene(nodes=[0])],
        nodes=[
            lib.Node(
                name=node_name,
                camera=0,
                translation=[float(v) for v in static_translation],
                rotation=[float(v) for v in static_rotation],
            )
        ],
        cameras=[
            lib.Camera(
                type="perspective",
                perspective=lib.Perspective(yfov=float(yfov_rad), znear=0.01, aspectRatio=16 / 9),
            )
        ],
        buffers=[buffer],
        bufferViews=views,
        accessors=accessors,
        animations=[
            lib.Animation(name=animation_name, samplers=anim_samplers, channels=anim_channels)
        ],
    )
    if uses_pointer:
        gltf.extensionsUsed = ["KHR_animation_pointer"]
    if binary:
        gltf.set_binary_blob(bytes(blob))
        return b"".join(gltf.save_to_bytes())
    return gltf.to_json().encode("utf-8")
