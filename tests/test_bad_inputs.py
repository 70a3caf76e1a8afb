"""Bad input through the real command (in this process): exit 2 with `file:line:col:`, no
traceback, at once and in bounded memory; never an internal error (exit 70).

Each test here was found by attacking the command: alias bombs, recursion, NUL bytes, FIFOs,
/dev/zero, huge files, YAML 1.1 numbers and tags, numbers beyond what the conversions keep,
misspelt keys, and errors that came out without a location.
"""

from __future__ import annotations

import contextlib
import os
import resource
import threading
import time
from pathlib import Path

import pytest
import yaml

from motionpath.errors import PathFileError
from motionpath.io import yaml_source
from tests.helpers import CONFIGS, DEVICES, main_cli

HEAD = CONFIGS / "pan-tilt-head.yaml"
DEVICE = DEVICES / "sim-pan-tilt.yaml"
PATH = """\
rate: 100
channels:
  pan: {unit: deg, limits: {velocity: 100}}
keyframes:
  - {t: 0, pan: 0}
  - {t: 1, pan: 10}
"""
LOADERS = [yaml.SafeLoader] + ([yaml.CSafeLoader] if yaml.__with_libyaml__ else [])


@pytest.fixture(params=LOADERS, ids=lambda loader: loader.__name__)
def loader(request, monkeypatch):
    """Run the test with each YAML parser: libyaml's and the pure-Python fallback."""
    monkeypatch.setattr(yaml_source, "LOADER", request.param, raising=False)
    return request.param


def write(tmp_path: Path, text: str | bytes, name: str = "bad.yaml") -> Path:
    f = tmp_path / name
    f.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
    return f


def path_commands(file: Path, tmp_path: Path) -> list[tuple[str, ...]]:
    """Every command that reads a path file."""
    return [
        ("validate", str(file)),
        ("sample", str(file), "-o", str(tmp_path / "out.csv")),
        ("check", str(file)),
        ("stream", str(file), "--device", str(DEVICE), "--dry-run", "-q"),
    ]


def device_commands(file: Path) -> list[tuple[str, ...]]:
    """Every command that reads a device file."""
    return [
        ("check", str(file)),
        ("check", str(HEAD), "--device", str(file)),
        ("stream", str(HEAD), "--device", str(file), "--dry-run", "-q"),
    ]


def assert_refused(
    result: tuple[int, str, str], file: Path | str, at: str | None, message: str
) -> str:
    """Exit 2, no traceback, the first line `file:line:col: ...message...` (`at` "line:col"),
    or naming the file where no line applies (`at` None). Returns the first line."""
    status, _, err = result
    assert status == 2, err
    assert "Traceback" not in err and "internal error" not in err, err
    first = err.splitlines()[0]
    if at is None:
        assert str(file) in first, first
    else:
        assert first.startswith(f"{file}:{at}: "), first
    assert message in first, first
    return first


def refused_by_all(commands, file, at, message, seconds: float = 5.0) -> None:
    for cmd in commands:
        start = time.monotonic()
        assert_refused(main_cli(*cmd), file, at, message)
        assert time.monotonic() - start < seconds, f"{cmd} took {time.monotonic() - start:.1f} s"


@contextlib.contextmanager
def memory_cap(extra_bytes: int = 1 << 30):
    """Cap this process's address space at its current size plus `extra_bytes` (so reading
    without a bound fails with MemoryError instead of eating the machine)."""
    with open("/proc/self/statm") as f:
        current = int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = current + extra_bytes
    resource.setrlimit(resource.RLIMIT_AS, (cap if hard < 0 else min(cap, hard), hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


# --- 1. alias bombs: refused at the first anchor, at once ------------------------------------


def bomb(levels: int) -> str:
    """Billion laughs: each level a list of 9 aliases of the one before (9**levels leaves)."""
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, levels + 1):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    return "\n".join(lines) + "\n"


def test_an_alias_bomb_is_refused_at_its_first_anchor(tmp_path, loader):
    f = write(tmp_path, bomb(7) + PATH)
    refused_by_all(path_commands(f, tmp_path), f, "1:5", "anchors and aliases are not allowed")
    dev = write(tmp_path, bomb(7) + DEVICE.read_text(), "dev.yaml")
    refused_by_all(device_commands(dev), dev, "1:5", "anchors and aliases are not allowed")


@pytest.mark.parametrize(
    "text, at, message",
    [
        (PATH.replace("  pan: {", "  pan: &p {"), "3:8", "anchor &p"),
        (PATH + "name: &n shot\nlabel: *n\n", "7:7", "anchor &n"),
        (PATH.replace("- {t: 1, pan: 10}", "- {t: 1, pan: *x}"), "6:17", "alias *x"),
        ("x: &a [*a]\n" + PATH, "1:4", "anchor &a"),  # recursive: RecursionError before
        ("<<: {rate: 50}\n" + PATH, "1:1", "merge keys (<<) are not allowed"),
    ],
    ids=["anchor", "scalar-alias", "undefined-alias", "recursive-alias", "merge-key"],
)
def test_anchors_aliases_and_merge_keys_are_refused_where_written(
    tmp_path, loader, text, at, message
):
    f = write(tmp_path, text)
    refused_by_all(path_commands(f, tmp_path), f, at, message)


# --- 2. recursion, NUL bytes, FIFOs, /dev/zero, huge files -----------------------------------


def test_deep_nesting_is_refused_without_recursion(tmp_path, loader):
    f = write(tmp_path, "x: " + "[" * 100_000 + "]" * 100_000 + "\n" + PATH)
    status, _, err = main_cli("validate", str(f))
    first = assert_refused((status, "", err), f, None, "nest")
    assert first.startswith(f"{f}:1:"), first
    # a setting nested deeper than anything a driver reads: refused too, not a RecursionError
    deep = "  deep: " + "{a: " * 500 + "1" + "}" * 500 + "\n"
    dev = write(tmp_path, DEVICE.read_text().replace("settings:\n", "settings:\n" + deep), "d.yaml")
    refused_by_all(device_commands(dev), dev, None, "nest")


def test_a_nul_byte_is_refused_at_its_line_and_column(tmp_path, loader):
    f = write(tmp_path, PATH.replace("rate: 100", "rate: 1\x0000"))
    refused_by_all(path_commands(f, tmp_path), f, "1:8", "U+0000 (NUL)")
    status, _, err = main_cli("validate", str(f))
    assert "\x00" not in err  # the excerpt shows it as a space


def run_with_deadline(args: tuple[str, ...], fifo: Path, seconds: float = 10.0):
    """`main_cli(*args)` in a thread; if it is still blocked on `fifo` after `seconds`, open the
    FIFO's writing end to release it and fail."""
    box: list = []
    thread = threading.Thread(target=lambda: box.append(main_cli(*args)), daemon=True)
    thread.start()
    thread.join(seconds)
    if thread.is_alive():
        fd = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
        os.close(fd)
        thread.join(seconds)
        pytest.fail(f"motionpath {' '.join(args)} blocked on the FIFO {fifo}")
    return box[0]


def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path):
    fifo = tmp_path / "move.yaml"
    os.mkfifo(fifo)
    for args in (
        ("validate", str(fifo)),
        ("check", str(fifo)),
        ("check", str(HEAD), "--device", str(fifo)),
        ("stream", str(HEAD), "--device", str(fifo), "--dry-run", "-q"),
    ):
        first = assert_refused(run_with_deadline(args, fifo), fifo, None, "a FIFO")
        assert first.endswith("not a regular file; give a path or device file"), first


@pytest.mark.parametrize("special", ["/dev/zero", "/dev/null", "/dev/urandom"])
def test_a_device_node_is_refused_unread(special):
    if not os.path.exists(special):
        pytest.skip(f"no {special}")
    with memory_cap():
        for args in (
            ("validate", special),
            ("check", special),
            ("stream", str(HEAD), "--device", special, "--dry-run", "-q"),
        ):
            assert_refused(main_cli(*args), special, None, "character device, not a regular file")


def test_a_directory_is_refused(tmp_path):
    assert_refused(main_cli("validate", str(tmp_path)), tmp_path, None, "it is a directory")


def test_a_file_over_64_mib_is_refused_unread(tmp_path):
    big = tmp_path / "big.yaml"
    with open(big, "wb") as f:  # sparse: 64 MiB + 1 of zeros on disk for free
        f.write(b"rate: 100\n")
        f.truncate(64 * 2**20 + 1)
    with memory_cap(256 << 20):
        refused_by_all(
            [("validate", str(big)), ("stream", str(HEAD), "--device", str(big), "--dry-run")],
            big,
            None,
            "larger than 64 MiB",
        )


def test_too_many_nodes_are_refused_early(tmp_path, monkeypatch):
    monkeypatch.setattr(yaml_source, "MAX_NODES", 1000)
    keys = "".join(f"  - {{t: {i}, pan: {i % 7}}}\n" for i in range(400))
    f = write(tmp_path, "channels: {pan: {}}\nkeyframes:\n" + keys)
    first = assert_refused(main_cli("validate", str(f)), f, None, "more than 1,000 YAML nodes")
    assert first.startswith(f"{f}:"), first


# --- 3. YAML 1.1 numbers and tags --------------------------------------------------------------


def test_yaml_12_exponents_are_numbers(tmp_path, loader):
    f = write(
        tmp_path,
        PATH.replace("rate: 100", "rate: 2e2").replace("{t: 1, pan: 10}", "{t: 1.5e0, pan: 1E1}"),
    )
    status, out, err = main_cli("check", str(f))
    assert status == 0, err
    assert "0 to 1.5 s, checked at 200 Hz" in out
    status, out, err = main_cli("sample", str(f), "--format", "json")
    assert status == 0 and '"rate_hz": 200.0' in out, err


@pytest.mark.parametrize(
    "value, message",
    [("010", "leading zero, which YAML 1.1 reads as octal (8)"), ("1:40", "base-60 number")],
)
def test_yaml_11_surprises_are_refused_naming_the_value(tmp_path, loader, value, message):
    f = write(tmp_path, PATH.replace("rate: 100", f"rate: {value}"))
    refused_by_all(path_commands(f, tmp_path), f, "1:7", f"{value} ")
    assert_refused(main_cli("validate", str(f)), f, "1:7", message)


@pytest.mark.parametrize(
    "old, new, at, tag",
    [
        (
            "channels:\n",
            "channels: !!python/object:os.system\n",
            "2:11",
            "!!python/object:os.system",
        ),
        ("  pan: {unit", "  pan: !foo {unit", "3:8", "!foo"),
        ("rate: 100", "rate: !!float 100", "1:7", "!!float"),
        ("- {t: 0,", "- !!map {t: 0,", "5:5", "!!map"),
        ("- {t: 1, pan: 10}", "- {t: 1, pan: ! 10}", "6:17", "tag !:"),
    ],
    ids=["python-object", "local-tag", "scalar-tag", "standard-tag", "non-specific-tag"],
)
def test_tags_are_refused_where_written(tmp_path, loader, old, new, at, tag):
    f = write(tmp_path, PATH.replace(old, new))
    refused_by_all(path_commands(f, tmp_path), f, at, tag)


def test_tags_in_device_files_are_refused(tmp_path, loader):
    dev = write(tmp_path, DEVICE.read_text().replace("approach: {", "approach: !foo {"), "d.yaml")
    refused_by_all(device_commands(dev), dev, None, "tags are not allowed")


# --- 4. numbers beyond what the conversions keep ---------------------------------------------


@pytest.mark.parametrize(
    "old, new, at, message",
    [
        ("rate: 100", "rate: 1e300", "1:7", "rate (Hz) must be at most 100000"),
        ("rate: 100", "rate: 100001", "1:7", "rate (Hz) must be at most 100000"),
        ("{t: 1, pan: 10}", "{t: 1e300, pan: 10}", "6:9", "keyframe 1 time 1e+300 is too large"),
        ("{t: 1, pan: 10}", "{t: 2e6, pan: 10}", "6:9", "beyond +-1e+06 s"),
        ("{t: 1, pan: 10}", "{t: 1, pan: 1e308}", "6:17", "'pan' 1e+308 is too large"),
        ("{t: 1, pan: 10}", "{t: 1, pan: " + "9" * 400 + "}", "6:17", "with 400 digits"),
        ("{t: 1, pan: 10}", "{t: 1e-300, pan: 10}", "6:9", "at least 1e-06 s apart"),
        ("velocity: 100", "velocity: 1e-300", "3:39", "1e-300 is too small"),
        ("rate: 100", "rate: 100000", "1:7", "takes 100,001 samples"),  # with the next line
    ],
    ids=[
        "rate-1e300",
        "rate-above-100kHz",
        "time-1e300",
        "time-beyond-1e6",
        "value-1e308",
        "value-400-digits",
        "keys-closer-than-1us",
        "limit-1e-300",
        "samples-at-the-file-rate",
    ],
)
def test_numbers_out_of_bounds_are_refused_at_their_node(tmp_path, old, new, at, message):
    text = PATH.replace(old, new)
    if "100000" in new:  # 200 s at 100 kHz: 20 million samples
        text = text.replace("{t: 1, pan: 10}", "{t: 200, pan: 10}")
        message = "takes 20,000,001 samples (200 s), more than the 10,000,000"
    f = write(tmp_path, text)
    refused_by_all(path_commands(f, tmp_path), f, at, message)


@pytest.mark.parametrize(
    "timing, at, message",
    [
        ("{mode: arclength, duration: 1e300}", "8:37", "timing duration must be at most 1e+06"),
        ("{mode: arclength, speed: 1e-8}", "8:34", "takes at least 1e+09 s"),
        ("{mode: arclength, speed: 1e-4}", "1:7", "takes at least 10,000,001 samples"),
    ],
)
def test_huge_durations_are_refused(tmp_path, timing, at, message):
    text = PATH + f"groups: {{position: [pan]}}\ntiming: {timing}\n"
    f = write(tmp_path, text)
    refused_by_all(path_commands(f, tmp_path)[:1], f, at, message)


def test_fastest_timing_slower_than_a_path_may_last_is_refused(tmp_path):
    text = PATH.replace("velocity: 100", "velocity: 1e-6") + "timing: {mode: fastest}\n"
    f = write(tmp_path, text)
    refused_by_all(path_commands(f, tmp_path), f, "3:39", "at least 1e+07 s")


def test_fastest_on_the_command_line_is_refused_where_no_limited_channel_moves(tmp_path):
    text = (
        PATH.replace("pan: 10}", "pan: 0, tilt: 5}")
        .replace("keyframes:", "  tilt: {unit: deg}\nkeyframes:")
        .replace("{t: 0, pan: 0}", "{t: 0, pan: 0, tilt: 0}")
    )
    f = write(tmp_path, text)
    assert main_cli("check", f)[0] == 0  # keyframe timing: fine
    for cmd in ("check", "sample"):
        args = (cmd, f, "--fastest") + (("-o", tmp_path / "o.csv") if cmd == "sample" else ())
        first = assert_refused(main_cli(*args), f, "1:1", "fastest timing: no channel that moves")
        assert "('pan' keeps its value)" in first
    assert not (tmp_path / "o.csv").exists()
    file_law = write(tmp_path, text + "timing: {mode: fastest}\n", "law.yaml")
    assert_refused(main_cli("validate", file_law), file_law, "8:16", "('pan' keeps its value)")


def test_a_fastest_law_too_slow_to_sample_names_the_limit_that_holds_it(tmp_path):
    text = PATH.replace("velocity: 100}", "velocity: 100, acceleration: 1e-9}")
    f = write(tmp_path, text)
    start = time.monotonic()
    first = assert_refused(main_cli("check", f, "--fastest"), f, "3:3", "more than 10,000,000")
    assert "hold it back: pan acceleration 1e-09 deg/s^2" in first
    assert time.monotonic() - start < 10


def test_a_look_at_target_on_the_camera_path_is_refused_at_look_at(tmp_path):
    text = (CONFIGS / "orbit-look-at.yaml").read_text()
    f = write(tmp_path, text.replace("point: [0, 0, 1.5]", "point: [0, -4, 1.5]"))
    line = next(i for i, s in enumerate(text.splitlines(), 1) if s.startswith("look_at:"))
    for cmd in (("check", f), ("sample", f, "-o", tmp_path / "o.csv")):
        first = assert_refused(main_cli(*cmd), f, f"{line}:1", "at t=9.0000 s the camera (x, y, z)")
        assert "is at the target (0, -4, 1.5)" in first


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("zero: 2048", "zero: 1e308", "pan' zero 1e+308 is too large"),
        ("zero: 2048", "zero: " + "1" * 30, "zero 1.11111e+29 is too large"),  # an exact int
        ("ticks_per_rev: 4096", "ticks_per_rev: 4e11", "the conversion is 1.11111e+09"),
        ("gear_ratio: 1", "gear_ratio: 1e-12", "gear_ratio 1e-12 is too small"),
        ("rate: 200 ", "rate: 1e300 ", "rate (Hz) must be at most 100000"),
        ("feedback_every: 2 ", "feedback_every: 10000000000 ", "from 0 to 1,000,000"),
        ("timeout_s: 5", "timeout_s: 1e300", "approach.timeout_s 1e+300 is too large"),
    ],
)
def test_device_numbers_whose_precision_would_be_lost_are_refused(tmp_path, old, new, message):
    text = DEVICE.read_text()
    assert old in text
    dev = write(tmp_path, text.replace(old, new, 1), "d.yaml")
    line = next(i for i, ln in enumerate(dev.read_text().splitlines(), 1) if new.strip() in ln)
    for cmd in device_commands(dev):
        first = assert_refused(main_cli(*cmd), dev, None, message)
        assert first.startswith(f"{dev}:{line}:"), first


# --- 5. misspelt keys in path files: "did you mean" ------------------------------------------


@pytest.mark.parametrize(
    "old, new, at, message",
    [
        ("rate: 100", "drvier: dynamixel", "1:1", "did you mean 'driver'? `driver:` belongs"),
        ("rate: 100", "port: sim:dynamixel", "1:1", "`port:` belongs in a device file"),
        ("keyframes:", "keyframs:", "4:1", "did you mean 'keyframes'?"),
        ("rate: 100", "interpolaton: {type: linear}", "1:1", "did you mean 'interpolation'?"),
        ("{unit: deg,", "{unit: deg, interpolaton: {type: linear},", "3:20", "did you mean"),
        ("velocity: 100", "velocty: 100", "3:29", "did you mean 'velocity'?"),
        ("{t: 0, pan: 0}", "{t: 0, pna: 0}", "5:12", "did you mean 'pan'?"),
        (
            "rate: 100",
            "rate: 100\ntiming: {mode: keyframes, sped: 2}",
            "2:27",
            "did you mean 'speed'",
        ),
        (
            "rate: 100",
            "rate: 100\ntiming: {mode: keyframes, speed: 2}",
            "2:27",
            "goes with `mode: arclength`",
        ),
    ],
    ids=[
        "driver",
        "port",
        "keyframes",
        "interpolation",
        "channel-interpolation",
        "limits",
        "keyframe-channel",
        "timing-speed-misspelt",
        "timing-speed-in-keyframes-mode",
    ],  # fmt: skip
)
def test_misspelt_keys_in_path_files_suggest_the_right_one(tmp_path, old, new, at, message):
    f = write(tmp_path, PATH.replace(old, new))
    refused_by_all(path_commands(f, tmp_path), f, at, message)


# --- 6. errors of the path file's validation carry its location ------------------------------


@pytest.mark.parametrize(
    "text, at, message",
    [
        (
            "channels: {x: {interpolation: {type: linear}}}\nclosed: true\n"
            "keyframes:\n  - {t: 0, x: 0}\n  - {t: 1, x: 0}\n",
            "5:5",
            "closed path: channel 'x' needs at least 3 keys",
        ),
        (  # ignored before: a loop is periodic through its seam, it has no ends
            "closed: true\nchannels:\n  x: {interpolation: {type: natural, ends: rest}}\n"
            "keyframes:\n  - {t: 0, x: 0}\n  - {t: 1, x: 5}\n  - {t: 2, x: 0}\n",
            "3:44",
            "closed path: `ends:` has no meaning on a loop",
        ),
        (
            "channels: {x: {unit: mm}, y: {unit: mm}}\ngroups: {position: [x, y]}\n"
            "timing: {mode: arclength, speed: 1}\nkeyframes:\n  - {t: 0, x: 1, y: 2}\n"
            "  - {t: 1, x: 1, y: 2}\n",
            "3:16",
            "group 'position' (x, y) does not move",
        ),
        (
            "channels: {x: {unit: mm, interpolation: {type: step}}}\ngroups: {p: [x]}\n"
            "timing: {mode: arclength, duration: 2}\nkeyframes:\n  - {t: 0, x: 0}\n"
            "  - {t: 1, x: 5}\n",
            "3:16",
            "step interpolation, which jumps",
        ),
        (
            "channels: {x: {unit: mm}, pan: {unit: deg}}\ngroups: {position: [x, pan]}\n"
            "timing: {mode: arclength, speed: 1}\nkeyframes:\n  - {t: 0, x: 0, pan: 0}\n"
            "  - {t: 1, x: 1, pan: 90}\n",
            "2:20",
            "different units (x: mm, pan: deg)",
        ),
        (
            "channels: {x: {limits: {velocity: 1}}, y: {}}\ntiming: {mode: fastest}\n"
            "keyframes:\n  - {t: 0, x: 0, y: 0}\n  - {t: 1, x: 0, y: 5}\n",
            "2:16",
            "no channel that moves has a velocity or acceleration limit",
        ),
        (
            "channels: {x: {limits: {velocity: 1e-300}}}\ntiming: {mode: fastest}\n"
            "keyframes:\n  - {t: 0, x: 0}\n  - {t: 1, x: 1}\n",
            "1:35",
            "velocity limit of 'x' 1e-300 is too small",
        ),
    ],
    ids=[
        "closed-two-keys",
        "closed-with-ends",
        "arclength-zero-length",
        "arclength-step",
        "arclength-unit-mismatch",
        "fastest-nothing-limited-moves",
        "fastest-tiny-limit",
    ],
)
def test_validation_errors_name_file_line_and_column(tmp_path, text, at, message):
    f = write(tmp_path, text)
    refused_by_all(path_commands(f, tmp_path)[:3], f, at, message)


def test_a_long_line_is_cut_in_the_excerpt(tmp_path):
    f = write(tmp_path, "rate: [" + "1, " * 5000 + "x]\n" + PATH.replace("rate: 100\n", ""))
    status, _, err = main_cli("validate", str(f))
    assert status == 2
    assert max(len(line) for line in err.splitlines()[1:]) < 120, err


# --- 7. the C parser, the same locations, one parse per command ------------------------------


def test_libyaml_is_used_when_pyyaml_has_it():
    if not yaml.__with_libyaml__:
        pytest.skip("PyYAML without libyaml: the pure-Python parser is the fallback")
    assert yaml_source.LOADER is yaml.CSafeLoader


@pytest.mark.parametrize(
    "text",
    [
        PATH.replace("{t: 1, pan: 10}", "{t: 1, pan: 10"),
        PATH.replace("  pan: {unit: deg", "  pan: {unit: 5"),
        PATH + "rate: 5\n",
        "channels:\n  pan: {}\n  pan: {}\n",
        "x: [1, 2\ny: 3\n",
        "a:\n\tb: 1\n",
        "a: 'unterminated\n",
        "- 1\n- 2\n",
        "# café ünïcödé\nrate: 'é'\nchannels: {é: {unit: 5}}\n",
    ],
)
def test_both_parsers_give_the_same_values_and_locations(text):
    def outcome():
        try:
            return repr(yaml_source.parse_yaml(text, "f.yaml")), None
        except Exception as exc:
            return type(exc).__name__, getattr(exc, "location", None)

    from motionpath.io.pathfile import parse_path

    results, path_errors = set(), set()
    for loader in LOADERS:  # (the wording of a syntax error is each parser's own)
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(yaml_source, "LOADER", loader)
            results.add(outcome())
            try:
                parse_path(text, "f.yaml")
            except PathFileError as exc:
                path_errors.add(exc.location)
    assert len(results) == 1 and len(path_errors) == 1, (results, path_errors)


def test_each_command_parses_each_file_once(tmp_path, monkeypatch):
    parsed: list[str] = []
    real = yaml_source._Builder

    def counting(loader, file):
        parsed.append(Path(file).name)
        return real(loader, file)

    monkeypatch.setattr(yaml_source, "_Builder", counting)
    f = write(tmp_path, PATH, "move.yaml")
    for args, expected in (
        (("validate", f), ["move.yaml"]),
        (("sample", f, "-o", tmp_path / "o.csv"), ["move.yaml"]),
        (("check", f), ["move.yaml"]),
        (("check", DEVICE), [DEVICE.name]),
        (("check", HEAD, "--device", DEVICE), [HEAD.name, DEVICE.name]),
        (("stream", HEAD, "--device", DEVICE, "--dry-run", "-q"), [HEAD.name, DEVICE.name]),
    ):
        parsed.clear()
        status, _, err = main_cli(*args)
        assert status == 0, err
        assert sorted(parsed) == sorted(expected), (args, parsed)


def test_a_10k_key_path_parses_in_seconds(tmp_path):
    keys = "".join(
        f"  - {{t: {i / 10}, x: {i % 17}, y: {i % 5}, label: k{i}}}\n" for i in range(10_000)
    )
    f = write(tmp_path, "channels: {x: {}, y: {}}\nkeyframes:\n" + keys)
    start = time.process_time()
    status, out, err = main_cli("validate", str(f))
    assert status == 0, err
    assert time.process_time() - start < (6.0 if yaml.__with_libyaml__ else 30.0)
