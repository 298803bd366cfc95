"""The well-formed parts of a document that failed the schema, for phase two to check.

A schema error in one place must not hide a bad cross-reference in another, so phase two
runs on what is left when every part with a schema error is taken out: a broken item or
layout is left out whole, a broken top-level value falls back to its default, a broken
``transition`` or ``policy`` section to the default plugin. What is taken out could make
some checks report what is not wrong (a layout naming an item whose entry is broken is not
naming an unknown item), so ``Partial`` records what the file had, and a check that cannot
be sure is skipped: phase two may miss a problem behind a schema error, never invent one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from pydantic import ValidationError

from dialog.domain.schema import Domain

WHOLE = object()
"""A problem with a section as a whole (not a mapping, missing), rather than with one entry of it."""

# sections whose entries are dropped one by one; any other section with a problem is dropped whole
BY_ENTRY = {"items", "layouts", "modalities", "feedback", "actions"}

STAND_IN = {"id": "stand-in", "words": ["stand-in"]}
"""The item a document with no well-formed item is validated with, and which is then removed."""


@dataclass(frozen=True)
class Partial:
    """The domain as far as it is well-formed, and what the file had where it is not."""

    domain: Domain
    """The well-formed parts (a broken item or layout left out, a broken value at its default)."""
    rows: tuple[int, ...]
    """``domain.items[k]`` is entry ``rows[k]`` of the file's ``items``."""
    ids: tuple[tuple[int, str], ...]
    """``(row, id)`` for every entry of ``items`` whose ``id`` is a string, broken entries too."""
    ids_complete: bool
    """``items`` is a list whose every entry has a string ``id``: a layout's item can be called unknown."""
    layout_names: tuple[str, ...]
    """The name of every layout in the file, broken ones too."""
    spatial: bool
    """The file has layouts (broken ones too): a spatial plugin cannot be told it has none."""
    response_words: bool
    """``response_words`` is well-formed, so it can be checked against the items' words."""

    @classmethod
    def whole(cls, domain: Domain) -> Partial:
        """A domain that passed the schema: everything can be checked."""
        return cls(
            domain,
            rows=tuple(range(len(domain.items))),
            ids=tuple(enumerate(domain.item_ids)),
            ids_complete=True,
            layout_names=tuple(domain.layouts),
            spatial=domain.spatial,
            response_words=True,
        )


def salvage(data: dict[Any, Any], error: ValidationError) -> Partial | None:
    """The well-formed parts of ``data`` given the schema's ``error``; None if nothing can be checked."""
    broken: dict[Any, set[Any]] = {}
    for detail in error.errors():
        loc = detail["loc"]
        if loc:
            broken.setdefault(loc[0], set()).add(loc[1] if len(loc) > 1 and loc[0] in BY_ENTRY else WHOLE)
    kept: dict[Any, Any] = {}
    for key, value in data.items():
        parts = broken.get(key, set())
        if WHOLE in parts:
            continue
        if isinstance(value, list):
            value = [entry for row, entry in enumerate(value) if row not in parts]
        elif isinstance(value, dict):
            value = {name: entry for name, entry in value.items() if name not in parts}
        kept[key] = value
    raw_items = data.get("items")
    entries = raw_items if isinstance(raw_items, list) else []
    rows = tuple(row for row in range(len(entries)) if row not in broken.get("items", set()))
    if "items" in broken and WHOLE in broken["items"]:
        rows = ()
    kept.setdefault("name", "-")
    kept["items"] = kept.get("items") or [STAND_IN]
    try:
        domain = Domain.model_validate(kept)
    except ValidationError:  # parts that fail only together: phase two has nothing it can trust
        return None
    if not rows:
        domain = domain.model_copy(update={"items": []})
    ids = tuple(
        (row, entry["id"])
        for row, entry in enumerate(entries)
        if isinstance(entry, dict) and isinstance(entry.get("id"), str)
    )
    layouts = data.get("layouts")
    return Partial(
        domain,
        rows=rows,
        ids=ids,
        ids_complete=isinstance(raw_items, list) and len(ids) == len(entries),
        layout_names=tuple(str(name) for name in layouts) if isinstance(layouts, dict) else (),
        spatial=bool(layouts),
        response_words="response_words" not in broken,
    )
