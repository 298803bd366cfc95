"""Problems found in a domain file, each printed as ``FILE:LINE: key.path: message``."""

from __future__ import annotations

from dataclasses import dataclass

from dialog.display import safe
from dialog.errors import UserError


@dataclass(frozen=True)
class Problem:
    file: str
    line: int | None
    path: str
    message: str

    def __str__(self) -> str:
        where = f"{self.file}:{self.line}" if self.line is not None else self.file
        text = f"{where}: {self.path}: {self.message}" if self.path else f"{where}: {self.message}"
        return safe(text)  # a file name, key or value quoted here came from a file or a person


class DomainError(UserError):
    """A domain file that cannot be used; ``problems`` holds one entry per mistake."""

    def __init__(self, problems: list[Problem]):
        self.problems = problems
        super().__init__("\n".join(str(p) for p in problems))

    def lines(self) -> list[str]:
        return [str(problem) for problem in self.problems]
