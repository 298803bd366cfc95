"""Subcommands of ``deixis``: every module here that has ``NAME``, ``HELP``, ``add_arguments`` and ``run``.

User errors (a broken domain, an unknown item or plugin, bad options) are printed
as one line on standard error with exit status 1 (2 for usage errors); tracebacks
are kept for the project's own bugs. An error may quote what the user typed, so it is
printed as data (``dialog.display.safe``).
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from collections.abc import Sequence
from typing import NoReturn

from dialog import __version__
from dialog.display import safe
from dialog.domain.errors import DomainError
from dialog.errors import UserError, user_errors


def _command_modules():
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda i: i.name):
        module = importlib.import_module(f"{__name__}.{info.name}")
        if hasattr(module, "NAME"):
            yield module


class _Parser(argparse.ArgumentParser):
    """A usage error is one line, ``deixis COMMAND: error: ...`` (``--help`` has the usage), and
    what argparse quotes as typed is made visible before it reaches the terminal."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {safe(message)}\n")


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, argparse.ArgumentParser]]:
    """The top-level parser (for help) and one standalone parser per command.

    Each command is parsed on its own with ``parse_intermixed_args``, so options may
    come after the positional turns (``deixis script pvd "glass" --json``).
    """
    parser = _Parser(
        prog="deixis",
        description="Multimodal dialog managers that decide what a person asks for and when to ask back.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"deixis {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    commands: dict[str, argparse.ArgumentParser] = {}
    for module in _command_modules():
        sub.add_parser(module.NAME, help=module.HELP, add_help=False)
        command = _Parser(prog=f"deixis {module.NAME}", description=module.__doc__)
        module.add_arguments(command)
        command.set_defaults(run=module.run)
        commands[module.NAME] = command
    return parser, commands


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser, commands = build_parser()
    if not argv and "tui" in commands:
        argv = ["tui"]
    if not argv or argv[0] not in commands:
        parser.parse_args(argv)  # --help, --version, or a usage error
        parser.print_help()
        return 0
    args = commands[argv[0]].parse_intermixed_args(argv[1:])
    if not sys.stdout.isatty():  # piped or redirected: rich tables get room instead of 80 columns
        os.environ.setdefault("COLUMNS", "200")
    try:
        return int(args.run(args) or 0)
    except DomainError as exc:
        for problem in exc.problems:
            print(safe(problem), file=sys.stderr)
        return 1
    except (UserError,) + user_errors() as exc:  # concatenated, not unpacked: mypy rejects a starred tuple here
        print(f"deixis: error: {safe(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return 0
