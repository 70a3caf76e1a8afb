"""glTF import through animated parents (motionpath.io.gltf_world): the world transform of a
camera under a rotating, moving rig, resampled as Hermite keys with exact derivatives, against
the composition computed here independently (the spec's samplers as tests/test_gltf.py reads
them, products with scipy's Rotation)."""

from __future__ import annotations

import base64
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from motionpath.interop.tables import FrameSampler
from motionpath.io.pathfile import load_path
from tests.helpers import REPO, main_cli
from tests.test_gltf import W, spec_sample

DATA = REPO / "tests" / "data"

RNG = np.random.default_rng(1717)


def _build(file: Path, animated: list[tuple[int, str, str, np.ndarray, np.ndarray]], nodes):
    """A .gltf of `nodes` (JSON dicts) and samplers (node, path, interpolation, times, out)."""
    blob, views, accs, samplers, channels = bytearray(), [], [], [], []

    def add(arr, kind):
        arr = np.ascontiguousarray(arr, "<f4")
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": arr.nbytes})
        blob.extend(arr.tobytes())
        accs.append(
            {"bufferView": len(views) - 1, "componentType": 5126, "count": len(arr), "type": kind}
        )
        if kind == "SCALAR":
            accs[-1].update(min=[float(arr.min())], max=[float(arr.max())])
        return len(accs) - 1

    for node, path, kind, times, out in animated:
        typ = {"rotation": "VEC4", "translation": "VEC3", "scale": "VEC3"}[path]
        samplers.append(
            {"input": add(times, "SCALAR"), "output": add(out, typ), "interpolation": kind}
        )
        channels.append({"sampler": len(samplers) - 1, "target": {"node": node, "path": path}})
    doc = {
        "asset": {"version": "2.0", "generator": "tests/test_gltf_parents.py"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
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
    file.write_text(json.dumps(doc))
    return doc


def _turning(n: int, start: float, step_deg: float) -> np.ndarray:
    """Unit quaternions turning about a tilted axis, plus a wobble, keys far apart in angle."""
    axis = np.array([0.3, 1.0, 0.2]) / np.linalg.norm([0.3, 1.0, 0.2])
    angles = np.radians(start + step_deg * np.arange(n))
    q = Rotation.from_rotvec(angles[:, None] * axis).as_quat()
    return q * np.where(np.arange(n) % 2, -1.0, 1.0)[:, None]  # signs as a file may have them


def rig_fixture(tmp_path: Path, kind: str):
    """Rig (root, scale 2): rotation `kind` at 0, 0.5, 1.25, 2; translation LINEAR at 0, 2.
    Arm (static, offset and turned) > Camera: offset (0, 0.3, 1.5), rotation LINEAR 0.25..1.75."""
    rig_t = np.array([0.0, 0.5, 1.25, 2.0])
    rig_q = _turning(4, 10.0, 70.0)
    if kind == "CUBICSPLINE":
        q = rig_q * np.where(np.arange(4) % 2, -1.0, 1.0)[:, None]  # one hemisphere for Hermite
        rig_out = np.stack([0.5 * RNG.normal(size=(4, 4)), q, 0.5 * RNG.normal(size=(4, 4))], 1)
        rig_out = rig_out.reshape(-1, 4)
    else:
        rig_out = rig_q
    cam_t = np.array([0.25, 1.0, 1.75])
    cam_q = Rotation.from_euler("xyz", [[0, 0, 0], [20, -10, 5], [-15, 30, 0]], degrees=True)
    nodes = [
        {"name": "Rig", "children": [1], "scale": [2, 2, 2]},
        {
            "name": "Arm",
            "children": [2],
            "translation": [0.5, 1.0, 0.0],
            "rotation": list(Rotation.from_euler("z", 30, degrees=True).as_quat()),
        },
        {"name": "Camera", "camera": 0, "translation": [0.0, 0.3, 1.5]},
    ]
    animated = [
        (0, "rotation", kind, rig_t, rig_out),
        (0, "translation", "LINEAR", np.array([0.0, 2.0]), np.array([[0, 0, 0], [3, 1, -2.0]])),
        (2, "rotation", "LINEAR", cam_t, cam_q.as_quat()),
    ]
    return _build(tmp_path / "rig.gltf", animated, nodes)


def composed(doc, base, t):
    """The camera's world transform at times t, composed here: the spec's samplers
    (tests/test_gltf.spec_sample) and scipy Rotation products; in glTF's frame."""
    arm_r = Rotation.from_quat(doc["nodes"][1]["rotation"])
    arm_p = np.array(doc["nodes"][1]["translation"])
    cam_p = np.array(doc["nodes"][2]["translation"])
    pos, rot = [], []
    for time in t:
        rig_r = Rotation.from_quat(spec_sample(doc, base, 0, 0, time, True))
        rig_p = spec_sample(doc, base, 0, 1, time, False)
        cam_r = Rotation.from_quat(spec_sample(doc, base, 0, 2, time, True))
        arm_world = rig_p + 2.0 * rig_r.apply(arm_p)
        pos.append(arm_world + 2.0 * (rig_r * arm_r).apply(cam_p))
        rot.append((rig_r * arm_r * cam_r).as_matrix())
    return np.array(pos), np.array(rot)


@pytest.mark.slow  # over half a second: the slow run
@pytest.mark.parametrize("kind", ["LINEAR", "CUBICSPLINE"])
def test_camera_on_a_turning_rig_matches_the_composition(tmp_path, kind):
    doc = rig_fixture(tmp_path, kind)
    out = tmp_path / "cam.yaml"
    status, _, err = main_cli("import", tmp_path / "rig.gltf", "-o", out)
    assert status == 0, err
    assert "composed through animated parents (Rig > Arm > Camera)" in err, err
    assert "bound" in err and "Resampled" in out.read_text()
    path = load_path(out)
    sampler = FrameSampler(path)
    assert sampler.interval == (0.0, 2.0)
    t = np.r_[np.linspace(0, 2, 401), RNG.uniform(0, 2, 200)]
    want_p, want_r = composed(doc, tmp_path, t)
    got_p = sampler.channels(t)[:, [path.index_of(n) for n in ("x", "y", "z")]]
    got_q = sampler.quats("camera", t)
    extent = np.max(np.ptp(want_p, axis=0))
    # the bound (1e-9 of the range) plus the float32 of the file's own keys, which both read
    np.testing.assert_allclose(got_p, want_p @ W.T, rtol=0, atol=2e-9 * extent)
    got_r = Rotation.from_quat(got_q).as_matrix()
    np.testing.assert_allclose(got_r, W @ want_r @ W.T, rtol=0, atol=2e-9)
    # keys at every input time, and the curve is C1 where the factors are (between keys)
    kt = path.keyframe_time_s
    for k in (0.0, 0.25, 0.5, 1.0, 1.25, 1.75, 2.0):
        assert np.min(np.abs(kt - k)) < 1e-12
    assert kt.size > 8  # resampled in between: a product of rotations is no cubic


@pytest.mark.slow  # over half a second: the slow run
def test_velocity_is_the_product_rule(tmp_path):
    """The curve's velocity equals the composed motion's numerical derivative (central
    differences of the independent composition, h = 1e-5 s)."""
    doc = rig_fixture(tmp_path, "CUBICSPLINE")
    out = tmp_path / "cam.yaml"
    assert main_cli("import", tmp_path / "rig.gltf", "-o", out)[0] == 0
    path = load_path(out)
    sampler = FrameSampler(path)
    t = np.array([0.1, 0.37, 0.8, 1.1, 1.6, 1.9])
    h = 1e-5
    plus, _ = composed(doc, tmp_path, t + h)
    minus, _ = composed(doc, tmp_path, t - h)
    numeric = (plus - minus) / (2 * h) @ W.T
    idx = [path.index_of(n) for n in ("x", "y", "z")]
    got = sampler.timed.evaluate(t, nu=1)[:, idx]
    np.testing.assert_allclose(got, numeric, rtol=0, atol=1e-6 * np.max(np.abs(numeric)))


def test_still_camera_on_an_animated_rig_is_found_and_moves(tmp_path):
    nodes = [
        {"name": "Rig", "children": [1]},
        {"name": "Cam", "camera": 0, "translation": [1, 0, 0]},
    ]
    q = Rotation.from_euler("y", [[0], [90]], degrees=True).as_quat()
    _build(tmp_path / "s.gltf", [(0, "rotation", "LINEAR", np.array([0.0, 1.0]), q)], nodes)
    out = tmp_path / "s.yaml"
    status, _, err = main_cli("import", tmp_path / "s.gltf", "--up", "y", "-o", out)
    assert status == 0, err
    path = load_path(out)
    s = FrameSampler(path)
    p = s.channels(np.array([0.0, 0.5, 1.0]))[:, [path.index_of(n) for n in ("x", "y", "z")]]
    # a quarter turn about +Y carries (1, 0, 0) along the unit circle to (0, 0, -1)
    c = np.sqrt(0.5)
    np.testing.assert_allclose(p, [[1, 0, 0], [c, 0, -c], [0, 0, -1]], rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    "animated, where, message",
    [
        ((0, "rotation", "STEP"), "animations[0].samplers[0]", "STEP sampler"),
        ((0, "scale", "LINEAR"), "animations[0].channels[0]", "animates the scale of 'Rig'"),
    ],
)
def test_what_cannot_be_composed_is_refused(tmp_path, animated, where, message):
    node, prop, kind = animated
    out = (
        Rotation.from_euler("y", [[0], [90]], degrees=True).as_quat()
        if prop == "rotation"
        else np.array([[1, 1, 1], [2, 2, 2.0]])
    )
    nodes = [{"name": "Rig", "children": [1]}, {"name": "Cam", "camera": 0}]
    _build(
        tmp_path / "bad.gltf",
        [
            (node, prop, kind, np.array([0.0, 1.0]), out),
            (1, "translation", "LINEAR", np.array([0.0, 1.0]), np.zeros((2, 3))),
        ],
        nodes,
    )
    target = tmp_path / "o.yaml"
    status, _, err = main_cli("import", tmp_path / "bad.gltf", "-o", target)
    assert status == 2 and "Traceback" not in err
    assert f"bad.gltf: {where}" in err and message in err, err
    assert not target.exists()


def test_blenders_camera_on_its_animated_rig(tmp_path):
    """Independent software: Blender 5.0.1 exported a camera on a turning, travelling rig
    (tests/data/make_blender_rig_fixture.py: one animation per object, per-frame samples) and
    evaluated the camera's world matrix at every frame; the import, playing both animations,
    matches it to float32 (2e-6) in position, view axis and up axis."""
    ref = json.loads((DATA / "blender-rig.json").read_text())
    out = tmp_path / "rig.yaml"
    status, _, err = main_cli(
        "import", DATA / "blender-rig.glb", "--animation", "Rig,Camera", "-o", out
    )
    assert status == 0, err
    assert "composed through animated parents (Rig > Camera)" in err
    path = load_path(out)
    sampler = FrameSampler(path)
    frames = np.array([f["frame"] for f in ref["frames"]], dtype=float)
    t = np.clip(frames / ref["fps"], *sampler.interval)  # the file's times are float32
    pos = sampler.channels(t)[:, [path.index_of(n) for n in ("x", "y", "z")]]
    np.testing.assert_allclose(pos, [f["location"] for f in ref["frames"]], rtol=0, atol=2e-6)
    rot = Rotation.from_quat(sampler.quats("camera", t)).as_matrix()
    blender = Rotation.from_quat([f["quat_xyzw"] for f in ref["frames"]]).as_matrix()
    np.testing.assert_allclose(rot @ [0, 1, 0], blender @ [0, 0, -1], rtol=0, atol=2e-6)
    np.testing.assert_allclose(rot @ [0, 0, 1], blender @ [0, 1, 0], rtol=0, atol=2e-6)
    # one animation alone leaves the rig at rest: the error names how to play both
    status, _, err = main_cli("import", DATA / "blender-rig.glb", "-o", tmp_path / "x.yaml")
    assert status == 2 and "comma-separated" in err and not (tmp_path / "x.yaml").exists()
