"""Read a domain's YAML text into data and a line index, within the limits of ``dialog.domain.limits``.

The text is parsed once into a node tree, as PyYAML's composer builds it; the tree is bounded
while it is built (nesting depth, number of values) and measured before anything walks it
(aliases expanded: a "billion laughs" of 342 bytes expands to 9^9 values, and an alias inside
its own anchor to infinitely many), and only then turned into Python data. Scalars that do not
convert (``!!float abc``, a 5,000-digit integer) are reported with their line.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from typing import Any

import yaml
from yaml.constructor import ConstructorError, SafeConstructor

from dialog.domain.errors import DomainError, Problem
from dialog.domain.limits import MAX_DEPTH, MAX_EXPANDED_CHARS, MAX_FILE_BYTES, MAX_NUMBER_CHARS, MAX_VALUES

_BOOL = "tag:yaml.org,2002:bool"
_INT = "tag:yaml.org,2002:int"
_FLOAT = "tag:yaml.org,2002:float"


class LimitExceeded(yaml.MarkedYAMLError):
    """A document beyond one of the limits; ``problem`` says which, ``problem_mark`` where."""

    def __init__(self, problem: str, mark: yaml.Mark | None):
        super().__init__(problem=problem, problem_mark=mark)


try:  # libyaml's scanner and parser: about seven times faster than PyYAML's own
    from yaml._yaml import CParser as _Events

    LIBYAML = True
except ImportError:  # pragma: no cover - PyYAML built without libyaml

    class _Events(yaml.reader.Reader, yaml.scanner.Scanner, yaml.parser.Parser):  # type: ignore[no-redef]
        def __init__(self, stream: str):
            yaml.reader.Reader.__init__(self, stream)
            yaml.scanner.Scanner.__init__(self)
            yaml.parser.Parser.__init__(self)

    LIBYAML = False

# the characters YAML allows (PyYAML's Reader.NON_PRINTABLE, YAML 1.1 5.1); libyaml allows the same
_NOT_YAML = re.compile("[^\x09\x0a\x0d\x20-\x7e\x85\xa0-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


class DomainLoader(yaml.composer.Composer, SafeConstructor, yaml.resolver.Resolver, _Events):
    """A safe loader with YAML 1.2 booleans, numbers of bounded length, and a bounded tree.

    The events come from libyaml when PyYAML has it; the tree is built here, by PyYAML's own
    composer, so that its depth and size are bounded while it is built (libyaml's composer
    recurses in C, beyond Python's recursion limit).

    Domain files are mostly word lists, and YAML 1.1 reads ``yes``, ``no``, ``on`` and ``off``
    as booleans: ``positive: [yes, yeah]`` would fail as "not a valid string". Boolean options
    still accept ``yes``/``no``, which pydantic converts.
    """

    def __init__(self, stream: str):
        _Events.__init__(self, stream)
        yaml.composer.Composer.__init__(self)
        SafeConstructor.__init__(self)
        yaml.resolver.Resolver.__init__(self)
        self._depth = 0
        self._values = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):  # no new node: measure() counts what it expands to
            return super().compose_node(parent, index)
        self._values += 1
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise LimitExceeded(
                    f"nested more than {MAX_DEPTH} levels deep (the limit is {MAX_DEPTH})", self.peek_event().start_mark
                )
            if self._values > MAX_VALUES:
                raise LimitExceeded(
                    f"more than {MAX_VALUES:,} values (the limit is {MAX_VALUES:,})", self.peek_event().start_mark
                )
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_object(self, node: yaml.Node, deep: bool = False) -> Any:
        try:
            return super().construct_object(node, deep)
        except (ValueError, TypeError, OverflowError) as exc:  # a scalar its tag's constructor cannot convert
            raise ConstructorError(
                None, None, f"{_shown(node)} is not a valid {_tag_name(node.tag)} ({exc})", node.start_mark
            ) from None


DomainLoader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag != _BOOL]
    for first, resolvers in yaml.resolver.Resolver.yaml_implicit_resolvers.items()
}
DomainLoader.add_implicit_resolver(_BOOL, re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF"))


def _number(construct: Callable[[SafeConstructor, yaml.ScalarNode], Any]) -> Callable[..., Any]:
    def bounded(loader: SafeConstructor, node: yaml.ScalarNode) -> Any:
        if len(node.value) > MAX_NUMBER_CHARS:
            raise LimitExceeded(
                f"a number written with {len(node.value):,} characters (the limit is {MAX_NUMBER_CHARS})",
                node.start_mark,
            )
        return construct(loader, node)

    return bounded


DomainLoader.add_constructor(_INT, _number(SafeConstructor.construct_yaml_int))
DomainLoader.add_constructor(_FLOAT, _number(SafeConstructor.construct_yaml_float))


def _shown(node: yaml.Node) -> str:
    if not isinstance(node, yaml.ScalarNode):
        return f"this {type(node).__name__.removesuffix('Node').lower()}"
    value = node.value if len(node.value) <= 40 else node.value[:40] + "…"
    return repr(value)


def _tag_name(tag: str) -> str:
    return tag.removeprefix("tag:yaml.org,2002:")


class Lines:
    """The line of every key path, looked up in the node tree when a problem needs one.

    Looked up after construction, which has merged ``<<`` keys into their mappings, so the
    last of a mapping's keys with one name wins, as it does in the data.
    """

    def __init__(self, root: yaml.Node):
        self.root = root
        self._keys: dict[int, dict[str, tuple[yaml.Node, yaml.Node]]] = {}

    def line(self, loc: tuple[Any, ...]) -> int:
        """The line of the longest prefix of ``loc`` that the file has."""
        node = self.root
        line = node.start_mark.line + 1
        for part in loc:
            if isinstance(node, yaml.MappingNode):
                found = self._mapping(node).get(str(part))
                if found is None:
                    break
                key, node = found
                line = key.start_mark.line + 1
            elif isinstance(node, yaml.SequenceNode) and isinstance(part, int) and 0 <= part < len(node.value):
                node = node.value[part]
                line = node.start_mark.line + 1
            else:
                break
        return line

    def _mapping(self, node: yaml.MappingNode) -> dict[str, tuple[yaml.Node, yaml.Node]]:
        keys = self._keys.get(id(node))
        if keys is None:
            keys = {str(k.value): (k, v) for k, v in node.value if isinstance(k, yaml.ScalarNode)}
            self._keys[id(node)] = keys
        return keys


def read_document(text: str, file: str) -> tuple[dict[Any, Any], Lines, list[Problem]]:
    """The document's data (a mapping), its line index and the problems that do not stop reading.

    Raises ``DomainError`` when the text cannot be read as a domain at all: beyond a limit,
    not YAML, empty, or not a mapping. Keys given twice are returned as problems (YAML would
    silently keep the last); the data holds the last.
    """
    if len(text) > MAX_FILE_BYTES:
        raise DomainError(
            [Problem(file, None, "", f"the text is {len(text):,} characters long (the limit is {MAX_FILE_BYTES:,})")]
        )
    bad = _NOT_YAML.search(text)
    if bad is not None:
        line = text.count("\n", 0, bad.start()) + 1
        column = bad.start() - (text.rfind("\n", 0, bad.start()) + 1) + 1
        message = f"the character U+{ord(bad.group()):04X} (column {column}) is not allowed in YAML text"
        raise DomainError([Problem(file, line, "", message)])
    loader = DomainLoader(text)
    node = None
    try:
        node = loader.get_single_node()
        if node is None:
            raise DomainError(
                [Problem(file, 1, "", "the file is empty; a domain is a mapping with 'name' and 'items'")]
            )
        _measure(node)
        duplicates = list(_duplicate_keys(node, file))
        data = loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise DomainError([_yaml_problem(exc, file, node)]) from None
    finally:
        loader.dispose()
    if not isinstance(data, dict):
        kind = type(data).__name__
        raise DomainError(
            [Problem(file, node.start_mark.line + 1, "", f"a domain must be a mapping of keys, not a {kind}")]
        )
    return data, Lines(node), duplicates


def _yaml_problem(exc: yaml.YAMLError, file: str, root: yaml.Node | None) -> Problem:
    """One line for a YAML error; once the tree is built (``root``), with the key path of the value."""
    if not isinstance(exc, yaml.MarkedYAMLError):
        return Problem(file, None, "", f"YAML error: {' '.join(str(exc).split())}")
    mark = exc.problem_mark or exc.context_mark
    line = mark.line + 1 if mark is not None else None
    reason = exc.problem or " ".join(str(exc).split())
    path = dotted(_path_at(root, mark)) if root is not None and mark is not None else ""
    if isinstance(exc, LimitExceeded):
        return Problem(file, line, path, reason)
    if isinstance(exc, ConstructorError):
        return Problem(file, line, path, f"YAML value error: {reason}")
    if exc.context:
        # the context often starts lines above the problem: an unclosed bracket
        where = exc.context_mark
        started = f" that starts on line {where.line + 1}" if where is not None and where.line + 1 != line else ""
        reason = f"{reason} ({exc.context}{started})"
    return Problem(file, line, "", f"YAML syntax error: {reason}")


def _measure(root: yaml.Node) -> None:
    """Refuse a tree that, aliases expanded, is infinite, too deep or too large.

    Aliases make the tree a graph whose nodes are shared; each node's expanded size is counted
    once (memoised), so measuring costs time in proportion to the text, not to the expansion.
    """
    sizes: dict[int, tuple[int, int, int]] = {}  # id(node) -> values, scalar characters, height
    inside: set[int] = set()

    def measure(node: yaml.Node, depth: int) -> tuple[int, int, int]:
        key = id(node)
        if key in inside:
            raise LimitExceeded(
                "a recursive alias: an alias inside its own anchor makes a value that contains itself", node.start_mark
            )
        if key not in sizes:
            if depth >= MAX_DEPTH:
                raise LimitExceeded(
                    f"aliases nest values more than {MAX_DEPTH} levels deep (the limit is {MAX_DEPTH})", node.start_mark
                )
            inside.add(key)
            values, chars, height = 1, len(node.value) if isinstance(node, yaml.ScalarNode) else 0, 0
            for child in _children(node):
                child_values, child_chars, child_height = measure(child, depth + 1)
                values, chars, height = values + child_values, chars + child_chars, max(height, child_height)
            inside.discard(key)
            sizes[key] = values, chars, height + 1
        if depth + sizes[key][2] > MAX_DEPTH:
            raise LimitExceeded(
                f"aliases nest values more than {MAX_DEPTH} levels deep (the limit is {MAX_DEPTH})", node.start_mark
            )
        return sizes[key]

    measure(root, 0)
    # name the top-level entry whose expansion goes over a limit
    values, chars = 1, 0
    for entry in root.value if isinstance(root, yaml.MappingNode) else [(root,)]:
        values += sum(sizes[id(node)][0] for node in entry)
        chars += sum(sizes[id(node)][1] for node in entry)
        if values > MAX_VALUES:
            raise LimitExceeded(
                f"aliases expand the document to {values:,} values or more (the limit is {MAX_VALUES:,})",
                entry[0].start_mark,
            )
        if chars > MAX_EXPANDED_CHARS:
            raise LimitExceeded(
                f"aliases expand the document to {chars:,} characters or more (the limit is {MAX_EXPANDED_CHARS:,})",
                entry[0].start_mark,
            )


def _path_at(root: yaml.Node, mark: yaml.Mark) -> tuple[Any, ...]:
    """The shortest key path of a value (or key) that starts at ``mark``; () if none does.

    Shortest: a block mapping starts where its first key does, and an anchor where its aliases point.
    """
    found: tuple[Any, ...] | None = None
    seen: set[int] = set()
    stack: list[tuple[yaml.Node, tuple[Any, ...]]] = [(root, ())]
    while stack:
        node, path = stack.pop()
        at = (node.start_mark.line, node.start_mark.column) == (mark.line, mark.column)
        if at and (found is None or len(path) < len(found)):
            found = path
        if id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, yaml.MappingNode):
            for key, value in node.value:
                # a key that is a list or a mapping has no path of its own: its mapping's
                here = path + (key.value,) if isinstance(key, yaml.ScalarNode) else path
                stack += [(key, here), (value, here)]
        elif isinstance(node, yaml.SequenceNode):
            stack.extend((child, path + (index,)) for index, child in enumerate(node.value))
    return found or ()


def _children(node: yaml.Node) -> Iterator[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        for key, value in node.value:
            yield key
            yield value
    elif isinstance(node, yaml.SequenceNode):
        yield from node.value


def _duplicate_keys(root: yaml.Node, file: str) -> Iterator[Problem]:
    """Keys given twice in one mapping, each mapping checked once however many aliases share it."""
    seen: set[int] = set()
    stack: list[tuple[yaml.Node, tuple[Any, ...]]] = [(root, ())]
    while stack:
        node, path = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, yaml.MappingNode):
            first: dict[str, int] = {}
            for key_node, value_node in node.value:
                key, line = key_node.value, key_node.start_mark.line + 1
                if isinstance(key, str) and key in first and key_node.tag != "tag:yaml.org,2002:merge":
                    yield Problem(
                        file, line, dotted(path + (key,)), f"duplicate key {key!r} (first given on line {first[key]})"
                    )
                elif isinstance(key, str):
                    first[key] = line
                stack.append((value_node, path + (key,)))
        elif isinstance(node, yaml.SequenceNode):
            stack.extend((child, path + (index,)) for index, child in enumerate(node.value))


def dotted(loc: tuple[Any, ...]) -> str:
    return ".".join(str(part) for part in loc)
