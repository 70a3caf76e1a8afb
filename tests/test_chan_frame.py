""".chan in Nuke's frame: the path's `frame: {up, units}` converted to Nuke's Y up on export
(and back on import with --up z), positions and rotations (motionpath.interop.tables.chan_table,
motionpath.io.nukechan.chan_path_text; docs/interop.md, "Nuke .chan")."""

from __future__ import annotations

import json

import numpy as np
import pytest

from motionpath.interop.tables import FrameSampler
from motionpath.io.pathfile import load_path
from tests.helpers import CONFIGS, REPO, main_cli

DATA = REPO / "tests" / "data"


def ok(*args):
    status, out, err = main_cli(*args)
    assert status == 0, err
    return out, err


def rot(axis: int, deg: float) -> np.ndarray:
    """The right-handed rotation matrix about x (0), y (1) or z (2), written out."""
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m = np.eye(3)
    m[i, i] = m[j, j] = c
    m[i, j], m[j, i] = -s, s
    return m


def quat_matrix(q) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def nuke_matrix(rx, ry, rz) -> np.ndarray:
    """Nuke's default rotation order ZXY, applied left to right about fixed axes."""
    return rot(1, ry) @ rot(0, rx) @ rot(2, rz)


Z_UP_MM = """\
name: z up in millimetres
fps: 24
frame: {up: z, units: mm}
channels:
  x: {unit: mm, interpolation: {type: linear}}
  y: {unit: mm, interpolation: {type: linear}}
  z: {unit: mm, interpolation: {type: linear}}
groups: {position: [x, y, z]}
rotations:
  head: {form: pan-tilt-roll, interpolation: {type: slerp}}
keyframes:
  - {frame: 0, x: 1000, y: 2000, z: 3000, head: [0, 0, 0]}
  - {frame: 1, x: 1000, y: 2000, z: 3000, head: [90, 0, 0]}
  - {frame: 2, x: 1000, y: 2000, z: 3000, head: [90, 30, 0]}
  - {frame: 3, x: -500, y: 250, z: 0, head: [90, 30, 10]}
"""


def test_z_up_millimetres_to_nuke_by_hand(tmp_path):
    """Worked by hand: Nuke's (x, y, z) = (x, z, -y) of a Z-up point, in the chosen unit; a
    Z-up camera (looking along +Y, +Z up) at pan 0 is Nuke's rest camera (looking down -Z, +Y
    up): all angles 0. Pan turns about world Z, which is Nuke's Y: ry = pan. Tilt turns about
    the camera's X, which stays X: rx = tilt. Roll turns about the view axis +Y, which is Nuke's
    -Z: rz = -roll. So pan 90, tilt 30, roll 10 = Ry(90) Rx(30) Rz(-10): rx 30, ry 90, rz -10."""
    src = tmp_path / "zup.yaml"
    src.write_text(Z_UP_MM)
    out = tmp_path / "zup.chan"
    _, err = ok("export", src, "--units", "m", "-o", out)
    assert "Z up -> Nuke's Y up, lengths in m" in err
    rows = np.loadtxt(out)
    expected = [
        [0, 1, 3, -2, 0, 0, 0],
        [1, 1, 3, -2, 0, 90, 0],
        [2, 1, 3, -2, 30, 90, 0],
        [3, -0.5, 0, -0.25, 30, 90, -10],
    ]
    np.testing.assert_allclose(rows, expected, rtol=0, atol=1e-12)
    # without --units the .chan keeps the path's millimetres
    ok("export", src, "-o", out)
    np.testing.assert_allclose(np.loadtxt(out)[0, 1:4], [1000, 3000, -2000], atol=1e-9)
    # read as Y up the same keys need no turn: positions as they are, and the orientation
    # Rz(pan) Rx(tilt) Ry(roll) (pan/tilt/roll, intrinsic ZXY) decomposed in Nuke's order
    ok("export", src, "--up", "y", "-o", out)
    row = np.loadtxt(out)[3]
    np.testing.assert_allclose(row[1:4], [-500, 250, 0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        nuke_matrix(*row[4:7]), rot(2, 90) @ rot(0, 30) @ rot(1, 10), rtol=0, atol=1e-12
    )


def test_blender_camera_in_nuke_frame(tmp_path):
    """Independent software: Blender's evaluated camera (Z up, looking down its -Z) seen in
    Nuke's Y-up world ((x, y, z) -> (x, z, -y)) is the .chan's camera (looking down its -Z)."""
    ref = json.loads((DATA / "blender-camera.json").read_text())
    out = tmp_path / "b.chan"
    ok("export", CONFIGS / "blender-camera.yaml", "-o", out)
    rows = np.loadtxt(out)
    by_frame = {int(f["frame"]): f for f in ref["frames"]}
    to_nuke = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])
    checked = 0
    for row in rows:
        f = by_frame.get(int(row[0]))
        if f is None:
            continue
        np.testing.assert_allclose(row[1:4], to_nuke @ f["location"], atol=2e-6)
        blender = to_nuke @ quat_matrix(f["quat_xyzw"])  # both cameras look down their -Z
        np.testing.assert_allclose(nuke_matrix(*row[4:7]), blender, atol=2e-6)
        checked += 1
    assert checked == len(ref["frames"]) == rows.shape[0]


@pytest.mark.parametrize("source", ["blender-camera.yaml", "ur-tool-quaternion.yaml"])
def test_z_up_round_trip_through_chan(tmp_path, source):
    """path (Z up) -> .chan (Y up) -> path (--up z): the samples at every frame come back,
    positions to 1e-12 relative and orientations to 1e-10 rad."""
    src = CONFIGS / source
    chan, back = tmp_path / "a.chan", tmp_path / "a.yaml"
    ok("export", src, "--fps", 24, "-o", chan)
    ok("import", chan, "--fps", 24, "--up", "z", "-o", back)
    a, b = load_path(src), load_path(back)
    assert b.frame.up == "z" and b.frame.units == (a.frame.units if a.frame else "m")
    frames = np.loadtxt(chan)[:, 0]
    sa, sb = FrameSampler(a, 24), FrameSampler(b, 24)
    t = np.clip(frames / 24, *sa.interval)
    from motionpath.interop.tables import camera_columns

    cols = camera_columns(a)
    pa = sa.channels(t)[:, [a.index_of(n) for n in cols.position]]
    pb = sb.channels(t)[:, [b.index_of(n) for n in ("tx", "ty", "tz")]]
    np.testing.assert_allclose(pb, pa, rtol=0, atol=1e-12 * np.max(np.abs(pa)))
    qa = sa.quats(cols.rotation_group, t)
    qb = sb.quats("camera", t)
    sign = np.where(np.sum(qa * qb, axis=1) < 0, -1.0, 1.0)[:, None]
    angle = 4 * np.arcsin(np.linalg.norm(qa - sign * qb, axis=1) / 2)  # exact near zero
    assert np.max(angle) < 1e-10
    if cols.vfov:
        np.testing.assert_allclose(
            sb.channels(t)[:, b.index_of("vfov")], sa.channels(t)[:, a.index_of(cols.vfov)]
        )


def test_units_round_trip(tmp_path):
    """A millimetre path written in metres and read back with --units m: the same move."""
    src = tmp_path / "zup.yaml"
    src.write_text(Z_UP_MM)
    chan, back = tmp_path / "m.chan", tmp_path / "m.yaml"
    ok("export", src, "--units", "m", "-o", chan)
    ok("import", chan, "--fps", 24, "--up", "z", "--units", "m", "-o", back)
    b = load_path(back)
    assert (b.frame.up, b.frame.units, b.channel("tx").unit) == ("z", "m", "m")
    np.testing.assert_allclose(
        [b.channel(n).keys.values for n in ("tx", "ty", "tz")],
        [[1, 1, 1, -0.5], [2, 2, 2, 0.25], [3, 3, 3, 0]],
        atol=1e-12,
    )


def test_y_up_import_keeps_nuke_channels_and_states_its_frame(tmp_path):
    chan = tmp_path / "v.chan"
    chan.write_text("1 0 1 2 10 20 30\n2 0.5 1 2 11 21 31\n")
    out = tmp_path / "v.yaml"
    ok("import", chan, "--fps", 24, "--units", "cm", "-o", out)
    path = load_path(out)
    assert (path.frame.up, path.frame.units) == ("y", "cm")
    assert path.channel("tx").unit == "cm"
    back = tmp_path / "back.chan"
    ok("export", out, "-o", back)
    np.testing.assert_allclose(np.loadtxt(back), np.loadtxt(chan), rtol=1e-12, atol=0)


def test_bad_units_write_nothing(tmp_path):
    out = tmp_path / "x.chan"
    status, _, err = main_cli(
        "export", CONFIGS / "blender-camera.yaml", "--units", "parsec-ish", "-o", out
    )
    assert status == 2 and "Traceback" not in err and "--units" in err, err
    assert not out.exists()
    status, _, err = main_cli(
        "import", DATA / "missing.chan", "--fps", 24, "--units", "kg", "-o", tmp_path / "y.yaml"
    )
    assert status == 2 and "Traceback" not in err and "--units" in err, err


@pytest.mark.parametrize(
    "interpolation, family", [("linear", "slerp"), ("step", "step"), ("natural", "catmull-rom")]
)
def test_z_up_import_rotation_family_follows_the_channels(tmp_path, interpolation, family):
    chan = tmp_path / "v.chan"
    chan.write_text("1 0 1 2 10 20 30\n2 0.5 1 2 11 21 31\n3 1 1 2 12 22 32\n")
    out = tmp_path / "v.yaml"
    ok("import", chan, "--fps", 24, "--up", "z", "--interpolation", interpolation, "-o", out)
    path = load_path(out)
    assert path.rotations[0].interpolation.type == family
    assert path.channel("tx").interpolation.type == interpolation
    # the keys are the file's rows turned to Z up: position (x, -z, y), R -> W R W^-1
    w = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    s = FrameSampler(path, 24)
    t = np.array([1, 2, 3]) / 24
    rows = np.loadtxt(chan)
    np.testing.assert_allclose(s.channels(t)[:, :3], rows[:, 1:4] @ w.T, atol=1e-12)
    got = [quat_matrix(q) for q in s.quats("camera", t)]
    for m, row in zip(got, rows, strict=True):
        np.testing.assert_allclose(m, w @ nuke_matrix(*row[4:7]) @ w.T, atol=1e-12)
