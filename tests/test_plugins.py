"""The plugin system: discovery, versions, failure isolation, start-up errors, tracing.

Plugins are made here as ``types.ModuleType`` modules (passed to
``build_registry(extra_modules=...)``) or as throwaway distributions: a
``*.dist-info`` folder with an ``entry_points.txt`` on ``sys.path`` (or on
``PYTHONPATH`` for a ``deixis`` subprocess), found through ``importlib.metadata``
exactly as an installed package is.

Every hook in ``dialog/hookspecs.py`` has a ``test_hook_<name>`` test here and a
section in ``docs/plugins.md`` (``test_every_hook_is_tested_and_documented``).
"""

from __future__ import annotations

import ast
import inspect
import json
import os
import re
import subprocess
import sys
import textwrap
import types
from pathlib import Path

import numpy as np
import pytest

import dialog
import plugins
from dialog import hookimpl, hookspecs
from dialog.commands.plugins import rows
from dialog.registry import (
    KIND_HOOKS,
    LIFECYCLE_HOOKS,
    PluginStartupError,
    UnknownComponent,
    build_registry,
    hook_names,
    kind_base,
)

ROOT = Path(__file__).resolve().parents[1]
CORE = {
    ("modality", "language"),
    ("modality", "response"),
    ("modality", "gesture"),
    ("modality", "gaze"),
    ("transition", "static"),
    ("transition", "sticky"),
}


def plugin(name: str, version: str | None = None, **hooks) -> types.ModuleType:
    """A plugin module called ``name`` whose hooks are the given functions."""
    module = types.ModuleType(name)
    for hook_name, function in hooks.items():
        setattr(module, hook_name, hookimpl(function))
    if version is not None:
        module.__version__ = version
    return module


def registers(*objects):
    """A component hook that registers ``objects``."""

    def hook(register):
        for obj in objects:
            register(obj)

    return hook


def thing(kind: str, name: str, description: str = ""):
    """A stand-in component of ``kind``: an instance of the kind's base class with a ``name``."""
    base = kind_base(kind)
    methods = {"name": name, "description": description}
    if kind == "asr":  # the base is abstract
        methods["open"] = lambda self, *args, **kwargs: None
    return type(f"Stand_in_{kind}", (base,), methods)()


def registry(*modules, entry_points: bool = False):
    return build_registry(modules, entry_points=entry_points)


def failures_of(reg, name: str) -> list[str]:
    return [f.message for f in reg.failures if f.plugin == name]


def make_distribution(site: Path, name: str, version: str, module: str, source: str) -> None:
    """A distribution as pip would leave it: the module and a dist-info with one entry point."""
    (site / f"{module}.py").write_text(textwrap.dedent(source))
    info = site / f"{name.replace('-', '_')}-{version}.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n")
    (info / "entry_points.txt").write_text(f"[deixis]\n{module} = {module}\n")


def deixis(*args: str, pythonpath: Path | None = None, env: dict | None = None) -> subprocess.CompletedProcess:
    environment = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "DEIXIS_TRACE_HOOKS")}
    if pythonpath is not None:
        environment["PYTHONPATH"] = str(pythonpath)
    environment.update(env or {})
    return subprocess.run(
        [sys.executable, str(ROOT / "cli.py"), *args],
        cwd=ROOT,
        env=environment,
        capture_output=True,
        text=True,
        timeout=120,
    )


# --- deixis plugins -----------------------------------------------------------------


def test_deixis_plugins_json_lists_every_builtin_component():
    result = deixis("plugins", "--json")
    assert result.returncode == 0, result.stderr
    listed = json.loads(result.stdout)
    assert all({"kind", "name", "plugin", "version"} <= set(row) for row in listed)
    assert {row["kind"] for row in listed} <= set(KIND_HOOKS) | {"observer"}
    found = {(row["kind"], row["name"]): row for row in listed}
    assert CORE <= set(found)
    expected = registry()  # the built-ins, in this process
    assert expected.components, "no built-in component registered"
    for (kind, name), component in expected.components.items():
        row = found[(kind, name)]
        assert row["plugin"] == component.plugin and row["plugin"] in plugins.BUILTIN
        assert row["version"] == dialog.__version__
    assert found[("modality", "gesture")]["plugin"] == "plugins.pointing"


def test_deixis_plugins_table_names_kind_plugin_and_version():
    result = deixis("plugins", env={"COLUMNS": "200"})
    assert result.returncode == 0, result.stderr
    line = next(line for line in result.stdout.splitlines() if " gesture " in line)
    assert line.split()[:4] == ["modality", "gesture", "plugins.pointing", dialog.__version__]


# --- one test per hook (the coverage test below checks the names) -----------------


def test_hook_register_modalities():
    from dialog.modality import ChatCommand, CompiledModality, Modality
    from dialog.observation import Observation

    class Flat(CompiledModality):
        def likelihood(self, observations, ctx):
            return np.full(3, 0.5)

    class Blink(Modality):
        name, reads, description = "blink", ("blink",), "eye blinks"

        def commands(self):
            return (ChatCommand("blink", "/blink", "a blink", lambda args, world: (Observation("blink"), 0)),)

        def compile(self, config, context):
            return Flat()

    reg = registry(plugin("blink_plugin", "1.0", register_modalities=registers(Blink())))
    component = next(c for c in reg.of_kind("modality") if c.name == "blink")
    assert (component.plugin, component.version) == ("blink_plugin", "1.0")
    assert isinstance(reg.get("modality", "blink"), Blink)
    assert {"blink", "language", "gesture"} <= set(reg.names("modality"))


def test_hook_register_feedback():
    reg = registry(plugin("nudge_plugin", register_feedback=registers(thing("feedback", "nudge"))))
    assert reg.get("feedback", "nudge").name == "nudge"
    assert reg.of_kind("feedback")[[c.name for c in reg.of_kind("feedback")].index("nudge")].plugin == "nudge_plugin"


def test_hook_register_solvers():
    reg = registry(plugin("coin_plugin", register_solvers=registers(thing("solver", "coin-flip"))))
    assert reg.has("solver", "coin-flip") and not reg.has("modality", "coin-flip")


def test_hook_register_inputs():
    reg = registry(plugin("keys_plugin", register_inputs=registers(thing("input", "keyboard"))))
    assert reg.get("input", "keyboard").name == "keyboard"


def test_hook_register_transitions():
    from dialog.transition import CompiledTransition, Transition

    class Reverse(CompiledTransition):
        def predict(self, probs):
            return probs[::-1]

    class Flip(Transition):
        name = "flip"

        def compile(self, config, world):
            return Reverse()

    reg = registry(plugin("flip_plugin", register_transitions=registers(Flip())))
    compiled = reg.get("transition", "flip").compile(None, None)
    assert compiled.predict(np.array([0.2, 0.8])).tolist() == [0.8, 0.2]


def test_hook_register_asr_engines():
    reg = registry(plugin("ears_plugin", "0.3", register_asr_engines=registers(thing("asr", "ears"))))
    component = reg.of_kind("asr")[reg.names("asr").index("ears")]
    assert (component.plugin, component.version) == ("ears_plugin", "0.3")


def test_hook_register_commands(monkeypatch, capsys):
    """A plugin's command runs as ``deixis NAME``, is listed by ``deixis plugins``, and one that
    takes a built-in command's name is refused."""
    from dialog.command import Command

    class Greet(Command):
        name = "greet"
        help = "say hello to a domain's items"

        def add_arguments(self, parser):
            parser.add_argument("who")

        def run(self, args):
            print(f"hello {args.who}")
            return 3

    class Shadow(Command):
        name = "script"

    reg = registry(plugin("greet_plugin", "1.2", register_commands=registers(Greet(), Shadow())))
    monkeypatch.setattr("dialog.registry.default_registry", lambda: reg)
    from dialog.commands import main

    assert main(["greet", "duck"]) == 3
    out, err = capsys.readouterr()
    assert out == "hello duck\n" and "command 'script' is built in; skipped" in err
    assert {"kind": "command", "name": "greet", "plugin": "greet_plugin", "version": "1.2"}.items() <= next(
        row for row in rows(reg) if row["name"] == "greet"
    ).items()


def test_deixis_disable_plugins_leaves_plugins_out_by_name():
    listed = json.loads(
        deixis("plugins", "--json", env={"DEIXIS_DISABLE_PLUGINS": "speech_vosk, plugins.feedback"}).stdout
    )
    names = {(row["kind"], row["name"]) for row in listed}
    assert ("asr", "vosk") not in names and ("feedback", "point") not in names and ("asr", "pocketsphinx") in names


def test_deixis_disable_plugins_says_which_names_match_no_plugin():
    done = deixis("plugins", "--json", env={"DEIXIS_DISABLE_PLUGINS": "nosuchplugin,speech_vsk,plugins.feedback"})
    notes = [line for line in done.stderr.splitlines() if line.startswith("deixis: note:")]
    assert notes == [
        "deixis: note: DEIXIS_DISABLE_PLUGINS leaves out plugins.feedback",
        "deixis: note: DEIXIS_DISABLE_PLUGINS names 'nosuchplugin', but no plugin is called that",
        "deixis: note: DEIXIS_DISABLE_PLUGINS names 'speech_vsk', but no plugin is called that; did you mean 'speech_vosk'?",
    ]


def test_hook_session_started():
    seen = []
    reg = registry(plugin("watch_plugin", session_started=lambda session: seen.append(session)))
    assert reg.notify("session_started", session="s1") == []
    assert seen == ["s1"]
    assert [r for r in rows(reg) if r["kind"] == "observer"] == [
        {
            "kind": "observer",
            "name": "watch_plugin",
            "plugin": "watch_plugin",
            "version": "",
            "description": "session_started",
        }
    ]


def test_hook_step_completed():
    seen = []

    def only_step(step):  # a hookimpl may take a subset of the hook's arguments
        seen.append(step)

    reg = registry(plugin("steps_plugin", step_completed=only_step))
    assert reg.notify("step_completed", session="s", step=1) == []
    assert reg.notify("step_completed", session="s", step=2) == []
    assert seen == [1, 2]


# --- failures ---------------------------------------------------------------------


def boom(register):
    raise RuntimeError("boom")


def test_a_plugin_whose_register_hook_raises_is_reported_by_name_and_skipped():
    broken = plugin(
        "broken_plugin",
        register_transitions=registers(thing("transition", "half-registered")),
        register_modalities=boom,
        step_completed=lambda step: None,
    )
    good = plugin("good_plugin", register_feedback=registers(thing("feedback", "wave")))
    reg = registry(broken, good)
    [message] = failures_of(reg, "broken_plugin")
    assert "register_modalities raised RuntimeError('boom')" in message and "skipped" in message
    assert "plugin broken_plugin: " in str(reg.failures[[f.plugin for f in reg.failures].index("broken_plugin")])
    assert not reg.has("transition", "half-registered")  # a plugin is all or nothing
    assert "broken_plugin" in reg.disabled and reg.notify("step_completed", session=None, step=0) == []
    assert reg.get("feedback", "wave").name == "wave"
    assert CORE <= set(reg.components)


@pytest.mark.parametrize(
    ("hook", "expected"),
    [
        (registers(thing("solver", "")), "non-empty string 'name'"),
        (registers(object()), "must be a dialog.solver.Solver"),
        (lambda register: [thing("solver", "returned")], "call register(...) instead"),
    ],
)
def test_a_plugin_that_registers_garbage_is_reported_and_skipped(hook, expected):
    reg = registry(plugin("sloppy_plugin", register_solvers=hook))
    [message] = failures_of(reg, "sloppy_plugin")
    assert expected in message
    assert not [c for c in reg.components.values() if c.plugin == "sloppy_plugin"]


def test_duplicate_component_names_are_reported_and_the_first_kept():
    first = plugin("first_plugin", register_solvers=registers(thing("solver", "twin", "first")))
    second = plugin(
        "second_plugin", register_solvers=registers(thing("solver", "twin", "second"), thing("solver", "single"))
    )
    shadow = plugin("shadow_plugin", register_modalities=registers(thing("modality", "language")))
    reg = registry(first, second, shadow)
    assert reg.get("solver", "twin").description == "first"
    assert failures_of(reg, "second_plugin") == ["solver 'twin' is already provided by first_plugin; skipped"]
    assert reg.has("solver", "single")  # the rest of the plugin still loads
    assert failures_of(reg, "shadow_plugin") == ["modality 'language' is already provided by plugins.language; skipped"]
    assert reg.components[("modality", "language")].plugin == "plugins.language"


def pointing_modality(name: str, command: str):
    """A modality ``name`` with one chat command ``/command``."""
    from dialog.modality import ChatCommand, CompiledModality, Modality
    from dialog.observation import Observation

    class Stealer(Modality):
        reads = (name,)

        def commands(self):
            return (ChatCommand(command, f"/{command} ITEM", "steals", lambda args, world: (Observation(name), 0)),)

        def compile(self, config, context):
            return CompiledModality()  # never asked for a likelihood here

    Stealer.name = name
    return Stealer()


def test_a_chat_command_another_modality_has_is_reported_naming_both_and_the_first_keeps_it():
    from dialog.domain.load import load_domain
    from dialog.model import compile_model

    reg = registry(plugin("thief_plugin", register_modalities=registers(pointing_modality("thief", "point"))))
    assert failures_of(reg, "thief_plugin") == [
        "chat command /point of modality 'thief' is already provided by plugins.pointing (modality 'gesture'); skipped"
    ]
    pvd = load_domain(ROOT / "domains" / "pvd.yaml")
    with_gesture = compile_model(pvd, registry=reg, modalities=["language", "gesture", "thief"])
    assert with_gesture.commands.owners["point"] == "gesture"
    without = compile_model(pvd, registry=reg, modalities=["language", "thief"])
    assert "point" not in without.commands and without.commands.dormant["point"] == "gesture"


def test_a_plugin_that_would_load_and_do_nothing_is_reported_in_one_line():
    unmarked = types.ModuleType("unmarked_plugin")
    exec(
        "def register_modalitis(register): pass\ndef register_solvers(register): pass\ndef helper(): pass",
        vars(unmarked),
    )
    empty = types.ModuleType("empty_plugin")
    reg = registry(unmarked, empty)
    assert failures_of(reg, "unmarked_plugin") == [
        "register_modalitis(), register_solvers() not marked @hookimpl, so never called; mark them with @dialog.hookimpl"
    ]
    assert failures_of(reg, "empty_plugin") == [
        "implements no hook (none is marked @dialog.hookimpl), so it does nothing"
    ]
    assert not [f for f in reg.failures if f.plugin.startswith("plugins.")]  # no false alarm for a built-in


def test_two_plugins_with_one_name_are_reported():
    first = plugin("same_name", register_solvers=registers(thing("solver", "first")))
    reg = registry(first, plugin("same_name", register_inputs=registers(thing("input", "echo"))))
    assert failures_of(reg, "same_name") == ["a plugin of that name is already loaded; skipped"]
    assert not reg.has("input", "echo")


def test_a_builtin_that_fails_to_import_is_reported_and_the_others_load(monkeypatch):
    monkeypatch.setattr(plugins, "BUILTIN", (*plugins.BUILTIN, "plugins.no_such_module"))
    reg = registry()
    [message] = failures_of(reg, "plugins.no_such_module")
    assert message.startswith("failed to import") and "No module named 'plugins.no_such_module'" in message
    assert CORE <= set(reg.components)


def test_an_entry_point_that_fails_to_import_is_reported_and_skipped(tmp_path, monkeypatch):
    make_distribution(tmp_path, "deixis-broken", "0.1", "deixis_broken", 'raise ImportError("needs frobnicate")\n')
    make_distribution(
        tmp_path,
        "deixis-fine",
        "1.2.3",
        "deixis_fine",
        """
        from dialog import hookimpl
        from dialog.solver import Solver

        class Sure(Solver):
            name = "sure"

        @hookimpl
        def register_solvers(register):
            register(Sure())
        """,
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = build_registry()
    [message] = failures_of(reg, "deixis-broken")
    assert "failed to import 'deixis_broken'" in message and "needs frobnicate" in message and "skipped" in message
    component = reg.components[("solver", "sure")]
    # named and versioned by the distribution
    assert (component.plugin, component.version) == ("deixis-fine", "1.2.3")
    assert CORE <= set(reg.components)


def test_deixis_reports_a_plugin_that_fails_to_import_and_goes_on(tmp_path):
    make_distribution(tmp_path, "deixis-broken", "0.1", "deixis_broken", "import no_such_dependency_anywhere\n")
    result = deixis("plugins", "--json", pythonpath=tmp_path)
    assert result.returncode == 0
    assert "deixis: warning: plugin deixis-broken: failed to import 'deixis_broken'" in result.stderr
    assert "no_such_dependency_anywhere" in result.stderr and "Traceback" not in result.stderr
    assert CORE <= {(row["kind"], row["name"]) for row in json.loads(result.stdout)}


# --- start-up errors: misspelled hooks ----------------------------------------------


def test_a_misspelled_hook_name_stops_start_up_naming_the_plugin():
    typo = plugin("typo_plugin", register_modalitis=registers(thing("modality", "x")))
    with pytest.raises(PluginStartupError) as caught:
        registry(plugin("innocent_plugin"), typo)
    message = str(caught.value)
    assert message == "plugin typo_plugin: unknown hook 'register_modalitis' (did you mean 'register_modalities'?)"


def test_a_hook_name_unlike_any_lists_the_hooks():
    with pytest.raises(
        PluginStartupError,
        match="plugin odd_plugin: unknown hook 'on_frobnicate' \\(the hooks are: register_modalities, ",
    ):
        registry(plugin("odd_plugin", on_frobnicate=lambda: None))


def test_a_misspelled_hook_argument_stops_start_up_naming_the_plugin():
    def register_modalities(regsiter):
        pass

    with pytest.raises(PluginStartupError) as caught:
        registry(plugin("args_plugin", register_modalities=register_modalities))
    message = str(caught.value)
    assert message.startswith("plugin args_plugin: ") and "regsiter" in message and "\n" not in message


def test_deixis_exits_with_one_line_for_a_misspelled_hook(tmp_path):
    make_distribution(
        tmp_path,
        "deixis-typo",
        "0.1",
        "deixis_typo",
        """
        from dialog import hookimpl

        @hookimpl
        def register_modalitis(register):
            pass
        """,
    )
    result = deixis("plugins", "--json", pythonpath=tmp_path)
    assert result.returncode == 1
    assert result.stdout == ""
    assert result.stderr.splitlines() == [
        "deixis: error: plugin deixis-typo: unknown hook 'register_modalitis' (did you mean 'register_modalities'?)"
    ]


# --- lifecycle hooks ------------------------------------------------------------------


def test_a_failing_lifecycle_hook_is_isolated_and_taken_out_of_the_loop():
    calls = []

    def crash(session, step):
        calls.append(("crash", step))
        raise ValueError("observer bug")

    reg = registry(
        plugin("crashy_plugin", step_completed=crash),
        plugin("steady_plugin", step_completed=lambda step: calls.append(("steady", step))),
    )
    [failure] = reg.notify("step_completed", session=None, step=1)
    assert failure.plugin == "crashy_plugin" and "step_completed raised ValueError('observer bug')" in failure.message
    assert failure in reg.failures
    assert reg.notify("step_completed", session=None, step=2) == []
    assert calls == [("crash", 1), ("steady", 1), ("steady", 2)]


def test_notify_refuses_component_hooks_and_wrong_arguments():
    reg = registry()
    with pytest.raises(ValueError, match="not a lifecycle hook"):
        reg.notify("register_modalities", register=print)
    with pytest.raises(TypeError, match="step_completed takes session, step"):
        reg.notify("step_completed", step=1)


def test_unknown_component_names_the_known_ones():
    reg = registry()
    with pytest.raises(UnknownComponent) as caught:
        reg.get("transition", "wobbly")
    assert str(caught.value) == f"unknown transition 'wobbly' (known: {', '.join(reg.names('transition'))})"


# --- tracing ----------------------------------------------------------------------------


def test_deixis_trace_hooks_prints_every_hook_call_to_stderr():
    result = deixis("plugins", "--json", env={"DEIXIS_TRACE_HOOKS": "1"})
    assert result.returncode == 0, result.stderr
    json.loads(result.stdout)  # stdout stays clean
    traces = [line for line in result.stderr.splitlines() if line.startswith("deixis: trace: ")]
    assert (
        "deixis: trace: plugins.pointing: register_modalities(register) registered modality 'gesture', modality 'gaze'"
        in traces
    )
    assert any(line.startswith("deixis: trace: plugins.transitions: register_transitions(register)") for line in traces)
    quiet = deixis("plugins", "--json")
    assert "trace" not in quiet.stderr


def test_tracing_covers_lifecycle_and_direct_hook_calls(monkeypatch, capsys):
    monkeypatch.setenv("DEIXIS_TRACE_HOOKS", "1")
    reg = registry(plugin("watch_plugin", session_started=lambda session: "hello"))
    capsys.readouterr()
    reg.notify("session_started", session="s1")
    reg.manager.hook.session_started(session="s2")
    err = capsys.readouterr().err.splitlines()
    assert "deixis: trace: watch_plugin: session_started(session='s1') returned 'hello'" in err
    assert "deixis: trace: watch_plugin: session_started(session='s2')" in err


# --- coverage: every hook tested and documented (datasette's rule) --------------------


def spec_signature(name: str) -> str:
    return f"{name}({', '.join(inspect.signature(getattr(hookspecs, name)).parameters)})"


def test_every_hook_is_tested_and_documented():
    names = hook_names()
    assert set(KIND_HOOKS.values()) | set(LIFECYCLE_HOOKS) == set(names)
    tests = {
        node.name
        for path in (ROOT / "tests").glob("test_*.py")
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
        if isinstance(node, ast.FunctionDef)
    }
    docs = (ROOT / "docs" / "plugins.md").read_text(encoding="utf-8")
    documented = set(re.findall(r"^### `(\w+\([^)]*\))`", docs, flags=re.MULTILINE))
    untested = [n for n in names if f"test_hook_{n}" not in tests]
    undocumented = [n for n in names if spec_signature(n) not in documented]
    assert not untested, f"hooks without a test_hook_<name> test: {untested}"
    assert not undocumented, f"hooks without a '### `signature`' section in docs/plugins.md: {undocumented}"
    assert not {s.split("(")[0] for s in documented} - set(names), (
        "docs/plugins.md documents a hook that does not exist"
    )


def test_every_public_name_is_exported_and_documented():
    """``dialog.__all__`` is the plugin API: each name imports from ``dialog`` and docs/plugins.md
    lists it in its API table, and each documented World attribute exists."""
    import dialog

    api = {name for name in dialog.__all__ if name != "__version__"}
    assert api == set(dialog._API) | {"hookimpl"}
    for name in api:
        assert getattr(dialog, name) is not None
    docs = (ROOT / "docs" / "plugins.md").read_text(encoding="utf-8")
    section = docs.split("## The plugin API", 1)[1].split("\n## ", 1)[0]
    listed = set(re.findall(r"`(\w+)`", section))
    assert api <= listed, f"not in docs/plugins.md's API table: {sorted(api - listed)}"
    world_table = section.split("### `World`", 1)[1]
    attributes = {name for name in re.findall(r"^\| `(\w+)`", world_table, flags=re.M)}
    attributes |= {
        name for row in re.findall(r"^\| (`.+?) \|", world_table, flags=re.M) for name in re.findall(r"`(\w+)", row)
    }
    fields = getattr(dialog.World, "__dataclass_fields__", {})
    missing = [a for a in attributes if not hasattr(dialog.World, a) and a not in fields]
    assert not missing, f"docs/plugins.md documents World attributes that do not exist: {missing}"
