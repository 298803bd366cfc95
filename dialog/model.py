"""Compile a validated domain, one layout and a set of feedback kinds into a DialogModel.

Everything that depends only on the domain (word matrices, interpretation matrices,
the pragmatic normaliser, item directions) is computed here, once; a step is then a
few numpy operations.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from pydantic import ValidationError

from dialog.domain.schema import Domain
from dialog.errors import UserError, first_validation_error
from dialog.feedback import CompiledFeedback, compiled_feedback_problem
from dialog.guard import PluginFaults
from dialog.modality import ChatCommand, Commands, CompileContext, CompiledModality
from dialog.registry import Registry, UnknownComponent, default_registry
from dialog.transition import CompiledTransition
from dialog.world import World


class ModelError(UserError, ValueError):
    """A domain, layout or option combination that cannot be compiled; the message says why."""


@dataclass(eq=False)
class DialogModel:
    domain: Domain
    world: World
    modalities: dict[str, CompiledModality]
    reads: dict[str, tuple[str, ...]]
    feedback: dict[str, CompiledFeedback]
    transition: CompiledTransition
    commands: Commands  # the chat commands of its modalities (and which installed ones it does not use)
    registry: Registry = field(repr=False)
    faults: PluginFaults = field(default_factory=PluginFaults, repr=False)  # shared by filter and planner

    def __post_init__(self) -> None:
        self.faults.registry = self.registry  # a fault's label names its plugin

    @property
    def item_ids(self) -> tuple[str, ...]:
        return self.world.item_ids

    @property
    def feedback_kinds(self) -> tuple[str, ...]:
        return tuple(self.feedback)

    def describe(self) -> dict[str, Any]:
        return {
            "domain": self.domain.name,
            "layout": self.world.layout_name,
            "feedback": list(self.feedback),
            "modalities": list(self.modalities),
            "transition": self.domain.transition.name,
        }


def enabled_feedback_configs(domain: Domain, registry: Registry) -> dict[str, Any]:
    """The feedback kinds the domain enables, with their validated configs (every kind is validated)."""
    configs = {}
    for name, options in domain.feedback.items():
        config = plugin_config(registry.get("feedback", name), options, f"feedback.{name}")
        if config.enabled:
            configs[name] = config
    return configs


def plugin_config(plugin: Any, options: dict[str, Any], where: str) -> Any:
    try:
        return plugin.Config.model_validate(options)
    except ValidationError as exc:
        raise ModelError(f"{where}.{first_validation_error(exc)}") from None


def _chat_commands(name: str, plugin: Any) -> list[ChatCommand]:
    """A modality plugin's chat commands; one that raises or lists something else is named in one
    ``ModelError``."""
    try:
        commands = list(plugin.commands())
    except Exception as exc:
        raise ModelError(f"modality plugin {name!r} failed to list its chat commands: {exc!r}") from None
    wrong = [command for command in commands if not isinstance(command, ChatCommand)]
    if wrong:
        raise ModelError(f"modality plugin {name!r}: commands() should give ChatCommand objects, not {wrong[0]!r}")
    return commands


def _dormant_commands(registry: Registry, used: set[str], commands: Commands, spatial: bool) -> dict[str, str]:
    dormant: dict[str, str] = {}
    for component in registry.of_kind("modality"):
        if component.name in used or (component.obj.spatial and not spatial):
            continue
        try:
            names = [command.name for command in _chat_commands(component.name, component.obj)]
        except ModelError:  # a plugin's bug: it is reported when the modality is used
            continue
        for command in names:
            if command not in commands and commands.claims.get(command, component.name) == component.name:
                dormant.setdefault(command, component.name)
    return dormant


def default_config(plugin: Any, name: str) -> Any:
    """An installed modality's options when the domain has no section for it: its defaults, or a
    ``ModelError`` naming the options it needs."""
    try:
        return plugin.Config.model_validate({})
    except ValidationError as exc:
        needed = sorted({str(error["loc"][0]) for error in exc.errors() if error["type"] == "missing"})
        if not needed:
            raise ModelError(f"modality {name!r}: {first_validation_error(exc)}") from None
        raise ModelError(
            f"modality {name!r} needs options ({', '.join(needed)}): give it a modalities.{name} section in the domain"
        ) from None


def component_label(registry: Registry, kind: str, name: str) -> str:
    """A component and the plugin (distribution) that registered it, for a line that names a
    fault: ``solver 'greedy' (plugin deixis-greedy)``."""
    component = registry.components.get((kind, name))
    return f"{kind} {name!r}" if component is None else f"{kind} {name!r} (plugin {component.plugin})"


def compile_plugin(label: str, compile: Any, *args: Any, gives: type | None = None) -> Any:
    """Call a plugin's ``compile``; a plugin that raises, or gives something other than a ``gives``,
    is named in one ``ModelError`` (``label``: the component and its plugin, ``component_label``)."""
    try:
        compiled = compile(*args)
    except ModelError:
        raise
    except Exception as exc:
        raise ModelError(f"{label} failed to compile the domain: {exc}") from None
    if gives is not None and not isinstance(compiled, gives):
        problem = f"compile should give a {gives.__name__}, not {compiled!r:.80}"
        raise ModelError(f"{label} failed to compile the domain: {problem}")
    return compiled


def compile_model(
    domain: Domain,
    layout: str | None = None,
    feedback: Sequence[str] | None = None,
    registry: Registry | None = None,
    modalities: Sequence[str] | None = None,
) -> DialogModel:
    """``feedback`` restricts or extends the domain's kinds (None keeps its own). ``modalities``
    names the modalities to use (None: the domain's): one the domain configures keeps its
    options, an installed one it does not gets its defaults (``--modalities language,tap``), so
    a plugin can be tried on a shipped domain without copying the file."""
    registry = registry or default_registry()
    sections = dict(domain.modalities)
    if modalities is not None:
        for name in modalities:
            if name not in sections and not registry.has("modality", name):
                installed = ", ".join(registry.names("modality"))
                raise ModelError(
                    f"unknown modality {name!r} (the domain's: {', '.join(domain.modalities)}; installed: {installed})"
                )
            sections.setdefault(name, {})
        sections = {name: sections[name] for name in sections if name in modalities}
    layout_name = domain.layout_name(layout)
    if layout_name is not None and layout_name not in domain.layouts:
        known = ", ".join(domain.layouts) or "none"
        raise ModelError(f"unknown layout {layout_name!r} (the layouts are: {known})")
    world = World(domain, layout_name)
    try:
        compiled_feedback = _compile_feedback(domain, world, feedback, registry)
        context = CompileContext(world, compiled_feedback)
        compiled_modalities: dict[str, CompiledModality] = {}
        reads: dict[str, tuple[str, ...]] = {}
        commands = Commands(registry.command_claims())
        for name, options in sections.items():
            plugin = registry.get("modality", name)
            if plugin.spatial and not world.spatial:
                raise ModelError(f"modality {name!r} needs item positions, but the domain has no layouts")
            if name not in domain.modalities:
                config = default_config(plugin, name)
            else:
                config = plugin_config(plugin, options, f"modalities.{name}")
            label = component_label(registry, "modality", name)
            compiled = compile_plugin(label, plugin.compile, config, context, gives=CompiledModality)
            compiled.name = name
            compiled_modalities[name] = compiled
            reads[name] = tuple(plugin.reads)
            for command in _chat_commands(name, plugin):
                commands.add(command, name)
        commands.dormant = _dormant_commands(registry, set(sections), commands, world.spatial)
        transition_plugin = registry.get("transition", domain.transition.name)
        transition_config = plugin_config(transition_plugin, domain.transition.options, "transition")
        transition = compile_plugin(
            component_label(registry, "transition", domain.transition.name),
            transition_plugin.compile,
            transition_config,
            world,
            gives=CompiledTransition,
        )
    except UnknownComponent as exc:
        raise ModelError(str(exc)) from None
    return DialogModel(domain, world, compiled_modalities, reads, compiled_feedback, transition, commands, registry)


def _compile_feedback(
    domain: Domain, world: World, override: Sequence[str] | None, registry: Registry
) -> dict[str, CompiledFeedback]:
    if override is None:  # the domain's enabled kinds, validated once, all before any is compiled
        configs = enabled_feedback_configs(domain, registry)
        names = list(configs)
    else:
        configs, names = {}, list(override)
    compiled = {}
    for name in names:
        plugin = registry.get("feedback", name)
        if plugin.spatial and not world.spatial:
            raise ModelError(f"feedback {name!r} needs item positions, but the domain has no layouts")
        config = configs.get(name)
        if config is None:  # a kind of the override: validated here, as it comes
            config = plugin_config(plugin, domain.feedback.get(name, {}), f"feedback.{name}")
        label = component_label(registry, "feedback", name)
        compiled[name] = compile_plugin(label, plugin.compile, config, world)
        problem = compiled_feedback_problem(compiled[name], world.n)
        if problem:
            raise ModelError(f"{label} failed to compile the domain: {problem}")
    return compiled
