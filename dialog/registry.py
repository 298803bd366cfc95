"""The plugin registry: built-in and third-party plugins, loaded the same way.

Built-in plugins are the modules listed in ``plugins.BUILTIN``; third-party ones
come from the ``deixis`` entry-point group. Each component hook is called once per
plugin with a ``register`` callback bound to that plugin, so a plugin that raises
is reported by name and skipped while the others still load. Set
``DEIXIS_TRACE_HOOKS=1`` to print every hook call to standard error.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Iterable
from dataclasses import dataclass, field
from importlib import metadata
from types import ModuleType
from typing import Any

import pluggy

from dialog import hookspecs

PROJECT = "deixis"

# kind -> the hook that registers components of that kind
KIND_HOOKS: dict[str, str] = {
    "modality": "register_modalities",
    "feedback": "register_feedback",
    "solver": "register_solvers",
    "input": "register_inputs",
    "transition": "register_transitions",
    "asr": "register_asr_engines",
}


class PluginStartupError(Exception):
    """A plugin that cannot be used at all (a misspelled hook): start-up stops."""


class UnknownComponent(KeyError):
    def __init__(self, kind: str, name: str, known: Iterable[str]):
        self.kind, self.name, self.known = kind, name, sorted(known)
        super().__init__(name)

    def __str__(self) -> str:
        known = ", ".join(self.known) or "none"
        return f"unknown {self.kind} {self.name!r} (known: {known})"


@dataclass(frozen=True)
class Component:
    kind: str
    name: str
    obj: Any
    plugin: str
    version: str


@dataclass(frozen=True)
class PluginFailure:
    plugin: str
    message: str

    def __str__(self) -> str:
        return f"plugin {self.plugin}: {self.message}"


@dataclass
class Registry:
    manager: pluggy.PluginManager
    components: dict[tuple[str, str], Component] = field(default_factory=dict)
    failures: list[PluginFailure] = field(default_factory=list)
    versions: dict[str, str] = field(default_factory=dict)

    def get(self, kind: str, name: str) -> Any:
        try:
            return self.components[(kind, name)].obj
        except KeyError:
            raise UnknownComponent(kind, name, self.names(kind)) from None

    def has(self, kind: str, name: str) -> bool:
        return (kind, name) in self.components

    def names(self, kind: str) -> list[str]:
        return sorted(name for (k, name) in self.components if k == kind)

    def of_kind(self, kind: str) -> list[Component]:
        return [c for (k, _), c in sorted(self.components.items()) if k == kind]

    def notify(self, hook_name: str, **kwargs: Any) -> list[PluginFailure]:
        """Call a lifecycle hook on every plugin, isolating failures; returns them."""
        failures = []
        for impl in getattr(self.manager.hook, hook_name).get_hookimpls():
            try:
                impl.function(**kwargs)
            except Exception as exc:  # a plugin's bug must not end the session
                failures.append(PluginFailure(impl.plugin_name, f"{hook_name} raised {exc!r}"))
        return failures

    def _collect(self) -> None:
        for kind, hook_name in KIND_HOOKS.items():
            for impl in getattr(self.manager.hook, hook_name).get_hookimpls():
                plugin = impl.plugin_name
                staged: list[Component] = []

                def register(obj: Any, *, _kind: str = kind, _plugin: str = plugin, _staged: list = staged) -> None:
                    name = getattr(obj, "name", None)
                    if not isinstance(name, str) or not name:
                        raise TypeError(f"a registered {_kind} needs a non-empty string 'name', got {obj!r}")
                    _staged.append(Component(_kind, name, obj, _plugin, self.versions.get(_plugin, "")))

                try:
                    impl.function(register=register)
                except Exception as exc:
                    self.failures.append(PluginFailure(plugin, f"{hook_name} raised {exc!r}; skipped"))
                    continue
                for component in staged:
                    key = (component.kind, component.name)
                    if key in self.components:
                        other = self.components[key].plugin
                        self.failures.append(
                            PluginFailure(plugin, f"{component.kind} {component.name!r} is already provided by {other}; skipped")
                        )
                        continue
                    self.components[key] = component


def _version_of_module(module: ModuleType) -> str:
    return str(getattr(module, "__version__", "") or "")


def build_registry(extra_modules: Iterable[ModuleType] = (), entry_points: bool = True) -> Registry:
    """Load the built-in plugins, then third-party entry points, then ``extra_modules``."""
    from dialog import __version__
    from plugins import BUILTIN

    manager = pluggy.PluginManager(PROJECT)
    manager.add_hookspecs(hookspecs)
    registry = Registry(manager)
    for module_name in BUILTIN:
        module = importlib.import_module(module_name)
        manager.register(module, name=module_name)
        registry.versions[module_name] = __version__
    if entry_points:
        _load_entry_points(registry)
    for module in extra_modules:
        manager.register(module, name=module.__name__)
        registry.versions[module.__name__] = _version_of_module(module)
    try:
        manager.check_pending()
    except pluggy.PluginValidationError as exc:
        raise PluginStartupError(f"plugin {exc.plugin_name}: {_hook_message(exc)}") from None
    if os.environ.get("DEIXIS_TRACE_HOOKS"):
        manager.trace.root.setwriter(lambda message: print(f"deixis: {message}", end="", file=sys.stderr))
        manager.enable_tracing()
    registry._collect()
    return registry


def _hook_message(exc: pluggy.PluginValidationError) -> str:
    known = ", ".join(sorted(n for n in dir(hookspecs) if n.startswith(("register_", "session_", "step_"))))
    return f"{exc}; the hooks are: {known}"


def _load_entry_points(registry: Registry) -> None:
    for entry_point in metadata.entry_points(group=PROJECT):
        dist = entry_point.dist
        label = dist.metadata["Name"] if dist is not None else entry_point.name
        try:
            module = entry_point.load()
        except Exception as exc:  # a broken third-party plugin is skipped, not fatal
            registry.failures.append(PluginFailure(label, f"failed to import ({exc!r}); skipped"))
            continue
        if registry.manager.is_registered(module):
            continue
        registry.manager.register(module, name=label)
        registry.versions[label] = dist.version if dist is not None else _version_of_module(module)


_default: Registry | None = None


def default_registry() -> Registry:
    """The process-wide registry, built on first use."""
    global _default
    if _default is None:
        _default = build_registry()
    return _default
