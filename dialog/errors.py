"""The exceptions that mean "the user's mistake", printed as one line, never a traceback."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pydantic import ValidationError


class UserError(Exception):
    """A mistake in what the user gave us (a file, an option, an id); the message says how to fix it."""


def first_validation_error(exc: ValidationError) -> str:
    """A pydantic error as one line: the first problem's location, dotted, and its message."""
    first = exc.errors()[0]
    return f"{'.'.join(map(str, first['loc']))}: {first['msg']}"


def user_errors() -> tuple[type[BaseException], ...]:
    from dialog.belief import ImpossibleEvidence
    from dialog.domain.errors import DomainError
    from dialog.model import ModelError
    from dialog.registry import PluginStartupError, UnknownComponent
    from dialog.textlang import TextInputError
    from dialog.world import NoLayout, UnknownItem

    return (
        DomainError,
        ModelError,
        UnknownComponent,
        PluginStartupError,
        TextInputError,
        UnknownItem,
        NoLayout,
        ImpossibleEvidence,
    )
