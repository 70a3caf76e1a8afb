"""`motionpath sample/check` with time laws, arc-length sampling and --fastest, end to end (in
this process)."""

import json
import re
from types import SimpleNamespace

import numpy as np
import pytest

from motionpath.curves.build import build_curves
from motionpath.io.pathfile import load_path
from motionpath.sampling.samples import iter_chunks, sample
from motionpath.splines.arclength import step_lengths
from motionpath.timing.arclength_sampling import ArcLengthSampler
from motionpath.timing.laws import timed_curve
from tests.helpers import CONFIGS, main_cli
from tests.test_preflight_agreement import loopback_device
from tests.test_timing import CRANE

PATH = CRANE.replace("{family}", "catmull-rom")  # the library tests' crane, Catmull-Rom


def write(tmp_path, timing="{mode: keyframes}", name="crane.yaml"):
    f = tmp_path / name
    f.write_text(PATH.format(timing=timing))
    return f


def run(*args):
    """`motionpath ARGS...` in this process: returncode, stdout, stderr."""
    status, out, err = main_cli(*args)
    return SimpleNamespace(returncode=status, stdout=out, stderr=err)


def table(stdout: str) -> tuple[list[str], np.ndarray]:
    lines = stdout.strip().splitlines()
    return lines[0].split(","), np.loadtxt(lines[1:], delimiter=",", ndmin=2)


def test_sample_by_arclength_reports_the_step_error(tmp_path):
    f = write(tmp_path)
    out = run("sample", f, "--by", "arclength", "--step", "7", "--derivatives")
    assert out.returncode == 0, out.stderr
    names, data = table(out.stdout)
    assert names[:5] == ["t", "x", "y", "z", "pan"]
    err = float(re.search(r"arc-step error ([0-9.e+-]+)", out.stderr).group(1))
    assert err <= 1e-9
    np.testing.assert_allclose(data[-1, 1:5], [700, 100, 80, 0], atol=1e-6)
    # NPZ keeps every bit: under keyframe timing t is the curve parameter itself
    npz = tmp_path / "arc.npz"
    assert run("sample", f, "--by", "arclength", "--step", "7", "-o", npz).returncode == 0
    t = np.load(npz)["t"]
    steps = step_lengths(build_curves(load_path(f)).group("position"), t)
    np.testing.assert_allclose(steps[:-1], 7.0, rtol=1e-9)
    assert 0 < steps[-1] <= 7.0
    assert t.size == int(np.floor(steps.sum() / 7.0)) + 2


def test_sample_by_arclength_under_an_arclength_law_has_the_passing_times(tmp_path):
    f = write(tmp_path, "{mode: arclength, speed: 100, ease: {in: 0.5, out: 0.5}}")
    out = run("sample", f, "--by", "arclength", "--step", "10")
    assert out.returncode == 0, out.stderr
    _, data = table(out.stdout)
    t = data[:, 0]
    assert np.all(np.diff(t) > 0)
    cruise = (t > 0.6) & (t < t[-1] - 0.6)
    # at 100 mm/s, 10 mm apart is 0.1 s apart during the cruise
    np.testing.assert_allclose(np.diff(t)[cruise[1:] & cruise[:-1]], 0.1, rtol=1e-8)


def test_sample_by_time_samples_the_retimed_path(tmp_path):
    f = write(tmp_path, "{mode: arclength, duration: 8, ease: {in: 1, out: 1, shape: s-curve}}")
    out = run("sample", f, "--rate", "50")
    assert out.returncode == 0, out.stderr
    _, data = table(out.stdout)
    assert data[-1, 0] == pytest.approx(8.0)
    assert data.shape[0] == 401
    np.testing.assert_allclose(data[-1, 1:], [700, 100, 80, 0], atol=1e-6)


def test_keyframe_timing_output_is_what_the_curves_give(tmp_path):
    f = write(tmp_path)
    out = run("sample", f, "--rate", "25", "--derivatives")
    assert out.returncode == 0, out.stderr
    _, data = table(out.stdout)
    path = load_path(f)
    ref = sample(build_curves(path), path.channel_names, 25.0, 3).columns()[1]
    np.testing.assert_allclose(data, ref, rtol=1e-9, atol=1e-9)


def test_infeasible_speed_exits_1_naming_channel_where_and_fastest(tmp_path):
    f = write(tmp_path, "{mode: arclength, speed: 900, ease: {in: 0.5, out: 0.5}}")
    for cmd in ("sample", "check"):
        out = run(cmd, f)
        assert out.returncode == 1, out.stderr
        assert "channel 'pan' acceleration" in out.stderr
        assert "at t=" in out.stderr
        assert "fastest feasible speed is" in out.stderr
        assert out.stdout == ""


def test_check_reports_physical_limits_and_the_c2_stream(tmp_path):
    f = write(
        tmp_path, "{mode: arclength, speed: 150, ease: {in: 0.5, out: 0.5, shape: trapezoid}}"
    )
    out = run("check", f)
    assert out.returncode == 0, out.stderr
    assert "time law: arclength" in out.stdout
    assert "C2 on the stream" in out.stdout
    assert "at a knot" in out.stdout and "natural interpolation" in out.stdout
    assert "at a ease" in out.stdout or "use ease shape s-curve" in out.stdout
    doc = json.loads(run("check", f, "--json").stdout)
    causes = {j["cause"] for j in doc["stream_jumps"]}
    assert {"knot", "ease"} <= causes
    assert doc["timing"]["mode"] == "arclength"


def test_check_and_sample_fastest(tmp_path):
    f = write(tmp_path)
    out = run("check", f, "--fastest", "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["ok"] and doc["timing"]["mode"] == "fastest"
    worst = max(abs(r["value"]) / r["limit"] for r in doc["limits"] if r["kind"] != "position")
    assert 0.95 <= worst <= 1 + 1e-9
    npz = tmp_path / "fast.npz"
    out = run("sample", f, "--fastest", "--derivatives", "-o", npz)
    assert out.returncode == 0, out.stderr
    data = np.load(npz)
    assert data["t"][-1] == pytest.approx(doc["timing"]["interval_s"][1])
    assert np.abs(data["x.acc"]).max() <= 1500 * (1 + 1e-9)


def test_check_fastest_says_what_the_laws_steps_are_in_one_line_per_channel(tmp_path):
    f = write(tmp_path)
    text = run("check", f, "--fastest").stdout
    doc = json.loads(run("check", f, "--fastest", "--json").stdout)
    law = [j for j in doc["stream_jumps"] if j["cause"] == "law"]
    assert law and "not listed" not in text
    for ch in {j["channel"] for j in law}:
        mine = [j for j in law if j["channel"] == ch]
        worst = max(mine, key=lambda j: abs(j["size"]))
        (line,) = [x for x in text.splitlines() if x.strip().startswith(f"{ch} ") and "law" in x]
        assert f"acceleration steps {len(mine)} times where the fastest law's acceleration" in line
        assert f"the largest {worst['size']:+.6g}" in line and "give jerk limits" in line


LINE = """\
channels:
  x: {unit: mm, limits: {velocity: 200, acceleration: 100}}
  y: {unit: mm, limits: {velocity: 200, acceleration: 100}}
groups: {position: [x, y]}
timing: {mode: arclength, speed: 50%s}
keyframes:
  - {t: 0, x: 0, y: 0}
  - {t: 2, x: 100, y: 20}
  - {t: 4, x: 200, y: 40}
"""


def test_a_missing_ease_is_named_as_the_cause_with_the_ease_that_fixes_it(tmp_path):
    f = tmp_path / "line.yaml"
    f.write_text(LINE % ", ease: {in: 1}")
    out = run("check", f)
    assert out.returncode == 1
    assert "comes to rest at full speed (50 mm/s) with no ease: a step of velocity" in out.stderr
    assert "add `ease: {out: 1}` (s)" in out.stderr and "fastest feasible" not in out.stderr
    f.write_text(LINE % "")
    err = run("check", f).stderr
    assert "starts from rest and comes to rest at full speed" in err
    assert "add `ease: {in: 1, out: 1}` (s)" in err
    f.write_text(LINE % ", ease: {in: 1, out: 1}")  # what it said
    assert run("check", f).returncode == 0


def test_step_without_arclength_is_refused(tmp_path):
    f = write(tmp_path)
    out = run("sample", f, "--step", "3")
    assert out.returncode == 2
    assert "--by arclength" in out.stderr


def test_arclength_sampling_in_chunks_equals_one_chunk_and_measures_across_them(tmp_path):
    f = write(tmp_path, "{mode: arclength, speed: 120, ease: {in: 0.5, out: 0.5}}")
    path = load_path(f)
    curves = build_curves(path)
    timed = timed_curve(path, curves)
    one = ArcLengthSampler(curves, timed, "position", 0.5)
    many = ArcLengthSampler(curves, timed, "position", 0.5)
    a = np.vstack(list(one.chunks(3, chunk=10_000)))
    parts = list(many.chunks(3, chunk=97))
    assert len(parts) == int(np.ceil(one.count / 97)) and len(parts) > 10
    np.testing.assert_allclose(np.vstack(parts), a, rtol=1e-9, atol=1e-9)
    assert many.max_error <= 1e-9 and one.max_error <= 1e-9
    assert a.shape[0] == one.count


def test_time_chunks_of_a_retimed_path_cover_it_once():
    from motionpath.io.pathfile import parse_path

    path = parse_path(
        PATH.format(timing="{mode: arclength, speed: 50, ease: {in: 1, out: 1}}"), "p.yaml"
    )
    timed = timed_curve(path, build_curves(path))
    chunks = list(iter_chunks(timed, path.channel_names, 1000.0, 1, chunk=1000))
    t = np.concatenate([c.time_s for c in chunks])
    assert len(chunks) > 5
    assert t[0] == 0.0 and t[-1] == timed.interval[1]
    np.testing.assert_allclose(np.diff(t[:-1]), 1e-3, rtol=1e-9)


@pytest.mark.slow  # a look-at path's fastest laws, their check and a dry run: about 3 s
def test_the_fastest_law_keeps_a_look_ats_limits_too(tmp_path):
    """The fastest law is the position channels'; a look-at's pan and tilt (not in its bounds)
    used to exceed theirs under it (pan velocity 114% of its limit on configs/orbit-look-at.yaml
    with --fastest). Now the law is slowed as a whole until they keep them, on its samples."""
    # without pan's jerk limit: the law is the channels' (velocity + acceleration), which steps
    # u'' at its start, so a jerk limit of a produced channel is not kept by it (a step of pan's
    # acceleration from rest: `check` refuses it on the samples sent, as the stream does)
    text = (CONFIGS / "orbit-look-at.yaml").read_text()
    jerked = "pan: {unit: deg, limits: {velocity: 60, acceleration: 60, jerk: 200}}"
    assert jerked in text
    f = tmp_path / "orbit.yaml"
    f.write_text(text.replace(jerked, "pan: {unit: deg, limits: {velocity: 60, acceleration: 60}}"))
    status, out, _ = main_cli("check", f, "--fastest")
    assert status == 0, out
    assert "result: within limits" in out
    pan = re.search(r"pan\s+velocity\s+limit 60 deg/s\s+worst \S+ at t=\S+ s\s+ok \((\d+)%\)", out)
    assert pan is not None and 99 <= int(pan.group(1)) <= 100, out  # as fast as the pan allows
    # with it (the file as it is): the law is jerk-limited on pan too (it was the channels'
    # bang-bang law, whose step of u'' at the start check and stream refused); pan's
    # acceleration steps at the camera path's C1 keys, so the law comes to rest at each
    status, out, _ = main_cli("check", "configs/orbit-look-at.yaml", "--fastest")
    assert status == 0 and "result: within limits" in out, out
    used = [int(p) for p in re.findall(r"limit .* ok \((\d+)%\)", out)]
    assert max(used) == 100, out  # some limit binds
    assert "the law comes to rest at key 1 (t=" in out and ", key 3 (t=" in out, out
    assert "look-at's pan or tilt" in out
    device = tmp_path / "device.yaml"
    device.write_text(loopback_device(100, {"x": "m", "y": "m", "z": "m", "pan": "deg"}))
    status, _, err = main_cli("stream", "configs/orbit-look-at.yaml", "--fastest", "--device",
                              device, "--dry-run")  # fmt: skip
    assert status == 0, err


@pytest.mark.slow  # a world path's joints under IK, fitted and checked: about 3 s
def test_a_world_path_is_timed_fastest_by_its_joints_limits(tmp_path):
    """configs/jib-move.yaml's camera path has no limits of its own, its rig's joints have:
    `timing: {mode: fastest}` was refused ("nothing to time the move by"); now the joints time
    it (a sequential LP on them, fitted on the samples): within every joint limit, one of them
    reached, and faster than the file's eased arc-length law (15.6 s)."""
    text = (CONFIGS / "jib-move.yaml").read_text()
    f = tmp_path / "jib-fastest.yaml"
    f.write_text(re.sub(r"^timing: .*$", "timing: {mode: fastest}", text, flags=re.M))
    status, out, _ = main_cli("check", f)
    assert status == 0, out
    assert "result: within limits" in out
    duration = float(re.search(r"time law: fastest, 0 to (\S+) s", out).group(1))
    assert duration < 15.0
    used = [int(p) for p in re.findall(r"(?:velocity|acceleration)\s+limit .* ok \((\d+)%\)", out)]
    assert max(used) >= 95, out
