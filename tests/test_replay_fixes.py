"""Replay of a log with no 'end' event (a killed session, a log cut at a line), and every event field's type."""

from __future__ import annotations

import json

import pytest

from dialog.payloads import SHOWN_CHARS
from tests.test_log_replay import count, fails_at_its_line, index_of, replaced, replay_cli, write
from tests.test_log_replay import recorded as recorded  # noqa: F401 (the fixture)

NO_END = "has no 'end' event after this line: the session was killed or the log was cut; replayed up to here"
CUT_LINE = ", but the session has no 'end' event (killed, or the log was cut)"


def summary(lines: list[str]) -> str:
    return f"{count(lines, 'belief')} steps and {count(lines, 'action')} decisions replayed; every step matches"


# a log with no 'end' ---------------------------------------------------------------------------


@pytest.mark.parametrize("where", ["after the header", "after the first step", "after a pick", "before the end"])
def test_a_log_cut_at_a_line_replays_what_it_has_and_says_the_end_is_missing(tmp_path, capsys, recorded, where):
    cut = {
        "after the header": 1,
        "after the first step": index_of(recorded, "belief") + 1,
        "after a pick": index_of(recorded, "trial", status="picked") + 1,
        "before the end": len(recorded) - 1,
    }[where]
    path = write(tmp_path / "log.jsonl", recorded[:cut])  # head -n CUT
    status, out, err = replay_cli(capsys, path)
    assert status == 0  # a killed session's log is supported, as its torn last line is
    assert out == f"{path}: {summary(recorded[:cut])}{CUT_LINE}\n"
    assert err == [f"{path}:{cut}: the session of line 1 {NO_END}"]


def test_a_torn_last_line_also_says_the_end_is_missing(tmp_path, capsys, recorded):
    cut = index_of(recorded, "belief", 5)
    path = write(tmp_path / "log.jsonl", [*recorded[:cut], recorded[cut][:25]], end="")
    status, out, err = replay_cli(capsys, path)
    assert status == 0 and out.endswith(f"{CUT_LINE}\n")
    assert err[0].startswith(f"{path}:{cut + 1}: ") and "torn last line" in err[0]
    assert err[1:] == [f"{path}:{cut}: the session of line 1 {NO_END}"]


def test_several_sessions_cut_in_the_middle_of_one_or_between_them(tmp_path, capsys, recorded):
    cut = index_of(recorded, "action", 1)
    killed = write(tmp_path / "killed.jsonl", [*recorded[:cut], *recorded])  # killed, then a session appended
    status, out, err = replay_cli(capsys, killed)
    assert status == 0 and out.splitlines() == [
        f"{killed}:1: session 1: {summary(recorded[:cut])}{CUT_LINE}",
        f"{killed}:{cut + 1}: session 2: {summary(recorded)}",
    ]
    assert err == [f"{killed}:{cut}: the session of line 1 {NO_END}"]

    second = len(recorded) + 1
    cut_short = write(tmp_path / "cut.jsonl", [*recorded, *recorded[:cut]])  # the second session cut
    status, out, err = replay_cli(capsys, cut_short, "--json")
    result = json.loads(out)
    assert status == 0 and result["ok"]
    assert [(s["line"], s["ended"]) for s in result["sessions"]] == [(1, True), (second, False)]
    assert result["notes"] == err == [f"{cut_short}:{second + cut - 1}: the session of line {second} {NO_END}"]

    between = write(tmp_path / "between.jsonl", [*recorded, recorded[0]])  # cut right after the second header
    status, out, err = replay_cli(capsys, between)
    assert status == 0 and out.splitlines()[1] == f"{between}:{second}: session 2: {summary([])}{CUT_LINE}"
    assert err == [f"{between}:{second}: the session of line {second} {NO_END}"]


def test_a_header_with_nothing_after_it_before_another_session_is_still_a_duplicated_line(tmp_path, capsys, recorded):
    path = write(tmp_path / "log.jsonl", [recorded[0], *recorded])
    status, _, err = replay_cli(capsys, path)
    assert status == 1 and err == [f"{path}:1: a session header with no events after it (a duplicated line?)"]


def test_a_damaged_session_with_no_end_is_a_failure_not_a_note(tmp_path, capsys, recorded):
    index = index_of(recorded, "belief", 3)
    lines = replaced(recorded[: index + 3], index, lambda r: r.update(step="4"))
    path = write(tmp_path / "log.jsonl", lines)
    status, out, err = replay_cli(capsys, path)
    assert status == 1 and out == "" and len(err) == 1 and "step: Input should be a valid integer" in err[0]
    from dialog.commands import main

    assert main(["replay", path, "--json"]) == 1
    (session,) = json.loads(capsys.readouterr().out)["sessions"]
    assert session["ended"] is None  # not known: what came after the damaged line was not read


# every field's type ----------------------------------------------------------------------------


def observation_data(nth: int, **fields):
    """A change to the ``nth`` observation's data (``nth`` 0: "the glass"; 3: the ray at the duck)."""
    return ("observation", nth, lambda r: r["observation"]["data"].update(fields))


# (which line, what is done to it, what the one line on standard error says after "LOG:LINE: ")
FIELDS = {
    "words as a string": (
        *observation_data(0, words="the glass"),
        "the 'observation' event is malformed: observation.data.words: Input should be a valid list, "
        'not a string "the glass"',
    ),
    "a word that is a number": (
        *observation_data(0, words=["the", 7]),
        "observation.data.words.1: Input should be a valid string, not an integer 7",
    ),
    "a confidence that is not one per word": (
        *observation_data(0, confidence=[0.9]),
        "observation.data: Value error, one confidence per word (2), not 1",
    ),
    "a confidence above 1": (
        *observation_data(0, confidence=[0.9, 1.5]),
        "observation.data.confidence.1: Input should be less than or equal to 1, not 1.5",
    ),
    "a ray of two numbers": (
        *observation_data(3, origin=[0.1, 0.2]),
        "observation.data.origin: List should have at least 3 items after validation, not 2",
    ),
    "a ray with a string in it": (
        *observation_data(3, direction=[0.1, "up", 0.3]),
        'observation.data.direction.1: Input should be a valid number, not a string "up"',
    ),
    "a ray with no direction": (
        "observation",
        3,
        lambda r: r["observation"]["data"].pop("direction"),
        "observation.data.direction: Field required",
    ),
    "an observation of no kind": (
        "observation",
        0,
        lambda r: r["observation"].update(kind=""),
        "observation.kind: String should have at least 1 character",
    ),
    "data that is a list": (
        "observation",
        0,
        lambda r: r["observation"].update(data=["the", "glass"]),
        "observation.data: Input should be a valid dictionary, not a list",
    ),
    "an observation that is a string": (
        "observation",
        0,
        lambda r: r.update(observation="the glass"),
        'observation: Input should be a valid dictionary, not a string "the glass"',
    ),
    "an action's text that is a number": ("action", 0, lambda r: r.update(text=3), "text: Input should be a valid"),
    "an action's values that are strings": (
        "action",
        0,
        lambda r: r.update(values={"wait": "-1"}),
        'values.wait: Input should be a valid number, not a string "-1"',
    ),
    "a negative decision time": (
        "action",
        0,
        lambda r: r.update(decision_ms=-0.5),
        "decision_ms: Input should be greater than or equal to 0, not -0.5",
    ),
    "what the robot waits for as a list": (
        "action",
        0,
        lambda r: r.update(waiting_for=["your answer"]),
        'waiting_for: Input should be a valid string, not a list ["your answer"]',
    ),
    "a trial's duration as a string": (
        "trial",
        1,
        lambda r: r.update(duration_s="0.8"),
        'duration_s: Input should be a valid number, not a string "0.8"',
    ),
    "a trial's prior as a number": ("trial", 0, lambda r: r.update(prior=1), "prior: Input should be a valid string"),
    "an unknown trial status": (
        "trial",
        1,
        lambda r: r.update(status="done"),
        "status: Input should be 'started', 'picked', 'timeout' or 'abandoned', not \"done\"",
    ),
    "a boolean time_update that is 0": (
        "belief",
        2,
        lambda r: r.update(time_update=0),
        "time_update: Input should be a valid boolean, not an integer 0",
    ),
    "an idle fraction above 1": (
        "end",
        0,
        lambda r: r.update(idle_fraction=98.7),
        "idle_fraction: Input should be less than or equal to 1, not 98.7",
    ),
    "a null step count": ("end", 0, lambda r: r.update(steps=None), "steps: Input should be a valid integer, not null"),
}


@pytest.mark.parametrize("case", list(FIELDS))
def test_a_field_of_the_wrong_type_is_named_with_what_it_holds(tmp_path, capsys, recorded, case):
    err = fails_at_its_line(tmp_path, capsys, recorded, *FIELDS[case])
    assert "differs" not in "".join(err)  # named as malformed, not found out by a belief that differs


def test_a_long_wrong_value_is_shown_cut_short(tmp_path, capsys, recorded):
    index = index_of(recorded, "observation")
    path = write(tmp_path / "log.jsonl", replaced(recorded, index, lambda r: r["observation"].update(data="x" * 500)))
    _, _, err = replay_cli(capsys, path)
    shown = '"' + "x" * (SHOWN_CHARS - 2) + "…"  # the first characters of the value as JSON, and an ellipsis
    assert len(err) == 1 and err[0].endswith(f"not a string {shown}")


@pytest.mark.parametrize(
    "fields",
    [
        # a recogniser's confidences and audio times, as the wav and mic sources log them, are not damage
        {"confidence": [0.9, 0.8], "audio_s": 0.4},
        # ``dialog.observation.made_at``: not a number, the observation counts as made when taken in
        {"made_at": "0.04"},
    ],
    ids=["optional fields", "made_at not a number"],
)
def test_an_observation_s_optional_or_ignored_fields_replay(tmp_path, capsys, recorded, fields):
    index = index_of(recorded, "observation")
    lines = replaced(recorded, index, lambda r: r["observation"]["data"].update(fields))
    status, out, err = replay_cli(capsys, write(tmp_path / "log.jsonl", lines))
    assert status == 0 and err == [] and out.endswith("every step matches\n")


def test_a_problem_of_the_whole_payload_has_no_empty_key_path():
    from dialog.payloads import payload_problem

    assert payload_problem("speech", {"words": ["a", "b"], "confidence": [0.5]}) == (
        "Value error, one confidence per word (2), not 1"
    )
    assert payload_problem("speech", {"words": ["a"]}) is None and payload_problem("nod", {"x": 1}) is None
