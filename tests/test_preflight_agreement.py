"""`motionpath check PATH --device DEV` and `motionpath stream PATH --device DEV --dry-run` ask the
same pre-flight, so they agree: check exits 0 exactly when the dry run does, and when both refuse,
the dry run names the very failure check lists first (the worst), in the same words.

Fast: in this process (`main_cli`), no simulator, no subprocess; the dry run runs on a manual
clock against the in-memory loopback device.
"""

from __future__ import annotations

import math
import re
import tempfile
from pathlib import Path

import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

from tests.helpers import CONFIGS, DEVICES, main_cli

CHANNELS = ("pan", "tilt")
INTERPOLATIONS = ("natural", "catmull-rom", "kochanek-bartels")


def check_failures(out: str) -> list[str]:
    """The failure sentences check printed: the lines after `result: LIMITS EXCEEDED`, worst
    first."""
    marker = "result: LIMITS EXCEEDED"
    assert marker in out, out
    tail = out.split(marker, 1)[1].splitlines()
    return [line.strip() for line in tail if line.startswith("  ") and line.strip()]


def stream_refusal(err: str) -> str:
    """The sentence of the dry run's refusal: `path: <describe()> ...; nothing was moved`."""
    lines = [line for line in err.splitlines() if line.startswith("motionpath: error: path: ")]
    assert len(lines) == 1, err
    assert lines[0].endswith("; nothing was moved"), err
    return lines[0]


def assert_agree(path_file: Path, device_file: Path) -> tuple[int, str, str]:
    """Run both commands; assert they agree; return (status, check stdout, dry-run stderr)."""
    c_status, c_out, c_err = main_cli("check", path_file, "--device", device_file)
    s_status, _s_out, s_err = main_cli("stream", path_file, "--device", device_file, "--dry-run")
    assert c_status in (0, 1), f"check: status {c_status}\n{c_out}\n{c_err}"
    assert s_status in (0, 1), f"dry run: status {s_status}\n{s_err}"
    assert (c_status == 0) == (s_status == 0), (
        f"check exited {c_status}, the dry run {s_status}\n--- check:\n{c_out}\n"
        f"--- dry run:\n{s_err}\n--- path:\n{path_file.read_text()}\n"
        f"--- device:\n{device_file.read_text()}"
    )
    if c_status == 0:
        assert "result: within limits" in c_out
        assert "completed:" in s_err and "nothing was moved" not in s_err, s_err
    else:
        worst = check_failures(c_out)[0]
        refusal = stream_refusal(s_err)
        assert f"path: {worst}" in refusal, (
            f"check's worst failure:\n  {worst}\nthe dry run's refusal:\n  {refusal}\n"
            f"--- check:\n{c_out}\n--- path:\n{path_file.read_text()}\n"
            f"--- device:\n{device_file.read_text()}"
        )
    return c_status, c_out, s_err


# ----------------------------------------------------------------------------- strategies


def num(x: float) -> str:
    return f"{x:.3f}"


@st.composite
def limits_text(draw, lo: float, hi: float, scale: float) -> str | None:
    """A YAML flow mapping of random limits (each kind sometimes absent), or None (no limits)."""
    if draw(st.booleans()) and draw(st.booleans()):
        return None
    parts = []
    if draw(st.booleans()):
        a = draw(st.floats(lo, -1.0))
        b = draw(st.floats(1.0, hi))
        parts.append(f"position: [{num(a)}, {num(b)}]")
    for kind, low, high in (
        ("velocity", 5.0, 300.0),
        ("acceleration", 10.0, 3000.0),
        ("jerk", 50.0, 1e5),
    ):
        if draw(st.booleans()):
            parts.append(f"{kind}: {num(draw(st.floats(low, high)) * scale)}")
    return "{" + ", ".join(parts) + "}" if parts else None


@st.composite
def path_text(draw) -> str:
    count = draw(st.integers(3, 6))
    steps = draw(st.lists(st.floats(0.15, 0.8), min_size=count - 1, max_size=count - 1))
    times = [0.0]
    for s in steps:
        times.append(times[-1] + s)
    kind = draw(st.sampled_from(INTERPOLATIONS))
    closed = draw(st.integers(0, 3)) == 0  # a loop: streamed once, from rest to rest
    ends = draw(st.sampled_from(("clamped", "natural")))
    interp = f"{{type: {kind}" + ("" if closed else f", ends: {ends}")
    if kind == "kochanek-bartels":
        for p in ("tension", "continuity", "bias"):
            interp += f", {p}: {num(draw(st.floats(-0.5, 0.5)))}"
    interp += "}"
    lines = ["name: random", f"closed: {str(closed).lower()}", f"interpolation: {interp}",
             "channels:"]  # fmt: skip
    for ch in CHANNELS:
        lim = draw(limits_text(-60.0, 60.0, 1.0))
        lines.append(f"  {ch}: {{unit: deg" + (f", limits: {lim}" if lim else "") + "}")
    lines.append("keyframes:")
    for t in times:
        # the dry run's machine starts at 0 (or inside the limits): the first key anywhere, so
        # the approach move, planned within every limit (jerk too), is part of what agrees
        values = ", ".join(f"{ch}: {num(draw(st.floats(-40.0, 40.0)))}" for ch in CHANNELS)
        lines.append(f"  - {{t: {num(t)}, {values}}}")
    return "\n".join(lines) + "\n"


@st.composite
def device_text(draw) -> str:
    rate = draw(st.integers(20, 500))
    lines = ["name: random-loopback", "driver: loopback", f"rate: {rate}", "axes:"]
    for i, ch in enumerate(CHANNELS, 1):
        lim = draw(limits_text(-80.0, 80.0, 1.5))
        lines.append(f"  {ch}: {{axis: {i}, unit: deg" + (f", limits: {lim}" if lim else "") + "}")
    return "\n".join(lines) + "\n"


@settings(max_examples=40, deadline=None)
@given(path=path_text(), device=device_text())
def test_check_with_the_device_and_the_dry_run_always_agree(path: str, device: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path_file, device_file = Path(tmp, "path.yaml"), Path(tmp, "device.yaml")
        path_file.write_text(path)
        device_file.write_text(device)
        status, out, _ = assert_agree(path_file, device_file)
    event("both run" if status == 0 else "both refuse")
    if status:
        worst = check_failures(out)[0]
        whose = "device" if "the device limit" in worst else "path"
        event(f"worst: {worst.split()[1]} ({whose} limit)")


def loopback_device(rate_hz: int, units: dict[str, str]) -> str:
    """A loopback device file with one axis per channel (`units`: name -> unit), no limits of
    its own."""
    axes = "".join(f"  {name}: {{axis: {i}, unit: {unit}}}\n" for i, (name, unit) in
                   enumerate(units.items()))  # fmt: skip
    return f"name: loopback\ndriver: loopback\nrate: {rate_hz}\naxes:\n{axes}"


BARE_DEVICE = loopback_device(100, {"pan": "deg", "tilt": "deg"})


def check_alone_vs_dry_run(path: str) -> tuple[int, int, str]:
    """`check PATH --rate 100` and the dry run to BARE_DEVICE: both statuses and check's
    report, after asserting that one refuses exactly when the other does (as input, exit 2, or
    on a limit, exit 1)."""
    with tempfile.TemporaryDirectory() as tmp:
        path_file, device_file = Path(tmp, "path.yaml"), Path(tmp, "device.yaml")
        path_file.write_text(path)
        device_file.write_text(BARE_DEVICE)
        c_status, c_out, c_err = main_cli("check", path_file, "--rate", "100")
        s_status, _, s_err = main_cli("stream", path_file, "--device", device_file, "--dry-run")
    assert (c_status == 2) == (s_status == 2), (c_err, s_err)
    assert (c_status == 0) == (s_status == 0), (
        f"check exited {c_status}, the dry run {s_status}\n--- check:\n{c_out}\n"
        f"--- dry run:\n{s_err}\n--- path:\n{path}"
    )
    return c_status, s_status, c_out


@settings(max_examples=40, deadline=None)
@given(path=path_text())
def test_check_alone_and_the_dry_run_agree_on_a_device_without_limits(path: str) -> None:
    """The path's own limits only, at one rate: `check PATH` (exact on the curves) refuses
    exactly when the stream's pre-flight of the samples sent does (a loop's steps from rest
    at its ends were one place where they did not)."""
    assert check_alone_vs_dry_run(path)[0] in (0, 1)  # every such file is valid input
    event("loop" if "closed: true" in path else "open")


@st.composite
def retimed_path_text(draw) -> str:
    """A random path of `path_text` under a time law: fastest, or constant speed along the
    two channels' curve with eases."""
    text = draw(path_text())
    if draw(st.booleans()):
        law = "timing: {mode: fastest}\n"
    else:
        ease = num(draw(st.floats(0.0, 0.5)))
        law = (f"timing: {{mode: arclength, duration: {num(draw(st.floats(1.0, 6.0)))}, "
               f"ease: {{in: {ease}, out: {ease}}}, group: g}}\n")  # fmt: skip
        text = text.replace("channels:", "groups: {g: [pan, tilt]}\nchannels:")
    return text.replace("keyframes:", law + "keyframes:")


@pytest.mark.slow  # 40 laws, fastest among them, checked and dry-run: a few seconds
@settings(max_examples=40, deadline=None)
@given(path=retimed_path_text())
def test_check_alone_and_the_dry_run_agree_under_a_time_law_too(path: str) -> None:
    """As above, under fastest and arc-length laws: `check` looked at the law's samples only,
    and passed a path whose pan acceleration peaked between two of them (13,400 deg/s^2 at a
    near-cusp of a loose Kochanek-Bartels loop, 963 at the samples), which the stream refused
    by the samples' finite differences (2,277 against 1,563). Now check looks at those too.
    Some are refused as input by both (fastest with nothing limited that moves)."""
    status, _, _ = check_alone_vs_dry_run(path)
    event(("fastest" if "fastest" in path else "arclength") + (" input refused" * (status == 2)))


@st.composite
def look_at_path_text(draw) -> str:
    """A camera path (x, y, z in m, random keys round a subject) whose pan and tilt are
    produced by a look-at, with random limits on both (pan's jerk among them), keyed or
    fastest timing."""
    count = draw(st.integers(3, 5))
    kind = draw(st.sampled_from(("natural", "catmull-rom")))
    lines = ["name: camera", f"interpolation: {{type: {kind}}}", "channels:"]
    for ch in ("x", "y"):
        lim = draw(limits_text(-20.0, 20.0, 0.02))
        lines.append(f"  {ch}: {{unit: m" + (f", limits: {lim}" if lim else "") + "}")
    lines.append("  z: {unit: m}")
    for ch in ("pan", "tilt"):
        lim = draw(limits_text(-170.0, 170.0, 1.0))
        lines.append(f"  {ch}: {{unit: deg" + (f", limits: {lim}" if lim else "") + "}")
    lines += ["groups: {position: [x, y, z]}",
              "look_at: {camera: [x, y, z], point: [0, 0, 1.5], pan: pan, tilt: tilt}"]  # fmt: skip
    if draw(st.booleans()):
        lines.append("timing: {mode: fastest}")
    lines.append("keyframes:")
    for k in range(count):
        angle = 1.2 * k + draw(st.floats(-0.4, 0.4))
        radius = draw(st.floats(2.0, 5.0))
        x, y = radius * math.cos(angle), radius * math.sin(angle)
        z = draw(st.floats(1.0, 2.5))
        lines.append(f"  - {{t: {num(1.5 * k)}, x: {num(x)}, y: {num(y)}, z: {num(z)}}}")
    return "\n".join(lines) + "\n"


@pytest.mark.slow  # 25 look-at paths, fastest among them, checked and dry-run: about 20 s
@settings(max_examples=25, deadline=None)
@given(path=look_at_path_text())
def test_check_alone_and_the_dry_run_agree_on_a_look_ats_produced_channels(path: str) -> None:
    """Pan and tilt produced by a look-at, with limits of their own: `check` refuses exactly
    when the stream's pre-flight does. And the fastest law keeps every limit a time law can
    keep (all but positions): its bang-bang start stepped pan's acceleration from rest where
    pan had a jerk limit, and stepped the velocity where only tilt had an acceleration limit."""
    status, _, out = check_alone_vs_dry_run(path)
    fastest = "fastest" in path
    event(("fastest" if fastest else "keyframes") + f" status {status}")
    if fastest and status == 1:
        failures = check_failures(out)
        assert all(" position " in f for f in failures), "\n".join(failures) + "\n" + path


# ----------------------------------------------------------------------------- examples


def camera_path(limits: dict[str, str], keys: list[tuple[float, ...]], law: str = "") -> str:
    """A natural camera path round a subject, pan and tilt produced by its look-at; `limits`:
    channel -> flow mapping; keys (x, y, z) 1.5 s apart."""
    lines = ["name: camera", "interpolation: {type: natural}", "channels:"]
    for ch, unit in (("x", "m"), ("y", "m"), ("z", "m"), ("pan", "deg"), ("tilt", "deg")):
        lines.append(f"  {ch}: {{unit: {unit}" + (f", limits: {limits[ch]}" if ch in limits else "")
                     + "}")  # fmt: skip
    lines += ["groups: {position: [x, y, z]}",
              "look_at: {camera: [x, y, z], point: [0, 0, 1.5], pan: pan, tilt: tilt}"]  # fmt: skip
    lines += [law] if law else []
    lines.append("keyframes:")
    lines += [f"  - {{t: {1.5 * k}, x: {x}, y: {y}, z: {z}}}" for k, (x, y, z) in enumerate(keys)]
    return "\n".join(lines) + "\n"


def test_a_look_ats_start_from_rest_is_refused_by_check_alone_as_by_the_stream() -> None:
    """Keyframe timing, clamped ends: the camera starts from rest with a step of acceleration,
    so tilt's jerk from rest is unbounded. The dry run refused it (tilt jerk 365 deg/s^3 on the
    samples sent) and `check` passed it: it looked at tilt on the samples, not from rest.
    Found by the look-at property above."""
    keys = [(2.0, 0.0, 1.0), (0.725, 1.864, 1.0), (-1.475, 1.351, 1.0)]
    status, _, out = check_alone_vs_dry_run(camera_path({"tilt": "{jerk: 50}"}, keys))
    assert status == 1
    assert check_failures(out)[0].startswith("tilt jerk ") and "from rest" in out


@pytest.mark.slow  # three fastest laws, checked and dry-run: about 3 s
@pytest.mark.parametrize(
    ("limits", "keys"),
    [
        # only tilt has an acceleration limit: the channels' law stepped the camera's velocity
        # at the start (tilt's acceleration 78 deg/s^2 against 10 on the samples sent)
        ({"x": "{velocity: 0.1}", "y": "{velocity: 1.137}", "pan": "{velocity: 5}",
          "tilt": "{velocity: 299, acceleration: 10}"},
         [(4.56, 0.0, 1.198), (2.553, 3.914, 2.035), (-3.093, 2.834, 2.364),
          (-2.025, -0.118, 1.885)]),
        # tilt's velocity limit: a secant between two samples went 3e-5 over it
        ({"y": "{velocity: 0.2, acceleration: 2.826}", "tilt": "{velocity: 7.777}"},
         [(4.933, 0.0, 2.21), (1.54, 1.586, 1.0), (-1.475, 1.351, 2.0), (-1.519, -1.301, 2.0),
          (0.175, -1.992, 1.0)]),
        # pan's acceleration limit binds though x has one: the channels' law, slowed in 0.1 %
        # steps, had not converged after 20 (pan 10.0138 against 10) and took 1,443 s; the law
        # with pan in it takes 105 s
        ({"x": "{acceleration: 31.051}", "y": "{velocity: 0.1}", "pan": "{acceleration: 10}"},
         [(1.976, 0.306, 1.0), (1.77, 2.371, 1.0), (-1.328, 1.8, 1.0), (-1.794, -0.885, 1.0),
          (0.355, -4.043, 1.0)]),
    ],
)  # fmt: skip
def test_the_fastest_law_keeps_a_look_ats_limits_on_the_samples_sent(limits, keys) -> None:
    """Both came from the look-at property above, refused by `check` and the dry run alike:
    the fastest law now keeps them, so both pass it."""
    path = camera_path(limits, keys, "timing: {mode: fastest}")
    status, _, out = check_alone_vs_dry_run(path)
    assert status == 0, out
    duration = float(re.search(r"time law: fastest, 0 to (\S+) s", out).group(1))
    assert duration < 150.0, out


def test_the_issue_repro_a_jerk_limit_refused_by_both_in_the_same_words(tmp_path) -> None:
    text = (CONFIGS / "pan-tilt-head.yaml").read_text()
    old = "limits: {position: [-90, 90], velocity: 60, acceleration: 120}"
    assert text.count(old) == 1
    path_file = tmp_path / "pan-tilt-head.yaml"
    path_file.write_text(text.replace(old, old[:-1] + ", jerk: 1}"))
    status, out, err = assert_agree(path_file, DEVICES / "sim-pan-tilt.yaml")
    assert status == 1
    worst = check_failures(out)[0]
    assert worst.startswith("pan jerk ") and "exceeds the path limit 1 deg/s^3" in worst
    assert f"path: {worst}" in err


def test_check_with_a_device_names_the_device_limit(tmp_path) -> None:
    path_file = tmp_path / "path.yaml"
    path_file.write_text(
        "name: fast pan\n"
        "interpolation: {type: natural, ends: clamped}\n"
        "channels:\n"
        "  pan: {unit: deg, limits: {velocity: 1000}}\n"
        "  tilt: {unit: deg}\n"
        "keyframes:\n"
        "  - {t: 0, pan: 0, tilt: 0}\n"
        "  - {t: 1, pan: 60, tilt: 1}\n"
    )
    device_file = tmp_path / "device.yaml"
    device_file.write_text(
        "driver: loopback\nrate: 100\naxes:\n"
        "  pan: {axis: 1, unit: deg, limits: {velocity: 20}}\n"
        "  tilt: {axis: 2, unit: deg}\n"
    )
    status, out, err = assert_agree(path_file, device_file)
    assert status == 1
    (worst,) = check_failures(out)
    assert worst.startswith("pan velocity +") and "exceeds the device limit 20 deg/s" in worst
    assert f"with device {device_file}" in out
    assert f"path: {worst}; nothing was moved" in err
    # without the device the path alone is within its limits
    status, out, _ = main_cli("check", path_file)
    assert status == 0 and "device limit" not in out


def test_agreement_when_the_path_starts_away_from_the_machine_on_a_jerk_limited_axis(tmp_path):
    path_file = tmp_path / "path.yaml"
    path_file.write_text(
        "name: starts off zero\n"
        "interpolation: {type: natural, ends: clamped}\n"
        "channels:\n  pan: {unit: deg}\n  tilt: {unit: deg}\n"
        "keyframes:\n"
        "  - {t: 0, pan: 0, tilt: 0.25}\n"
        "  - {t: 0.75, pan: 0, tilt: 0}\n"
        "  - {t: 1.25, pan: 0, tilt: 0}\n"
    )
    device_file = tmp_path / "device.yaml"
    device_file.write_text(
        "driver: loopback\nrate: 20\naxes:\n"
        "  pan: {axis: 1, unit: deg}\n"
        "  tilt: {axis: 2, unit: deg, limits: {velocity: 7.5, acceleration: 15, jerk: 75}}\n"
    )
    assert_agree(path_file, device_file)


LOOP_DEVICE = loopback_device(50, {"x": "mm", "y": "mm", "table": "deg", "tilt": "deg"})


def test_a_loop_at_its_keyed_times_is_refused_by_check_alone_as_by_the_stream(tmp_path):
    """A closed path is streamed once, from rest: `check` without a device lists the loop's
    steps from rest under `ends` and refuses the velocity step at its first key, as the dry run
    does (check said "within limits" and the stream refused it); the example loop, eased in and
    out by its time law, passes both."""
    eased = (CONFIGS / "turntable-loop.yaml").read_text()
    timing = "timing: {mode: arclength, duration: 16, ease: {in: 3, out: 3}, group: position}\n"
    assert timing in eased
    path_file = tmp_path / "loop.yaml"
    path_file.write_text(eased.replace(timing, ""))
    device_file = tmp_path / "dev.yaml"
    device_file.write_text(LOOP_DEVICE)
    status, out, _ = main_cli("check", path_file)
    assert status == 1, out
    assert "ends (the machine is at rest before the start and after the end)" in out
    assert "start  y      velocity step +750 mm/s from rest; a loop is streamed once" in out
    worst = check_failures(out)[0]
    assert "velocity step +750 mm/s at t=0.0000 s (key 0)" in worst
    assert "a loop is streamed once, from rest to rest" in worst
    assert assert_agree(path_file, device_file)[0] == 1
    status, out, _ = main_cli("check", CONFIGS / "turntable-loop.yaml")
    assert status == 0 and "result: within limits" in out
    assert assert_agree(CONFIGS / "turntable-loop.yaml", device_file)[0] == 0


def test_a_velocity_step_is_refused_where_only_a_jerk_limit_is_set(tmp_path):
    """Found by the property above: natural ends leave the machine moving at its ends (here
    -2.5 deg/s at the last key) where it is at rest; with only a jerk limit set, `check` looked
    for acceleration steps alone and passed it, the stream's pre-flight refused it (its jerk is
    unbounded: a step of a lower derivative)."""
    path_file = tmp_path / "path.yaml"
    path_file.write_text(
        "name: jerk only\ninterpolation: {type: natural, ends: natural}\nchannels:\n"
        "  pan: {unit: deg}\n  tilt: {unit: deg, limits: {jerk: 50}}\nkeyframes:\n"
        "  - {t: 0, pan: 0, tilt: 0}\n  - {t: 0.5, pan: 0, tilt: 0}\n"
        "  - {t: 1, pan: 0, tilt: 0}\n  - {t: 1.5, pan: 0, tilt: 1}\n"
    )
    device_file = tmp_path / "device.yaml"
    device_file.write_text(BARE_DEVICE)
    status, out, _ = main_cli("check", path_file)
    assert status == 1, out
    worst = check_failures(out)[0]
    assert worst.startswith("tilt velocity step -2.53333 deg/s at t=1.5000 s (key 3): its jerk")
    s_status, _, _ = main_cli("stream", path_file, "--device", device_file, "--dry-run")
    assert s_status == 1
