"""The plugin registry: built-in and third-party plugins, loaded the same way.

Built-in plugins are the modules listed in ``plugins.BUILTIN``; third-party ones
come from the ``deixis`` entry-point group. Each component hook is called once per
plugin with a ``register`` callback bound to that plugin, so a plugin that fails to
import or whose hook raises is reported by name and skipped while the others still
load. A hook name that no hookspec defines (a misspelling) stops start-up with
``PluginStartupError`` (tox's ``check_pending``); a module function named like a hook but not
marked ``@hookimpl``, or a plugin with no hook at all, is reported (it would load and do nothing).
A chat command name belongs to the first modality that lists it (built-ins first); a later
modality's command of that name is reported and left out. Lifecycle hooks go through
``Registry.notify``, which takes a plugin that raises out of the loop.

Set ``DEIXIS_TRACE_HOOKS=1`` to print every hook call to standard error, and
``DEIXIS_DISABLE_PLUGINS=NAME,...`` to leave plugins out (by distribution, entry-point or
module name: ``deixis-nod``, ``plugins.speech_vosk``), to find which one breaks an install.
"""

from __future__ import annotations

import importlib
import inspect
import os
import reprlib
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from types import ModuleType
from typing import Any

import pluggy

from dialog import hookspecs
from dialog.display import safe
from dialog.errors import UserError

PROJECT = "deixis"
TRACE_ENV = "DEIXIS_TRACE_HOOKS"
DISABLE_ENV = "DEIXIS_DISABLE_PLUGINS"  # a comma list of plugins not to load (tox's way to debug an install)

# kind -> the hook that registers components of that kind
KIND_HOOKS: dict[str, str] = {
    "modality": "register_modalities",
    "feedback": "register_feedback",
    "solver": "register_solvers",
    "input": "register_inputs",
    "transition": "register_transitions",
    "asr": "register_asr_engines",
    "command": "register_commands",
    "behaviour": "register_behaviours",
}
LIFECYCLE_HOOKS: tuple[str, ...] = ("session_started", "step_completed")
# kind -> the class every component of that kind is an instance of (module, name)
KIND_BASES: dict[str, tuple[str, str]] = {
    "modality": ("dialog.modality", "Modality"),
    "feedback": ("dialog.feedback", "FeedbackKind"),
    "solver": ("dialog.solver", "Solver"),
    "input": ("dialog.inputs", "InputSource"),
    "transition": ("dialog.transition", "Transition"),
    "asr": ("dialog.speech.asr", "AsrEngine"),
    "command": ("dialog.command", "Command"),
    "behaviour": ("dialog.modality", "SimulatedModality"),
}


def kind_base(kind: str) -> type:
    """The base class of a component kind (imported when first needed)."""
    module, name = KIND_BASES[kind]
    return getattr(importlib.import_module(module), name)


def hook_names() -> list[str]:
    """Every hook ``dialog.hookspecs`` defines, in file order."""
    return [name for name, value in vars(hookspecs).items() if hasattr(value, f"{PROJECT}_spec")]


class PluginStartupError(UserError):
    """A plugin that cannot be used at all (a misspelled hook): start-up stops."""


class UnknownComponent(UserError, KeyError):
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


_short = reprlib.Repr()
_short.maxstring = _short.maxother = 60


def _show(args: Mapping[str, Any]) -> str:
    """Hook arguments for a trace line: ``register`` by name, the rest as short reprs."""
    return ", ".join(k if k == "register" else f"{k}={_short.repr(v)}" for k, v in args.items())


@dataclass
class Registry:
    manager: pluggy.PluginManager
    components: dict[tuple[str, str], Component] = field(default_factory=dict)
    failures: list[PluginFailure] = field(default_factory=list)
    versions: dict[str, str] = field(default_factory=dict)
    trace: bool = False
    disabled: set[str] = field(default_factory=set)  # plugins taken out of the lifecycle hooks
    blocked: set[str] = field(default_factory=set)  # the names DEIXIS_DISABLE_PLUGINS gives
    left_out: set[str] = field(default_factory=set)  # the plugins it left out, by the name each was found by
    plugin_names: set[str] = field(default_factory=set)  # every name a plugin could be left out by
    # chat command name -> (plugin, modality) of the first modality to list it (docs/plugins.md)
    chat_commands: dict[str, tuple[str, str]] = field(default_factory=dict)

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

    def observers(self) -> dict[str, list[str]]:
        """Plugin name -> the lifecycle hooks it implements, in load order."""
        found: dict[str, list[str]] = {}
        for plugin_name, plugin in self.manager.list_name_plugin():
            for hook_name in LIFECYCLE_HOOKS:
                impls = getattr(self.manager.hook, hook_name).get_hookimpls()
                if any(impl.plugin is plugin for impl in impls):
                    found.setdefault(plugin_name, []).append(hook_name)
        return found

    def notify(self, hook_name: str, **kwargs: Any) -> list[PluginFailure]:
        """Call a lifecycle hook on every plugin in load order, isolating failures; returns them.

        A plugin whose lifecycle hook raises is reported (here and in ``failures``) and
        taken out of every later lifecycle call; the caller and the other plugins go on.
        """
        if hook_name not in LIFECYCLE_HOOKS:
            raise ValueError(f"{hook_name!r} is not a lifecycle hook (they are: {', '.join(LIFECYCLE_HOOKS)})")
        caller = getattr(self.manager.hook, hook_name)
        expected = set(caller.spec.argnames)
        if set(kwargs) != expected:
            raise TypeError(
                f"{hook_name} takes {', '.join(sorted(expected))}, got {', '.join(sorted(kwargs)) or 'nothing'}"
            )
        failures = []
        for impl in caller.get_hookimpls():
            if impl.plugin_name in self.disabled:
                continue
            args = {name: kwargs[name] for name in impl.argnames}
            try:
                result = impl.function(**args)
            except Exception as exc:  # a plugin's bug must not end the session
                self._trace(impl.plugin_name, hook_name, args, f"raised {exc!r}")
                self.disabled.add(impl.plugin_name)
                failure = PluginFailure(
                    impl.plugin_name,
                    f"{hook_name} raised {exc!r}; its lifecycle hooks are disabled",
                )
                failures.append(failure)
                self.failures.append(failure)
                continue
            self._trace(impl.plugin_name, hook_name, args, f"returned {_short.repr(result)}")
        return failures

    def _trace(self, plugin: str, hook_name: str, args: dict[str, Any], outcome: str) -> None:
        if self.trace:
            print(
                f"deixis: trace: {plugin}: {hook_name}({_show(args)}) {outcome}",
                file=sys.stderr,
                flush=True,
            )

    def leaves_out(self, names: set[str]) -> bool:
        """Whether ``DEIXIS_DISABLE_PLUGINS`` names a plugin known by ``names``; remembers them all."""
        self.plugin_names |= names
        matched = names & self.blocked
        self.left_out |= matched
        return bool(matched)

    def unmatched_blocked(self) -> list[str]:
        """The names ``DEIXIS_DISABLE_PLUGINS`` gives that no plugin has (a misspelling, most likely)."""
        return sorted(self.blocked - self.left_out)

    def command_claims(self) -> dict[str, str]:
        """Chat command name -> the modality it belongs to (``dialog.modality.Commands``)."""
        return {name: modality for name, (_, modality) in self.chat_commands.items()}

    def _claim_chat_commands(self) -> None:
        """Give each chat command name to the first modality that lists it, in load order (built-ins,
        then entry points), and report a later modality's command of that name, naming both plugins.

        A modality's ``commands()`` that raises or lists garbage is reported when the modality is used
        (``dialog.model``), not here: the registry serves commands that never compile a model.
        """
        for component in self.components.values():  # in load order
            if component.kind != "modality":
                continue
            try:
                names = [command.name for command in component.obj.commands()]
            except Exception:
                continue
            for name in names:
                if not isinstance(name, str):
                    continue
                owner = self.chat_commands.setdefault(name, (component.plugin, component.name))
                if owner != (component.plugin, component.name):
                    message = (
                        f"chat command /{name} of modality {component.name!r} is already provided by {owner[0]} "
                        f"(modality {owner[1]!r}); skipped"
                    )
                    self.failures.append(PluginFailure(component.plugin, message))

    def _collect(self) -> None:
        """Call every plugin's component hooks, plugin by plugin in load order.

        A plugin is all or nothing: if one of its hooks raises, none of its components
        are kept and its lifecycle hooks are disabled.
        """
        for plugin_name, plugin in self.manager.list_name_plugin():
            staged: list[Component] = []
            failure = None
            for kind, hook_name in KIND_HOOKS.items():
                for impl in getattr(self.manager.hook, hook_name).get_hookimpls():
                    if impl.plugin is plugin:
                        failure = failure or self._call_register(kind, hook_name, impl, staged)
            if failure is not None:
                self.failures.append(PluginFailure(plugin_name, f"{failure}; plugin skipped"))
                self.disabled.add(plugin_name)
                continue
            for component in staged:
                key = (component.kind, component.name)
                if key in self.components:
                    other = self.components[key].plugin
                    message = f"{component.kind} {component.name!r} is already provided by {other}; skipped"
                    self.failures.append(PluginFailure(plugin_name, message))
                    continue
                self.components[key] = component

    def _call_register(self, kind: str, hook_name: str, impl: pluggy.HookImpl, staged: list[Component]) -> str | None:
        """Call one component hook, adding what it registers to ``staged``; the failure, if any."""
        plugin = impl.plugin_name
        mine: list[Component] = []

        base = kind_base(kind)

        def register(obj: Any) -> None:
            if not isinstance(obj, base):
                raise TypeError(
                    f"a registered {kind} must be a {base.__module__}.{base.__name__}, got {_short.repr(obj)}"
                )
            name = getattr(obj, "name", None)
            if not isinstance(name, str) or not name:
                raise TypeError(f"a registered {kind} needs a non-empty string 'name', got {_short.repr(obj)}")
            mine.append(Component(kind, name, obj, plugin, self.versions.get(plugin, "")))

        args = {"register": register} if "register" in impl.argnames else {}
        try:
            result = impl.function(**args)
        except Exception as exc:
            self._trace(plugin, hook_name, args, f"raised {exc!r}")
            return f"{hook_name} raised {exc!r}"
        if result is not None:
            self._trace(plugin, hook_name, args, f"returned {_short.repr(result)}")
            return f"{hook_name} returned {_short.repr(result)} (call register(...) instead)"
        self._trace(
            plugin,
            hook_name,
            args,
            "registered " + (", ".join(f"{c.kind} {c.name!r}" for c in mine) or "nothing"),
        )
        staged.extend(mine)
        return None


def _version_of_module(module: Any) -> str:
    return str(getattr(module, "__version__", "") or "")


def build_registry(extra_modules: Iterable[ModuleType] = (), entry_points: bool = True) -> Registry:
    """Load the built-in plugins, then third-party entry points, then ``extra_modules``.

    Components keep the first registration of a name: built-ins win over entry points,
    which win over ``extra_modules``; a later duplicate is reported and skipped.
    """
    from dialog import __version__
    from plugins import BUILTIN

    manager = pluggy.PluginManager(PROJECT)
    manager.add_hookspecs(hookspecs)
    registry = Registry(manager, trace=bool(os.environ.get(TRACE_ENV)))
    registry.blocked = {name.strip() for name in os.environ.get(DISABLE_ENV, "").split(",") if name.strip()}
    for module_name in BUILTIN:
        if registry.leaves_out({module_name, module_name.removeprefix("plugins.")}):
            continue
        try:
            module = importlib.import_module(module_name)
        except Exception as exc:  # loaded exactly as a third-party plugin: reported and skipped
            registry.failures.append(PluginFailure(module_name, f"failed to import {module_name!r} ({exc!r}); skipped"))
            continue
        _register(registry, module, module_name, __version__)
    if entry_points:
        _load_entry_points(registry)
    for module in extra_modules:
        _register(registry, module, module.__name__, _version_of_module(module))
    _check_hook_names(manager)
    if registry.trace:
        _trace_direct_calls(manager)
    registry._collect()
    registry._claim_chat_commands()
    return registry


def _register(registry: Registry, plugin: Any, name: str, version: str) -> None:
    manager = registry.manager
    if manager.has_plugin(name):
        registry.failures.append(PluginFailure(name, "a plugin of that name is already loaded; skipped"))
        return
    try:
        manager.register(plugin, name=name)
    except pluggy.PluginValidationError as exc:
        # a hookimpl whose arguments the hookspec does not have: a misspelling, like a bad hook name
        detail = str(exc).replace("\n", "; ")
        raise PluginStartupError(f"plugin {name}: {detail}") from None
    registry.versions[name] = version
    problem = _does_nothing(manager, plugin, name)
    if problem is not None:
        registry.failures.append(PluginFailure(name, problem))


def _does_nothing(manager: pluggy.PluginManager, plugin: Any, name: str) -> str | None:
    """Why a registered plugin will load and do nothing, or None: functions of its module named like
    hooks (or nearly: ``register_modalitis``) but not marked ``@hookimpl``, which pluggy never calls,
    or no hook implemented at all. The misspelled-hook rule is there for the same silence."""
    implemented = manager.get_hookcallers(plugin) or []
    unmarked = []
    if isinstance(plugin, ModuleType):
        known = hook_names()
        starts = {hook[:3] for hook in known}  # a cheap first sieve: difflib is loaded for a likely hook only
        for attribute, value in vars(plugin).items():
            own = inspect.isfunction(value) and value.__module__ == plugin.__name__
            if own and attribute[:3] in starts and not hasattr(value, f"{PROJECT}_impl"):
                import difflib

                if difflib.get_close_matches(attribute, known, n=1, cutoff=0.85):
                    unmarked.append(attribute)
    if unmarked:
        listed = ", ".join(f"{function}()" for function in unmarked)
        return f"{listed} not marked @hookimpl, so never called; mark {'it' if len(unmarked) == 1 else 'them'} with @dialog.hookimpl"
    if not implemented:
        return "implements no hook (none is marked @dialog.hookimpl), so it does nothing"
    return None


def _check_hook_names(manager: pluggy.PluginManager) -> None:
    """``check_pending`` with one clear line per misspelled hook (and a suggestion)."""
    known = hook_names()
    problems = []
    for hook_name, caller in vars(manager.hook).items():
        if hook_name.startswith("_") or caller.has_spec():
            continue
        for impl in caller.get_hookimpls():
            if impl.optionalhook:
                continue
            import difflib  # only to suggest a name for a misspelled hook

            close = difflib.get_close_matches(hook_name, known, n=1)
            hint = f"did you mean {close[0]!r}?" if close else f"the hooks are: {', '.join(known)}"
            problems.append(f"plugin {impl.plugin_name}: unknown hook {hook_name!r} ({hint})")
    if problems:
        raise PluginStartupError("; ".join(problems))
    manager.check_pending()  # nothing left for it to find; kept so pluggy's own rule is enforced too


def _trace_direct_calls(manager: pluggy.PluginManager) -> None:
    """Trace calls made through ``manager.hook.NAME(...)`` (the registry's own calls trace themselves)."""

    def before(hook_name: str, impls: Sequence[pluggy.HookImpl], kwargs: Mapping[str, Any]) -> None:
        plugins = ", ".join(impl.plugin_name for impl in impls) or "no plugin"
        print(f"deixis: trace: {plugins}: {hook_name}({_show(kwargs)})", file=sys.stderr, flush=True)

    def after(
        outcome: pluggy.Result[Any], hook_name: str, impls: Sequence[pluggy.HookImpl], kwargs: Mapping[str, Any]
    ) -> None:
        if outcome.exception is not None:
            print(
                f"deixis: trace: {hook_name} raised {outcome.exception!r}",
                file=sys.stderr,
                flush=True,
            )

    manager.add_hookcall_monitoring(before, after)


def _entry_points() -> list[metadata.EntryPoint]:
    """The ``deixis`` entry points, as ``metadata.entry_points(group=PROJECT)`` finds them, in its order.

    That call parses the entry points of every installed distribution (on Python 3.11 it sorts
    them all by group too) to keep the few of one group: a few milliseconds of every command's
    start. Here a distribution whose ``entry_points.txt`` does not mention the group is not
    parsed. Each distribution name counts once, the first found on the path, as there.
    """
    found: list[metadata.EntryPoint] = []
    seen: set[str] = set()
    for dist in metadata.distributions():
        name = dist._normalized_name  # type: ignore[attr-defined]  # entry_points' own key, read from the path
        if name in seen:
            continue
        seen.add(name)
        text = dist.read_text("entry_points.txt")
        if text and PROJECT in text:
            found.extend(dist.entry_points.select(group=PROJECT))
    return found


def _load_entry_points(registry: Registry) -> None:
    for entry_point in _entry_points():
        dist = entry_point.dist
        label = dist.metadata["Name"] if dist is not None else entry_point.name
        if registry.leaves_out({label, entry_point.name, entry_point.value.split(":")[0]}):
            continue
        if registry.manager.has_plugin(label):  # a second entry point of the same distribution
            label = f"{label}:{entry_point.name}"
        try:
            module = entry_point.load()
        except Exception as exc:  # a broken third-party plugin is skipped, not fatal
            registry.failures.append(PluginFailure(label, f"failed to import {entry_point.value!r} ({exc!r}); skipped"))
            continue
        if registry.manager.is_registered(module):
            continue
        _register(
            registry,
            module,
            label,
            dist.version if dist is not None else _version_of_module(module),
        )


def _blocked_notes(registry: Registry) -> list[str]:
    """What ``DEIXIS_DISABLE_PLUGINS`` did: the plugins it left out, and each name that matched none."""
    from dialog.domain.suggest import did_you_mean

    notes = []
    if registry.left_out:
        notes.append(f"{DISABLE_ENV} leaves out {', '.join(sorted(registry.left_out))}")
    for name in registry.unmatched_blocked():
        hint = did_you_mean(name, sorted(registry.plugin_names))
        notes.append(f"{DISABLE_ENV} names {name!r}, but no plugin is called that{hint}")
    return notes


_default: Registry | None = None


def default_registry() -> Registry:
    """The process-wide registry, built on first use; plugin failures are printed to stderr once
    (by the main process: the simulator's workers build their own registries quietly)."""
    global _default
    if _default is None:
        _default = build_registry()
        # a simulator's worker has multiprocessing loaded (it started it); the main process need not load it
        workers = sys.modules.get("multiprocessing")
        if workers is None or workers.parent_process() is None:
            for failure in _default.failures:
                print(safe(f"deixis: warning: {failure}"), file=sys.stderr)
            for line in _blocked_notes(_default):
                print(safe(f"deixis: note: {line}"), file=sys.stderr)
    return _default
