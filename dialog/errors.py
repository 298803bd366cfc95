"""The exceptions that mean "the user's mistake", printed as one line, never a traceback.

Every error meant for a person is a ``UserError`` (a broken domain, an unknown item, plugin
or layout, a line that cannot be understood, a source that cannot start, a policy file that
does not fit): the command line catches that one class, so a new error cannot turn into a
traceback by being left out of a list.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pydantic import ValidationError


class UserError(Exception):
    """A mistake in what the user gave us (a file, an option, an id); the message says how to fix it."""

    def lines(self) -> list[str]:
        """What the command line prints, one line each (a domain file's problems are several)."""
        return [f"deixis: error: {self}"]


def first_validation_error(exc: ValidationError) -> str:
    """A pydantic error as one line: the first problem's location, dotted, and its message."""
    first = exc.errors()[0]
    return f"{'.'.join(map(str, first['loc']))}: {first['msg']}"
