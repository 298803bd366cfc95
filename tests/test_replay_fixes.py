"""Replay of a log with no 'end' event (a killed session, a log cut at a line)."""

from __future__ import annotations

import json

import pytest

from tests.test_log_replay import count, index_of, replaced, replay_cli, write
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
    status, out, err = replay_cli(capsys, write(tmp_path / "log.jsonl", lines))
    assert status == 1 and out == "" and len(err) == 1 and "step: Input should be a valid integer" in err[0]
