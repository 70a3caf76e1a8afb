"""What a user trips on at the command line (issue 15): shell completion, -V, help wrapped to the
terminal, `sim ... -- ...`, output files (mode, terminals, folders, extensions), exit statuses
with --traceback, plurals, the bus-capture decoder, warnings and progress on long work."""

from __future__ import annotations

import ast
import contextlib
import io
import os
import pty
import shlex
import shutil
import subprocess
import sys

import pytest
import tomllib

from tests.helpers import CLI, CONFIGS, DEVICES, REPO, main_cli, wait_until

HEAD = CONFIGS / "pan-tilt-head.yaml"


@pytest.fixture
def tiny(tmp_path):
    """A path quick to plot: one channel, two keys."""
    f = tmp_path / "tiny.yaml"
    f.write_text("channels: {x: {unit: mm}}\nkeyframes: [{t: 0, x: 0}, {t: 1, x: 1}]\n")
    return f


# --- shell completion ----------------------------------------------------------------------


def test_completion_bash_knows_commands_options_choices_and_files():
    status, script, err = main_cli("completion", "bash")
    assert status == 0, err
    assert "_shtab_motionpath_subparsers=(validate sample check" in script
    assert "completion" in script.split("_shtab_motionpath_subparsers=(")[1].split(")")[0]
    assert "_shtab_motionpath_sample___format_choices=(csv json npz)" in script
    for var in (  # path files, outputs, device files, logs complete as files; demo's --out as dirs
        "_shtab_motionpath_sample_pos_0_COMPGEN=_shtab_compgen_files",
        "_shtab_motionpath_sample___output_COMPGEN=_shtab_compgen_files",
        "_shtab_motionpath_stream___device_COMPGEN=_shtab_compgen_files",
        "_shtab_motionpath_plot___log_COMPGEN=_shtab_compgen_files",
        "_shtab_motionpath_import_pos_0_COMPGEN=_shtab_compgen_files",
        "_shtab_motionpath_demo___out_COMPGEN=_shtab_compgen_dirs",
    ):
        assert var in script, var


def test_completion_zsh_and_tcsh_and_an_unknown_shell():
    status, script, _ = main_cli("completion", "zsh")
    assert status == 0 and script.startswith("#compdef motionpath")
    assert ":path file (YAML), see docs\\/path-format.md:_files" in script
    status, script, _ = main_cli("completion", "tcsh")
    assert status == 0 and "complete motionpath" in script
    status, _, err = main_cli("completion", "fish")
    assert status == 2 and "invalid choice: 'fish'" in err


def test_completion_leaves_the_running_parser_alone():
    from motionpath_cli.commands.completion import _actions
    from motionpath_cli.main import _parser

    main_cli("completion", "bash")
    assert not [a for a in _actions(_parser()) if hasattr(a, "complete")]


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("bash") is None, reason="no bash")
def test_bash_completes_with_the_script_and_help_does_not_load_shtab(tmp_path):
    (tmp_path / "move.yaml").write_text("")
    script = subprocess.run(
        [*CLI, "completion", "bash"], capture_output=True, text=True, check=True
    ).stdout
    (tmp_path / "motionpath.bash").write_text(script)

    def complete(*words: str) -> list[str]:
        line = " ".join(("motionpath", *words))
        array = " ".join(shlex.quote(w) for w in ("motionpath", *words))
        out = subprocess.run(
            ["bash", "--norc", "-c", f"source motionpath.bash; COMP_LINE='{line}'; "
             f"COMP_WORDS=({array}); COMP_CWORD={len(words)}; COMP_POINT={len(line)}; "
             'COMPREPLY=(); _shtab_motionpath; printf "%s\\n" "${COMPREPLY[@]}"'],
            cwd=tmp_path, capture_output=True, text=True, timeout=30,
        )  # fmt: skip
        return out.stdout.split()

    assert complete("sam") == ["sample"]
    assert complete("sample", "mov") == ["move.yaml"]
    assert set(complete("sample", "--format", "")) == {"csv", "json", "npz"}
    probe = "from motionpath_cli.main import main\ntry: main(['--help'])\nexcept SystemExit: pass\n"
    probe += "import sys; print('shtab' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert out.stdout.splitlines()[-1] == "False", out.stderr


# --- -V, help wrapped to the terminal, LICENSE, .gitignore ---------------------------------


def test_dash_v_is_version():
    status, out, _ = main_cli("-V")
    assert status == 0 and out.startswith("motionpath ")
    assert main_cli("--version")[1] == out


@pytest.mark.parametrize("width", [60, 100])
def test_help_prose_is_wrapped_to_the_terminal_and_examples_kept(monkeypatch, width):
    monkeypatch.setenv("COLUMNS", str(width))
    for command in ("", "sample", "check", "stream", "sim"):
        status, text, _ = main_cli(*([command] if command else []), "--help")
        assert status == 0
        prose = text.split("\n\n", 1)[1]  # after the usage
        for line in prose.splitlines():
            if not line.startswith(" "):  # a paragraph's line; examples keep their width
                assert len(line) <= width, (command, line)
    text = main_cli("sample", "--help")[1]
    assert (
        "  motionpath sample configs/crane-hermite.yaml --by arclength --step 0.005 -o 5mm.csv\n"
        in text
    )


def test_license_matches_pyproject_and_demo_out_is_ignored():
    meta = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert meta["license"] == {"text": "MIT"}
    text = (REPO / "LICENSE").read_text()
    assert text.startswith("MIT License\n") and "WITHOUT WARRANTY OF ANY KIND" in text
    ignored = (REPO / ".gitignore").read_text().split()
    assert "/demo-out/" in ignored or "demo-out/" in ignored
    assert any(d.startswith("shtab") for d in meta["dependencies"])


# --- sim NAME [options] -- [simulator options] ---------------------------------------------


def test_sim_options_before_the_double_dash_and_simulator_options_after(monkeypatch):
    from motionpath_cli.commands import sim

    started = []

    @contextlib.contextmanager
    def start(name, args):  # the real composition of argv, without a process
        started.append((name, args))
        yield subprocess.Popen([sys.executable, "-c", "pass"]), "127.0.0.1:1"

    monkeypatch.setattr(sim, "start_simulator", start)
    argv = ["sim", "ur", "--faults", "protective=1.0", "--", "--version", "3.15"]
    status, out, err = main_cli(*argv)
    assert status == 0, err
    assert started == [("ur", ["--faults", "protective=1.0", "--version", "3.15"])]
    assert out == "127.0.0.1:1\n"


def test_double_dash_ends_the_options_of_other_commands(tmp_path):
    odd = tmp_path / "-odd.yaml"
    odd.write_text(HEAD.read_text())
    os.chdir(tmp_path)
    try:
        status, out, err = main_cli("validate", "--", "-odd.yaml")
    finally:
        os.chdir(REPO)
    assert status == 0 and "-odd.yaml: valid" in out, err
    status, _, err = main_cli("validate", HEAD, "--", "extra")
    assert status == 2 and "unrecognized arguments: extra" in err


@pytest.mark.slow
def test_sim_passes_what_follows_the_double_dash_to_a_real_simulator(tmp_path):
    capture = tmp_path / "bus.txt"
    proc = subprocess.Popen(
        [*CLI, "sim", "dynamixel", "--ids", "1,2", "--", "--capture", str(capture)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        address = proc.stdout.readline().strip()
        assert address.startswith("/dev/"), proc.stderr.read() if proc.poll() is not None else ""
        wait_until(capture.exists, 10.0, message="the simulator's --capture file")
        assert "simulator dynamixel running" in proc.stderr.readline()
    finally:
        proc.terminate()
        assert proc.wait(15) == 0


# --- output files --------------------------------------------------------------------------


def test_output_mode_honours_the_umask_and_keeps_an_existing_files_mode(tmp_path):
    new, old = tmp_path / "new.csv", tmp_path / "old.csv"
    old.write_text("x\n")
    old.chmod(0o604)
    mask = os.umask(0o027)
    try:
        assert main_cli("sample", HEAD, "-o", new)[0] == 0
        assert main_cli("sample", HEAD, "-o", old)[0] == 0
    finally:
        os.umask(mask)
    assert new.stat().st_mode & 0o777 == 0o640  # 0666 & ~027, not mkstemp's 0600
    assert old.stat().st_mode & 0o777 == 0o604
    assert old.read_text().startswith("t,pan,tilt")


def test_binary_output_to_a_terminal_is_refused():
    from motionpath_cli.main import main

    master, slave = pty.openpty()
    err = io.StringIO()
    try:
        with open(slave, "w", closefd=False) as tty:
            with contextlib.redirect_stdout(tty), contextlib.redirect_stderr(err):
                status = main(["sample", str(HEAD), "--format", "npz"])
        os.set_blocking(master, False)
        with pytest.raises(BlockingIOError):  # not one byte reached the terminal
            os.read(master, 1024)
    finally:
        os.close(master)
        os.close(slave)
    assert status == 2
    assert "refusing to write binary output to a terminal: give -o FILE" in err.getvalue()


def test_a_missing_output_folder_is_named_without_a_temporary_file(tmp_path):
    status, _, err = main_cli("sample", HEAD, "-o", tmp_path / "nope" / "x.csv")
    assert status == 2
    assert f"the folder {tmp_path / 'nope'} does not exist" in err
    assert (
        ".part" not in err
        and "Traceback" not in err
        and "tmp" not in err.replace(str(tmp_path), "")
    )


def test_an_unknown_extension_is_refused_unless_format_is_given(tmp_path):
    out = tmp_path / "out.xlsx"
    status, _, err = main_cli("sample", HEAD, "-o", out)
    assert status == 2 and f"{out}: .xlsx is not a format motionpath writes" in err
    assert not out.exists()
    assert main_cli("sample", HEAD, "-o", out, "--format", "csv")[0] == 0
    assert out.read_text().startswith("t,pan,tilt")


@pytest.mark.slow  # over half a second: the slow run
def test_plot_show_without_a_display_fails_or_writes_the_file(tiny, tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")  # what a headless session gets
    monkeypatch.chdir(tmp_path)
    status, _, err = main_cli("plot", tiny, "--show")
    assert status == 2 and "no display to --show on: give -o OUT" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiny.yaml"]  # nothing written
    status, _, err = main_cli("plot", tiny, "--show", "-o", "tiny.png", "--dpi", "20")
    assert status == 0 and "the figure is in the file" in err
    assert (tmp_path / "tiny.png").read_bytes().startswith(b"\x89PNG")


def test_traceback_keeps_the_exit_status(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("channels: {x: {}}\n")
    plain = main_cli("validate", bad)
    traced = main_cli("--traceback", "validate", bad)
    assert plain[0] == traced[0] == 2
    assert "Traceback" in traced[2] and "Traceback" not in plain[2]


# --- plurals --------------------------------------------------------------------------------


def test_plural():
    from motionpath.model.text import plural

    assert plural(1, "channel") == "1 channel"
    assert plural(0, "channel") == "0 channels"
    assert plural(1, "missed deadline") == "1 missed deadline"
    assert plural(3, "axis", "axes") == "3 axes"
    assert plural(1, "axis", "axes") == "1 axis"


def test_a_device_read_back_every_cycle_says_so(tmp_path):
    f = tmp_path / "every.yaml"
    f.write_text(
        (DEVICES / "sim-pan-tilt.yaml")
        .read_text()
        .replace("feedback_every: 2", "feedback_every: 1")
    )
    status, out, err = main_cli("check", f)
    assert status == 0, err
    assert "feedback every cycle," in out and "(s)" not in out
    status, out, _ = main_cli("check", DEVICES / "sim-pan-tilt.yaml")
    assert "feedback every 2 cycles," in out


MESSAGES = [
    *sorted((REPO / "cli").rglob("*.py")),
    *sorted((REPO / "motionpath/devices").rglob("*.py")),
]


@pytest.mark.parametrize("module", MESSAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_no_message_counts_thing_s(module):
    """'N thing(s)' reads badly: messages use motionpath.model.text.plural."""
    tree = ast.parse(module.read_text())
    docstrings = {
        id(n.body[0].value)
        for n in ast.walk(tree)
        if isinstance(n, (ast.Module, ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef))
        and n.body
        and isinstance(n.body[0], ast.Expr)
    }
    found = [
        (n.lineno, n.value)
        for n in ast.walk(tree)
        if isinstance(n, ast.Constant)
        and isinstance(n.value, str)
        and id(n) not in docstrings
        and "(s)" in n.value.replace(" (s)", "")  # "time (s)" is a unit, "cycle(s)" a plural
    ]
    assert not found, found


# --- the bus-capture decoder ----------------------------------------------------------------


def test_capture_decoder_names_a_missing_or_bad_file(tmp_path, capsys):
    from motionpath_simulators.dynamixel.capture import main

    assert main([str(tmp_path / "nope.txt")]) == 2
    err = capsys.readouterr().err
    assert f"cannot read {tmp_path / 'nope.txt'}: No such file or directory" in err
    bad = tmp_path / "bad.txt"
    bad.write_text("# dynamixel bus capture\n0.1 < fffd00\n0.2 ? zz\n")
    assert main([str(bad)]) == 2
    assert f"{bad}:3: not a capture line" in capsys.readouterr().err


PING = "ff ff fd 00 01 03 00 01 19 4e".replace(" ", "")  # Protocol 2.0 ping of id 1 (e-Manual)


def test_capture_decoder_reads_a_capture(tmp_path, capsys):
    from motionpath_simulators.dynamixel.capture import main

    f = tmp_path / "bus.txt"
    f.write_text(f"# dynamixel bus capture\n1.5 < {PING}\n")
    assert main([str(f)]) == 0
    assert capsys.readouterr().out.split() == ["0.000000", "<", "id", "1", "PING"]


@pytest.mark.slow
def test_capture_decoder_into_a_closed_pipe_is_quiet(tmp_path):
    f = tmp_path / "bus.txt"
    f.write_text("".join(f"{i / 1000:.6f} < {PING}\n" for i in range(200_000)))
    proc = subprocess.Popen(
        [sys.executable, "-m", "motionpath_simulators.dynamixel.capture", str(f)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    assert b"PING" in proc.stdout.readline()
    proc.stdout.close()  # `| head -1`
    err = proc.stderr.read().decode()
    assert proc.wait(60) == 0 and err == ""


# --- sample warns; progress on long work ----------------------------------------------------


def test_sample_past_a_limit_warns_and_still_writes(tmp_path):
    f = tmp_path / "fast.yaml"
    f.write_text(
        "channels:\n  x: {unit: mm, limits: {velocity: 50}}\n"
        "keyframes:\n  - {t: 0, x: 0}\n  - {t: 1, x: 90}\n"
    )
    out = tmp_path / "fast.csv"
    status, _, err = main_cli("sample", f, "-o", out)
    assert status == 0
    assert "motionpath: warning: limit exceeded: x velocity" in err
    assert out.read_text().startswith("t,x\n")


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_busy_says_what_runs_on_a_terminal_and_nothing_elsewhere():
    from motionpath_cli.progress import Busy

    term = _Terminal()
    with Busy("checking x.yaml", stream=term, delay_s=0.01) as busy:
        wait_until(lambda: busy.drawn >= 2, 5.0, message="two redraws")
        busy.stage("drawing x.yaml")
        drawn = busy.drawn
        wait_until(lambda: busy.drawn > drawn + 1, 5.0, message="a redraw after the stage")
    text = term.getvalue()
    assert "\rchecking x.yaml... " in text and "\rdrawing x.yaml... " in text
    assert text.endswith("\r") and text.rstrip("\r").endswith(" ")  # the line erased
    piped = io.StringIO()
    with Busy("checking x.yaml", stream=piped, delay_s=0):
        pass
    assert piped.getvalue() == ""


@pytest.mark.parametrize(
    "command",
    [["check"], pytest.param(["plot", "-o", "x.png", "--dpi", "20"], marks=pytest.mark.slow)],
)
def test_check_and_plot_show_what_runs_on_a_terminal(command, tiny, tmp_path, monkeypatch):
    from motionpath_cli import progress
    from motionpath_cli.main import main

    monkeypatch.setattr(progress, "BUSY_DELAY_S", 0)  # a long path's seconds, at once
    monkeypatch.chdir(tmp_path)
    term = _Terminal()
    with contextlib.redirect_stderr(term), contextlib.redirect_stdout(io.StringIO()):
        assert main([command[0], str(tiny), *command[1:]]) == 0
    assert f"{'reading' if command[0] == 'check' else 'checking'} {tiny}... " in term.getvalue()


def test_only_some_keys_of_a_long_path_are_labelled():
    from motionpath.plotting.profile import MAX_KEY_LABELS, labelled_keys

    assert labelled_keys(5).tolist() == [0, 1, 2, 3, 4]
    many = labelled_keys(10_000)
    assert len(many) == MAX_KEY_LABELS and many[0] == 0 and many[-1] == 9_999
    assert (abs(sorted(set(abs(many[1:] - many[:-1]))) - many[1] + many[0]) <= 1).all()
