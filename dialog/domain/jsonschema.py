"""The JSON schema of a domain file, for editors and for tools outside Deixis.

``Domain.model_json_schema()`` leaves the plugin-owned sections open, since each
plugin validates its own section in phase two. Here every built-in plugin's
``Config`` schema is filled in under its name: ``modalities`` and ``feedback`` get a
property per plugin, ``transition`` and ``policy`` one alternative per plugin, told
apart by ``name``; ``simulation`` is the simulator's ``SimulationConfig``. Other names stay allowed with any options, so a domain that uses
a third-party plugin still passes. Only the built-in plugins are used (no entry
points), so the shipped ``domains/domain.schema.json`` does not depend on what is
installed; ``deixis schema -o domains/domain.schema.json`` regenerates it.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel
from pydantic.json_schema import models_json_schema

from dialog.domain.schema import Domain
from dialog.registry import Registry, build_registry

DRAFT = "https://json-schema.org/draft/2020-12/schema"
REF = "#/$defs/"

# section -> plugin kind; keyed sections map plugin names to options, named ones
# hold a plugin's ``name`` beside its options
KEYED_SECTIONS = {"modalities": "modality", "feedback": "feedback"}
NAMED_SECTIONS = {"transition": "transition", "policy": "solver"}


def domain_schema(registry: Registry | None = None) -> dict[str, Any]:
    """The domain file's JSON schema with the built-in plugins' options filled in."""
    registry = registry or build_registry(entry_points=False)
    kinds = {**KEYED_SECTIONS, **NAMED_SECTIONS}
    plugins = {section: registry.of_kind(kind) for section, kind in kinds.items()}
    configs: list[type[BaseModel]] = []
    for components in plugins.values():
        for component in components:
            config = getattr(component.obj, "Config", None)
            if config is not None and config not in configs:
                configs.append(config)
    from dialog.sim.config import SimulationConfig

    models: list[type[BaseModel]] = [Domain, SimulationConfig, *configs]
    refs, definitions = models_json_schema([(model, "validation") for model in models], ref_template=REF + "{model}")
    defs = definitions["$defs"]
    config_ref = {model: refs[(model, "validation")]["$ref"] for model in configs}
    root = defs.pop(refs[(Domain, "validation")]["$ref"].removeprefix(REF))
    properties = root["properties"]
    for section, kind in KEYED_SECTIONS.items():
        properties[section] = _keyed_section(properties[section], kind, plugins[section], config_ref)
    for section, kind in NAMED_SECTIONS.items():
        section_def = defs[properties[section]["$ref"].removeprefix(REF)]
        properties[section] = _named_section(section_def, kind, plugins[section], config_ref, defs)
    simulation = refs[(SimulationConfig, "validation")]
    properties["simulation"] = {**simulation, "description": properties["simulation"].get("description", "")}
    schema = {"$schema": DRAFT, **root, "$defs": defs}
    used = _refs(schema)
    schema["$defs"] = {name: value for name, value in defs.items() if name in used}
    return schema


def _describe(component: Any) -> str:
    text = str(getattr(component.obj, "description", "") or component.name)
    if getattr(component.obj, "spatial", False):
        text += " Needs item positions: a domain without layouts cannot enable it."
    return text


def _keyed_section(section: dict, kind: str, components: list, config_ref: dict) -> dict:
    entries = {}
    for component in components:
        config = getattr(component.obj, "Config", None)
        entry = {"$ref": config_ref[config]} if config is not None else {"type": "object"}
        entries[component.name] = {**entry, "description": _describe(component)}
    open_entry = {"type": "object", "description": f"The options of a third-party {kind} plugin."}
    return {**section, "properties": entries, "additionalProperties": open_entry}


def _named_section(section: dict, kind: str, components: list, config_ref: dict, defs: dict) -> dict:
    name_field = section["properties"]["name"]
    default = name_field["default"]
    choices = []
    for component in components:
        config = getattr(component.obj, "Config", None)
        if config is None:
            options: dict = {"properties": {}, "additionalProperties": True}
        else:
            options = defs[config_ref[config].removeprefix(REF)]
        choice = {
            "type": "object",
            "title": component.name,
            "description": _describe(component),
            "properties": {"name": {"const": component.name}, **options.get("properties", {})},
            "additionalProperties": options.get("additionalProperties", True),
        }
        required = ([] if component.name == default else ["name"]) + options.get("required", [])
        if required:
            choice["required"] = required
        choices.append(choice)
    builtin = [component.name for component in components]
    choices.append(
        {
            "type": "object",
            "title": f"third-party {kind}",
            "description": f"A third-party {kind} plugin with its options.",
            "properties": {"name": {"type": "string", "not": {"enum": builtin}}},
            "required": ["name"],
        }
    )
    return {
        "description": f"{name_field['description']} Its options sit beside `name` (default {default!r}).",
        "default": {"name": default},
        "anyOf": choices,
    }


def _refs(node: Any) -> set[str]:
    """The names of every ``$defs`` entry that ``node`` refers to, followed through the entries."""
    found: set[str] = set()
    stack = [node]
    defs = node.get("$defs", {}) if isinstance(node, dict) else {}
    while stack:
        item = stack.pop()
        if isinstance(item, dict):
            ref = item.get("$ref")
            if isinstance(ref, str) and ref.startswith(REF):
                name = ref.removeprefix(REF)
                if name not in found:
                    found.add(name)
                    stack.append(defs.get(name))
            stack.extend(value for key, value in item.items() if key != "$defs")
        elif isinstance(item, list):
            stack.extend(item)
    return found
