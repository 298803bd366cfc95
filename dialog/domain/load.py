"""Load a domain file: YAML with line numbers, the schema, then cross-references.

Every mistake becomes a ``Problem`` naming the file, the line and the key path
(the approach of Dagster's ``pydantic_yaml``): the YAML node tree gives a line for
every key path, and each pydantic error's ``loc`` is looked up in it.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from dialog.domain.errors import DomainError, Problem
from dialog.domain.schema import Domain

LineMap = dict[tuple[Any, ...], int]

_BOOL = "tag:yaml.org,2002:bool"


class DomainLoader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 booleans: only true/false.

    Domain files are mostly word lists, and YAML 1.1 reads ``yes``, ``no``, ``on``
    and ``off`` as booleans: ``positive: [yes, yeah]`` would fail as "not a valid
    string". Boolean options still accept ``yes``/``no``, which pydantic converts.
    """


DomainLoader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag != _BOOL]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
DomainLoader.add_implicit_resolver(_BOOL, re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF"))


def _line_map(node: yaml.Node, path: tuple[Any, ...] = (), lines: LineMap | None = None) -> LineMap:
    """Map every key path in a YAML node tree to its 1-based line."""
    lines = {} if lines is None else lines
    lines.setdefault(path, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode):
        for key_node, value_node in node.value:
            key = key_node.value
            lines[path + (key,)] = key_node.start_mark.line + 1
            _line_map(value_node, path + (key,), lines)
    elif isinstance(node, yaml.SequenceNode):
        for index, child in enumerate(node.value):
            _line_map(child, path + (index,), lines)
    return lines


def line_for(lines: LineMap, loc: tuple[Any, ...]) -> int | None:
    """The line of the longest prefix of ``loc`` that the file has."""
    for end in range(len(loc), -1, -1):
        if loc[:end] in lines:
            return lines[loc[:end]]
    return None


def dotted(loc: tuple[Any, ...]) -> str:
    return ".".join(str(part) for part in loc)


def problems_from_validation(
    error: ValidationError, file: str, lines: LineMap, prefix: tuple[Any, ...] = ()
) -> list[Problem]:
    problems = []
    for detail in error.errors():
        loc = prefix + tuple(p for p in detail["loc"] if not _is_union_tag(p))
        message = detail["msg"]
        if detail["type"] == "extra_forbidden":
            message = f"unknown key {loc[-1]!r}"
        elif detail["type"] == "missing":
            message = f"missing required key {loc[-1]!r}"
        elif detail["type"] == "value_error":
            message = message.removeprefix("Value error, ")  # our validators' own words
        elif detail["type"] == "string_pattern_mismatch":
            message = (
                f"{detail['input']!r} is not an id: use letters, digits, '_' and '-', starting with a letter or digit"
            )
        elif detail["type"] in {"model_type", "dict_type", "model_attributes_type"}:
            message = "should be a mapping of keys to values, e.g. {name: sticky, stay: 0.9995}"
        problems.append(Problem(file, line_for(lines, loc), dotted(loc), message))
    return problems


def _is_union_tag(part: Any) -> bool:
    # pydantic inserts the union member's type name (e.g. 'tuple[float, float, float]') into loc
    return isinstance(part, str) and ("[" in part or part in {"function-after", "function-before"})


def _read_yaml(text: str, file: str) -> tuple[Any, LineMap]:
    try:
        node = yaml.compose(text, Loader=DomainLoader)
        data = yaml.load(text, Loader=DomainLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        reason = exc.problem or str(exc)
        if exc.context:
            # the context often starts lines above the problem: an unclosed bracket
            where = exc.context_mark
            started = f" that starts on line {where.line + 1}" if where is not None and where.line + 1 != line else ""
            reason = f"{reason} ({exc.context}{started})"
        raise DomainError([Problem(file, line, "", f"YAML syntax error: {reason}")]) from None
    except yaml.YAMLError as exc:
        raise DomainError([Problem(file, None, "", f"YAML error: {exc}")]) from None
    if node is None:
        raise DomainError([Problem(file, 1, "", "the file is empty; a domain is a mapping with 'name' and 'items'")])
    if not isinstance(data, dict):
        kind = type(data).__name__
        raise DomainError(
            [Problem(file, node.start_mark.line + 1, "", f"a domain must be a mapping of keys, not a {kind}")]
        )
    duplicates = list(_duplicate_keys(node, file))
    if duplicates:
        raise DomainError(duplicates)
    return data, _line_map(node)


def _duplicate_keys(node: yaml.Node, file: str, path: tuple[Any, ...] = ()) -> Iterator[Problem]:
    """Keys given twice in one mapping: YAML would silently keep only the last."""
    if isinstance(node, yaml.MappingNode):
        first: dict[Any, int] = {}
        for key_node, value_node in node.value:
            key, line = key_node.value, key_node.start_mark.line + 1
            if isinstance(key, str) and key in first:
                yield Problem(
                    file, line, dotted(path + (key,)), f"duplicate key {key!r} (first given on line {first[key]})"
                )
            elif isinstance(key, str):
                first[key] = line
            yield from _duplicate_keys(value_node, file, path + (key,))
    elif isinstance(node, yaml.SequenceNode):
        for index, child in enumerate(node.value):
            yield from _duplicate_keys(child, file, path + (index,))


def parse_domain(text: str, file: str = "<string>", registry: Any = None) -> Domain:
    """Validate a domain's text (schema, then cross-references) and return the model."""
    from dialog.domain.crossref import check_references

    data, lines = _read_yaml(text, file)
    try:
        domain = Domain.model_validate(data)
    except ValidationError as exc:
        raise DomainError(problems_from_validation(exc, file, lines)) from None
    problems = check_references(domain, file, lines, registry)
    if problems:
        raise DomainError(problems)
    return domain


def load_domain(path: str | Path, registry: Any = None) -> Domain:
    """Load and validate a domain file; raises ``DomainError`` with one problem per mistake."""
    path = Path(path)
    if not path.exists():
        shipped = resolve_shipped(str(path))
        if shipped is None:
            raise DomainError([Problem(str(path), None, "", "no such file (and no shipped domain of that name)")])
        path = shipped
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise DomainError([Problem(str(path), None, "", f"cannot read the file: {exc}")]) from None
    return parse_domain(text, str(path), registry)


def resolve_shipped(name: str) -> Path | None:
    """A bare name such as ``pvd`` names a shipped domain in ``domains/``."""
    from domains import DIRECTORY

    candidate = DIRECTORY / f"{name}.yaml"
    return candidate if "/" not in name and candidate.exists() else None
