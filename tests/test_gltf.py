"""glTF 2.0 import and export (motionpath.io.gltf, motionpath.interop.gltf_export).

The reference is the glTF 2.0 specification, Appendix C, written here independently: a small
reader of the JSON and its buffers (no pygltflib) and the spec's STEP, LINEAR (lerp; slerp with
the sign of the dot product) and CUBICSPLINE formulas, clamped outside the keys. Fixtures are
written with pygltflib in the tests; configs/blender-camera.gltf is Blender's own exporter's
(tests/data/make_blender_fixture.py), with Blender's evaluation of the camera beside it.
"""

from __future__ import annotations

import base64
import json
from pathlib import Path

import numpy as np
import pytest

from motionpath.interop.tables import FrameSampler
from motionpath.io.pathfile import load_path
from tests.helpers import CONFIGS, REPO, main_cli

DATA = REPO / "tests" / "data"
W = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # Z up from glTF's Y up (Blender's)


def ok(*args):
    status, out, err = main_cli(*args)
    assert status == 0, err
    return err


def fails(*args):
    status, out, err = main_cli(*args)
    assert status == 2, (status, err)
    assert "Traceback" not in err
    return err


# --- the specification, independently -------------------------------------------------------


def spec_accessor(doc: dict, base: Path, index: int) -> np.ndarray:
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    uri = doc["buffers"][view["buffer"]]["uri"]
    raw = (
        base64.b64decode(uri.split(",", 1)[1])
        if uri.startswith("data:")
        else (base / uri).read_bytes()
    )
    n = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc["type"]]
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    stride = view.get("byteStride", 4 * n)
    rows = [
        np.frombuffer(raw, "<f4", n, start + i * stride).astype(float) for i in range(acc["count"])
    ]
    return np.array(rows)


def spec_slerp(a, b, t):
    """glTF 2.0 Appendix C: a = arccos(|dot|), s = sign(dot); the shorter way. The spec's keys
    are unit quaternions; float32 storage leaves them ~1e-7 off, so they are normalized first
    (as the path file does with a `quaternion` key)."""
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    d = float(np.dot(a, b))
    s = 1.0 if d >= 0 else -1.0
    ang = np.arccos(min(1.0, abs(d)))
    if ang < 1e-12:
        return a
    return np.sin(ang * (1 - t)) / np.sin(ang) * a + s * np.sin(ang * t) / np.sin(ang) * b


def spec_sample(doc, base, anim: int, sampler: int, time: float, rotation: bool) -> np.ndarray:
    smp = doc["animations"][anim]["samplers"][sampler]
    t = spec_accessor(doc, base, smp["input"])[:, 0]
    out = spec_accessor(doc, base, smp["output"])
    kind = smp.get("interpolation", "LINEAR")
    if kind == "CUBICSPLINE":
        a, v, b = out[0::3], out[1::3], out[2::3]
    else:
        v = out
    if time <= t[0]:
        res = v[0]
    elif time >= t[-1]:
        res = v[-1]
    else:
        k = int(np.searchsorted(t, time, side="right") - 1)
        td = t[k + 1] - t[k]
        u = (time - t[k]) / td
        if kind == "STEP":
            res = v[k]
        elif kind == "LINEAR":
            res = spec_slerp(v[k], v[k + 1], u) if rotation else (1 - u) * v[k] + u * v[k + 1]
        else:
            res = (
                (2 * u**3 - 3 * u**2 + 1) * v[k]
                + td * (u**3 - 2 * u**2 + u) * b[k]
                + (-2 * u**3 + 3 * u**2) * v[k + 1]
                + td * (u**3 - u**2) * a[k + 1]
            )
    return res / np.linalg.norm(res) if rotation else res


def rotation_angle(qa, qb):
    """The angle (rad) of the rotation between unit quaternions (N, 4), accurate near 0."""
    qa = qa / np.linalg.norm(qa, axis=1, keepdims=True)
    qb = qb / np.linalg.norm(qb, axis=1, keepdims=True)
    sign = np.where(np.sum(qa * qb, 1) < 0, -1.0, 1.0)[:, None]
    chord = np.linalg.norm(qa - sign * qb, axis=1)
    return 4 * np.arcsin(np.clip(chord / 2, 0, 1))


def quat_matrix(q):
    x, y, z, w = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


# --- fixtures written with pygltflib ----------------------------------------------------------


def write_gltf(
    file: Path,
    tracks: dict,
    *,
    parent: dict | None = None,
    extra: dict | None = None,
    camera: bool = True,
) -> Path:
    """tracks: path -> (interpolation, times, output rows). One node 'cam' (a camera), under
    a parent node when `parent` gives its TRS; `extra` patches the JSON."""
    blob, views, accs = bytearray(), [], []

    def add(arr, kind):
        arr = np.ascontiguousarray(arr, "<f4")
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": arr.nbytes})
        blob.extend(arr.tobytes())
        acc = {"bufferView": len(views) - 1, "componentType": 5126, "count": len(arr), "type": kind}
        if kind == "SCALAR":
            acc.update(min=[float(arr.min())], max=[float(arr.max())])
        accs.append(acc)
        return len(accs) - 1

    samplers, channels = [], []
    for path, (kind, times, out) in tracks.items():
        typ = "VEC4" if path == "rotation" else "VEC3"
        samplers.append(
            {"input": add(times, "SCALAR"), "output": add(out, typ), "interpolation": kind}
        )
        channels.append({"sampler": len(samplers) - 1, "target": {"node": 0, "path": path}})
    nodes = [{"name": "cam", **({"camera": 0} if camera else {})}]
    scene_nodes = [0]
    if parent is not None:
        nodes.append({"name": "rig", "children": [0], **parent})
        scene_nodes = [1]
    doc = {
        "asset": {"version": "2.0", "generator": "tests/test_gltf.py"},
        "scene": 0,
        "scenes": [{"nodes": scene_nodes}],
        "nodes": nodes,
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.7, "znear": 0.1}}],
        "buffers": [
            {
                "byteLength": len(blob),
                "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode(),
            }
        ],
        "bufferViews": views,
        "accessors": accs,
        "animations": [{"name": "move", "samplers": samplers, "channels": channels}],
    }
    for key, value in (extra or {}).items():
        doc[key] = value
    file.write_text(json.dumps(doc))
    return file


RNG = np.random.default_rng(17)
TIMES = np.array([0.0, 0.4, 1.1, 1.5, 2.75])


def random_quats(n):
    q = RNG.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[1::2] *= -1  # signs as a file may have them
    return q


def tracks(kind: str):
    n = TIMES.size
    per = 3 if kind == "CUBICSPLINE" else 1
    pos = RNG.normal(size=(n * per, 3))
    if kind == "CUBICSPLINE":
        q = random_quats(n)
        # keep consecutive keys in the same hemisphere so the Hermite stays away from zero
        q *= np.sign(np.cumprod(np.r_[1, np.sign(np.sum(q[1:] * q[:-1], axis=1))]))[:, None]
        rot = np.stack([0.3 * RNG.normal(size=(n, 4)), q, 0.3 * RNG.normal(size=(n, 4))], 1)
        rot = rot.reshape(-1, 4)
    else:
        rot = random_quats(n)
    return {"translation": (kind, TIMES, pos), "rotation": (kind, TIMES, rot)}


def imported(tmp_path, src, *args):
    out = tmp_path / "imported.yaml"
    ok("import", src, *args, "-o", out)
    ok("check", out)
    return load_path(out)


def probe_times():
    inside = np.sort(RNG.uniform(-0.2, 3.0, 400))
    return np.clip(np.r_[TIMES, inside], 0.0, TIMES[-1])


def check_against_spec(path, doc, base, up_z=True, parent_m=None, scale=1.0):
    sampler = FrameSampler(path)
    lo, hi = sampler.interval
    t = probe_times()
    t = t[(t >= lo) & (t <= hi)]
    got_p = sampler.channels(t)[:, [path.index_of(n) for n in ("x", "y", "z")]]
    got_q = sampler.quats("camera", t)
    world = W if up_z else np.eye(3)
    pm = np.eye(4) if parent_m is None else parent_m
    for i, time in enumerate(t):
        p = spec_sample(doc, base, 0, 0, time, False)
        q = spec_sample(doc, base, 0, 1, time, True)
        want_p = scale * world @ (pm[:3, :3] @ p + pm[:3, 3])
        rp = pm[:3, :3] / np.linalg.norm(pm[:3, :3], axis=0)
        want_r = world @ rp @ quat_matrix(q) @ world.T
        np.testing.assert_allclose(got_p[i], want_p, rtol=0, atol=1e-12 * max(1, scale))
        np.testing.assert_allclose(quat_matrix(got_q[i]), want_r, rtol=0, atol=1e-12)


@pytest.mark.parametrize("kind", ["STEP", "LINEAR", "CUBICSPLINE"])
@pytest.mark.parametrize("up", ["z", "y"])
def test_each_sampler_type_matches_the_spec(tmp_path, kind, up):
    src = write_gltf(tmp_path / "m.gltf", tracks(kind))
    path = imported(tmp_path, src, "--up", up)
    family = {"STEP": "step", "LINEAR": "linear", "CUBICSPLINE": "hermite"}[kind]
    assert path.channel("x").interpolation.type == family
    rot = {"STEP": "step", "LINEAR": "slerp", "CUBICSPLINE": "hermite"}[kind]
    assert path.rotations[0].interpolation.type == rot
    check_against_spec(path, json.loads(src.read_text()), tmp_path, up_z=up == "z")


def test_units_scale_lengths_and_tangents(tmp_path):
    src = write_gltf(tmp_path / "m.gltf", tracks("CUBICSPLINE"))
    path = imported(tmp_path, src, "--units", "mm")
    assert path.channel("x").unit == "mm"
    check_against_spec(path, json.loads(src.read_text()), tmp_path, scale=1000.0)


def test_a_parented_node_moves_in_world_coordinates(tmp_path):
    angle = 0.7
    parent = {
        "translation": [1.0, 2.0, -0.5],
        "rotation": [0.0, np.sin(angle / 2), 0.0, np.cos(angle / 2)],
        "scale": [2.0, 2.0, 2.0],
    }
    src = write_gltf(tmp_path / "p.gltf", tracks("CUBICSPLINE"), parent=parent)
    path = imported(tmp_path, src)
    m = np.eye(4)
    m[:3, :3] = quat_matrix(np.array(parent["rotation"])) * 2.0
    m[:3, 3] = parent["translation"]
    check_against_spec(path, json.loads(src.read_text()), tmp_path, parent_m=m)


def test_camera_yfov_becomes_vfov(tmp_path):
    src = write_gltf(tmp_path / "m.gltf", tracks("LINEAR"))
    path = imported(tmp_path, src)
    assert path.channel("vfov").unit == "deg"
    assert path.channel("vfov").keys.values[0] == pytest.approx(np.degrees(0.7), abs=1e-12)  # JSON


def test_blender_fixture_matches_blenders_own_evaluation(tmp_path):
    """Blender's exporter (an independent writer) and Blender's evaluation of the camera."""
    ref = json.loads((DATA / "blender-camera.json").read_text())
    path = imported(tmp_path, CONFIGS / "blender-camera.gltf")
    sampler = FrameSampler(path)
    frames = np.array([f["frame"] for f in ref["frames"]], dtype=float)
    t = np.clip(frames / ref["fps"], *sampler.interval)  # the file's times are float32
    pos = sampler.channels(t)[:, [path.index_of(n) for n in ("x", "y", "z")]]
    np.testing.assert_allclose(pos, [f["location"] for f in ref["frames"]], atol=2e-6)
    q = sampler.quats("camera", t)
    for got, f in zip(q, ref["frames"], strict=True):
        blender = quat_matrix(np.array(f["quat_xyzw"]))  # Blender's camera looks down -Z
        ours_view = quat_matrix(got) @ [0, 1, 0]  # ours (Z up) looks along +Y
        ours_up = quat_matrix(got) @ [0, 0, 1]
        np.testing.assert_allclose(ours_view, blender @ [0, 0, -1], atol=2e-6)
        np.testing.assert_allclose(ours_up, blender @ [0, 1, 0], atol=2e-6)
    assert path.channel("vfov").keys.values[0] == pytest.approx(
        ref["frames"][0]["vfov_deg"], abs=1e-5
    )


# --- export and round trips ---------------------------------------------------------------------

HERMITE_ROT = """\
name: hermite rotation
channels:
  x: {unit: m, interpolation: {type: catmull-rom}}
  y: {unit: m, interpolation: {type: linear}}
  z: {unit: m}
  vfov: {unit: deg, interpolation: {type: natural}}
rotations:
  cam: {form: quaternion, output: quaternion, interpolation: {type: hermite}}
keyframes:
  - {t: 0, x: 0, y: 0, z: 1, vfov: 40, cam: {value: [0, 0, 0, 1], out: [0.1, 0, 0.5, 0]}}
  - {t: 0.7, x: 1, y: 2, z: 1.5, vfov: 35,
     cam: {value: [0.1, 0, 0.38, 0.92], in: [0, 0.2, 0.2, -0.1], out: [0, 0.1, 0.3, -0.1]}}
  - {t: 2, x: 3, y: 1, z: 1.2, vfov: 30, cam: [0.05, 0.1, 0.7, 0.7]}
"""
SLERP_ROT = (
    HERMITE_ROT.replace("type: hermite", "type: slerp")
    .replace("cam: {value: [0, 0, 0, 1], out: [0.1, 0, 0.5, 0]}", "cam: [0, 0, 0, 1]")
    .replace(
        "cam: {value: [0.1, 0, 0.38, 0.92], in: [0, 0.2, 0.2, -0.1], out: [0, 0.1, 0.3, -0.1]}",
        "cam: [0.1, 0, 0.38, 0.92]",
    )
)


def round_trip_error(
    tmp_path, src: Path, fmt: str = "gltf", *export_args
) -> tuple[float, float, str]:
    """(max relative position/vfov error, max rotation angle error rad, export summary)."""
    out = tmp_path / f"rt.{fmt}"
    err = ok("export", src, "-o", out, *export_args)
    back = tmp_path / "rt.yaml"
    ok("import", out, "-o", back)
    ok("check", back)
    a, b = FrameSampler(load_path(src)), FrameSampler(load_path(back))
    lo, hi = a.interval
    assert b.interval == pytest.approx((lo, hi), abs=1e-12)
    t = np.r_[np.linspace(lo, hi, 2001), RNG.uniform(lo, hi, 500)]
    pa, pb = load_path(src), load_path(back)
    names = [n for n in ("x", "y", "z", "vfov") if n in pa.channel_names]
    va = a.channels(t)[:, [pa.index_of(n) for n in names]]
    vb = b.channels(t)[:, [pb.index_of(n) for n in names]]
    rel = float(np.max(np.abs(va - vb) / np.maximum(np.max(np.abs(va), axis=0), 1e-300)))
    angle = 0.0
    if pa.rotations:
        qa, qb = a.quats(pa.rotations[0].name, t), b.quats("camera", t)
        angle = float(np.max(rotation_angle(qa, qb)))
    return rel, angle, err


@pytest.mark.parametrize("text", [HERMITE_ROT, SLERP_ROT], ids=["hermite", "slerp"])
@pytest.mark.parametrize("fmt", ["gltf", "glb"])
def test_exact_round_trip(tmp_path, text, fmt):
    src = tmp_path / "src.yaml"
    src.write_text(text)
    rel, angle, summary = round_trip_error(tmp_path, src, fmt)
    assert "resampled" not in summary, summary
    assert rel < 1e-9 and angle < 1e-9, (rel, angle)


@pytest.mark.parametrize(
    "config", ["crane-hermite.yaml", "ur-tool-quaternion.yaml", "virtual-camera.yaml"]
)
def test_round_trip_of_the_examples(tmp_path, config):
    """The examples' translation is exact; squad / Catmull-Rom rotations are resampled
    (CUBICSPLINE with exact derivatives at 100 Hz) and then round-trip exactly."""
    src = CONFIGS / config
    rel, angle, summary = round_trip_error(tmp_path, src)
    assert "translation CUBICSPLINE, exact" in summary
    assert rel < 1e-9, rel
    assert angle < 1e-9, (angle, summary)


def test_float32_alone_is_float32_exact(tmp_path):
    """Without our float64 extras (as another program would write it) the glTF's float32 is
    what comes back: relative error ~1e-7, which is why the extras are there."""
    src = tmp_path / "src.yaml"
    src.write_text(HERMITE_ROT)
    out = tmp_path / "a.gltf"
    ok("export", src, "-o", out)
    doc = json.loads(out.read_text())
    for anim in doc["animations"]:
        for s in anim["samplers"]:
            s.pop("extras", None)
    stripped = tmp_path / "stripped.gltf"
    stripped.write_text(json.dumps(doc))
    back = tmp_path / "b.yaml"
    ok("import", stripped, "-o", back)
    a, b = FrameSampler(load_path(src)), FrameSampler(load_path(back))
    t = np.linspace(0, 2, 1001)
    pa = a.channels(t)[:, :3]
    pb = b.channels(t)[:, [load_path(back).index_of(n) for n in "xyz"]]
    rel = np.max(np.abs(pa - pb)) / np.max(np.abs(pa))
    assert 1e-10 < rel < 1e-6


def test_exported_file_matches_the_spec_formulas(tmp_path):
    """Our writer, read by the independent spec reader, reproduces the path (float32)."""
    src = tmp_path / "src.yaml"
    src.write_text(HERMITE_ROT)
    out = tmp_path / "a.gltf"
    ok("export", src, "--up", "y", "-o", out)
    doc = json.loads(out.read_text())
    a = FrameSampler(load_path(src))
    for time in np.linspace(0, 2, 101):
        p = spec_sample(doc, tmp_path, 0, 0, time, False)
        q = spec_sample(doc, tmp_path, 0, 1, time, True)
        np.testing.assert_allclose(p, a.channels([time])[0, :3], atol=3e-6)
        np.testing.assert_allclose(
            quat_matrix(q), quat_matrix(a.quats("cam", [time])[0]), atol=3e-6
        )
    assert doc["extensionsUsed"] == ["KHR_animation_pointer"]


def test_export_refuses_euler_channels_and_says_what_it_resampled(tmp_path):
    chan_yaml = tmp_path / "c.yaml"
    (tmp_path / "c.chan").write_text("1 0 0 0 0 0 0\n2 1 0 0 5 0 0\n")
    ok("import", tmp_path / "c.chan", "--fps", 24, "-o", chan_yaml)
    assert "rotation group" in fails("export", chan_yaml, "-o", tmp_path / "c.gltf")
    assert not (tmp_path / "c.gltf").exists()


# --- errors -------------------------------------------------------------------------------------


def base_doc(tmp_path):
    src = write_gltf(tmp_path / "ok.gltf", tracks("LINEAR"))
    return json.loads(src.read_text())


def mutate(tmp_path, change) -> Path:
    doc = base_doc(tmp_path)
    change(doc)
    bad = tmp_path / "bad.gltf"
    bad.write_text(json.dumps(doc))
    return bad


def _sparse(d):
    d["accessors"][1]["sparse"] = {
        "count": 1,
        "indices": {"bufferView": 0, "componentType": 5125},
        "values": {"bufferView": 1},
    }


def _count(d):
    d["accessors"][0]["count"] = 3
    d["accessors"][1]["count"] = 8 if False else d["accessors"][1]["count"]
    d["accessors"][1]["count"] = 5  # 5 outputs for 3 times (LINEAR): mismatch


ERRORS = [
    ("no animation", lambda d: d.pop("animations"), "the file has no animation"),
    (
        "required extension",
        lambda d: d.update(extensionsRequired=["KHR_draco_mesh_compression"]),
        "extensionsRequired[0]: unsupported extension 'KHR_draco_mesh_compression'",
    ),
    ("sparse accessor", _sparse, "accessors[1]: sparse accessors are not supported"),
    (
        "count mismatch",
        lambda d: d["accessors"][0].update(count=3),
        "animations[0].samplers[0]: input accessor has 3 times but output has 5 values",
    ),
    (
        "bad interpolation",
        lambda d: d["animations"][0]["samplers"][1].update(interpolation="BEZIER"),
        "animations[0].samplers[1]: interpolation 'BEZIER'",
    ),
    (
        "out of bounds",
        lambda d: d["bufferViews"][1].update(byteLength=8),
        "accessors[1]: needs 60 bytes of its bufferView, which has 8",
    ),
    (
        "times not increasing",
        lambda d: d["bufferViews"][0].update(byteOffset=d["bufferViews"][1]["byteOffset"]),
        "animations[0].samplers[0].input: times must increase strictly",
    ),
    ("glTF 1", lambda d: d["asset"].update(version="1.0"), "asset.version"),
    (
        "unknown pointer",
        lambda d: d["animations"][0]["channels"][0]["target"].update(
            path="pointer", extensions={"KHR_animation_pointer": {"pointer": "/materials/0"}}
        ),
        "animations[0].channels[0].target: animation pointer '/materials/0' is not supported",
    ),
]


@pytest.mark.parametrize("name, change, message", ERRORS, ids=[e[0] for e in ERRORS])
def test_bad_gltf_files(tmp_path, name, change, message):
    bad = mutate(tmp_path, change)
    out = tmp_path / "out.yaml"
    out.write_text("untouched")
    err = fails("import", bad, "-o", out)
    assert message in err, err
    assert "bad.gltf" in err
    assert out.read_text() == "untouched"


def test_non_uniform_scale_above_the_node_is_refused(tmp_path):
    """Static or animated parent (animated parents are composed: tests/test_gltf_parents.py)."""
    tr = tracks("LINEAR")
    src = write_gltf(tmp_path / "p.gltf", tr, parent={"scale": [1, 2, 1]})
    assert "non-uniformly" in fails("import", src, "-o", tmp_path / "o.yaml")
    doc = json.loads(write_gltf(tmp_path / "q.gltf", tr, parent={"scale": [1, 2, 1]}).read_text())
    doc["animations"][0]["channels"].append(
        {"sampler": 0, "target": {"node": 1, "path": "translation"}}
    )
    (tmp_path / "q.gltf").write_text(json.dumps(doc))
    err = fails("import", tmp_path / "q.gltf", "--node", "cam", "-o", tmp_path / "o.yaml")
    assert "q.gltf: nodes[1]" in err and "non-uniformly" in err, err
    assert not (tmp_path / "o.yaml").exists()


def test_choosing_nodes_and_animations(tmp_path):
    doc = base_doc(tmp_path)
    doc["nodes"][0].pop("camera")
    doc["nodes"].append({"name": "other"})
    doc["scenes"][0]["nodes"].append(1)
    doc["animations"][0]["channels"].append(
        {"sampler": 0, "target": {"node": 1, "path": "translation"}}
    )
    src = tmp_path / "two.gltf"
    src.write_text(json.dumps(doc))
    assert "--node" in fails("import", src, "-o", tmp_path / "o.yaml")
    assert "no node 'nope'" in fails("import", src, "--node", "nope", "-o", tmp_path / "o.yaml")
    assert "no animation 'nope'" in fails(
        "import", src, "--node", "other", "--animation", "nope", "-o", tmp_path / "o.yaml"
    )
    ok("import", src, "--node", "other", "--animation", "move", "-o", tmp_path / "o.yaml")
    assert "channels x, y, z" not in fails(
        "import", tmp_path / "missing.gltf", "-o", tmp_path / "p.yaml"
    )
    (tmp_path / "junk.gltf").write_text("{not json")
    assert "not a glTF 2.0 file" in fails(
        "import", tmp_path / "junk.gltf", "-o", tmp_path / "p.yaml"
    )


# --- the quaternion key families ----------------------------------------------------------------


def test_quaternion_hermite_rates_are_exact():
    """Angular velocity and acceleration in closed form against central differences of the
    sampled orientation (omega = 2 q' q*)."""
    from motionpath.orientation import QuaternionKeyCurve

    t = np.array([0.0, 0.6, 1.5])
    v = np.array([[0, 0, 0, 1.0], [0.2, 0.1, 0.4, 0.9], [0.1, 0.5, 0.6, 0.6]])
    curve = QuaternionKeyCurve(t, v, "hermite", velocity_out=0.4 * RNG.normal(size=(3, 4)))
    s = np.linspace(0.01, 1.49, 97)
    h = 1e-5
    q0, qp, qm = curve(s), curve(s + h), curve(s - h)
    dq = (qp - qm) / (2 * h)
    from motionpath.orientation import quaternion as qt

    omega = 2 * qt.multiply(dq, qt.conjugate(q0))[:, :3]
    np.testing.assert_allclose(curve.angular_velocity(s), omega, atol=1e-8)
    w_p, w_m = curve.angular_velocity(s + h), curve.angular_velocity(s - h)
    np.testing.assert_allclose(curve.angular_acceleration(s), (w_p - w_m) / (2 * h), atol=1e-6)
    body = curve.angular_velocity(s, "body")
    np.testing.assert_allclose(qt.rotate(q0, body), curve.angular_velocity(s), atol=1e-12)
    left, _ = curve.one_sided_rates(1, "left")
    np.testing.assert_allclose(left, curve.angular_velocity([0.6 - 1e-9])[0], atol=1e-6)
    with pytest.raises(Exception, match="passes through zero"):
        QuaternionKeyCurve(t[:2], np.array([[0, 0, 0, 1.0], [0, 0, 0, -1.0]]), "hermite")


@pytest.mark.parametrize(
    "rotation, key, message",
    [
        (
            "{form: euler:ZYX, interpolation: {type: hermite}}",
            "[0, 0, 0]",
            "needs `form: quaternion`",
        ),
        (
            "{form: quaternion}",
            "{value: [0, 0, 0, 1], in: [0, 0, 0, 0]}",
            "needs `interpolation: {type: hermite}`",
        ),
        (
            "{form: quaternion, interpolation: {type: hermite}}",
            "{in: [0, 0, 0, 0]}",
            "needs `value:",
        ),
        (
            "{form: quaternion, interpolation: {type: hermite}}",
            "{value: [0, 0, 0, 1], tangent: [0, 0, 0, 0], in: [0, 0, 0, 0]}",
            "not both",
        ),
        (
            "{form: quaternion, interpolation: {type: hermite}}",
            "{value: [0, 0, 0, 1], out: [0, 0]}",
            "list of 4 numbers",
        ),
    ],
)
def test_hermite_rotation_keys_in_path_files(tmp_path, rotation, key, message):
    f = tmp_path / "r.yaml"
    f.write_text(
        f"channels: {{x: {{}}}}\nrotations:\n  cam: {rotation}\nkeyframes:\n"
        f"  - {{t: 0, x: 0, cam: {key}}}\n  - {{t: 1, x: 1}}\n"
    )
    err = fails("check", f)
    assert message in err and "r.yaml:" in err, err


def test_fps_writes_whole_frames_when_the_times_are_frames(tmp_path):
    out = tmp_path / "b.yaml"
    ok("import", CONFIGS / "blender-camera.gltf", "--fps", 24, "-o", out)
    path = load_path(out)
    assert path.fps == 24
    np.testing.assert_array_equal(path.keyframe_time_s, np.arange(1, 73) / 24)
    assert "frame: 1," in out.read_text()
    ok("import", CONFIGS / "blender-camera.gltf", "--fps", 25, "-o", out)
    assert load_path(out).fps is None and "not whole frames" in out.read_text()
    chan = tmp_path / "b.chan"
    ok("export", CONFIGS / "blender-camera.yaml", "--format", "chan", "-o", chan)
    assert np.loadtxt(chan)[[0, -1], 0].tolist() == [1, 72]


def test_the_path_file_states_its_frame_and_export_follows_it(tmp_path):
    """Import writes `frame:`; export uses a file's `frame:` unless --up/--units say else."""
    path = imported(tmp_path, CONFIGS / "blender-camera.gltf", "--up", "y", "--units", "mm")
    assert (path.frame.up, path.frame.units) == ("y", "mm")
    src = tmp_path / "imported.yaml"
    by_frame, by_flags = tmp_path / "a.gltf", tmp_path / "b.gltf"
    ok("export", src, "-o", by_frame)
    ok("export", src, "--up", "y", "--units", "mm", "-o", by_flags)
    assert by_frame.read_bytes() == by_flags.read_bytes()
    back = imported(tmp_path, by_frame, "--up", "y", "--units", "mm")
    t = np.linspace(*path.interval, 301)
    from motionpath.curves.build import build_curves

    np.testing.assert_allclose(
        build_curves(back).evaluate(t), build_curves(path).evaluate(t), rtol=0, atol=1e-6
    )
    ok("export", src, "--units", "m", "-o", tmp_path / "c.gltf")  # the flag wins
    assert tmp_path.joinpath("c.gltf").read_bytes() != by_frame.read_bytes()


@pytest.mark.parametrize(
    ("frame", "at", "message"),
    [
        ("{up: x}", "1:13", "frame up must be one of z, y, got 'x'"),
        ("{units: deg}", "1:16", "frame units must be a length"),
        ("{units: mmm}", "1:16", "unknown unit 'mmm'"),
        ("{upp: z}", "1:9", "unknown key 'upp' in `frame`"),
    ],
)
def test_a_bad_frame_is_refused_where_written(tmp_path, frame, at, message):
    f = tmp_path / "f.yaml"
    keys = "keyframes: [{t: 0, x: 0}, {t: 1, x: 1}]\n"
    f.write_text(f"frame: {frame}\nchannels: {{x: {{unit: m}}}}\n" + keys)
    status, _, err = main_cli("validate", f)
    assert status == 2 and err.startswith(f"{f}:{at}: ") and message in err, err
