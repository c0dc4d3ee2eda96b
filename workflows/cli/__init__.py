"""The ``lvstab`` command: a thin layer over the library API.

One module per area (:mod:`~workflows.cli.cases`, :mod:`~workflows.cli.vehicle`,
:mod:`~workflows.cli.control`, :mod:`~workflows.cli.campaign`, :mod:`~workflows.cli.surrogate`,
:mod:`~workflows.cli.reliability`, :mod:`~workflows.cli.calibration`,
:mod:`~workflows.cli.serve`,
:mod:`~workflows.cli.report`), each registering its
subcommands; an action parses its
arguments, calls one library function and prints a table or, with ``--json``, one
JSON document. Actions import what they compute with, so ``lvstab --help`` and the
commands that only read files start at once. Any :class:`lvstab.errors.LvstabError`
becomes a one-line message on standard error and exit code 2.
"""

import argparse
import os
import sys
from collections.abc import Callable, Sequence

from lvstab.errors import LvstabError
from workflows.cli import (
    calibration,
    campaign,
    cases,
    control,
    design,
    reliability,
    report,
    serve,
    simulate,
    surrogate,
    vehicle,
)
from workflows.cli.options import printable

EXIT_INPUT = 2
AREAS = (cases, vehicle, control, simulate, design, campaign, surrogate, reliability,
         calibration, report, serve)


class Parser(argparse.ArgumentParser):
    """argparse with the project's one-line errors (exit code 2, no usage dump)."""

    def error(self, message: str):
        where = self.prog.removeprefix("lvstab").strip()
        print(f"lvstab: error: {where + ': ' if where else ''}{message} "
              f"(see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(EXIT_INPUT)


def version() -> str:
    """The installed distribution's version (the source tree's pyproject.toml where it is
    not installed)."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as installed

    try:
        return installed("lvstab")
    except PackageNotFoundError:
        import tomllib
        from pathlib import Path

        pyproject = Path(__file__).resolve().parents[2] / "pyproject.toml"
        return tomllib.loads(pyproject.read_text())["project"]["version"]


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="lvstab",
                    description="Probabilistic stability analysis of flexible launch vehicles")
    parser.add_argument("--version", action="version", version=f"lvstab {version()}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for area in AREAS:
        area.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    func: Callable[[argparse.Namespace], int | None] = args.func
    try:
        code = int(func(args) or 0)
        sys.stdout.flush()
        return code
    except LvstabError as exc:
        print(f"lvstab: error: {printable(exc, lines=False)}", file=sys.stderr)
        return EXIT_INPUT
    except BrokenPipeError:  # output piped into `head` and the like: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except OSError as exc:  # a path that cannot be used: one line, not a traceback
        where = exc.filename if exc.filename is not None else ""
        print(printable(f"lvstab: error: {str(where)[:200]}{': ' if where else ''}"
                        f"{exc.strerror or type(exc).__name__}", lines=False), file=sys.stderr)
        return EXIT_INPUT
