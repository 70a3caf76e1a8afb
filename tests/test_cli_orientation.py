"""`motionpath sample / check / plot` with rotation groups and look-at, end to end (in this
process), under keyframe timing and under an arc-length time law."""

from __future__ import annotations

import csv
import json
import re
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.helpers import CONFIGS, main_cli

HEAD = CONFIGS / "head-rotation.yaml"
ORBIT = CONFIGS / "orbit-look-at.yaml"


def run(*args):
    """`motionpath ARGS...` in this process: returncode, stdout, stderr."""
    status, out, err = main_cli(*args)
    return SimpleNamespace(returncode=status, stdout=out, stderr=err)


def table(text: str) -> dict[str, np.ndarray]:
    rows = list(csv.reader(text.splitlines()))
    data = np.array(rows[1:], dtype=float)
    return {name: data[:, i] for i, name in enumerate(rows[0])}


def test_sample_rotation_columns_and_rates():
    out = run("sample", HEAD, "--derivatives", "--rate", "1000")
    assert out.returncode == 0, out.stderr
    cols = table(out.stdout)
    for name in ("head.pan", "head.tilt", "head.roll", "head.wx", "head.alphaz", "pan.vel"):
        assert name in cols
    t = cols["t"]
    assert cols["head.pan"][0] == 350.0 and abs(cols["head.pan"][t == 2.0][0] - 370.0) < 1e-9
    assert np.max(np.abs(np.diff(cols["head.pan"]))) < 1.0  # continuous, no 360 jumps
    ptr = np.stack([cols["head.pan"], cols["head.tilt"], cols["head.roll"]], axis=1)
    q = Rotation.from_euler("ZXY", ptr, degrees=True)  # the camera convention
    h = t[1] - t[0]
    w_fd = np.degrees((q[2:] * q[:-2].inv()).as_rotvec()) / (2 * h)
    w = np.stack([cols[f"head.w{a}"] for a in "xyz"], axis=1)[1:-1]
    assert np.allclose(w, w_fd, atol=1e-3 * np.abs(w).max())


def test_check_reports_rotation_continuity_and_limits_json():
    out = run("check", HEAD, "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    classes = {(k["rotation"], k["keyframe"]): k["class"] for k in doc["rotations"]}
    assert classes == {("head", 1): "C1", ("head", 2): "C1"}  # squad: C1, not C2
    kinds = {(r["channel"], r["kind"]) for r in doc["limits"]}
    assert {("head", "angular_velocity"), ("head", "angular_acceleration")} <= kinds
    assert doc["ok"]
    text = run("check", HEAD).stdout
    assert "rotation head at t=2.0000 s key 1: C1" in text


def test_slerp_rotation_is_c0_and_limit_exceeded_exit_1(tmp_path):
    f = tmp_path / "slerp.yaml"
    f.write_text(
        HEAD.read_text()
        .replace("type: squad", "type: slerp")
        .replace("angular_velocity: 90", "angular_velocity: 10")
    )
    out = run("check", f, "--json")
    assert out.returncode == 1, out.stderr
    doc = json.loads(out.stdout)
    assert {k["class"] for k in doc["rotations"]} == {"C0"}
    bad = [r for r in doc["limits"] if not r["ok"]]
    assert [(r["channel"], r["kind"]) for r in bad] == [
        ("head", "angular_velocity"),
        ("head", "angular_acceleration"),  # slerp's velocity step at a key: unbounded
    ]
    jump = max(k["jumps"]["angular_velocity"] for k in doc["rotations"])
    assert bad[1]["value"] is None and bad[1]["step_kind"] == "angular_velocity"
    # the worst step: a key's jump (keyframe timing: u' = 1) or, larger here, the one from
    # rest into the slerp's last segment at its end, where the stream stops
    assert bad[1]["step"] > jump and bad[1]["time_s"] == pytest.approx(6.0)
    assert bad[1]["note"].startswith("from rest at its end")
    text = run("check", f).stdout
    assert "head angular velocity step +" in text
    assert "angular acceleration there is unbounded" in text


@pytest.mark.slow  # renders whole figures: the slow run
def test_orbit_sample_check_plot(tmp_path):
    out = run("check", ORBIT, "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["produced"] == ["pan", "tilt"]
    assert {("pan", "velocity"), ("tilt", "position")} <= {
        (r["channel"], r["kind"]) for r in doc["limits"]
    }
    out = run("sample", ORBIT, "--derivatives", "--rate", "200")
    cols = table(out.stdout)
    pan = cols["pan"]
    assert pan[0] == 90.0 and abs(pan[-1] - 450.0) < 1e-9  # a whole turn, continuous
    assert np.max(np.abs(np.diff(pan))) < 1.0
    png = tmp_path / "orbit.png"
    out = run("plot", ORBIT, "--view", "orientation", "-o", png)
    assert out.returncode == 0, out.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out = run("plot", HEAD, "--view", "orientation", "-o", tmp_path / "head.svg")
    assert out.returncode == 0, out.stderr
    assert 'id="head:angular_velocity"' in (tmp_path / "head.svg").read_text()


def test_retimed_arclength_orbit_follows_the_time_law(tmp_path):
    f = tmp_path / "orbit-arc.yaml"
    f.write_text(
        re.sub(r"^timing: .*$", "timing: {mode: arclength, speed: 1.5, ease: {in: 1, out: 1}}",
               ORBIT.read_text(), flags=re.M)  # fmt: skip
    )
    out = run("sample", f, "--derivatives", "--rate", "500")
    assert out.returncode == 0, out.stderr
    cols = table(out.stdout)
    t, pan, vel, acc = cols["t"], cols["pan"], cols["pan.vel"], cols["pan.acc"]
    assert t[-1] != 12.0  # retimed
    h = t[1] - t[0]
    inner = slice(2, -2)
    assert np.allclose(np.gradient(pan, h)[inner], vel[inner], atol=2e-3 * np.abs(vel).max())
    assert np.allclose(np.gradient(vel, h)[inner], acc[inner], atol=2e-2 * np.abs(acc).max())
    assert vel[0] == 0.0 or abs(vel[0]) < 1e-6  # eased in from rest
    out = run("check", f, "--json")
    assert out.returncode in (0, 1), out.stderr
    assert any(r["channel"] == "pan" for r in json.loads(out.stdout)["limits"])


def test_retimed_rotation_rates_chain_rule(tmp_path):
    f = tmp_path / "head-arc.yaml"
    f.write_text(
        HEAD.read_text()
        .replace("channels:", "groups: {position: [slide]}\ntiming: {mode: arclength, speed: 150, "
                 "ease: {in: 1, out: 1}}\nchannels:")
    )
    out = run("sample", f, "--derivatives", "--rate", "1000")
    assert out.returncode == 0, out.stderr
    cols = table(out.stdout)
    t = cols["t"]
    ptr = np.stack([cols["head.pan"], cols["head.tilt"], cols["head.roll"]], axis=1)
    q = Rotation.from_euler("ZXY", ptr, degrees=True)
    h = t[1] - t[0]
    w_fd = np.degrees((q[2:] * q[:-2].inv()).as_rotvec()) / (2 * h)
    w = np.stack([cols[f"head.w{a}"] for a in "xyz"], axis=1)
    assert np.allclose(w[1:-1], w_fd, atol=2e-3 * np.abs(w).max())
    alpha = np.stack([cols[f"head.alpha{a}"] for a in "xyz"], axis=1)
    a_fd = (w[2:] - w[:-2]) / (2 * h)
    key = np.zeros(t.size, bool)  # angular acceleration jumps at keys (C1): skip them
    for u in (2.0, 4.0):
        i = int(np.argmin(np.abs(cols["slide"] - {2.0: 300, 4.0: 600}[u])))
        key[max(i - 3, 0) : i + 4] = True
    ok = ~key[1:-1]
    assert np.allclose(alpha[1:-1][ok], a_fd[ok], atol=5e-3 * np.abs(alpha).max())


SLERP_FROM_REST = """\
name: slerp-head
channels:
  slide: {unit: mm, limits: {velocity: 200}}
rotations:
  head:
    form: pan-tilt-roll
    degrees: true
    interpolation: %s
    limits: {angular_velocity: 90, angular_acceleration: 180}
keyframes:
  - {t: 0, slide: 0, head: [0, 0, 0]}
  - {t: 4, slide: 300, head: [80, 0, 0]}
"""


@pytest.mark.slow  # two checks of a rotation path: about 1 s
def test_a_rotation_that_starts_moving_is_a_step_from_rest_where_its_acceleration_is_limited(
    tmp_path,
):
    """A slerp turns at 20 deg/s from its first key, so a stream, which starts at rest, steps
    the head's angular velocity there: unbounded angular acceleration, whatever the rate. Like
    a channel's step from rest, it is refused where an angular acceleration limit is set (it
    passed: the samples' angular acceleration is 0). Clamped squad ends start at rest."""
    f = tmp_path / "slerp.yaml"
    f.write_text(SLERP_FROM_REST % "{type: slerp}")
    status, out, _ = main_cli("check", f)
    assert status == 1, out
    assert ("head angular velocity step +20 deg/s at t=0.0000 s (key 0): its angular "
            "acceleration there is unbounded") in out and "from rest at its start" in out
    f.write_text(SLERP_FROM_REST % "{type: squad, ends: clamped}")
    status, out, _ = main_cli("check", f)
    assert status == 0, out
