# PYTHON_ARGCOMPLETE_OK  (shell completion through argcomplete: docs/cli.md)
"""Command line: argument parsing and error-to-exit-code mapping only.

Each module ``smarig/cli/cmd_<name>.py`` adds one subcommand through
``register(subparsers)``, which sets ``func`` on its parser; ``func(args)``
returns the exit code. Exit codes (docs/cli.md): 0 success, 1 a run failed,
2 bad usage or recipe, 3 device or port problem, 4 analysis not possible,
130 aborted by the operator.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import pkgutil
import sys

from smarig import __version__
from smarig.errors import (
    AnalysisError,
    DeviceError,
    RecipeError,
    SmarigError,
    TransportError,
)

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_DEVICE, EXIT_ANALYSIS, EXIT_ABORTED = 0, 1, 2, 3, 4, 130


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="smarig",
        description="Bench control for shape-memory-alloy wire actuators (real rig or sim://).",
    )
    p.add_argument("--version", action="version", version=f"smarig {__version__}")
    p.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv: debug)")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    import smarig.cli as pkg

    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda i: i.name):
        if info.name.startswith("cmd_"):
            importlib.import_module(f"smarig.cli.{info.name}").register(sub)
    return p


def complete(parser: argparse.ArgumentParser, **kw) -> None:
    """Answer a shell's completion request (argcomplete): subcommands, options, modes;
    recipe and run directory arguments complete as file names."""
    import argcomplete

    argcomplete.autocomplete(parser, **kw)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    if "_ARGCOMPLETE" in os.environ:  # the shell asks for completions (argcomplete)
        complete(parser)
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args))
    except RecipeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except (TransportError, DeviceError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_DEVICE
    except AnalysisError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_ANALYSIS
    except SmarigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except OSError as exc:
        # an output path that cannot be written (a missing or read-only directory, a full
        # disk) in a command that does not name it itself: the path and the reason, not a
        # traceback (the run and commissioning paths handle their own files first)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_ABORTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
