"""Phase two of validation: cross-references and the checks plugins contribute.

Runs on a domain that passed the schema. Every plugin named in the file must be
registered; each plugin validates its own section against its ``Config`` model; a
plugin may add checks of its own with ``check_domain(domain, config)``, which yields
``(key_path_tuple, message)`` pairs.
"""

from __future__ import annotations

from typing import Any

from pydantic import ValidationError

from dialog.domain.errors import Problem
from dialog.domain.load import LineMap, dotted, line_for, problems_from_validation
from dialog.domain.schema import Domain


def check_references(domain: Domain, file: str, lines: LineMap, registry: Any = None) -> list[Problem]:
    from dialog.registry import default_registry

    registry = registry or default_registry()
    problems: list[Problem] = []

    def report(loc: tuple[Any, ...], message: str) -> None:
        problems.append(Problem(file, line_for(lines, loc), dotted(loc), message))

    _check_items(domain, report)
    _check_layouts(domain, report)
    spatial_needed = "needs item positions, but the domain has no layouts (add a layout or remove it)"
    for section, kind in (("modalities", "modality"), ("feedback", "feedback")):
        for name, options in getattr(domain, section).items():
            loc = (section, name)
            if not registry.has(kind, name):
                report(loc, f"unknown {kind} plugin {name!r} (known: {', '.join(registry.names(kind)) or 'none'})")
                continue
            plugin = registry.get(kind, name)
            if getattr(plugin, "spatial", False) and not domain.spatial and _enabled(plugin, options):
                report(loc, f"{kind} {name!r} {spatial_needed}")
            problems.extend(_plugin_checks(plugin, options, loc, domain, file, lines))
    for section, kind in (("transition", "transition"), ("policy", "solver")):
        value = getattr(domain, section)
        if not registry.has(kind, value.name):
            report(
                (section, "name"),
                f"unknown {kind} plugin {value.name!r} (known: {', '.join(registry.names(kind)) or 'none'})",
            )
            continue
        problems.extend(_plugin_checks(registry.get(kind, value.name), value.options, (section,), domain, file, lines))
    problems.extend(_simulation_checks(domain, file, lines))
    return problems


def _enabled(plugin: Any, options: dict) -> bool:
    """Whether a section is switched on, as its plugin reads ``enabled`` (``no`` is false)."""
    try:
        return bool(getattr(plugin.Config.model_validate(options), "enabled", True))
    except ValidationError:
        return True  # the section's own problems are reported by its Config


def _plugin_checks(plugin: Any, options: dict, loc: tuple, domain: Domain, file: str, lines: LineMap) -> list[Problem]:
    config_model = getattr(plugin, "Config", None)
    if config_model is None:
        return []
    try:
        config = config_model.model_validate(options)
    except ValidationError as exc:
        return problems_from_validation(exc, file, lines, loc)
    check = getattr(plugin, "check_domain", None)
    if check is None:
        return []
    found = []
    try:
        for sub, message in check(domain, config):
            found.append(Problem(file, line_for(lines, loc + tuple(sub)), dotted(loc + tuple(sub)), message))
    except Exception as exc:  # a plugin's own check must not crash validation
        found.append(Problem(file, line_for(lines, loc), dotted(loc), f"the plugin's check raised {exc!r}"))
    return found


def _simulation_checks(domain: Domain, file: str, lines: LineMap) -> list[Problem]:
    try:
        from dialog.sim.config import SimulationConfig
    except ImportError:
        return []
    try:
        SimulationConfig.model_validate(domain.simulation)
    except ValidationError as exc:
        return problems_from_validation(exc, file, lines, ("simulation",))
    return []


def _check_items(domain: Domain, report) -> None:
    first: dict[str, int] = {}
    response = set(domain.response_words.positive) | set(domain.response_words.negative)
    for index, item in enumerate(domain.items):
        if item.id in first:
            report(("items", index, "id"), f"duplicate item id {item.id!r} (also items.{first[item.id]})")
        first.setdefault(item.id, index)
        for word in item.words:
            if word in response:
                report(
                    ("items", index, "words"), f"{word!r} is a response word (response_words); it cannot name an item"
                )


def _check_layouts(domain: Domain, report) -> None:
    known = set(domain.item_ids)
    if domain.default_layout is not None and domain.default_layout not in domain.layouts:
        report(
            ("default_layout",),
            f"unknown layout {domain.default_layout!r} (the layouts are: {', '.join(domain.layouts) or 'none'})",
        )
    for name, layout in domain.layouts.items():
        for item_id in layout.items:
            if item_id not in known:
                report(
                    ("layouts", name, "items", item_id),
                    f"unknown item {item_id!r} (the items are: {', '.join(domain.item_ids)})",
                )
        missing = [i for i in domain.item_ids if i not in layout.items]
        if missing:
            report(("layouts", name, "items"), f"no position for item(s) {', '.join(missing)}")
