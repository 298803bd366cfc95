"""Problems found in a domain file, each printed as ``FILE:LINE: key.path: message``."""

from __future__ import annotations

import unicodedata
from dataclasses import dataclass

# Unicode categories printed as escapes: controls, format characters (bidi overrides), line separators
_HIDDEN = {"Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp"}


def visible(text: str) -> str:
    """``text`` with control and format characters (escape sequences, bidi overrides) written as escapes.

    A file name, a key or a value quoted in a message comes from a file or a person; printed raw,
    an escape sequence in it would reach the terminal.
    """
    if text.isprintable():
        return text
    return "".join(
        char.encode("unicode_escape").decode() if unicodedata.category(char) in _HIDDEN else char for char in text
    )


@dataclass(frozen=True)
class Problem:
    file: str
    line: int | None
    path: str
    message: str

    def __str__(self) -> str:
        where = f"{self.file}:{self.line}" if self.line is not None else self.file
        text = f"{where}: {self.path}: {self.message}" if self.path else f"{where}: {self.message}"
        return visible(text)


class DomainError(Exception):
    """A domain file that cannot be used; ``problems`` holds one entry per mistake."""

    def __init__(self, problems: list[Problem]):
        self.problems = problems
        super().__init__("\n".join(str(p) for p in problems))
