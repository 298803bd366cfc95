"""Open the TUI: chat with the robot and watch its belief (``deixis`` with no arguments).

``deixis tui [DOMAIN]`` is ``deixis run DOMAIN`` with DOMAIN defaulting to the shipped
PVD table, and takes the same options. Textual is imported only when the TUI opens.
"""

from __future__ import annotations

from dialog.commands import run as run_command

NAME = "tui"
HELP = "open the TUI on a domain (default pvd); what `deixis` alone does"
DEFAULT_DOMAIN = "pvd"


def add_arguments(parser) -> None:
    run_command.add_arguments(parser, default_domain=DEFAULT_DOMAIN, headless=False)


def run(args) -> int:
    return run_command.run(args)
