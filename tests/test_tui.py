"""The TUI, driven by Textual's Pilot against live sessions (harlequin's functional tests).

Each test runs the app headless at 80×24 on a shipped domain, with the session loop in
its thread worker at the domain's rate, and waits for what it expects to appear.
Expected names and numbers are derived from the model, not pasted.
"""

from __future__ import annotations

import asyncio
import io
import subprocess
import sys
import wave
from dataclasses import replace

import pytest
from rich.console import Console
from textual.binding import Binding

from dialog.actions import WAIT
from dialog.commands import main
from dialog.domain.errors import DomainError
from dialog.errors import UserError
from dialog.session.setup import SessionSettings
from dialog.speech.asr import EngineUnavailable
from plugins.tui import app as tui_app
from plugins.tui.app import DeixisApp
from plugins.tui.belief import bar
from plugins.tui.canvas import BRAILLE, Canvas
from plugins.tui.feedback import FeedbackScreen
from plugins.tui.help import HelpScreen, help_text
from plugins.tui.live import numbered_log
from plugins.tui.messages import BeliefUpdated, Decided, Observed
from plugins.tui.switches import cycle
from plugins.tui.tablemap import ray_end
from plugins.tui.transcript import PAUSE_S

VOICE_ONLY = "tests/fixtures/voice_only.yaml"
TIMEOUT_S = 8.0


# helpers ---------------------------------------------------------------------------
def transcript(app) -> str:
    """The transcript as one line of words (lines wrap at the panel's width)."""
    return " ".join(" ".join(strip.text.split()) for strip in app.transcript.lines)


async def until(pilot, condition, what: str, timeout: float = TIMEOUT_S) -> None:
    """Let the app run until ``condition()`` holds; fail saying ``what`` never happened."""
    for _ in range(int(timeout / 0.02)):
        if condition():
            return
        await pilot.pause(0.02)
    raise AssertionError(f"timed out waiting for {what}; transcript:\n{transcript(pilot.app)}")


async def started(pilot) -> None:
    await until(
        pilot,
        lambda: pilot.app.live is not None and "trial 1" in transcript(pilot.app),
        "the first trial",
    )
    await until(pilot, lambda: pilot.app.beliefs.belief, "the first belief")


async def say(pilot, line: str, typed: bool = False) -> None:
    """Enter ``line`` in the chat box, key by key if ``typed`` (slower), else pasted in one go."""
    if typed:
        await pilot.press(*line)
    else:
        pilot.app.chat.value = line
    await pilot.press("enter")


def drive(scenario, settings: SessionSettings | None = None, messages: list | None = None, **options):
    """Run ``scenario(pilot)`` on a fresh app; ``messages`` collects every message dispatched."""
    app = DeixisApp(settings or SessionSettings("pvd"), **{"steady": True, **options})
    hook = messages.append if messages is not None else None

    async def run() -> None:
        async with app.run_test(size=(80, 24), message_hook=hook) as pilot:
            await started(pilot)
            await scenario(pilot)

    asyncio.run(run())
    return app


def uniform(belief: dict[str, float]) -> bool:
    return max(belief.values()) - min(belief.values()) < 1e-9


async def ask_for_a_glass(pilot, typed: bool = False) -> str:
    """Say "the glass" and wait for the robot's question; the id of the item it asks about."""
    app = pilot.app
    await say(pilot, "the glass", typed)
    await until(pilot, lambda: "robot" in transcript(app), "the robot's question")
    return app.decision.decided.item


# a request, an answer ----------------------------------------------------------------
def test_a_request_moves_the_bars_and_the_robot_asks():
    async def scenario(pilot):
        app = pilot.app
        asked = await ask_for_a_glass(pilot, typed=True)
        world = app.live.model.world
        glasses = [item.id for item in world.items if "glass" in item.words]
        belief = app.beliefs.belief
        assert {asked} <= set(glasses)
        assert all(belief[g] > 0.4 for g in glasses) and sum(belief[g] for g in glasses) > 0.95
        text = transcript(app)
        assert "you the glass" in text
        assert app.live.model.feedback["highlight"].describe(world.index(asked)) in text
        decided = app.decision.decided
        assert decided.kind == "highlight" and decided.values[decided.label] == max(decided.values.values())
        assert app.map.asked == ("highlight", world.index(asked))
        rendered = app.decision.render().plain.splitlines()
        assert rendered[0] == "waiting for your answer"
        assert rendered[1].startswith("▶ " + decided.label) and len(rendered) > 2

    drive(scenario)


def test_yes_makes_the_robot_pick_the_item_it_asked_about():
    async def scenario(pilot):
        app = pilot.app
        asked = await ask_for_a_glass(pilot)
        await say(pilot, "yes")
        name = app.live.model.world.items[app.live.model.world.index(asked)].display_name
        await until(pilot, lambda: f"picks {name}" in transcript(app), "the pick")
        await until(pilot, lambda: "trial 2" in transcript(app), "the next trial")
        await until(pilot, lambda: uniform(app.beliefs.belief), "the new trial's uniform belief")
        assert "trial 1 done" in transcript(app)
        assert app.map.asked is None and app.map.rays == {}

    drive(scenario)


def test_no_turns_the_robot_to_the_other_glass():
    async def scenario(pilot):
        app = pilot.app
        asked = await ask_for_a_glass(pilot)
        world = app.live.model.world
        other = next(i for i in world.items if "glass" in i.words and i.id != asked)
        await say(pilot, "no")

        def after_no() -> str:
            return transcript(app).partition("you no")[2]

        await until(pilot, lambda: "robot" in after_no(), "the robot's next action")
        assert other.display_name in after_no()
        assert world.items[world.index(asked)].display_name not in after_no()

    drive(scenario)


def test_bad_lines_are_answered_in_the_transcript_and_go_no_further():
    lines = ["/point cup", "/point", "/nod yes"]

    async def scenario(pilot):
        app = pilot.app
        for line in lines:
            await say(pilot, line)
        text = transcript(app)
        assert "error /point cup: unknown item 'cup'" in text
        assert "error /point: /point needs an item id" in text
        assert "error /nod yes: unknown command /nod" in text
        assert "you " not in text
        await pilot.pause(0.3)
        assert uniform(app.beliefs.belief) and app.decision.decided is None
        assert app.chat.value == ""

    drive(scenario)


def test_a_pointing_ray_is_drawn_on_the_map():
    async def scenario(pilot):
        app = pilot.app
        await say(pilot, "/point marker_2")
        await until(pilot, lambda: "gesture" in app.map.rays, "the pointing ray")
        origin, direction = app.map.rays["gesture"]
        world = app.live.model.world
        assert origin.tolist() == world.hand.tolist()
        assert app.beliefs.belief["marker_2"] == max(app.beliefs.belief.values())
        drawn = app.map.render().plain
        assert any(BRAILLE < ord(c) < BRAILLE + 256 for c in drawn)
        assert "P" in drawn and "R" in drawn and all(str(n) in drawn for n in range(1, world.n + 1))

    drive(scenario)


# keys ----------------------------------------------------------------------------------
def test_new_trial_key_abandons_the_trial_and_resets_the_belief():
    async def scenario(pilot):
        app = pilot.app
        await ask_for_a_glass(pilot)
        await pilot.press("ctrl+n")
        await until(pilot, lambda: "trial 2" in transcript(app), "trial 2")
        assert "trial 1 abandoned" in transcript(app)
        await until(pilot, lambda: uniform(app.beliefs.belief), "a uniform belief")

    drive(scenario)


def test_layout_key_cycles_the_layouts_and_keeps_the_transcript():
    async def scenario(pilot):
        app = pilot.app
        layouts = list(app.live.model.domain.layouts)
        first = app.live
        await say(pilot, "the bowl")
        await pilot.press("ctrl+l")
        await until(pilot, lambda: app.live is not first, "the new session")
        assert app.live.model.world.layout_name == layouts[1] == app.status.status.layout
        assert first.session.stop_event.is_set()
        assert app.map.world is app.live.model.world
        assert "you the bowl" in transcript(app) and f"layout {layouts[1]}" in transcript(app)
        await pilot.press("ctrl+l")
        await until(pilot, lambda: app.live.model.world.layout_name == layouts[0], "the first layout again")

    drive(scenario, SessionSettings("fetch"))


def test_layout_key_on_a_domain_with_one_layout_says_so():
    async def scenario(pilot):
        app = pilot.app
        live = app.live
        await pilot.press("ctrl+l")
        assert "has one layout (table): nothing to switch to" in transcript(app)
        await pilot.pause(0.2)
        assert app.live is live

    drive(scenario)


def test_policy_key_cycles_through_the_solvers():
    async def scenario(pilot):
        app = pilot.app
        solvers = app.live.model.registry.names("solver")
        current = app.live.model.domain.policy.name
        expected = solvers[(solvers.index(current) + 1) % len(solvers)]
        await pilot.press("ctrl+p")
        await until(pilot, lambda: app.status.status.policy == expected, f"policy {expected}")
        assert app.live.settings.policy == expected
        assert f"policy {expected}…" in transcript(app)

    drive(scenario)


def test_feedback_key_toggles_the_kinds_the_robot_may_use():
    async def scenario(pilot):
        app = pilot.app
        kinds = list(app.live.model.domain.feedback)
        before = list(app.live.model.feedback)
        await pilot.press("ctrl+f")
        await until(pilot, lambda: isinstance(app.screen, FeedbackScreen), "the feedback picker")
        await pilot.press("1", "enter")
        toggled = [k for k in kinds if (k in before) != (k == kinds[0])]
        await until(pilot, lambda: list(app.status.status.feedback) == toggled, f"feedback {toggled}")
        assert list(app.live.model.feedback) == toggled
        await pilot.press("ctrl+f", "escape")  # escape keeps the kinds
        await pilot.pause(0.2)
        assert list(app.live.model.feedback) == toggled and not isinstance(app.screen, FeedbackScreen)

    drive(scenario)


def test_help_key_shows_the_keys_and_the_chat_commands():
    async def scenario(pilot):
        app = pilot.app
        await pilot.press("f1")
        await until(pilot, lambda: isinstance(app.screen, HelpScreen), "the help screen")
        console = Console(width=100, record=True, file=io.StringIO())
        console.print(help_text(app.screen.keys, app.screen.model))
        shown = console.export_text()
        for usage in (c.usage for c in app.live.model.commands.values()):
            assert usage in shown
        for binding in Binding.make_bindings(app.BINDINGS):
            assert binding.tooltip in shown and app.get_key_display(binding) in shown
        await pilot.press("ctrl+n")  # session keys are off while the help is open
        await pilot.pause(0.2)
        assert "trial 2" not in transcript(app)
        await pilot.press("escape")
        assert not isinstance(app.screen, HelpScreen)

    drive(scenario)


def test_quit_key_stops_the_session():
    lives = []

    async def scenario(pilot):
        lives.append(pilot.app.live)
        await pilot.press("ctrl+q")

    app = drive(scenario)
    assert app.return_code == 0 and lives[0].session.stop_event.is_set()


def test_the_status_line_shows_the_live_step_rate_and_the_decision_time():
    async def scenario(pilot):
        app = pilot.app
        rate = app.live.session.rate_hz
        await until(pilot, lambda: app.status.status.periods_per_s is not None, "a measured step rate")
        assert 0.5 * rate < app.status.status.periods_per_s < 1.5 * rate
        await ask_for_a_glass(pilot)
        assert app.status.status.decision_ms == app.decision.decided.decision_ms > 0
        shown = app.status.render().plain
        assert (
            f"{app.status.status.periods_per_s:.1f} Hz" in shown
            and f"{app.decision.decided.decision_ms:.1f} ms" in shown
        )

    drive(scenario, steady=False)


# the messages ------------------------------------------------------------------------------
def test_stale_beliefs_are_dropped_not_queued():
    messages: list = []
    posted = 100

    async def scenario(pilot):
        app = pilot.app
        app.bridge.detach()  # only the beliefs posted here arrive now
        await pilot.pause(0.2)
        messages.clear()
        ids = app.live.model.item_ids
        for step in range(posted):
            app.beliefs.post_message(BeliefUpdated(step, {i: float(k == step % len(ids)) for k, i in enumerate(ids)}))
        await pilot.pause(0.2)
        assert app.beliefs.belief == {i: float(k == (posted - 1) % len(ids)) for k, i in enumerate(ids)}

    drive(scenario, messages=messages)
    shown = [m for m in messages if isinstance(m, BeliefUpdated)]
    assert 1 <= len(shown) < posted


def test_waits_give_way_to_newer_decisions_but_questions_never_do():
    wait = Decided(WAIT, None, "waits", {}, 0.1)
    question = Decided("point", "duck", "points at the duck", {}, 0.1)
    assert wait.can_replace(question) and wait.can_replace(wait)
    assert not question.can_replace(wait)
    assert BeliefUpdated(1, {}).can_replace(BeliefUpdated(2, {})) and not BeliefUpdated(1, {}).can_replace(wait)


# other domains and inputs -------------------------------------------------------------------
def test_a_voice_only_domain_has_no_map_and_no_gestures():
    async def scenario(pilot):
        app = pilot.app
        assert "has no layouts" in app.map.render().plain
        await say(pilot, "/point rye")
        assert "error /point rye: unknown command /point" in transcript(app)
        await say(pilot, "the dark rye bread")
        rye = app.live.model.world.items[app.live.model.world.index("rye")].display_name
        await until(pilot, lambda: f"robot picks {rye}" in transcript(app), "the pick of the rye")

    drive(scenario, SessionSettings(VOICE_ONLY))


def test_microphone_key_reports_a_missing_device_in_one_line(monkeypatch):
    import dialog.speech.audio

    def no_microphone(device=None):
        raise EngineUnavailable("no microphone: the default input device is not available")

    monkeypatch.setattr(dialog.speech.audio, "open_microphone", no_microphone)

    async def scenario(pilot):
        app = pilot.app
        first = app.live
        await pilot.press("ctrl+r")
        await until(pilot, lambda: app.live is not first, "the session without the microphone")
        assert transcript(app).count("error mic: no microphone") == 1
        assert app.status.status.unavailable == ("mic",) and app.status.status.speech == ()
        assert "speech: mic unavailable" in app.status.render().plain
        await say(pilot, "the glass")  # the chat still works
        await until(pilot, lambda: "robot" in transcript(app), "the robot's question")

    drive(scenario)


def test_words_from_a_speech_input_are_one_heard_line_until_a_pause():
    async def scenario(pilot):
        app = pilot.app
        app.bridge.detach()  # only what is posted here arrives now
        for word in ("the", "red", "marker"):
            app.post_message(Observed("speech", {"words": [word]}, "mic"))
        app.post_message(Observed("gaze", {"origin": [0, 2, 1], "direction": [0, -1, -1]}, "mic"))
        await until(pilot, lambda: "heard" in transcript(app), "the heard line", timeout=2 * PAUSE_S + 1)
        assert "heard “the red marker” (mic)" in transcript(app) and "gaze" not in transcript(app)
        assert "gaze" in app.map.rays

    drive(scenario)


def test_speech_from_a_wav_file_is_shown_in_the_status_line(tmp_path):
    pytest.importorskip("pocketsphinx")
    path = tmp_path / "silence.wav"
    with wave.open(str(path), "wb") as wav:
        wav.setnchannels(1), wav.setsampwidth(2), wav.setframerate(16000)
        wav.writeframes(b"\0\0" * 16000)
    settings = SessionSettings("pvd", inputs=[f"wav:{path}"], options={"asr": "pocketsphinx"})

    async def scenario(pilot):
        status = pilot.app.status
        assert status.status.speech == (f"wav:{path}",)
        assert f"speech: wav:{path} (pocketsphinx)" in status.render().plain

    drive(scenario, settings)


# the session's life ----------------------------------------------------------------------------
def test_a_switch_that_cannot_be_built_keeps_the_running_session():
    async def scenario(pilot):
        app = pilot.app
        live = app.live
        app._switch(replace(app.settings, policy="no-such-solver"), "policy no-such-solver")
        await until(pilot, lambda: "kept the running session" in transcript(app), "the failure")
        assert "unknown solver 'no-such-solver'" in transcript(app)
        assert app.live is live and not live.session.stop_event.is_set()
        assert app.wanted == app.settings

    drive(scenario)


def test_a_first_session_that_cannot_be_built_is_a_user_error(monkeypatch):
    opened = []

    def run_headless(self):
        opened.append(self)
        asyncio.run(self.run_async(headless=True))

    monkeypatch.setattr(DeixisApp, "run", run_headless)
    with pytest.raises(UserError, match="no-such-solver"):
        tui_app.run_tui(SessionSettings("pvd", policy="no-such-solver"))
    assert opened[0].return_code == 1
    with pytest.raises(DomainError):  # before the screen opens
        tui_app.run_tui(SessionSettings("no-such-domain"))
    assert len(opened) == 1


def test_when_the_session_ends_the_chat_says_so_and_new_trial_starts_another():
    async def scenario(pilot):
        app = pilot.app
        await ask_for_a_glass(pilot)
        await say(pilot, "yes")
        await until(pilot, lambda: "the session ended (trials)" in transcript(app), "the end")
        assert app.status.status.state == "ended"
        await say(pilot, "the duck")
        assert "no session is running" in transcript(app)
        first = app.live
        await pilot.press("ctrl+n")
        await until(
            pilot,
            lambda: app.live is not first and app.status.status.state == "running",
            "a new session",
        )

    drive(scenario, SessionSettings("pvd", trials=1))


def test_each_session_is_logged_to_its_own_file(tmp_path):
    log = tmp_path / "run.jsonl"

    async def scenario(pilot):
        app = pilot.app
        first = app.live
        await say(pilot, "the glass")
        await pilot.press("ctrl+p")
        await until(pilot, lambda: app.live is not first, "the second session")
        await pilot.pause(0.2)

    drive(scenario, log=str(log))
    second = tmp_path / "run-2.jsonl"
    assert numbered_log(str(log), 2) == str(second)
    assert '"event":"session"' in log.read_text() and '"the","glass"' in log.read_text()
    assert '"event":"session"' in second.read_text()


# the command line ----------------------------------------------------------------------------
def test_deixis_alone_opens_the_tui_on_pvd_and_run_opens_it_on_any_domain(monkeypatch):
    opened = []
    monkeypatch.setattr(tui_app, "run_tui", lambda settings, log=None: opened.append((settings, log)) or 0)
    monkeypatch.setattr("dialog.commands.run.on_a_terminal", lambda: True)
    assert main([]) == 0
    assert main(["run", "fetch", "--layout", "ambiguous", "--log", "x.jsonl"]) == 0
    assert main(["tui", "tabletop"]) == 0
    (alone, _), (fetch, log), (tabletop, _) = opened
    assert alone.domain == "pvd" and alone.inputs == ["text"]
    assert (fetch.domain, fetch.layout, log) == ("fetch", "ambiguous", "x.jsonl")
    assert tabletop.domain == "tabletop"


def test_without_a_terminal_the_tui_says_to_run_headless_and_opens_nothing(monkeypatch, capsys):
    """``deixis | cat`` or ``deixis < file``: one line instead of a TUI drawn into a pipe, waiting forever."""
    opened = []
    monkeypatch.setattr(tui_app, "run_tui", lambda settings, log=None: opened.append(settings) or 0)
    monkeypatch.setattr("dialog.commands.run.on_a_terminal", lambda: False)
    assert main([]) == 1 and main(["run", "fetch"]) == 1 and opened == []
    err = capsys.readouterr().err.splitlines()
    assert err[0] == (
        "deixis: error: the TUI needs a terminal, and standard input or output is not one: for turns from "
        "a pipe or a file use deixis run pvd --headless (--json for JSON lines)"
    )
    assert err[1].endswith("use deixis run fetch --headless (--json for JSON lines)")


def test_importing_every_dialog_module_never_imports_textual():
    code = (
        "import importlib, pkgutil, sys, dialog\n"
        "for info in pkgutil.walk_packages(dialog.__path__, 'dialog.'):\n"
        "    importlib.import_module(info.name)\n"
        "loaded = sorted(m for m in sys.modules if m == 'textual' or m.startswith('textual.'))\n"
        "assert not loaded, loaded\n"
        "print(len([m for m in sys.modules if m.startswith('dialog.')]))\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    assert int(result.stdout) > 20


# drawing ---------------------------------------------------------------------------------------
def test_bars_are_drawn_to_an_eighth_of_a_cell():
    assert bar(0.0, 4) == "    " and bar(1.0, 4) == "████"
    assert bar(0.5, 3) == "█▌ " and bar(1 / 32, 4) == "▏   "


def test_canvas_draws_braille_lines_under_characters():
    canvas = Canvas(3, 1)
    canvas.line(0, 0, 5, 0)
    canvas.put(1, 0, "X")
    assert canvas.to_text().plain == chr(BRAILLE + 0x09) + "X" + chr(BRAILLE + 0x09)


def test_a_ray_ends_where_it_meets_the_table():
    import numpy as np

    end = ray_end(np.array([0.0, 2.0, 1.0]), np.array([0.0, -1.0, -0.5]))
    assert end.tolist() == [0.0, 0.0, 0.0]
    up = ray_end(np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
    assert up[0] > 1.0 and up[2] == 1.0


def test_cycling_wraps_around_and_starts_over_from_an_unknown_choice():
    assert cycle(["a", "b", "c"], "c") == "a" and cycle(["a", "b"], "a") == "b"
    assert cycle(["a", "b"], "policy.json") == "a"


# the TUI tells the truth ----------------------------------------------------------------
def test_a_new_trial_clears_the_decision_panel_after_a_pick_and_after_ctrl_n():
    async def scenario(pilot):
        app = pilot.app
        await ask_for_a_glass(pilot)
        await say(pilot, "yes")
        await until(pilot, lambda: "trial 2" in transcript(app), "the next trial")
        assert app.decision.decided is None
        assert app.decision.render().plain.startswith("trial 2: no decision yet")
        assert "ended with pick(" in app.decision.render().plain
        await say(pilot, "the marker")
        await until(pilot, lambda: app.decision.decided is not None, "a question in trial 2")
        await pilot.press("ctrl+n")
        await until(pilot, lambda: "trial 3" in transcript(app), "the abandoned trial's successor")
        assert app.decision.decided is None

    drive(scenario)


def test_transcript_lines_wrap_and_are_never_clipped_once_it_scrolls():
    async def scenario(pilot):
        app = pilot.app
        for trial in range(2, 10):  # more than the panel holds: it scrolls
            await say(pilot, "the duck")
            await until(pilot, lambda t=trial: f"trial {t}" in transcript(app), f"trial {trial}")
        log = app.transcript
        assert log.max_scroll_y > 0
        assert log.virtual_size.width <= log.scrollable_content_region.width
        assert all(strip.cell_length <= log.scrollable_content_region.width for strip in log.lines)

    drive(scenario)


def test_long_item_names_are_shortened_with_an_ellipsis_and_stay_aligned(tmp_path):
    domain = tmp_path / "long.yaml"
    domain.write_text(
        "name: long\nitems:\n"
        "  - {id: a, name: an extraordinarily long item name indeed, words: [long]}\n"
        "  - {id: b, name: 短い名前の品物です, words: [short]}\n"
        "modalities:\n  language: {}\n"
    )

    async def scenario(pilot):
        app = pilot.app
        from rich.cells import cell_len

        lines = app.beliefs.render().plain.splitlines()
        assert "…" in lines[0] and "短い" in lines[1]
        assert len({cell_len(line) for line in lines}) == 1  # the bars and numbers line up

    drive(scenario, SessionSettings(str(domain)))


def test_what_the_robot_did_not_understand_is_in_the_transcript():
    async def scenario(pilot):
        app = pilot.app
        await say(pilot, "the banana")
        await until(pilot, lambda: "moved nothing" in transcript(app), "the note")
        assert "“the banana” moved nothing: no word the robot knows" in transcript(app)
        assert app.decision.decided is None  # it opened no trial: the robot has nothing to act on

    drive(scenario)


def test_markup_and_control_characters_from_a_person_or_a_file_are_shown_as_text(tmp_path):
    domain = tmp_path / "hostile.yaml"
    domain.write_text(
        "name: hostile\nitems:\n"
        '  - {id: a, name: "[/x] glass \\e[2J", words: [glass, tumbler]}\n'
        '  - {id: b, name: "[link=https://x]cup[/link]", words: [glass, cup]}\n'
        "modalities:\n  language: {}\n  response: {model: pvd}\nfeedback:\n  speak: {}\n"
    )

    async def scenario(pilot):
        app = pilot.app
        await say(pilot, "tumbler [/bold] \x1b]0;pwned\x07")
        await until(pilot, lambda: "robot" in transcript(app), "the robot's question")
        text = transcript(app)
        assert "[/bold]" in text and "\\x1b]0;pwned\\x07" in text and "\x1b" not in text
        bars = app.beliefs.render().plain
        assert "[/x] glass" in bars and "[link=https" in bars and "\x1b" not in bars  # names cut with "…"
        assert "\x1b" not in app.decision.render().plain

    drive(scenario, SessionSettings(str(domain)))


def test_the_kitchen_starts_a_request_from_what_was_handed_over_before():
    """After flour and sugar are handed over, the next trial's bars start from the bigram's prior."""

    async def scenario(pilot):
        app = pilot.app
        for trial, request in ((2, "the all-purpose flour"), (3, "the white sugar")):
            await say(pilot, request)
            await until(pilot, lambda t=trial: f"trial {t}" in transcript(app), f"trial {trial}")
        await until(pilot, lambda: "from bigram" in str(app.beliefs.border_title), "the prior in the bars")
        belief = app.beliefs.belief
        assert max(belief.values()) > 3 * min(belief.values())  # not uniform before anything is said
        assert "trial 3, from bigram after white_sugar" in transcript(app)

    drive(scenario, SessionSettings("kitchen"))
