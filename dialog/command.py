"""A ``deixis`` command that a plugin adds (the ``register_commands`` hook, as simonw/llm has).

Register an instance of a ``Command`` subclass; ``deixis NAME ...`` then parses its
arguments with the parser ``add_arguments`` filled and calls ``run(args)``, whose return
value is the exit status. A mistake meant for the person raises ``dialog.UserError``:
it is printed as one line and the command exits 1. ``deixis plugins`` lists the command.
A name that a built-in command has is refused (reported, and the plugin's command skipped).
"""

from __future__ import annotations

import argparse
from typing import ClassVar


class Command:
    name: ClassVar[str]  # deixis NAME
    help: ClassVar[str] = ""  # one line for ``deixis --help``
    description: ClassVar[str] = ""  # ``deixis NAME --help``'s text (default: ``help``)

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Add the command's arguments and options."""

    def run(self, args: argparse.Namespace) -> int:
        raise NotImplementedError
