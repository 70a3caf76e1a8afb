"""World-space paths (`space: world`, a `rig:` section): parsing at file:line:col, the produced
joint channels (FK(IK(pose)) = pose along every example, derivatives against independent
analytic ones), kinematic problems refused with their time, `check`'s reconstruction report,
`export --world`, and (slow) streams to the simulated Dynamixel bus whose measured joints put
the camera within their following error of the requested pose."""

from __future__ import annotations

import json

import numpy as np
import pytest

from motionpath.curves.build import build_curves
from motionpath.curves.oriented import OrientedCurve
from motionpath.errors import PathFileError
from motionpath.io.pathfile import load_path, parse_path
from motionpath.kinematics import pose_error, pose_looking_at
from motionpath.sampling.samples import sample_times
from motionpath.timing.laws import timed_curve
from tests.helpers import CONFIGS, DEVICES, main_cli

EXAMPLES = ("slider-head-orbit.yaml", "jib-move.yaml")
SLIDER = (CONFIGS / "slider-head-orbit.yaml").read_text()


def oriented_of(path, rate_hz: float = 100.0) -> OrientedCurve:
    curves = build_curves(path)
    return OrientedCurve(curves, timed_curve(path, curves, rate_hz, path.timing))


def edited(old: str, new: str, text: str = SLIDER) -> str:
    assert old in text, old
    return text.replace(old, new)


def located(text: str) -> PathFileError:
    """The error of a path text, at load or when its curves are built."""
    with pytest.raises(PathFileError) as info:
        oriented_of(parse_path(text, "w.yaml"))
    return info.value


def line_of(text: str, needle: str) -> int:
    """The line (from 1) that starts with `needle` (indentation aside)."""
    return next(i + 1 for i, s in enumerate(text.splitlines()) if s.lstrip().startswith(needle))


# ----- round trips along the examples ------------------------------------------------------


@pytest.mark.parametrize("name", EXAMPLES)
def test_fk_of_the_joints_is_the_requested_pose_along_every_example(name):
    path = load_path(CONFIGS / name)
    oriented = oriented_of(path)
    rig = oriented.rig
    t = sample_times(oriented.interval, 100.0)
    joints = rig.evaluate(t, 0)
    # the requested pose, built here from the channels and the file's point (not by the curve)
    cam = oriented.timed.evaluate(t, 0)[:, [path.index_of(n) for n in path.rig.camera]]
    wanted = pose_looking_at(cam, path.rig.point)
    miss, miss_deg = pose_error(path.rig.kinematics.fk(joints), wanted)
    assert miss.max() < 0.01 and miss_deg.max() < 0.001
    # and the view ray passes through the target
    got = path.rig.kinematics.fk(joints)
    d = np.asarray(path.rig.point) - got.position
    off = np.linalg.norm(np.cross(d, got.view_axis), axis=1)
    assert off.max() < 1e-6
    rec = oriented.reconstruction(100.0)
    assert rec.ok and rec.samples == t.size
    assert rec.position_error == pytest.approx(miss.max(), abs=1e-9)


def test_slider_joints_are_the_look_at_angles_and_the_rail_position():
    """With the head upright on the carriage and no nodal offset, the slide is the camera's x
    (minus nothing) and pan/tilt are look-at's analytic angles and derivatives."""
    path = load_path(CONFIGS / "slider-head-orbit.yaml")
    rig = oriented_of(path).rig
    look = """\
space: joints
interpolation: {type: natural, ends: rest}
channels: {x: {unit: mm}, y: {unit: mm}, z: {unit: mm}, pan: {unit: deg}, tilt: {unit: deg}}
look_at: {camera: [x, y, z], point: [0, 1500, 1000], pan: pan, tilt: tilt}
keyframes:
  - {t: 0,  x: -500, y: 0, z: 920}
  - {t: 10, x: 0,    y: 0, z: 920}
  - {t: 20, x: 500,  y: 0, z: 920}
"""
    reference = oriented_of(parse_path(look, "look.yaml"))
    t = np.linspace(0.0, 20.0, 401)
    x = path.index_of("x")
    tol = {0: 1e-9, 1: 1e-7, 2: 1e-5, 3: 1e-3}
    for nu in range(4):
        got = rig.evaluate(t, nu)
        want = reference.evaluate_produced(t, nu)
        np.testing.assert_allclose(got[:, 1:], want, atol=tol[nu], err_msg=f"nu={nu}")
        slide = oriented_of(path).timed.evaluate(t, nu)[:, x]
        np.testing.assert_allclose(got[:, 0], slide, atol=tol[nu] * 100, err_msg=f"slide nu={nu}")


def test_jib_swing_derivatives_under_the_arclength_law_are_the_circle_s():
    """The jib's camera runs on a horizontal circle about the column under an arc-length law
    with eases: swing = atan2(y, x) - 90 deg, whose time derivatives follow from the channels'
    exact ones (r is constant): swing' = (x y' - y x') / r^2, swing'' = (x y'' - y x'') / r^2,
    swing''' = (x y''' - y x''' + x' y'' - y' x'') / r^2."""
    path = load_path(CONFIGS / "jib-move.yaml")
    oriented = oriented_of(path)
    t = np.linspace(*oriented.interval, 313)
    ch = [oriented.timed.evaluate(t, k) for k in range(4)]
    xi, yi = path.index_of("x"), path.index_of("y")
    x, y = (np.stack([c[:, i] for c in ch]) for i in (xi, yi))
    r2 = x[0] ** 2 + y[0] ** 2
    want = [
        np.degrees(np.arctan2(y[0], x[0])) - 90.0,
        np.degrees((x[0] * y[1] - y[0] * x[1]) / r2),
        np.degrees((x[0] * y[2] - y[0] * x[2]) / r2),
        np.degrees((x[0] * y[3] - y[0] * x[3] + x[1] * y[2] - y[1] * x[2]) / r2),
    ]
    tol = {0: 1e-9, 1: 1e-7, 2: 1e-5, 3: 1e-3}
    for nu in range(4):
        got = oriented.rig.evaluate(t, nu)[:, 0]
        np.testing.assert_allclose(got, want[nu], atol=tol[nu], err_msg=f"nu={nu}")
    assert np.abs(want[3]).max() > 1.0  # the ease's jerk is really there to be matched


ORIENTED_HEAD = """\
name: head-orientation
space: world
interpolation: {type: natural, ends: clamped}
channels:
  x: {unit: mm}
  y: {unit: mm}
  z: {unit: mm}
  pan: {unit: deg}
  tilt: {unit: deg}
  roll: {unit: deg}
rotations:
  cam: {form: pan-tilt-roll}
rig:
  model: head
  roll_axis: true
  tilt_height: 200
  camera: [x, y, z]
  orientation: cam
  joints: {pan: pan, tilt: tilt, roll: roll}
  seed: {pan: 0}
keyframes:
  - {t: 0, x: 0, y: 0, z: 200, cam: [-30, 5, 0]}
  - {t: 2, x: 0, y: 0, z: 200, cam: [40, 20, 10]}
  - {t: 4, x: 0, y: 0, z: 200, cam: [170, -10, -5]}
  - {t: 6, x: 0, y: 0, z: 200, cam: [200, 0, 0]}
"""


def test_a_head_played_by_a_rotation_group_reproduces_its_keys():
    """A pan/tilt/roll head at the origin whose orientation comes from a rotation group keyed
    in pan-tilt-roll: the joints at the keys are the keys (pan continuous past 180)."""
    oriented = oriented_of(parse_path(ORIENTED_HEAD, "head.yaml"))
    got = oriented.rig.evaluate(np.array([0.0, 2.0, 4.0, 6.0]), 0)
    np.testing.assert_allclose(
        got, [[-30, 5, 0], [40, 20, 10], [170, -10, -5], [200, 0, 0]], atol=1e-9
    )
    assert oriented.reconstruction(100.0).ok
    assert oriented.produced_names[-3:] == ("pan", "tilt", "roll")


# ----- errors at file:line:col -------------------------------------------------------------


@pytest.mark.parametrize(
    ("old", "new", "needle", "words"),
    [
        ("model: slider-head", "model: slider-hed", "model:", "unknown rig model 'slider-hed'; "
         "did you mean 'slider-head'?"),
        ("joints: {slide: slide, pan: pan, tilt: tilt}", "joints: {slide: slide, pan: pan}",
         "joints:", "joint 'tilt' of the slider is not mapped to a channel"),
        ("joints: {slide: slide, pan: pan, tilt: tilt}",
         "joints: {slide: slide, pan: pan, tilt: tlt}", "joints:",
         "declare the produced channel 'tlt' in `channels:`"),
        ("joints: {slide: slide, pan: pan, tilt: tilt}",
         "joints: {slide: slide, pan: pan, tilt: tilt, roll: tilt}", "joints:",
         "the slider has no joint 'roll'"),
        ("camera: [x, y, z]", "camera: [x, y, w]", "camera:", "'w' is not a channel"),
        ("space: world\n", "", "rig:", "add `space: world`"),
        ("  tilt:  {unit: deg,", "  tilt:  {unit: mm,", "tilt:  {unit",
         "channel 'tilt' must have unit deg"),
        ("  - {t: 0,  label: left,   x: -500,", "  - {t: 0,  label: left, pan: 3, x: -500,",
         "- {t: 0,", "channel 'pan' is a joint produced by the rig and cannot be keyed"),
        ("point: [0, 1500, 1000]", "point: [0, 1500, 1000]\n  orientation: cam", "orientation:",
         "exactly one of `target:`"),
    ],
)  # fmt: skip
def test_bad_rig_sections_are_refused_at_their_line(old, new, needle, words):
    text = edited(old, new)
    err = located(text)
    assert words in err.message
    assert err.location.file == "w.yaml" and err.location.line == line_of(text, needle)


def test_an_unreachable_pose_is_refused_with_its_time_and_miss():
    text = edited("nodal_offset: [0, 0, 0]", "nodal_offset: [0, 60, 0]")  # lens ahead of the axis
    err = located(text)
    assert err.location.line == line_of(text, "rig:")
    assert "at t=0.0000 s the slider cannot reach the camera pose: it misses by 56.93 mm" in str(
        err
    )
    assert "the worst by 60 mm" in err.message  # at t=10 s, looking straight ahead


def test_a_near_singular_pose_is_refused_with_its_time_and_joint_speed():
    err = located(edited("point: [0, 1500, 1000]", "point: [0, 10, 3000]"))  # passes below it
    msg = err.message
    assert "at t=10.0000 s the slider is 0.2755 deg from its singularity" in msg
    assert "tilt at +-90 deg: pan undetermined" in msg and "pan would turn at 418 deg/s" in msg


def test_a_target_at_the_camera_is_refused_with_its_time():
    err = located(edited("point: [0, 1500, 1000]", "point: [0, 0, 920]"))
    assert "at t=10.0000 s the target is 0 mm from the camera" in err.message


def test_check_and_stream_refuse_a_kinematic_problem_before_anything_moves(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(edited("point: [0, 1500, 1000]", "point: [0, 10, 3000]"))
    status, _, err = main_cli("check", bad)
    assert status == 2 and f"{bad}:17:1:" in err and "pan would turn at 418 deg/s" in err
    assert "Traceback" not in err
    status, _, err = main_cli(
        "stream", bad, "--device", DEVICES / "sim-slider-head.yaml", "--dry-run"
    )
    assert status == 2 and "from its singularity" in err
    assert "started simulator" not in err and "completed:" not in err


# ----- check's report and export --world ---------------------------------------------------


@pytest.mark.slow  # over half a second: the slow run
def test_check_reports_the_reconstruction_in_text_and_json():
    status, out, _ = main_cli("check", CONFIGS / "jib-move.yaml")
    assert status == 0, out
    line = next(s for s in out.splitlines() if s.startswith("  jib (swing, lift, pan, tilt):"))
    assert "position error" in line and "angle error" in line and line.endswith(
        "ok (tolerance 0.01 mm, 0.001 deg)"
    )
    status, out, _ = main_cli("check", CONFIGS / "jib-move.yaml", "--json")
    doc = json.loads(out)
    assert status == 0 and doc["ok"]
    assert doc["produced"] == ["swing", "lift", "pan", "tilt"]
    rec = doc["reconstruction"]
    assert rec["ok"] and rec["position_error"] < 0.01 and rec["angle_error_deg"] < 0.001
    assert rec["samples"] == 1562 and rec["unit"] == "mm"


def test_export_world_of_the_path_is_the_requested_pose(tmp_path):
    out = tmp_path / "camera.csv"
    status, _, err = main_cli(
        "export", CONFIGS / "slider-head-orbit.yaml", "--world", "--rate", "50", "-o", out
    )
    assert status == 0, err
    header = out.read_text().splitlines()[0].split(",")
    assert header == ["t", "x", "y", "z", "qx", "qy", "qz", "qw", "pan", "tilt", "roll"]
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert table.shape == (1001, 11)
    path = load_path(CONFIGS / "slider-head-orbit.yaml")
    cam = oriented_of(path).timed.evaluate(table[:, 0], 0)[:, :3]
    wanted = pose_looking_at(cam, path.rig.point)
    np.testing.assert_allclose(table[:, 1:4], wanted.position, atol=0.01)
    _, miss_deg = pose_error(wanted, type(wanted)(table[:, 1:4], table[:, 4:8]))
    assert miss_deg.max() < 0.001
    np.testing.assert_allclose(table[-1, 8], np.degrees(np.arctan2(500, 1500)), atol=1e-9)


def test_export_world_of_a_log_plays_its_measured_joints(tmp_path):
    log = tmp_path / "run.csv"
    status, _, err = main_cli(
        "stream", CONFIGS / "jib-move.yaml", "--device", DEVICES / "sim-jib.yaml", "--dry-run",
        "--log", log,
    )  # fmt: skip
    assert status == 0, err
    out = tmp_path / "measured.csv"
    status, _, err = main_cli(
        "export", CONFIGS / "jib-move.yaml", "--world", "--log", log, "-o", out
    )
    assert status == 0, err
    from motionpath.devices.log import read_log

    _, sample, meas = read_log(log).measured
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert table.shape == (sample.size, 12) and np.array_equal(table[:, 1], sample)
    rig = load_path(CONFIGS / "jib-move.yaml").rig.kinematics
    np.testing.assert_allclose(table[:, 2:5], rig.fk(meas).position, atol=1e-9)


def test_export_world_refuses_a_path_without_a_rig(tmp_path):
    status, _, err = main_cli(
        "export", CONFIGS / "pan-tilt-head.yaml", "--world", "-o", tmp_path / "c.csv"
    )
    assert status == 2 and "no `rig:` section (space: world)" in err
    assert not (tmp_path / "c.csv").exists()


# ----- streams to the simulator ------------------------------------------------------------


def _following_bound(rig, measured: np.ndarray, planned: np.ndarray):
    """Per row, the first-order bound of FK's position and angle change from the planned to
    the measured joints: sum_i |dp/dq_i| |dq_i| (Jacobian by central differences) and the sum
    of the angular joints' |dq_i|."""
    dq = measured - planned
    step = 1e-4
    col = np.zeros(measured.shape[1])
    lever = []
    for i in range(measured.shape[1]):
        col[:] = 0
        col[i] = step
        dp = rig.fk(measured + col).position - rig.fk(measured - col).position
        lever.append(np.linalg.norm(dp, axis=1) / (2 * step))
    lever = np.stack(lever, axis=1)
    angular = np.asarray(rig.angular)
    return (lever * np.abs(dq)).sum(axis=1), np.abs(dq[:, angular]).sum(axis=1)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "device"),
    [("slider-head-orbit.yaml", "sim-slider-head.yaml"), ("jib-move.yaml", "sim-jib.yaml")],
)
def test_streamed_joints_put_the_camera_where_the_path_asks(tmp_path, name, device):
    from motionpath.checks.preflight import preflight
    from motionpath.devices.log import read_log
    from motionpath.io.devicefile import load_device_file
    from tests.helpers import run_cli

    log = tmp_path / "run.csv"
    proc = run_cli("stream", CONFIGS / name, "--device", DEVICES / device, "--log", log,
                   timeout=180)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    data = read_log(log)
    assert data.complete and data.end == "completed", data.end
    _, sample, meas = data.measured
    keep = sample >= 0  # the path's samples (-1: the approach)
    sample, meas = sample[keep], meas[keep]
    path = load_path(CONFIGS / name)
    report = preflight(path, load_device_file(DEVICES / device))
    rig_curve = report.oriented.rig
    t = sample_times(report.timed.interval, report.rate_hz)[sample]
    order = [data.channels.index(p.name) for p in path.rig.produced]
    meas = meas[:, order]
    rig = path.rig.kinematics
    miss, miss_deg = pose_error(rig.fk(meas), rig_curve.poses(t))
    bound, bound_deg = _following_bound(rig, meas, rig_curve.evaluate(t, 0))
    assert np.all(miss <= 1.01 * bound + 0.01), (miss - bound).max()
    assert np.all(miss_deg <= 1.01 * bound_deg + 0.001), (miss_deg - bound_deg).max()
    assert sample.size > 500 and 0 < miss.max() < 20.0  # the servos really followed


def test_a_ur5e_plays_a_tool_pose_path_on_the_branch_of_its_seed():
    """A `serial` rig (the UR5e's DH table) with a quaternion rotation group: keyed with the FK
    of two joint sets, the produced joints at the keys are those joints (seeded near the
    first), and every sample between reconstructs its pose."""
    from motionpath.kinematics import SerialChain

    ur = SerialChain.ur5e()
    keys = np.array([[10, -80, 90, -100, -90, 20], [40, -70, 80, -110, -80, 50]], dtype=float)
    pose = ur.fk(keys)
    rows = "\n".join(
        f"  - {{t: {2 * i}, x: {p[0]:.17g}, y: {p[1]:.17g}, z: {p[2]:.17g}, "
        f"tool: [{', '.join(f'{c:.17g}' for c in q)}]}}"
        for i, (p, q) in enumerate(zip(pose.position, pose.quat, strict=True))
    )
    joints = "\n".join(f"  j{i}: {{unit: deg}}" for i in range(1, 7))
    text = (
        "space: world\ninterpolation: {type: natural, ends: clamped}\n"
        f"channels:\n  x: {{unit: mm}}\n  y: {{unit: mm}}\n  z: {{unit: mm}}\n{joints}\n"
        "rotations:\n  tool: {form: quaternion, interpolation: {type: slerp}}\n"
        "rig:\n  model: serial\n  dh: ur5e\n  camera: [x, y, z]\n  orientation: tool\n"
        "  joints: {" + ", ".join(f"j{i}: j{i}" for i in range(1, 7)) + "}\n"
        "  seed: {j1: 10, j2: -80, j3: 90, j4: -100, j5: -90, j6: 20}\n"
        f"keyframes:\n{rows}\n"
    )
    oriented = oriented_of(parse_path(text, "ur.yaml"), 50.0)
    np.testing.assert_allclose(oriented.rig.evaluate(np.array([0.0, 2.0]), 0), keys, atol=1e-6)
    assert oriented.reconstruction(50.0).ok
