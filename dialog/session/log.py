"""The session log: JSONL, one event per line, written as it happens, and read back with bounds.

Writing: every event is one ``write`` of a whole line to a file opened for appending
(no buffer in between), so a session killed with SIGKILL loses at most the line being
written. Opening writes at once, and fails when that cannot be done (``/dev/full``, a
full disk, a FIFO nobody reads): a newline that ends a torn line a killed session left
at the end of the file (the next session then starts on a line of its own), else a
newline taken back at once. A write that fails later marks the writer failed and
raises ``LogWriteError``: a log with a hole in it cannot be replayed, so the session
must stop.

Reading: a log is a regular file of at most ``MAX_LOG_BYTES``, read line by line (at
most ``MAX_LINE_BYTES`` each, the session header with the domain's text included).
Every line must be one JSON object (RFC 8259: no NaN or infinity) that is a known
event with the fields ``dialog.session.events`` asks of its kind. A line that is not is
damage, with one exception: an unreadable line that was cut short (no newline at the
end of the file, or JSON that stops early just before the next session's header) is
the write a killed session never finished; it is marked ``torn`` and may be skipped.
"""

from __future__ import annotations

import errno
import itertools
import json
import os
import stat
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, NoReturn

from pydantic import ValidationError

from dialog.errors import UserError
from dialog.payloads import field_problem
from dialog.session.events import EVENT_MODELS

MAX_LOG_BYTES = 2 * 1024**3  # 2 GiB: some 150 hours of a 6-item session at 14 Hz (about 13 MB an hour)
MAX_LINE_BYTES = 16 * 1024**2  # 16 MiB: a header holds the domain's text, JSON-escaped (up to 6 bytes a character)


class LogWriteError(UserError):
    """Writing the session log failed; the session must stop (its log would have a hole)."""


class LogWriter:
    """A listener that appends every event to a JSONL file.

    ``failure`` is None while every write succeeded, else the one line that says why the
    log stopped; from then on every call raises ``LogWriteError`` with it.
    """

    __name__ = "log"
    essential = True  # the session stops when its log fails (``Session.emit``): no session runs unlogged

    def __init__(self, path: str | Path):
        self.path = str(path)
        self.failure: str | None = None
        self._lock = threading.Lock()  # sources report errors from their own threads
        self._fd = _open_for_append(self.path)
        try:
            self._probe()
        except LogWriteError:
            os.close(self._fd)
            raise

    def __call__(self, record: dict[str, Any]) -> None:
        try:
            line = json.dumps(record, separators=(",", ":"), allow_nan=False) + "\n"
        except (TypeError, ValueError) as exc:  # NaN, infinity, or not JSON at all
            self._fail(f"cannot log a {record.get('event')!r} event: {exc}")
        with self._lock:
            self._write(line.encode("utf-8"))

    def _probe(self) -> None:
        """Write now what proves the log writable, leaving the file as it was or with its torn line ended."""
        info = os.fstat(self._fd)
        if not stat.S_ISREG(info.st_mode):
            self._write(b"")  # a device or a pipe: /dev/full refuses even an empty write
        elif info.st_size and _last_byte(self.path, info.st_size) not in (b"\n", None):
            self._write(b"\n")  # a killed session's torn last line: end it
        else:
            self._write(b"\n")  # a byte must reach the disk; take it back
            os.ftruncate(self._fd, info.st_size)

    def _write(self, data: bytes) -> None:
        if self.failure is not None:
            raise LogWriteError(self.failure)
        view = memoryview(data)
        while True:
            try:
                written = os.write(self._fd, view)
            except OSError as exc:
                self._fail(f"cannot write the log {self.path}: {exc.strerror or exc}")
            view = view[written:]
            if not view:
                return

    def _fail(self, message: str) -> NoReturn:
        self.failure = message
        raise LogWriteError(message)

    def close(self) -> None:
        try:
            os.close(self._fd)
        except OSError as exc:  # NFS and some others report a write error only at close
            if self.failure is None:
                self.failure = f"cannot write the log {self.path}: {exc.strerror or exc}"


def _last_byte(path: str, size: int) -> bytes | None:
    """The last byte of a file of ``size`` bytes (the descriptor we write to cannot read); None if unreadable."""
    try:
        with open(path, "rb") as handle:
            handle.seek(size - 1)
            return handle.read(1)
    except OSError:  # a file we may append to but not read
        return None


def _open_for_append(path: str) -> int:
    """A descriptor appending to ``path``; a FIFO nobody reads fails here instead of blocking."""
    flags = os.O_WRONLY | os.O_APPEND | os.O_CREAT | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags | getattr(os, "O_NONBLOCK", 0), 0o644)
    except OSError as exc:
        reason = "a FIFO with no reader" if exc.errno == errno.ENXIO else exc.strerror
        raise UserError(f"cannot write the log {path}: {reason}") from None
    os.set_blocking(fd, True)
    return fd


@dataclass(frozen=True)
class LogLine:
    """One non-blank line of a log: its event, or why it could not be read."""

    number: int
    record: dict[str, Any] | None
    problem: str | None = None
    torn: bool = False  # unreadable because a killed session never finished writing it

    @property
    def kind(self) -> str | None:
        return None if self.record is None else self.record["event"]


@dataclass(frozen=True)
class LogProblem:
    line: int
    message: str


def read_log(path: str | Path) -> tuple[list[dict[str, Any]], list[LogProblem]]:
    """The events of a log, and its unreadable lines."""
    events, problems = [], []
    for line in read_lines(path):
        if line.record is not None:
            events.append(line.record)
        else:
            problems.append(LogProblem(line.number, line.problem or ""))
    return events, problems


def read_lines(path: str | Path) -> Iterator[LogLine]:
    """The non-blank lines of a log, read one at a time; ``UserError`` for a log that cannot be read."""
    with _open_log(str(path)) as handle:
        held: tuple[LogLine, bytes | None, bool] | None = None  # each line waits for the next: is it torn?
        for number, raw, ended in _raw_lines(handle, str(path)):
            if raw is not None and not raw.strip():
                continue
            line = _parse(number, raw)
            if held is not None:
                yield _torn_or_not(*held, last=line.kind == "session")
            held = (line, raw, ended)
        if held is not None:
            yield _torn_or_not(*held, last=True)


def _open_log(path: str) -> IO[bytes]:
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise UserError(f"cannot read the log {path}: {exc.strerror}") from None
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode):
        os.close(fd)
        raise UserError(f"cannot read the log {path}: not a regular file")
    if info.st_size > MAX_LOG_BYTES:
        os.close(fd)
        raise UserError(f"{path}: {info.st_size:,} bytes, more than a log may have ({MAX_LOG_BYTES:,})")
    return os.fdopen(fd, "rb")


def _raw_lines(handle: IO[bytes], path: str) -> Iterator[tuple[int, bytes | None, bool]]:
    """(number, bytes without the newline or None when too long, whether a newline ended it)."""
    total = 0
    for number in itertools.count(1):
        raw = handle.readline(MAX_LINE_BYTES + 1)
        if not raw:
            return
        total += len(raw)
        long = len(raw) > MAX_LINE_BYTES
        while raw and not raw.endswith(b"\n") and long:  # skip the rest of a line too long to read
            raw = handle.readline(MAX_LINE_BYTES)
            total += len(raw)
        if total > MAX_LOG_BYTES:  # the file grew while being read
            raise UserError(f"{path}: more than the {MAX_LOG_BYTES:,} bytes a log may have")
        yield number, None if long else raw.rstrip(b"\n"), raw.endswith(b"\n")


def _torn_or_not(line: LogLine, raw: bytes | None, ended: bool, last: bool) -> LogLine:
    """``line``, marked torn when it is the unreadable last line of a session and was cut short."""
    if line.record is None and raw is not None and last and (not ended or _stops_early(raw)):
        return LogLine(line.number, None, f"{line.problem} (a torn last line: the session was killed)", torn=True)
    return line


def _parse(number: int, raw: bytes | None) -> LogLine:
    if raw is None:
        return LogLine(number, None, f"a line longer than the {MAX_LINE_BYTES:,} bytes a log line may have")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        return LogLine(number, None, f"not UTF-8 text (byte {exc.start + 1})")
    try:
        record = json.loads(text, parse_constant=_no_constant, parse_float=_finite)
    except RecursionError:
        return LogLine(number, None, "nested too deeply to be an event")
    except ValueError as exc:  # JSONDecodeError, NaN or infinity, an integer of thousands of digits
        return LogLine(number, None, f"not a JSON event: {exc}")
    if not isinstance(record, dict) or not isinstance(record.get("event"), str):
        return LogLine(number, None, "not a session event (a JSON object with an 'event' field)")
    kind = record["event"]
    if kind not in EVENT_MODELS:
        return LogLine(number, None, f"unknown event kind {kind!r} (known: {', '.join(EVENT_MODELS)})")
    try:
        EVENT_MODELS[kind].model_validate(record)
    except ValidationError as exc:
        return LogLine(number, None, f"the {kind!r} event is malformed: {field_problem(exc)}")
    return LogLine(number, record)


def _stops_early(raw: bytes) -> bool:
    """Whether this unreadable line is the start of a valid one: its bytes or its JSON end too soon."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        return exc.end == len(raw)  # a character cut in half
    try:
        json.loads(text)
    except json.JSONDecodeError as exc:
        return exc.pos >= len(text.rstrip()) or exc.msg.startswith("Unterminated string")
    except (ValueError, RecursionError):
        return False
    return False


def _no_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number a log may hold")


def _finite(text: str) -> float:
    value = float(text)
    if value in (float("inf"), float("-inf")):
        raise ValueError(f"{text} is too large for a number a log may hold")
    return value
