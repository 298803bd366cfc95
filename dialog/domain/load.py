"""Load a domain file: bounded reading, YAML with line numbers, the schema, then cross-references.

Every mistake becomes a ``Problem`` naming the file, the line and the key path
(the approach of Dagster's ``pydantic_yaml``): the YAML node tree gives a line for
every key path, and each pydantic error's ``loc`` is looked up in it. Every problem
of a file is reported at once: a document that fails the schema still has its
well-formed parts checked for cross-references (``dialog.domain.salvage``).
"""

from __future__ import annotations

import math
import os
import re
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from dialog.display import clipped
from dialog.domain.errors import DomainError, Problem
from dialog.domain.limits import MAX_FILE_BYTES
from dialog.domain.salvage import Partial, salvage
from dialog.domain.schema import Domain
from dialog.domain.suggest import unknown_key
from dialog.domain.yamltree import Lines, dotted, read_document


def problems_from_validation(
    error: ValidationError,
    file: str,
    lines: Lines,
    prefix: tuple[Any, ...] = (),
    model: type[BaseModel] | None = None,
) -> list[Problem]:
    """One problem per pydantic error; ``model`` (validated at ``prefix``) names the keys a typo could mean."""
    problems = []
    for detail in error.errors():
        inner = tuple(p for p in detail["loc"] if not _is_union_tag(p))
        loc = prefix + inner
        message = detail["msg"]
        if detail["type"] == "extra_forbidden":
            message = unknown_key(loc[-1], model, inner[:-1])
        elif detail["type"] == "missing":
            message = f"missing required key {loc[-1]!r}"
        elif detail["type"] == "value_error":
            message = message.removeprefix("Value error, ")  # our validators' own words
        elif detail["type"] == "string_pattern_mismatch":
            message = (
                f"{detail['input']!r} is not an id: use ASCII letters (a-z, A-Z), digits, '_' and '-', "
                "starting with a letter or digit"
            )
        elif detail["type"] == "finite_number" and isinstance(detail["input"], float):
            continue  # a YAML .nan or .inf: check_text reported it wherever it stands
        elif detail["type"] in {"model_type", "dict_type", "model_attributes_type"}:
            message = f"should be a mapping of keys to values, not {_kind_of(detail['input'])}"
        problems.append(Problem(file, lines.line(loc), dotted(loc), message))
    return problems


def _kind_of(value: Any) -> str:
    """What a file holds where a mapping should be, for a message: "the text 'apple'", "a list"."""
    if isinstance(value, str):
        return f"the text {clipped(value)!r}"
    if isinstance(value, list):
        return "a list"
    return f"{value!r}" if value is None or isinstance(value, bool | int | float) else type(value).__name__


_TYPE_NAME = re.compile(r"[A-Za-z_][\w.]*\[.*\]")  # 'tuple[float, float, float]', 'list[str]'


def _is_union_tag(part: Any) -> bool:
    """Whether a ``loc`` part is pydantic's name of a union member, not a key of the file (a key such
    as ``n[ame`` is the file's: it is reported, not dropped)."""
    return isinstance(part, str) and (
        _TYPE_NAME.fullmatch(part) is not None or part in {"function-after", "function-before"}
    )


def non_finite(value: Any, loc: tuple[Any, ...] = ()) -> Iterator[tuple[tuple[Any, ...], float]]:
    """Every number in ``value`` that is not finite (YAML's ``.nan``, ``.inf``, ``1e999``), with its key path.

    No number in a domain may be: a NaN reward leaves the robot waiting for ever, and JSON has no NaN.
    """
    stack = [(loc, value)]
    while stack:
        loc, value = stack.pop()
        if isinstance(value, float) and not math.isfinite(value):
            yield loc, value
        elif isinstance(value, dict):
            stack.extend((loc + (key,), child) for key, child in reversed(value.items()))
        elif isinstance(value, list | tuple):
            stack.extend((loc + (index,), child) for index, child in reversed(list(enumerate(value))))


def check_text(
    text: str, file: str = "<string>", registry: Any = None, folder: str | None = None
) -> tuple[Domain | None, list[Problem]]:
    """Every problem of a domain's text, in file order, and the domain when there are none; its relative
    paths start at ``folder`` when given (a logged domain: where its session's file was), else at ``file``'s."""
    from dialog.domain.crossref import check_references  # crossref imports this module

    data, lines, problems = read_document(text, file)
    problems += [
        Problem(file, lines.line(loc), dotted(loc), f"should be a finite number, not {value}")
        for loc, value in non_finite(data)
    ]
    domain: Domain | None
    try:
        domain = Domain.model_validate(data).located(file, folder)
        part: Partial | None = Partial.whole(domain)
    except ValidationError as exc:
        domain = None
        problems += problems_from_validation(exc, file, lines, model=Domain)
        part = salvage(data, exc)
        if part is not None:
            part.domain.located(file, folder)
    if part is not None:
        problems += check_references(part, file, lines, registry)
    problems.sort(key=lambda problem: problem.line or 0)
    return (None if problems else domain), problems


def parse_domain(text: str, file: str = "<string>", registry: Any = None, folder: str | None = None) -> Domain:
    """Validate a domain's text (schema, then cross-references) and return the model (``folder``: ``check_text``)."""
    domain, problems = check_text(text, file, registry, folder)
    if domain is None:
        raise DomainError(problems)
    return domain


def load_domain(path: str | Path, registry: Any = None) -> Domain:
    """Load and validate a domain file; raises ``DomainError`` with one problem per mistake."""
    text, file = read_domain_file(path)
    return parse_domain(text, file, registry)


def read_domain_file(path: str | Path) -> tuple[str, str]:
    """The text of a domain file (or of the shipped domain a bare name names) and the file's name.

    Only a regular file is read, and at most ``MAX_FILE_BYTES`` of it: a FIFO would block
    forever and ``/dev/zero`` never ends. It is opened without blocking, and checked once open.
    """
    try:
        return _read_bounded(Path(path)), str(path)
    except FileNotFoundError:
        shipped = resolve_shipped(str(path))
        if shipped is None:
            raise DomainError(
                [Problem(str(path), None, "", "no such file (and no shipped domain of that name)")]
            ) from None
        return _read_bounded(shipped), str(shipped)
    except OSError as exc:
        raise DomainError([Problem(str(path), None, "", f"cannot read the file: {exc.strerror or exc}")]) from None


def _read_bounded(path: Path) -> str:
    file = str(path)
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            kind = _kind(info.st_mode)
            raise DomainError([Problem(file, None, "", f"not a regular file ({kind}); a domain is a YAML file")])
        if info.st_size > MAX_FILE_BYTES:
            raise DomainError([Problem(file, None, "", _too_big(info.st_size))])
        handle = os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    with handle:
        data = handle.read(MAX_FILE_BYTES + 1)
    if len(data) > MAX_FILE_BYTES:  # it grew while we read
        raise DomainError([Problem(file, None, "", _too_big(len(data)))])
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        column = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        message = f"not UTF-8 text: byte 0x{data[exc.start]:02x} in column {column} cannot be decoded ({exc.reason})"
        raise DomainError([Problem(file, line, "", message)]) from None


def _too_big(size: int) -> str:
    return f"the file is {size:,} bytes or more (the limit is {MAX_FILE_BYTES:,} bytes, 4 MiB)"


def _kind(mode: int) -> str:
    kinds = {stat.S_ISDIR: "a directory", stat.S_ISFIFO: "a FIFO", stat.S_ISCHR: "a character device"}
    return next((name for test, name in kinds.items() if test(mode)), "a special file")


def resolve_shipped(name: str) -> Path | None:
    """A bare name such as ``pvd`` names a shipped domain in ``domains/``."""
    from domains import DIRECTORY

    if "/" in name or os.sep in name:
        return None
    candidate = DIRECTORY / f"{name}.yaml"
    try:
        return candidate if candidate.is_file() else None
    except OSError:  # a name too long for the file system
        return None
