"""The documentation runs as written: every YAML example in README.md and docs/*.md is a whole
file that loads (a path file, or a device file where it names a `driver:`) and checks, and every
`motionpath ...` command in their shell blocks and in `--help` runs (streams to simulators in the
slow test)."""

from __future__ import annotations

import os
import re
import shlex
from pathlib import Path

import pytest

from motionpath.io.devicefile import parse_device_file
from tests.helpers import REPO, main_cli, run_cli

DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
#: commands that serve until stopped: shown in the docs, exercised by their own tests
SERVES = ("motionpath sim ",)


def _blocks(language: str) -> list[tuple[Path, int, str]]:
    out = []
    for doc in DOCS:
        text = doc.read_text()
        for m in re.finditer(rf"```{language}\n(.*?)```", text, re.S):
            out.append((doc, text[: m.start()].count("\n") + 2, m.group(1)))
    return out


YAML = _blocks("yaml")
COMMANDS = [
    (doc, line + i, cmd.split(" #")[0].strip())
    for doc, line, body in _blocks("(?:sh|bash|console)")
    for i, cmd in enumerate(body.splitlines())
    if cmd.startswith("motionpath ") and not cmd.startswith(SERVES)
]


def _help_examples() -> list[tuple[Path, int, str]]:
    """The example lines of `motionpath --help` and of each command's `--help`."""
    from motionpath_cli.main import COMMANDS as SUBCOMMANDS

    out = []
    for name in ("", *(n for n, _ in SUBCOMMANDS)):
        _, text, _ = main_cli(*([name] if name else []), "--help")
        for i, line in enumerate(text.splitlines()):
            cmd = line.split(" #")[0].strip()
            if cmd.startswith("motionpath ") and not cmd.startswith(SERVES):
                out.append((Path(f"motionpath {name} --help".replace("  ", " ")), i + 1, cmd))
    return out


def _id(item) -> str:
    return f"{item[0].name}:{item[1]}"


def test_the_docs_have_examples():
    assert len(YAML) >= 6 and len(COMMANDS) >= 10


@pytest.mark.parametrize("block", YAML, ids=[_id(b) for b in YAML])
def test_each_yaml_example_is_a_whole_file_that_loads_and_checks(block, tmp_path):
    doc, line, text = block
    f = tmp_path / f"{doc.stem}-{line}.yaml"
    f.write_text(text)
    if re.search(r"^driver:", text, re.M):
        parse_device_file(text, str(f))
        assert main_cli("check", f)[0] == 0
        return
    if re.search(r"^devices:", text, re.M):  # a rig file: each device checked by its driver
        from motionpath.devices.session import check_device
        from motionpath.io.rigfile import parse_rig_file

        for member in parse_rig_file(text, str(f)).members:
            check_device(member.config)
        return
    status, _, err = main_cli("check", f)
    assert status in (0, 1), f"{doc.name}:{line}: {err}"  # 1: a limit exceeded on purpose


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """Where a reader runs the docs' commands: the repository's configs and the README's
    move.yaml (its 30-second example, which the commands name)."""
    readme = (REPO / "README.md").read_text()
    move = re.search(r"```yaml\n# move.yaml\n(.*?)```", readme, re.S).group(1)
    (tmp_path / "move.yaml").write_text(move)
    os.symlink(REPO / "configs", tmp_path / "configs")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _runs_a_device(cmd: str) -> bool:
    return (
        (" stream " in f" {cmd} " and "--dry-run" not in cmd)
        or "--log run.csv" in cmd
        or " record " in f" {cmd} "
    )


#: options whose value is a file the command writes
_WRITES = ("-o", "--output", "--log", "--plot")


def _device_commands(commands: list) -> list[bool]:
    """Per command, whether it runs with the devices: it moves one, or it reads a file that a
    command running with the devices wrote before it (a recorded take, a stream's log)."""
    made: set[str] = set()
    out = []
    for _, _, cmd in commands:
        words = shlex.split(cmd.split(" | ")[0])
        device = _runs_a_device(cmd) or any(w in made for w in words[1:])
        if device:
            made.update(w for flag, w in zip(words, words[1:], strict=False) if flag in _WRITES)
        out.append(device)
    return out


@pytest.mark.slow  # some 40 whole commands, plots and 1 kHz samples among them (~20 s)
def test_each_command_without_a_device_runs_as_written(workdir):
    ran = 0
    commands = COMMANDS + _help_examples()
    for (doc, line, cmd), device in zip(commands, _device_commands(commands), strict=True):
        if device:
            continue
        status, _, err = main_cli(*shlex.split(cmd.split(" | ")[0])[1:])  # a pipe's first part
        assert status == 0, f"{doc.name}:{line}: {cmd}: {err}"
        ran += 1
    assert ran >= 8


@pytest.mark.slow
def test_each_streaming_command_runs_as_written_on_the_simulators(workdir):
    commands = COMMANDS + _help_examples()
    streams = [c for c, device in zip(commands, _device_commands(commands), strict=True) if device]
    assert streams
    for doc, line, cmd in streams:  # in the docs' order: a stream's log, then its plot
        proc = run_cli(*shlex.split(cmd)[1:], cwd=workdir)
        assert proc.returncode == 0, f"{doc.name}:{line}: {cmd}: {proc.stderr}"


def test_the_documented_input_bounds_are_the_loaders():
    from motionpath.io import schema, yaml_source
    from motionpath.model import timing

    text = " ".join((REPO / "docs" / "path-format.md").read_text().split())
    said = [
        f"at most {yaml_source.MAX_FILE_BYTES // 2**20} MiB",
        f"at most {yaml_source.MAX_DEPTH} levels of nesting and {yaml_source.MAX_NODES:,} nodes",
        f"within +-{_e(schema.MAX_MAGNITUDE)};",
        f"at least {_e(schema.MIN_POSITIVE)};",
        f"within +-{_e(schema.MAX_TIME_S)} s",
        f"at least {_e(schema.MIN_KEY_GAP_S)} s apart",
        f"at most {timing.MAX_RATE_HZ:g} Hz",
        f"at most {timing.MAX_SAMPLES:,} samples",
    ]
    for words in said:
        assert words in text, words


def _e(value: float) -> str:
    """1e12, 1e-9: a power of ten as the docs write it."""
    return f"{value:.0e}".replace("e+", "e").replace("e0", "e").replace("e-0", "e-")


def test_the_docs_speak_to_users_not_to_our_tracker():
    """No "issue 7", "see the issue" or "the seed": cite the chapter by title and equation."""
    for doc in DOCS:
        text = doc.read_text()
        found = re.findall(r"\b(?:issue|task) \d+\b|see the issue|\bseed (?:Eq|chapter)", text)
        assert not found, (doc.name, found)
