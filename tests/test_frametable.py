"""Frame tables: Nuke .chan export/import, Dragonframe raw moves, CSV import, and the capture
fps vs playback fps arithmetic (motionpath.io.frametable, motionpath.interop.tables)."""

from __future__ import annotations

import numpy as np
import pytest

from motionpath.io.frametable import FrameRate, keep_every
from motionpath.io.pathfile import load_path
from tests.helpers import CONFIGS, main_cli

CAMERA = CONFIGS / "virtual-camera.yaml"
QUAT_TOOL = CONFIGS / "ur-tool-quaternion.yaml"


def ok(*args):
    status, out, err = main_cli(*args)
    assert status == 0, err
    return out, err


def fails(*args):
    status, out, err = main_cli(*args)
    assert status == 2, (status, err)
    assert "Traceback" not in err
    return err


# --- capture fps vs playback fps ----------------------------------------------------------


def test_24_fps_shot_played_at_25():
    rate = FrameRate(25, capture_fps=24)
    assert rate.speed == pytest.approx(25 / 24, abs=1e-15)
    assert rate.frame_time_s([0, 24, 48])[2] == 48 / 25 == 1.92  # a frame is a frame
    # a time measured while shooting at 24 fps plays 24/25 as long
    assert rate.playback_time_s([2.0])[0] == pytest.approx(1.92, abs=1e-15)
    assert FrameRate(24).playback_time_s([2.0])[0] == 2.0


def test_chan_captured_at_24_played_at_25(tmp_path):
    chan = tmp_path / "shot.chan"
    chan.write_text("".join(f"{n} {n * 0.1} 0 0 0 0 0\n" for n in range(49)))
    out = tmp_path / "m.yaml"
    ok("import", chan, "--capture-fps", 24, "--fps", 25, "--interpolation", "linear", "-o", out)
    path = load_path(out)
    assert path.keyframe_time_s[-1] == 1.92
    np.testing.assert_allclose(path.keyframe_time_s, np.arange(49) / 25, rtol=0, atol=1e-15)
    assert "Captured at 24 fps, played at 25 fps" in out.read_text()
    ok("check", out)


@pytest.mark.slow  # over half a second: the slow run
def test_1000_fps_samples_of_a_24_fps_move_keep_exact_key_times(tmp_path):
    """A move keyed every 3 frames at 24 fps (0.125 s) recorded at 1000 fps: 10 s, 10 001
    rows. Keys every 125 rows fall on the 24 fps keys; times are n / 1000 with no drift."""
    n = np.arange(10_001)
    t = n / 1000.0
    key_t = np.arange(0, 10.0001, 0.125)
    key_v = np.sin(key_t)  # a linear move between the 24 fps keys
    values = np.interp(t, key_t, key_v)
    csv = tmp_path / "rec.csv"
    csv.write_text(
        "frame,x\n" + "".join(f"{i},{float(v)!r}\n" for i, v in zip(n, values, strict=True))
    )
    out = tmp_path / "rec.yaml"
    ok("import", csv, "--fps", 1000, "--every", 125, "--interpolation", "linear", "-o", out)
    path = load_path(out)
    assert path.keyframe_time_s.size == key_t.size
    assert np.max(np.abs(path.keyframe_time_s - key_t)) < 1e-9
    assert np.max(np.abs(path.keyframe_time_s * 24 - np.round(key_t * 24))) < 1e-9
    np.testing.assert_allclose(path.channels[0].keys.values, key_v, rtol=0, atol=1e-15)
    # every row as a key: times n / 1000 to the last bit, even at row 10 000
    ok("import", csv, "--fps", 1000, "--interpolation", "linear", "-o", out)
    times = load_path(out).keyframe_time_s
    assert np.array_equal(times, n / 1000.0)
    assert np.max(np.abs(times - np.cumsum(np.r_[0, np.full(10_000, 0.001)]))) > 0  # drift avoided


def test_t_column_with_capture_fps_scales_times(tmp_path):
    csv = tmp_path / "t.csv"
    csv.write_text("t,x\n0,0\n1,1\n2,4\n")
    out = tmp_path / "t.yaml"
    ok("import", csv, "--capture-fps", 24, "--fps", 25, "-o", out)
    np.testing.assert_allclose(load_path(out).keyframe_time_s, [0, 0.96, 1.92], atol=1e-15)


def test_keep_every_keeps_the_last():
    assert keep_every(10, 3).tolist() == [0, 3, 6, 9]
    assert keep_every(11, 3).tolist() == [0, 3, 6, 9, 10]
    assert keep_every(5, 1).tolist() == [0, 1, 2, 3, 4]


def test_frames_in_an_interval():
    assert FrameRate(24).frames_in((0.0, 1.0)).tolist() == list(range(25))
    assert FrameRate(24).frames_in((0.01, 0.1)).tolist() == [1, 2]
    assert FrameRate(3).frames_in((0.0, 1.0 / 3.0 * 2.0)).tolist() == [0, 1, 2]


# --- Nuke .chan ---------------------------------------------------------------------------


def test_chan_export_of_a_rotation_group_is_nuke_zxy(tmp_path):
    """rx, ry, rz with Nuke's default order ZXY (Z applied first, fixed axes): the matrix
    Ry(ry) Rx(rx) Rz(rz), written here independently, is the path's orientation."""
    from motionpath.interop.tables import FrameSampler
    from motionpath.orientation import matrix_from_quat

    out = tmp_path / "tool.chan"  # --up y: the path's axes are Nuke's (no frame conversion)
    ok("export", QUAT_TOOL, "--format", "chan", "--fps", 24, "--up", "y", "-o", out)
    rows = np.loadtxt(out)
    assert rows.shape == (97, 7)
    path = load_path(QUAT_TOOL)
    sampler = FrameSampler(path, 24)
    t = rows[:, 0] / 24
    np.testing.assert_allclose(rows[:, 1:4], sampler.channels(t), atol=1e-12)
    q = sampler.quats("tool", t)

    def rot(axis, deg):
        a = np.radians(deg)
        c, s = np.cos(a), np.sin(a)
        i, j = [(1, 2), (2, 0), (0, 1)][axis]
        m = np.eye(3)
        m[i, i] = m[j, j] = c
        m[i, j], m[j, i] = -s, s
        return m

    for row, quat in zip(rows, q, strict=True):
        rx, ry, rz = row[4:7]
        nuke = rot(1, ry) @ rot(0, rx) @ rot(2, rz)
        np.testing.assert_allclose(nuke, matrix_from_quat(quat[None])[0], atol=1e-12)
    assert np.max(np.abs(np.diff(rows[:, 4:7], axis=0))) < 10  # unwrapped: no 360 jumps


def test_chan_round_trip_is_exact(tmp_path):
    a, yaml_file, b = tmp_path / "a.chan", tmp_path / "a.yaml", tmp_path / "b.chan"
    ok("export", QUAT_TOOL, "--format", "chan", "--fps", 24, "-o", a)
    ok("import", a, "--fps", 24, "-o", yaml_file)
    ok("check", yaml_file)
    ok("export", yaml_file, "-o", b)
    ra, rb = np.loadtxt(a), np.loadtxt(b)
    assert ra.shape == rb.shape
    scale = np.max(np.abs(ra), axis=0) + 1e-300
    assert np.max(np.abs(ra - rb) / scale) < 1e-12


def test_chan_with_vfov_and_other_orders(tmp_path):
    chan = tmp_path / "v.chan"
    chan.write_text("1 0 1 2 10 20 30 40\n2 0.5 1 2 11 21 31 41\n3 1 1 2 12 22 32 42\n")
    out = tmp_path / "v.yaml"
    ok("import", chan, "--fps", 24, "--rotation-order", "XYZ", "-o", out)
    path = load_path(out)
    assert path.channel_names == ("tx", "ty", "tz", "rx", "ry", "rz", "vfov")
    assert path.groups == {"position": ("tx", "ty", "tz")}
    assert path.channel("vfov").unit == "deg"
    assert "rotation order XYZ" in out.read_text()
    back = tmp_path / "back.chan"
    ok("export", out, "-o", back)
    assert np.array_equal(np.loadtxt(back), np.loadtxt(chan))


def test_chan_export_of_channels_without_rotation_writes_zeros(tmp_path):
    out = tmp_path / "c.chan"
    _, err = ok(
        "export", CONFIGS / "crane-hermite.yaml", "--format", "chan", "--fps", 10, "-o", out
    )
    rows = np.loadtxt(out)
    assert rows.shape == (91, 7) and np.all(rows[:, 4:] == 0)
    assert "no rotation" in err


@pytest.mark.parametrize(
    "text, where, message",
    [
        ("1 0 0 0 0 0 0\n2 0 0 0 0 0\n", ":2:", "fields"),
        ("1 0 0 0 0 0\n", ":1:1:", "7 or 8 fields"),
        ("1 0 0 0 0 0 0\n2 0 x 0 0 0 0\n", ":2:5:", "'x' is not a finite number"),
        ("1 0 0 0 0 0 0\n1 0 0 0 0 0 0\n", ":2:1:", "frame 1 is not after"),
        ("1 0 0 0 0 0 nan\n2 0 0 0 0 0 0\n", ":1:13:", "not a finite number"),
        ("# only a comment\n", "", "no rows"),
    ],
)
def test_bad_chan_files(tmp_path, text, where, message):
    chan = tmp_path / "bad.chan"
    chan.write_text(text)
    out = tmp_path / "out.yaml"
    out.write_text("untouched")
    err = fails("import", chan, "--fps", 24, "-o", out)
    assert f"bad.chan{where}" in err and message in err, err
    assert out.read_text() == "untouched"  # nothing written on an error


def test_chan_needs_fps_and_a_camera(tmp_path):
    chan = tmp_path / "a.chan"
    chan.write_text("1 0 0 0 0 0 0\n2 0 0 0 0 0 0\n")
    assert "--fps" in fails("import", chan, "-o", tmp_path / "a.yaml")
    err = fails(
        "export",
        CONFIGS / "robot-joints.yaml",
        "--format",
        "chan",
        "--fps",
        24,
        "-o",
        tmp_path / "r.chan",
    )
    assert "3 translation channels" in err
    assert "rotation order" in fails(
        "export",
        CAMERA,
        "--format",
        "chan",
        "--fps",
        24,
        "--rotation-order",
        "ABC",
        "-o",
        tmp_path / "x.chan",
    )
    assert not (tmp_path / "x.chan").exists() and not (tmp_path / "r.chan").exists()


# --- Dragonframe raw move -----------------------------------------------------------------


def test_raw_move_rows_are_frames_and_columns_axes(tmp_path):
    from motionpath.interop.tables import FrameSampler

    out = tmp_path / "move.txt"
    ok("export", CAMERA, "--format", "dragonframe", "--fps", 24, "-o", out)
    rows = np.loadtxt(out, ndmin=2)
    path = load_path(CAMERA)
    assert rows.shape == (97, len(path.channel_names))
    expected = FrameSampler(path, 24).channels(np.arange(97) / 24)
    np.testing.assert_array_equal(rows, expected)
    assert "\t" in out.read_text().splitlines()[0]
    ok("export", CAMERA, "--format", "dragonframe", "--fps", 24, "--axes", "x,pan", "-o", out)
    np.testing.assert_array_equal(np.loadtxt(out), expected[:, [3, 0]])
    assert "not a column" in fails(
        "export", CAMERA, "--format", "dragonframe", "--fps", 24, "--axes", "nope", "-o", out
    )


def test_raw_move_takes_rotation_outputs(tmp_path):
    out = tmp_path / "head.txt"
    cfg = CONFIGS / "head-rotation.yaml"
    from motionpath.interop.tables import FrameSampler

    names = FrameSampler(load_path(cfg)).columns()
    rot = [n for n in names if "." in n]
    ok("export", cfg, "--format", "dragonframe", "--fps", 25, "--axes", ",".join(rot), "-o", out)
    assert np.loadtxt(out, ndmin=2).shape[1] == len(rot)


def test_export_needs_fps_when_the_path_has_none(tmp_path):
    assert "--fps" in fails("export", CAMERA, "--format", "chan", "-o", tmp_path / "a.chan")
    assert "format" in fails("export", CAMERA, "-o", tmp_path / "a.xyz")


# --- CSV import ---------------------------------------------------------------------------


def test_csv_import_units_every_and_interpolation(tmp_path):
    csv = tmp_path / "m.csv"
    csv.write_text("# recorded\nt,slide[mm],pan[deg]\n0,0,0\n0.5,10,1\n1,20,2\n1.5,30,3\n")
    out = tmp_path / "m.yaml"
    ok("import", csv, "--every", 2, "--interpolation", "catmull-rom", "-o", out)
    path = load_path(out)
    assert path.channel_names == ("slide", "pan")
    assert path.channel("slide").unit == "mm" and path.channel("pan").unit == "deg"
    assert path.keyframe_time_s.tolist() == [0, 1, 1.5]  # every 2nd row and the last
    assert path.channel("slide").interpolation.type == "catmull-rom"
    ok("check", out)


@pytest.mark.parametrize(
    "text, args, where, message",
    [
        ("x,y\n0,1\n1,2\n", (), ":1:1:", "first column must be `t`"),
        ("frame,x\n0,1\n1,2\n", (), ":1:1:", "needs --fps"),
        ("t,x\n0,1\n1\n", (), ":3:1:", "row has 1 fields"),
        ("t,x\n0,1\n0,2\n", (), ":3:1:", "time 0 is not after"),
        ("t,x,x\n0,1,1\n1,2,2\n", (), ":1:5:", "appears twice"),
        ("t,1x\n0,1\n1,2\n", (), ":1:3:", "cannot name a channel"),
        ("t,x\n0,1\n", (), "", "at least 2 rows"),
        ("t,x\n0,1\n1,2\n", ("--interpolation", "spline"), "", "is not one of"),
        ("t,x\n0,1\n1,2\n", ("--every", "0"), "", "at least 1"),
        ("t,x\n0,1\n0.0000001,2\n", (), ":3:1:", "apart"),
    ],
)
def test_bad_csv_files(tmp_path, text, args, where, message):
    csv = tmp_path / "bad.csv"
    csv.write_text(text)
    out = tmp_path / "out.yaml"
    err = fails("import", csv, *args, "-o", out)
    assert message in err and (not where or f"bad.csv{where}" in err), err
    assert not out.exists()
