"""Arguments and loading shared by the subcommands."""

from __future__ import annotations

import argparse
import re

from motionpath.model.text import plural  # noqa: F401 (the commands' one word-count helper)

#: what an argument's value completes to in the shell (`motionpath completion`, which turns it
#: into shtab's): a file (path files, outputs, logs, ports) or a folder
FILES, FOLDERS = "files", "folders"


def completes(action: argparse.Action, what: str = FILES) -> argparse.Action:
    """Mark `action` as taking a file (or a folder) name, for shell completion."""
    action.completes = what
    return action


class HelpFormatter(argparse.HelpFormatter):
    """Prose paragraphs wrapped to the terminal; indented lines (examples, lists) as written.

    A paragraph is a run of lines that do not start with a space; it is refilled to the
    terminal's width (argparse's). A line that starts with a space is kept as it is, so an
    epilog's example commands stay whole and can be copied."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        out: list[str] = []
        prose: list[str] = []

        def flush() -> None:
            if prose:
                words = re.sub(r"\s+", " ", " ".join(prose)).strip()
                out.append(super(HelpFormatter, self)._fill_text(words, width, indent))
                prose.clear()

        for line in text.splitlines():
            if line.strip() and not line[0].isspace():
                prose.append(line)
                if line.endswith(":"):  # "examples:" heads what follows
                    flush()
                continue
            flush()
            out.append(indent + line if line.strip() else "")
        flush()
        return "\n".join(out)


def add_path_argument(parser: argparse.ArgumentParser) -> None:
    completes(
        parser.add_argument(
            "file", metavar="FILE", help="path file (YAML), see docs/path-format.md"
        )
    )


def add_rate_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--rate",
        type=positive_float,
        metavar="HZ",
        help="samples per second (default: the file's `rate:`, else 100)",
    )


def add_fastest_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--fastest",
        action="store_true",
        help="retime to the fastest motion within every channel's velocity/acceleration/jerk "
        "limits (as `timing: {mode: fastest}`)",
    )


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number")
    return value


def load_path_file(args: argparse.Namespace, root=None):
    """The path file `args.file` as the library reads it (`root`: its YAML, already parsed)."""
    from motionpath.io.pathfile import load_path, path_from_data

    return load_path(args.file) if root is None else path_from_data(root, args.file)


def law_of(args: argparse.Namespace, path):
    """The time law the command asks for: --fastest (`fastest_for` the file's timing), else None
    (the path file's)."""
    from motionpath.model.timing import fastest_for

    return fastest_for(path.timing) if getattr(args, "fastest", False) else None


def load_preflight(args: argparse.Namespace, root=None, frames: bool = False):
    """The pre-flight of `args.file` (with `args.device` when given) at `args.rate`."""
    from motionpath.checks.preflight import preflight
    from motionpath.io.devicefile import load_device_file

    path = load_path_file(args, root)
    device = None
    if getattr(args, "device", None):
        from motionpath.devices.session import prepare_device

        _, device = prepare_device(load_device_file(args.device))  # as `stream` sees it
    return preflight(path, device, rate_hz=args.rate, law=law_of(args, path), frames=frames)


def warn_limits(report) -> None:
    """On stderr, each limit the pre-flight found exceeded (the command goes on)."""
    import sys

    for r in report.failures:
        print(f"motionpath: warning: limit exceeded: {r.describe()}", file=sys.stderr)
