"""Plugins written from docs/plugins.md alone: its example modules, installed as a pip would
install them (one module, one entry point each), on a shipped domain with ``--modalities``."""

from __future__ import annotations

import asyncio
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = (ROOT / "docs" / "plugins.md").read_text(encoding="utf-8")
SLOW = "deixis-slow-taps"  # the docs' separate person for the tap modality, left out where the tap's own is shown


def example(module: str) -> str:
    """The code block of docs/plugins.md that begins ``# MODULE.py``."""
    found = re.search(rf"```python\n(# {module}\.py.*?)```", DOCS, flags=re.S)
    assert found, f"docs/plugins.md has no example {module}.py"
    return found.group(1)


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """A folder with the docs' tap modality, tablet source and hello command as installed distributions."""
    site = tmp_path_factory.mktemp("site")
    for module, name in (
        ("deixis_tap", "deixis-tap"),
        ("deixis_tablet", "deixis-tablet"),
        ("deixis_hello", "deixis-hello"),
        ("deixis_slow_taps", "deixis-slow-taps"),
    ):
        (site / f"{module}.py").write_text(example(module), encoding="utf-8")
        info = site / f"{name.replace('-', '_')}-0.1.0.dist-info"
        info.mkdir()
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1.0\n")
        entry = module.removeprefix("deixis_").replace("_", "-")
        (info / "entry_points.txt").write_text(f"[deixis]\n{entry} = {module}\n")
    return site


def deixis(*args: str, site: Path, stdin: str | None = None, disable: str = "") -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "DEIXIS_TRACE_HOOKS")}
    env["PYTHONPATH"] = str(site)
    env["DEIXIS_DISABLE_PLUGINS"] = disable
    return subprocess.run(
        [sys.executable, str(ROOT / "cli.py"), *args],
        cwd=ROOT,
        env=env,
        input=stdin,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_every_docs_plugin_is_listed_with_its_distribution(site):
    listed = {
        (row["kind"], row["name"], row["plugin"]) for row in json.loads(deixis("plugins", "--json", site=site).stdout)
    }
    assert {
        ("modality", "tap", "deixis-tap"),
        ("input", "tablet", "deixis-tablet"),
        ("command", "hello", "deixis-hello"),
        ("behaviour", "tap", "deixis-slow-taps"),
    } <= listed


def test_the_tap_modality_on_a_shipped_domain_in_a_script(site):
    done = deixis(
        "script", "pvd", "--modalities", "language,response,tap", "--json", "the glass", "/tap glass_2", site=site
    )
    assert done.returncode == 0, done.stderr
    first, second = (json.loads(line) for line in done.stdout.splitlines())
    assert first["belief"]["glass_1"] == pytest.approx(first["belief"]["glass_2"])
    assert second["belief"]["glass_2"] > 0.8  # a tap at 0.9 accuracy (the docs' default)
    bad = deixis("script", "pvd", "--modalities", "language,response,tap", "/tap cup", site=site)
    assert bad.returncode == 1 and "unknown item 'cup'" in bad.stdout


def test_the_tap_modality_in_simulation_as_the_docs_show_it(site):
    """The docs' two ``deixis simulate`` runs print the rows docs/plugins.md shows; the person taps."""
    block = DOCS.split("$ deixis simulate pvd --modalities language,response,tap --trials 36\n", 1)[1]
    with_rows, without = block.split("```", 1)[0].split(
        "$ deixis simulate pvd --modalities language,response --trials 36\n"
    )
    shown = [with_rows.splitlines()[1], without.splitlines()[0]]  # the row under each header
    runs = {}
    for modalities, row in zip(("language,response,tap", "language,response"), shown, strict=True):
        done = deixis("simulate", "pvd", "--modalities", modalities, "--trials", "36", site=site, disable=SLOW)
        assert done.returncode == 0, done.stderr
        assert row.split() in [line.split() for line in done.stdout.splitlines()], done.stdout
        as_json = deixis(
            "simulate", "pvd", "--modalities", modalities, "--trials", "36", "--json", site=site, disable=SLOW
        )
        runs[modalities] = json.loads(as_json.stdout)
    tapping, talking = runs["language,response,tap"], runs["language,response"]
    assert tapping["modalities"] == ["language", "response", "tap"]
    # a tap in 30 % of the 14 Hz steps, 0.9 on the wanted item: picked within a second, before
    # the person's first word is heard (its length and the recogniser's 1.0 s)
    assert tapping["mean_time_s"] < 1.0 < talking["mean_time_s"]
    assert tapping["accuracy"] > talking["accuracy"]


def test_a_separate_plugins_person_makes_the_taps_in_simulation(site):
    """With deixis-slow-taps installed the simulated person taps once, 1.5 s into each trial, instead
    of the tap modality's own sampler (a tap in 30 % of steps): with nothing else to go on, no
    trial ends before that tap."""
    done = deixis("simulate", "pvd", "--modalities", "tap", "--trials", "12", "--json", site=site)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["mean_time_s"] >= 1.5
    env_off = deixis(
        "simulate", "pvd", "--modalities", "tap", "--trials", "12", "--json", site=site, disable="deixis-slow-taps"
    )
    assert env_off.returncode == 0, env_off.stderr
    assert json.loads(env_off.stdout)["mean_time_s"] < 1.5  # the modality's own sampler taps at once


def test_the_tablet_source_streams_taps_into_a_headless_run(site, tmp_path):
    taps = tmp_path / "taps.txt"
    taps.write_text("0.1 marker_2\n0.2 marker_2\n")
    log = tmp_path / "tablet.jsonl"
    done = deixis(
        "run",
        "pvd",
        "--headless",
        "--modalities",
        "language,response,tap",
        "--input",
        f"tablet:{taps}",
        "--trials",
        "1",
        "--log",
        str(log),
        site=site,
    )
    assert done.returncode == 0, done.stderr
    events = [json.loads(line) for line in log.read_text().splitlines()]
    assert events[0]["sensors"]["tap"] == "streamed"
    assert any(e["event"] == "trial" and e["status"] == "picked" and e["item"] == "marker_2" for e in events)


def test_the_hello_command_runs(site):
    done = deixis("hello", "pvd", site=site)
    assert done.returncode == 0 and "yellow duck" in done.stdout


def test_the_tap_modality_in_the_tui(site, monkeypatch):
    from dialog import registry as registry_module
    from dialog.session.setup import SessionSettings
    from plugins.tui.app import DeixisApp

    monkeypatch.syspath_prepend(str(site))
    registry = registry_module.build_registry()
    monkeypatch.setattr(registry_module, "default_registry", lambda: registry)
    monkeypatch.setattr("dialog.model.default_registry", lambda: registry)
    app = DeixisApp(SessionSettings("pvd", modalities=["language", "response", "tap"]), steady=True)

    async def talk() -> None:
        async with app.run_test(size=(100, 30)) as pilot:
            for _ in range(400):
                if app.live is not None:
                    break
                await pilot.pause(0.02)
            app.chat.value = "/tap duck"
            await pilot.press("enter")
            for _ in range(400):
                if "picks" in said():
                    break
                await pilot.pause(0.02)
            app.live.stop()

    def said() -> str:
        return " ".join(strip.text for strip in app.transcript.lines)

    asyncio.run(talk())
    assert "robot picks yellow duck" in said()  # the tap was evidence enough (0.9 on the duck)
