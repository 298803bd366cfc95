"""Snapshots of the TUI's main screens (pytest-textual-snapshot's ``snap_compare``).

The app runs ``steady`` (no live step rate or decision time on screen, no blinking
cursor) at a fixed terminal size. A scripted exchange waits for what it expects and
then stops the session, so nothing moves while the screenshot is taken: the first
decision after a request is the same every run (the planner's seed is fixed and the
belief does not depend on when the request arrives). Update the files under
``tests/__snapshots__/`` with ``pytest tests/test_tui_snapshots.py --snapshot-update``
and look at them before committing.
"""

from __future__ import annotations

from dialog.session.setup import SessionSettings
from plugins.tui.app import DeixisApp

VOICE_ONLY = "tests/fixtures/voice_only.yaml"


def transcript(app) -> str:
    return " ".join(" ".join(strip.text.split()) for strip in app.transcript.lines)


async def until(pilot, condition, what: str, timeout: float = 8.0) -> None:
    for _ in range(int(timeout / 0.02)):
        if condition():
            return
        await pilot.pause(0.02)
    raise AssertionError(f"timed out waiting for {what}; transcript: {transcript(pilot.app)}")


async def started(pilot) -> None:
    app = pilot.app
    await until(pilot, lambda: app.live is not None and "trial 1" in transcript(app), "the first trial")
    await until(pilot, lambda: app.beliefs.belief, "the first belief")


async def freeze(pilot) -> None:
    """Stop the loop, so that the screen stays as it is, once the screen shows the loop's last belief
    (on a loaded machine the bars' messages may still be on their way)."""
    app = pilot.app
    app.live.stop()
    await pilot.pause(0.1)
    session = app.live.session
    await until(pilot, lambda: app.beliefs.belief == session.filter.belief.as_dict(), "the last belief on screen")
    app.bridge.detach()
    await pilot.pause(0.1)


def exchange(*lines: str, wait_for: str = "robot"):
    """A ``run_before`` that says ``lines`` and freezes once the transcript has ``wait_for``."""

    async def run_before(pilot) -> None:
        await started(pilot)
        for line in lines:
            pilot.app.chat.value = line
            await pilot.press("enter")
        await until(pilot, lambda: wait_for in transcript(pilot.app), repr(wait_for))
        await freeze(pilot)

    return run_before


def app(domain: str = "pvd") -> DeixisApp:
    return DeixisApp(SessionSettings(domain), steady=True)


def test_start_screen(snap_compare):
    async def run_before(pilot) -> None:
        await started(pilot)
        await freeze(pilot)

    assert snap_compare(app(), run_before=run_before)


def test_the_robot_asks_back_after_a_request(snap_compare):
    assert snap_compare(app(), run_before=exchange("the glass"))


def test_a_larger_terminal_gives_the_map_and_the_decision_more_room(snap_compare):
    run_before = exchange("the glass /point glass_1")
    assert snap_compare(app(), run_before=run_before, terminal_size=(120, 36))


def test_a_bad_line_is_answered_in_the_transcript(snap_compare):
    assert snap_compare(app(), run_before=exchange("/point cup", wait_for="unknown item"))


def test_help_screen(snap_compare):
    async def run_before(pilot) -> None:
        await started(pilot)
        await freeze(pilot)
        await pilot.press("f1")

    assert snap_compare(app(), run_before=run_before)


def test_feedback_picker(snap_compare):
    async def run_before(pilot) -> None:
        await started(pilot)
        await freeze(pilot)
        await pilot.press("ctrl+f", "1")

    assert snap_compare(app(), run_before=run_before)


def test_a_voice_only_domain(snap_compare):
    assert snap_compare(app(VOICE_ONLY), run_before=exchange("bread"))
