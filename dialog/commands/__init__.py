"""Subcommands of ``deixis``: every module here that has ``NAME``, ``HELP``, ``add_arguments`` and
``run`` (its ``NAME`` is its module's name), and every command a plugin registers
(``dialog.command.Command``). Only the command asked for is imported, so a command starts
with what it needs.

User errors (a broken domain, an unknown item or plugin, bad options) are printed
as one line on standard error with exit status 1 (2 for usage errors); tracebacks
are kept for the project's own bugs. An error may quote what the user typed, so it is
printed as data (``dialog.display.safe``).
"""

from __future__ import annotations

import argparse
import gc
import importlib
import os
import pkgutil
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import NoReturn

from dialog import __version__
from dialog.display import safe
from dialog.errors import UserError

BUILTIN = tuple(sorted(info.name for info in pkgutil.iter_modules(__path__) if not info.name.startswith("_")))
LIBRARY = {"common", "options", "outputs"}  # helper modules here that are not commands


def _builtin(name: str):
    return importlib.import_module(f"{__name__}.{name}")


def _plugin_commands() -> dict:
    """Commands plugins register, by name; one that shadows a built-in is reported and left out."""
    from dialog.registry import default_registry

    found = {}
    for component in default_registry().of_kind("command"):
        if component.name in BUILTIN:
            message = f"deixis: warning: plugin {component.plugin}: command {component.name!r} is built in; skipped"
            print(safe(message), file=sys.stderr)
            continue
        found[component.name] = component.obj
    return found


class _Parser(argparse.ArgumentParser):
    """A usage error is one line, ``deixis COMMAND: error: ...`` (``--help`` has the usage), and
    what argparse quotes as typed is made visible before it reaches the terminal."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {safe(message)}\n")


def build_parser(only: str | None = None) -> tuple[argparse.ArgumentParser, dict[str, argparse.ArgumentParser]]:
    """The top-level parser (for help) and one standalone parser per command (with ``only``, just
    that command's when it is built in: nothing else is imported).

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
    for name in BUILTIN if only is None or only in BUILTIN else ():
        if name in LIBRARY or (only is not None and name != only):
            continue
        module = _builtin(name)
        sub.add_parser(module.NAME, help=module.HELP, add_help=False)
        command = _Parser(prog=f"deixis {module.NAME}", description=module.__doc__)
        module.add_arguments(command)
        command.set_defaults(run=module.run)
        commands[module.NAME] = command
    if only is None or only not in BUILTIN:
        for name, plugin_command in _plugin_commands().items():
            sub.add_parser(name, help=safe(plugin_command.help), add_help=False)
            command = _Parser(prog=f"deixis {name}", description=plugin_command.description or plugin_command.help)
            plugin_command.add_arguments(command)
            command.set_defaults(run=plugin_command.run)
            commands[name] = command
    return parser, commands


@contextmanager
def _imported_for_good(process_start: bool) -> Iterator[None]:
    """At the start of a process, import with the cyclic garbage collector paused, then freeze what was made.

    A command's imports make tens of thousands of objects that live as long as the process
    (modules, classes, functions, schemas) and almost no garbage (a few hundred objects). The
    collector would traverse all of them again as they age through its generations, for
    nothing: ``gc.freeze`` takes them out of its sight for good, and what the command allocates
    afterwards is collected as usual (about 5 % of a cold ``deixis script``). Only where
    ``main`` starts the process: a caller's own objects (a test's) are not frozen.
    """
    if not process_start:
        yield
        return
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        if enabled:
            gc.enable()


def main(argv: Sequence[str] | None = None) -> int:
    """The ``deixis`` command line; ``argv`` None: this process's own arguments (the process starts here)."""
    process_start = argv is None
    argv = list(sys.argv[1:] if argv is None else argv) or ["tui"]
    with _imported_for_good(process_start):
        parser, commands = build_parser(argv[0] if argv[0] in BUILTIN else None)
    if not argv or argv[0] not in commands:
        parser.parse_args(argv)  # --help, --version, or a usage error
        parser.print_help()
        return 0
    args = commands[argv[0]].parse_intermixed_args(argv[1:])
    if not sys.stdout.isatty():  # piped or redirected: rich tables get room instead of 80 columns
        os.environ.setdefault("COLUMNS", "200")
    try:
        return int(args.run(args) or 0)
    except UserError as exc:  # every mistake meant for a person: its lines, never a traceback
        for line in exc.lines():
            print(safe(line), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return 0
