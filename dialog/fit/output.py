"""The fitted domain file: the logged domain's own text with the fitted values in place.

Each value replaces the scalar that holds it (``modalities.gesture.sigma``), found in the
YAML's node tree by its position, so the file keeps its comments, order and layout; a value the
file did not set (the plugin's default was used) is added to its section, in the section's own
style (``{sigma: 0.06, p_g: 0.3}`` or one key a line). Should the file hold no section for the
plugin at all, the whole document is written out again with the
values in place, without its comments (and the header says so). A header of comments names the
logs the values came from. The result is parsed again before it is written: it must be a domain
that ``deixis validate`` accepts.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping

import yaml

from dialog.display import safe
from dialog.domain.errors import DomainError
from dialog.domain.load import parse_domain

Key = tuple[str, str, str]  # section, plugin, parameter


def number(value: float) -> str:
    """Six significant digits, always a float in YAML (``3.0``, not ``3``)."""
    text = f"{value:.6g}"
    return text if any(c in text for c in ".en") else f"{text}.0"


def _child(node: yaml.Node | None, key: str) -> yaml.Node | None:
    if not isinstance(node, yaml.MappingNode):
        return None
    for k, v in node.value:
        if isinstance(k, yaml.ScalarNode) and k.value == key:
            return v
    return None


def _edits(text: str, values: Mapping[Key, float]) -> list[tuple[int, int, str]] | None:
    """(start, end, replacement) character edits, or None when some value has no place to go."""
    root = yaml.compose(text, Loader=yaml.SafeLoader)
    edits = []
    added: dict[int, tuple[yaml.MappingNode, list[str]]] = {}  # per mapping, the entries it gains
    for (section, plugin, name), value in values.items():
        mapping = _child(_child(root, section), plugin)
        if not isinstance(mapping, yaml.MappingNode):
            return None
        scalar = _child(mapping, name)
        if isinstance(scalar, yaml.ScalarNode):
            edits.append((scalar.start_mark.index, scalar.end_mark.index, number(value)))
        elif scalar is not None:
            return None
        else:
            added.setdefault(id(mapping), (mapping, []))[1].append(f"{name}: {number(value)}")
    edits += [_added(text, mapping, entries) for mapping, entries in added.values()]
    return edits


def _added(text: str, mapping: yaml.MappingNode, entries: list[str]) -> tuple[int, int, str]:
    """The insertion of ``entries`` into ``mapping``, in its style: after its last value, or after
    the brace of an empty ``{}``; in a block mapping whose last value is not a one-line scalar (a
    nested block ends where the next key starts), before its first key."""
    if not mapping.value:  # an empty mapping is a flow one, ``{}``
        at = mapping.start_mark.index + 1
        return at, at, ", ".join(entries)
    last = mapping.value[-1][1]
    if mapping.flow_style:
        at = last.end_mark.index
        return at, at, "".join(f", {entry}" for entry in entries)
    first = mapping.value[0][0]
    indent = " " * first.start_mark.column
    if (
        isinstance(last, yaml.ScalarNode)
        and last.style in (None, "'", '"')
        and last.start_mark.line == last.end_mark.line
    ):
        end = text.find("\n", last.end_mark.index)
        end = len(text) if end < 0 else end
        return end, end, "".join(f"\n{indent}{entry}" for entry in entries)
    at = first.start_mark.index
    return at, at, "".join(f"{entry}\n{indent}" for entry in entries)


_NOT_PRINTABLE = yaml.reader.Reader.NON_PRINTABLE  # what a YAML stream may not hold, even in a comment


class MovedPaths(DomainError):
    """The fitted domain is valid where the original was, not where it is written: a relative path."""


def comment(line: str) -> str:
    """``line`` as one YAML comment line: line breaks and every character YAML may not hold (an
    escape, a C1 control) made visible as ``\\n``, ``\\x1b``, so no text can add a key or break the file."""
    return "# " + _NOT_PRINTABLE.sub(lambda m: f"\\u{ord(m.group()):04x}", safe(line)) + "\n"


def check_at(text: str, file: str, origin: str) -> None:
    """``DomainError`` unless ``text`` is a valid domain read as ``file``; ``MovedPaths`` when it is
    one read as ``origin`` (the original's file): a path relative to the domain's folder. Each is read
    in its file's folder, whether or not the file is there yet (``file`` is checked before it is written)."""
    try:
        parse_domain(text, file, folder=_folder(file))
    except DomainError as exc:
        try:
            parse_domain(text, origin, folder=_folder(origin))
        except DomainError:
            raise exc from None
        raise MovedPaths(exc.problems) from None


def _folder(file: str) -> str:
    return os.path.dirname(os.path.abspath(file))


def in_place(text: str, values: Mapping[Key, float]) -> tuple[str, bool]:
    """The YAML ``text`` with ``values`` in place, and whether it had to be written out again."""
    edits = _edits(text, values)
    if edits is None:
        data = yaml.safe_load(text)
        for (section, plugin, name), value in values.items():
            data.setdefault(section, {}).setdefault(plugin, {})[name] = float(number(value))
        return yaml.safe_dump(data, sort_keys=False, allow_unicode=True), True
    body = text
    for start, end, replacement in sorted(edits, reverse=True):
        body = body[:start] + replacement + body[end:]
    return body, False


def fitted_text(
    text: str, values: Mapping[Key, float], header: Iterable[str], file: str, origin: str | None = None
) -> str:
    """``text`` with ``values`` in place and ``header`` as comments above it, validated as ``file``
    (``check_at``; ``origin``: the file the text was read from, by default ``file``)."""
    body, rewritten = in_place(text, values)
    notes = [*header, *(["(written out again: the original's comments are not kept)"] if rewritten else [])]
    result = "".join(comment(line) for line in notes) + body
    check_at(result, file, origin or file)
    return result
