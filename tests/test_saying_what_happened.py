"""What the front ends tell a person: how a trial ended, what moved nothing (quoted as typed, and
in a domain that cannot read it), what the robot waits for, and the chat box's hint.

The same observation is said the same way in ``deixis script``, ``deixis run --headless`` (the
headless printer) and the TUI (its bridge from events to messages).
"""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path
from typing import get_args

from rich.console import Console

from dialog.commands import main
from dialog.domain.load import load_domain
from dialog.model import compile_model
from dialog.session.console import HeadlessPrinter
from dialog.session.events import TRIAL_ENDINGS, TrialEvent
from plugins.tui.app import chat_hint, short_usage
from plugins.tui.bridge import event_message
from tests.test_output import domain_with

ROOT = Path(__file__).resolve().parent.parent
PVD = ROOT / "domains" / "pvd.yaml"


def printed(*records) -> list[str]:
    console = Console(record=True, width=200, file=io.StringIO())
    printer = HeadlessPrinter(console)
    for record in records:
        printer(record)
    return console.export_text().splitlines()


def pvd_with(tmp_path: Path, modalities: dict) -> Path:
    """The shipped PVD domain with these modalities alone."""
    return domain_with(tmp_path, lambda data: data.update(modalities=modalities), "changed.yaml")


def headless(domain: Path | str, turns: str, *extra: str) -> str:
    done = subprocess.run(
        [sys.executable, "cli.py", "run", str(domain), "--headless", *extra],
        cwd=ROOT,
        input=turns,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


# --- how a trial ended ------------------------------------------------------------------


def test_every_status_a_trial_can_end_with_is_said_as_what_it_is():
    endings = set(get_args(TrialEvent.model_fields["status"].annotation)) - {"started"}
    assert endings == set(TRIAL_ENDINGS)
    for status in endings:
        record = {"event": "trial", "t": 2.0, "status": status, "trial": 2, "duration_s": 16.4, "item": None}
        if status == "picked":
            record["item"] = "glass_1"
        [line] = printed(record)
        assert f"trial 2 {TRIAL_ENDINGS[status]}" in line and "after 16.4 s" in line
        assert ("timed out" in line) == (status == "timeout")
    assert printed({"event": "trial", "t": 1, "status": "abandoned", "trial": 2, "duration_s": 1.0})[0].endswith(
        "trial 2 abandoned after 1.0 s"
    )


# --- what moved nothing, as typed -------------------------------------------------------


def test_script_quotes_a_command_that_moved_nothing_as_it_was_typed(capsys, tmp_path):
    single = tmp_path / "single.yaml"
    single.write_text(
        "name: single\nitems:\n  - {id: wrench, words: [wrench]}\n"
        "layouts:\n  bench:\n    items: {wrench: [0.0, 0.5, 0.02]}\n"
        "    person: {head: [0.0, 1.8, 1.0], hand: [0.1, 1.4, 0.6]}\n    robot: {face: [0.0, 0.0, 0.9]}\n"
        "modalities:\n  language: {}\n  gesture: {sigma: 0.1}\n",
        encoding="utf-8",
    )
    assert main(["script", str(single), "/POINT   wrench the"]) == 0
    out = capsys.readouterr().out
    # a point at the only item tells no item apart, but it is the request (``refers_to_an_item``)
    assert "no evidence: '/POINT wrench': it favours no item over another, but the robot takes it as the request" in out
    assert "no evidence: 'the': no word the robot knows" in out


def test_words_in_a_domain_without_language_are_said_to_move_nothing(capsys, tmp_path):
    gestures = pvd_with(tmp_path, {"gesture": {"sigma": 0.06}})
    assert main(["script", str(gestures), "the glass", "yes"]) == 0
    out = capsys.readouterr().out
    assert "no evidence: 'the glass': this session has no language modality" in out
    assert "no evidence: 'yes': this session has no language modality" in out


def test_an_answer_with_nothing_to_read_answers_says_so(capsys, tmp_path):
    words_only = pvd_with(tmp_path, {"language": {}})
    assert main(["script", str(words_only), "yes"]) == 0
    assert "no evidence: 'yes': an answer, but this session has no response modality" in capsys.readouterr().out


def test_a_headless_run_says_words_moved_nothing_in_a_domain_that_cannot_read_them(tmp_path):
    out = headless(pvd_with(tmp_path, {"gesture": {"sigma": 0.06}}), "the glass\n")
    assert "moved nothing 'the glass' (text): this session has no language modality" in out
    assert "error" not in out  # a person's words are not a source's fault


def test_the_tui_quotes_what_moved_nothing_as_the_event_says_it_was_typed():
    observation = {"kind": "nod", "data": {"nod": False}, "time": 1.0, "source": "tui"}
    record = {"event": "no_evidence", "step": 1, "t": 1.0, "observation": observation, "reason": "why"}
    assert event_message({**record, "said": "/shake"}).said == "/shake"
    assert event_message(record).said == "/nod"  # an older log's event: the kind is all there is


def test_the_session_event_says_what_was_typed(tmp_path):
    from dialog.session.log import read_log

    log = tmp_path / "log.jsonl"
    headless("pvd", "the /POINT glass_1 x\n", "--log", str(log))
    said = [record["said"] for record in read_log(log)[0] if record["event"] == "no_evidence"]
    assert said == ["the x"]  # the words around the command: the ray moved the belief


# --- the robot's waits and the header ------------------------------------------------


def wait(t: float, waiting_for: str) -> dict:
    return {"event": "action", "t": t, "action": {"kind": "wait"}, "text": "waits", "waiting_for": waiting_for}


def test_a_wait_is_one_line_when_what_the_robot_waits_for_changes():
    question = {"event": "action", "t": 2.0, "action": {"kind": "point"}, "text": "points at glass_1"}
    lines = printed(
        wait(0.1, "your next turn: say more, point or look"),
        wait(0.2, "your next turn: say more, point or look"),
        question,
        wait(2.1, "your answer"),
        wait(2.2, "your answer"),
    )
    assert [line.split("s ", 1)[1] for line in lines] == [
        "robot waits for your next turn: say more, point or look",
        "robot points at glass_1",
        "robot waits for your answer",
    ]


def test_a_domain_without_layouts_says_it_has_no_positions():
    header = {"event": "session", "domain": "café", "layout": None, "policy": "p", "feedback": [], "rate_hz": 5}
    assert "layout=none (no positions)" in printed(header)[0]


def test_a_headless_run_shows_what_the_robot_waits_for():
    out = headless("tabletop", "the bowl\n")  # two bowls, and a question would cost more than a turn
    assert out.count("robot waits for your next turn: say more, point or look") == 1


# --- the chat box's hint ---------------------------------------------------------------


def test_the_chat_hint_uses_each_commands_own_usage():
    model = compile_model(load_domain(PVD))
    assert chat_hint(model) == "type words, /gaze ITEM, /point ITEM, yes or no · f1 help"
    from dialog.modality import ChatCommand

    def parse(args, world):
        raise AssertionError

    assert short_usage(ChatCommand("nod", "/nod", "a nod", parse)) == "/nod"
    assert short_usage(ChatCommand("nod", "nod your head", "a nod", parse)) == "/nod"
    assert short_usage(ChatCommand("tap", "/tap ITEM [FORCE]", "a tap", parse)) == "/tap ITEM [FORCE]"


def test_the_chat_hint_offers_words_and_answers_only_where_a_modality_reads_them(tmp_path):
    gestures = compile_model(load_domain(pvd_with(tmp_path, {"gesture": {}})))
    assert chat_hint(gestures) == "/point ITEM · f1 help"
    words = compile_model(load_domain(pvd_with(tmp_path, {"language": {}, "gesture": {}})))
    assert chat_hint(words) == "type words, /point ITEM · f1 help"  # nothing reads a yes or a no
