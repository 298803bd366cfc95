"""The session log: JSONL, one event per line, written and flushed as it happens.

A session killed with SIGKILL loses at most the line being written; ``read_log``
reports a torn last line and skips it instead of failing.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from dialog.errors import UserError


class LogWriter:
    """A listener that appends every event to a JSONL file."""

    __name__ = "log"

    def __init__(self, path: str | Path):
        try:
            self.file: IO[str] = open(path, "a", encoding="utf-8", buffering=1)
        except OSError as exc:
            raise UserError(f"cannot write the log {path}: {exc.strerror}") from None

    def __call__(self, record: dict[str, Any]) -> None:
        self.file.write(json.dumps(record, separators=(",", ":")) + "\n")
        self.file.flush()

    def close(self) -> None:
        self.file.close()


@dataclass(frozen=True)
class LogProblem:
    line: int
    message: str


def read_log(path: str | Path) -> tuple[list[dict[str, Any]], list[LogProblem]]:
    """The events of a log and the lines that could not be read (a torn last line)."""
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise UserError(f"cannot read the log {path}: {exc.strerror}") from None
    events, problems = [], []
    for number, line in _lines(text):
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            problems.append(LogProblem(number, "not a complete JSON event (a torn last line?); skipped"))
            continue
        if not isinstance(record, dict) or "event" not in record:
            problems.append(LogProblem(number, "not a session event; skipped"))
            continue
        events.append(record)
    return events, problems


def _lines(text: str) -> Iterator[tuple[int, str]]:
    for number, line in enumerate(text.splitlines(), start=1):
        if line.strip():
            yield number, line
