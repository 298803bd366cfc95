"""Phase two of validation: cross-references and the checks plugins contribute.

Runs on the well-formed parts of a domain (``dialog.domain.salvage.Partial``: the whole
domain when it passed the schema). Every plugin named in the file must be registered; each
plugin validates its own section against its ``Config`` model; a plugin may add checks of
its own with ``check_domain(domain, config)``, which yields ``(key_path_tuple, message)``
pairs. Whatever a plugin's ``Config`` accepts must also be a finite number wherever it is
a number: a quoted ``"nan"`` passes a plain pydantic ``float``.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

from pydantic import BaseModel, ValidationError

from dialog.domain.errors import Problem
from dialog.domain.load import non_finite, problems_from_validation
from dialog.domain.salvage import Partial
from dialog.domain.schema import ID_PATTERN
from dialog.domain.suggest import did_you_mean, listing
from dialog.domain.yamltree import Lines, dotted

Report = Callable[[tuple[Any, ...], str], None]


def check_references(part: Partial, file: str, lines: Lines, registry: Any = None) -> list[Problem]:
    from dialog.registry import default_registry

    registry = registry or default_registry()
    domain = part.domain
    problems: list[Problem] = []

    def report(loc: tuple[Any, ...], message: str) -> None:
        problems.append(Problem(file, lines.line(loc), dotted(loc), message))

    _check_items(part, report)
    _check_answers(part, report)
    _check_layouts(part, report)
    spatial_needed = "needs item positions, but the domain has no layouts (add a layout or remove it)"
    for section, kind in (("modalities", "modality"), ("feedback", "feedback")):
        for name, options in getattr(domain, section).items():
            loc = (section, name)
            if not registry.has(kind, name):
                report(loc, _unknown_plugin(kind, name, registry))
                continue
            plugin = registry.get(kind, name)
            if getattr(plugin, "spatial", False) and not part.spatial and _enabled(plugin, options):
                report(loc, f"{kind} {name!r} {spatial_needed}")
            problems.extend(_plugin_checks(plugin, options, loc, part, file, lines))
    for section, kind in (("transition", "transition"), ("policy", "solver")):
        value = getattr(domain, section)
        if not registry.has(kind, value.name):
            report((section, "name"), _unknown_plugin(kind, value.name, registry))
            continue
        problems.extend(_plugin_checks(registry.get(kind, value.name), value.options, (section,), part, file, lines))
    problems.extend(_simulation_checks(domain.simulation, file, lines))
    return problems


def _unknown_plugin(kind: str, name: str, registry: Any) -> str:
    known = registry.names(kind)
    return f"unknown {kind} plugin {name!r}{did_you_mean(name, known)} (known: {', '.join(known) or 'none'})"


def _enabled(plugin: Any, options: dict) -> bool:
    """Whether a section is switched on, as its plugin reads ``enabled`` (``no`` is false)."""
    config_model = getattr(plugin, "Config", None)
    if config_model is None:
        return bool(options.get("enabled", True))
    try:
        return bool(getattr(config_model.model_validate(options), "enabled", True))
    except ValidationError:
        return True  # the section's own problems are reported by its Config


def _plugin_checks(plugin: Any, options: dict, loc: tuple, part: Partial, file: str, lines: Lines) -> list[Problem]:
    config, found = _validated(plugin.Config, options, loc, file, lines)
    if config is None or not part.domain.items:  # a check on no items could only mislead
        return found
    try:
        for sub, message in plugin.check_domain(part.domain, config):
            found.append(Problem(file, lines.line(loc + tuple(sub)), dotted(loc + tuple(sub)), message))
    except Exception as exc:  # a plugin's own check must not crash validation
        found.append(Problem(file, lines.line(loc), dotted(loc), f"the plugin's check raised {exc!r}"))
    return found


def _validated(
    model: type[BaseModel], options: Any, loc: tuple, file: str, lines: Lines
) -> tuple[BaseModel | None, list[Problem]]:
    """``options`` validated by ``model``, or the problems; a number that is not finite is one.

    A YAML ``.nan`` in the options is reported already (``check_text``); a quoted ``"nan"`` that
    the model read as a float is reported here.
    """
    try:
        config = model.model_validate(options)
    except ValidationError as exc:
        return None, problems_from_validation(exc, file, lines, loc, model=model)
    bad = [sub for sub, _ in non_finite(config.model_dump())]
    found = [
        Problem(file, lines.line(loc + sub), dotted(loc + sub), f"should be a finite number, not {_at(options, sub)!r}")
        for sub in bad
        if not isinstance(_at(options, sub), float)
    ]
    return (None if bad else config), found


def _at(value: Any, loc: tuple[Any, ...]) -> Any:
    """The value at key path ``loc`` in the file's data, or None where the file has none."""
    for part in loc:
        if isinstance(value, dict):
            value = value.get(part)
        elif isinstance(value, list | tuple) and isinstance(part, int) and 0 <= part < len(value):
            value = value[part]
        else:
            return None
    return value


def _simulation_checks(section: dict, file: str, lines: Lines) -> list[Problem]:
    try:
        from dialog.sim.config import SimulationConfig
    except ImportError:
        return []
    return _validated(SimulationConfig, section, ("simulation",), file, lines)[1]


def _check_items(part: Partial, report: Report) -> None:
    first: dict[str, int] = {}
    for row, item_id in part.ids:
        if item_id in first:
            report(("items", row, "id"), f"duplicate item id {item_id!r} (also items.{first[item_id]})")
        first.setdefault(item_id, row)
    if not part.response_words:
        return
    response = part.domain.response_words.all
    for row, item in zip(part.rows, part.domain.items, strict=True):
        for word in item.words:
            if word in response:
                report(("items", row, "words"), f"{word!r} is a response word (response_words); it cannot name an item")


def _check_answers(part: Partial, report: Report) -> None:
    """A word may be a positive or a negative answer, not both (it would be read as yes)."""
    if not part.response_words:
        return
    answers = part.domain.response_words
    positive = {word: k for k, word in enumerate(answers.positive)}
    for k, word in enumerate(answers.negative):
        if word in positive:
            report(
                ("response_words", "negative", k),
                f"{word!r} is a positive response word too (response_words.positive.{positive[word]}): "
                "an answer cannot mean both yes and no",
            )


def _check_layouts(part: Partial, report: Report) -> None:
    domain = part.domain
    default = domain.default_layout
    if default is not None and default not in part.layout_names:
        names = part.layout_names
        report(
            ("default_layout",),
            f"unknown layout {default!r}{did_you_mean(default, names)} (the layouts are: {listing(names)})",
        )
    known = {item_id for _, item_id in part.ids}
    ids = [item_id for _, item_id in part.ids if re.match(ID_PATTERN, item_id)]
    for name, layout in domain.layouts.items():
        if part.ids_complete:
            for item_id in layout.items:
                if item_id not in known:
                    report(
                        ("layouts", name, "items", item_id),
                        f"unknown item {item_id!r}{did_you_mean(item_id, ids)} (the items are: {listing(ids)})",
                    )
        missing = [item_id for item_id in domain.item_ids if item_id not in layout.items]
        if missing:
            report(("layouts", name, "items"), f"no position for item(s) {listing(missing)}")
