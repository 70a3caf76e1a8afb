"""Entry point of the `motionpath` command."""

from __future__ import annotations

import argparse
import functools
import importlib
import sys

from motionpath_cli.status import ExitStatus

#: Subcommands in the order `--help` lists them: (name, module under cli.commands).
COMMANDS = (
    ("validate", "validate"),
    ("sample", "sample"),
    ("check", "check"),
    ("stream", "stream"),
    ("devices", "devices"),
    ("sim", "sim"),
    ("plot", "plot"),
    ("demo", "demo"),
    ("export", "export"),
    ("import", "importfile"),
    ("record", "record"),
    ("fit", "fit"),
    ("completion", "completion"),
)

DESCRIPTION = """\
Turn keyframes into motion for real machines.

A path file (YAML) keys channels such as camera x/y/z, pan, tilt, focus or robot
joints at times; motionpath interpolates them with the splines of computer
animation, samples them, checks continuity and the axes' limits, and streams
them to rigs.

examples:
  motionpath demo                       # the whole job on the built-in example
  motionpath validate configs/slider-pan-tilt.yaml
  motionpath sample configs/slider-pan-tilt.yaml --rate 50 -o move.csv
  motionpath check configs/slider-pan-tilt.yaml
"""

EPILOG = """\
exit status: 0 ok, 1 a limit is exceeded (or a stream stopped early), 2 invalid input.
Use `motionpath COMMAND --help` for each command; the path-file format is in
docs/path-format.md."""


def build_parser() -> argparse.ArgumentParser:
    from motionpath import __version__
    from motionpath_cli.commands._common import HelpFormatter

    parser = argparse.ArgumentParser(
        prog="motionpath",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=HelpFormatter,
    )
    parser.add_argument("-V", "--version", action="version", version=f"motionpath {__version__}")
    parser.add_argument(
        "--traceback",
        action="store_true",
        help="show the Python traceback of an error (for bug reports)",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for _, module in COMMANDS:
        importlib.import_module(f"motionpath_cli.commands.{module}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        return _main(argv)
    except KeyboardInterrupt:  # also while the parser's modules are still being imported
        print("motionpath: interrupted", file=sys.stderr)
        return ExitStatus.INTERRUPTED


@functools.cache
def _parser() -> argparse.ArgumentParser:
    """One parser per process (building it imports every command module)."""
    return build_parser()


def _main(argv: list[str] | None) -> int:
    parser = _parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    # `motionpath sim NAME [options] -- [simulator options]`: what follows `--` goes to the
    # simulator; for every other command `--` ends the options, as argparse has it
    # (`motionpath validate -- -odd.yaml`). The top-level options take no value, so the command
    # is the first word before `--` that is not an option.
    passthrough: list[str] = []
    cut = argv.index("--") if "--" in argv else len(argv)
    if next((a for a in argv[:cut] if not a.startswith("-")), None) == "sim" and cut < len(argv):
        argv, passthrough = argv[:cut], argv[cut + 1 :]
    args = parser.parse_args(argv)
    args.passthrough = passthrough
    if not args.command:
        parser.print_help()
        return ExitStatus.INVALID_INPUT
    try:
        return int(args.run(args))
    except KeyboardInterrupt:
        print("motionpath: interrupted", file=sys.stderr)
        return ExitStatus.INTERRUPTED
    except BrokenPipeError:  # `motionpath sample x.yaml | head`: the reader left, not an error
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return ExitStatus.OK
    except Exception as exc:  # the one place that maps errors to messages and statuses
        from motionpath.errors import MotionPathError

        known = isinstance(exc, (MotionPathError, OSError))
        if args.traceback:  # the traceback, and the same exit status as without it
            import traceback

            traceback.print_exc()
            return _status_of(exc) if known else ExitStatus.INTERNAL
        if not known:
            print(
                f"motionpath: internal error: {type(exc).__name__}: {exc}\n"
                "  (a bug: please report it with the output of --traceback)",
                file=sys.stderr,
            )
            return ExitStatus.INTERNAL
        from motionpath_cli.report import print_error

        print_error(exc)
        return _status_of(exc)


def _status_of(exc: BaseException) -> int:
    from motionpath.errors import DeviceError, LimitExceededError

    if isinstance(exc, (LimitExceededError, DeviceError)):
        return ExitStatus.LIMITS_EXCEEDED
    return ExitStatus.INVALID_INPUT


if __name__ == "__main__":
    sys.exit(main())
