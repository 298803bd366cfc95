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

from collections.abc import Iterable, Mapping

import yaml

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
    for (section, plugin, name), value in values.items():
        mapping = _child(_child(root, section), plugin)
        if not isinstance(mapping, yaml.MappingNode):
            return None
        scalar = _child(mapping, name)
        if isinstance(scalar, yaml.ScalarNode):
            edits.append((scalar.start_mark.index, scalar.end_mark.index, number(value)))
        elif scalar is not None:
            return None
        elif mapping.flow_style:
            close = mapping.end_mark.index - 1  # the closing brace
            separator = ", " if mapping.value else ""
            edits.append((close, close, f"{separator}{name}: {number(value)}"))
        elif mapping.value:
            indent = " " * mapping.value[0][0].start_mark.column
            end = text.find("\n", mapping.value[-1][1].end_mark.index)
            end = len(text) if end < 0 else end
            edits.append((end, end, f"\n{indent}{name}: {number(value)}"))
        else:
            return None
    return edits


def fitted_text(text: str, values: Mapping[Key, float], header: Iterable[str], file: str) -> str:
    """``text`` with ``values`` in place and ``header`` as comments above it (validated)."""
    edits = _edits(text, values)
    notes = list(header)
    if edits is None:
        data = yaml.safe_load(text)
        for (section, plugin, name), value in values.items():
            data.setdefault(section, {}).setdefault(plugin, {})[name] = float(number(value))
        body = yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
        notes.append("(written out again: the original's comments are not kept)")
    else:
        body = text
        for start, end, replacement in sorted(edits, reverse=True):
            body = body[:start] + replacement + body[end:]
    result = "".join(f"# {line}\n" for line in notes) + body
    parse_domain(result, file)  # a DomainError: a path relative to the domain's folder does not resolve at ``file``
    return result
