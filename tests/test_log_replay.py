"""The session log and replay: an unwritable log, damaged lines, several sessions in one file, bounds."""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import threading
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dialog.commands import main
from dialog.commands.run import run_headless
from dialog.errors import UserError
from dialog.session import log as log_module
from dialog.session.log import LogWriteError, LogWriter, read_lines
from dialog.session.setup import SessionSettings

TURNS = ("@0.05 the glass", "@0.3 no", "@1.6 duck /point duck")


def record_session(tmp_path: Path, name: str = "recorded.jsonl", turns=TURNS) -> list[str]:
    """A real two-trial session's log lines: a question answered 'no', then a pick."""
    source = tmp_path / f"{name}.turns"
    source.write_text("\n".join(turns) + "\n")
    log = tmp_path / name
    settings = SessionSettings("pvd", inputs=[f"text:{source}"], trials=2, rate_hz=40, seed=3)
    assert run_headless(settings, log=str(log)) == 0
    return [line for line in log.read_text().splitlines() if line]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> list[str]:
    lines = record_session(tmp_path_factory.mktemp("log"))
    kinds = [json.loads(line)["event"] for line in lines]
    assert kinds[0] == "session" and kinds[-1] == "end" and "observation" in kinds
    assert "picked" in [json.loads(line).get("status") for line in lines]  # a pick ends trial 1
    return lines


def write(path: Path, lines: list[str], end: str = "\n") -> str:
    path.write_text("\n".join(lines) + end)
    return str(path)


def replay_cli(capsys, path: str, *extra: str) -> tuple[int, str, list[str]]:
    status = main(["replay", path, *extra])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return status, out, err.splitlines()


def index_of(lines: list[str], kind: str, nth: int = 0, **fields) -> int:
    """The index of the ``nth`` line of event ``kind`` whose fields (``action_kind`` for an action's kind) match."""

    def matches(record):
        if record["event"] != kind:
            return False
        wanted = {("action" if k == "action_kind" else k): v for k, v in fields.items()}
        return all((record[k]["kind"] if k == "action" else record.get(k)) == v for k, v in wanted.items())

    return [i for i, line in enumerate(lines) if matches(json.loads(line))][nth]


def replaced(lines: list[str], index: int, change) -> list[str]:
    record = json.loads(lines[index])
    change(record)
    return [*lines[:index], json.dumps(record), *lines[index + 1 :]]


# writing ---------------------------------------------------------------------------------------


def test_an_unwritable_log_is_refused_before_the_session_starts(tmp_path, capsys):
    turns = tmp_path / "turns.txt"
    turns.write_text("@0.05 duck /point duck\n")
    argv = ["run", "pvd", "--headless", "--input", f"text:{turns}", "--log", "/dev/full", "--trials", "1"]
    assert main(argv) == 1
    out, err = capsys.readouterr()
    assert err.splitlines() == ["deixis: error: cannot write the log /dev/full: No space left on device"]
    assert out == ""  # no session ran


def test_a_fifo_nobody_reads_is_refused_instead_of_waited_for(tmp_path):
    fifo = tmp_path / "log.fifo"
    os.mkfifo(fifo)
    with pytest.raises(UserError, match="a FIFO with no reader"):
        LogWriter(fifo)


def test_a_write_that_fails_later_stops_the_log_with_one_line(tmp_path):
    fifo = tmp_path / "log.fifo"
    os.mkfifo(fifo)
    reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
    writer = LogWriter(fifo)
    writer({"event": "trial", "trial": 1})
    assert os.read(reader, 1000) == b'{"event":"trial","trial":1}\n'
    os.close(reader)  # the reader goes away: the next write fails (EPIPE)
    with pytest.raises(LogWriteError) as failed:
        writer({"event": "trial", "trial": 2})
    assert writer.failure == str(failed.value) == f"cannot write the log {fifo}: Broken pipe"
    with pytest.raises(LogWriteError, match="Broken pipe"):  # and every write after it, without trying
        writer({"event": "end"})
    writer.close()


def test_an_event_holding_nan_is_refused_rather_than_written_as_bare_nan(tmp_path):
    path = tmp_path / "nan.jsonl"
    writer = LogWriter(path)
    with pytest.raises(LogWriteError, match="cannot log a 'action' event"):
        writer({"event": "action", "values": {"wait": float("nan")}})
    writer.close()
    assert path.read_text() == ""


@pytest.mark.parametrize(
    ("before", "after"),
    [("", ""), ('{"event":"end"}\n', '{"event":"end"}\n'), ('{"event":"end"', '{"event":"end"\n')],
)
def test_opening_a_log_leaves_it_as_it_was_or_ends_its_torn_last_line(tmp_path, before, after):
    path = tmp_path / "log.jsonl"
    path.write_text(before)
    LogWriter(path).close()
    assert path.read_text() == after


def test_events_from_several_threads_stay_whole_lines(tmp_path):
    path = tmp_path / "threads.jsonl"
    writer = LogWriter(path)
    record = {"event": "error", "source": "x" * 5000, "message": "m", "t": 0.0}

    def burst():
        for _ in range(200):
            writer(record)

    threads = [threading.Thread(target=burst) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    writer.close()
    lines = path.read_text().splitlines()
    assert len(lines) == 800 and all(json.loads(line) == record for line in lines)


# reading and replaying -------------------------------------------------------------------------


def test_a_recorded_session_replays_with_every_step_matching(tmp_path, capsys, recorded):
    path = write(tmp_path / "log.jsonl", recorded)
    status, out, err = replay_cli(capsys, path)
    steps = sum(json.loads(line)["event"] == "belief" for line in recorded)
    decisions = sum(json.loads(line)["event"] == "action" for line in recorded)
    assert status == 0 and err == []
    assert out == f"{path}: {steps} steps and {decisions} decisions replayed; every step matches\n"


def test_a_torn_last_line_is_skipped_with_a_note(tmp_path, capsys, recorded):
    path = write(tmp_path / "log.jsonl", [*recorded, recorded[-2][:30]], end="")
    status, out, err = replay_cli(capsys, path)
    assert status == 0 and "every step matches" in out
    assert len(err) == 1 and err[0].startswith(f"{path}:{len(recorded) + 1}: ") and "torn last line" in err[0]


def test_a_torn_line_in_the_middle_is_a_failure_naming_its_line(tmp_path, capsys, recorded):
    index = index_of(recorded, "belief", 3)
    lines = [*recorded[:index], recorded[index][:40], *recorded[index + 1 :]]
    status, out, err = replay_cli(capsys, write(tmp_path / "log.jsonl", lines))
    assert status == 1 and out == ""
    assert len(err) == 1 and err[0].startswith(f"{tmp_path / 'log.jsonl'}:{index + 1}: not a JSON event")


def count(lines: list[str], kind: str) -> int:
    return sum(json.loads(line)["event"] == kind for line in lines)


def test_a_killed_session_with_a_new_one_appended_replays_both(tmp_path, capsys, recorded):
    path = tmp_path / "log.jsonl"
    cut = index_of(recorded, "belief", 5)
    path.write_text("\n".join(recorded[:cut]) + "\n" + recorded[cut][:25])  # killed mid-write
    LogWriter(path).close()  # the next `deixis run --log` opens the same file ...
    with path.open("a") as handle:  # ... and appends its session
        handle.write("\n".join(recorded) + "\n")
    status, out, err = replay_cli(capsys, str(path))
    first, second = recorded[:cut], recorded
    assert status == 0
    assert out.splitlines() == [
        f"{path}:1: session 1: {count(first, 'belief')} steps and {count(first, 'action')} decisions replayed; "
        "every step matches, but the session has no 'end' event (killed, or the log was cut)",
        f"{path}:{cut + 2}: session 2: {count(second, 'belief')} steps and {count(second, 'action')} decisions "
        "replayed; every step matches",
    ]
    assert len(err) == 2 and err[0].startswith(f"{path}:{cut + 1}: ") and "torn last line" in err[0]
    assert err[1].startswith(f"{path}:{cut}: the session of line 1 has no 'end' event after this line")


def test_sessions_in_one_file_are_replayed_one_by_one(tmp_path, capsys, recorded):
    """``--log`` appends: a mismatch in the second session is the second session's, named by its line."""
    second = replaced(
        recorded, index_of(recorded, "observation"), lambda r: r["observation"]["data"].update(words=["duck"])
    )
    path = write(tmp_path / "log.jsonl", [*recorded, *second])
    status, out, err = replay_cli(capsys, path)
    lines = out.splitlines()
    assert status == 1 and err == [] and len(lines) == 2
    assert lines[0].startswith(f"{path}:1: session 1: ") and lines[0].endswith("every step matches")
    assert lines[1].startswith(f"{path}:{len(recorded) + 1}: session 2: step ") and "belief differs" in lines[1]


def test_the_json_result_reports_each_session(tmp_path, capsys, recorded):
    path = write(tmp_path / "log.jsonl", [*recorded, *recorded[:-1], '{"event": "bel'], end="")
    status, out, _ = replay_cli(capsys, path, "--json")
    result = json.loads(out)
    assert status == 0 and result["ok"] and len(result["notes"]) == 2  # the torn line, the second session's end
    assert [s["line"] for s in result["sessions"]] == [1, len(recorded) + 1]
    assert [s["ended"] for s in result["sessions"]] == [True, False]
    assert result["steps"] == sum(s["steps"] for s in result["sessions"])


def test_the_json_result_s_top_level_error_is_the_first_sessions_damage(tmp_path, capsys, recorded):
    """A session that failed leaves no top level that looks like success: ``error`` is the first damage, as
    ``mismatch`` is the first mismatch."""
    index = index_of(recorded, "belief", 3)
    damaged = [*recorded[:index], recorded[index][:40], *recorded[index + 1 :]]
    path = write(tmp_path / "log.jsonl", [*recorded, *damaged])
    status, out, _ = replay_cli(capsys, path, "--json")
    result = json.loads(out)
    assert status == 1 and not result["ok"] and result["mismatch"] is None
    assert [s["error"] is None for s in result["sessions"]] == [True, False]
    assert result["error"] == result["sessions"][1]["error"]
    assert result["error"].startswith(f"{path}:{len(recorded) + index + 1}: not a JSON event")


def set_action(value):
    return lambda r: r.update(action=value)


# (what is done to which line, the line's 1-based number counted from the kind's index, what the one line says)
DAMAGE = {
    "a null action": ("action", 0, set_action(None), "the 'action' event is malformed: action:"),
    "a pick of no item": ("action", 0, set_action({"kind": "pick"}), "is not an action of this model"),
    "an action on an unknown item": ("action", 0, set_action({"kind": "pick", "item": "teapot"}), "unknown item"),
    "a header without domain_text": ("session", 0, lambda r: r.pop("domain_text"), "domain_text: Field required"),
    "a string seed": ("session", 0, lambda r: r.update(seed="7"), "seed: Input should be a valid integer"),
    "a float seed": ("session", 0, lambda r: r.update(seed=7.0), "seed: Input should be a valid integer"),
    "a seed of 2**63": ("session", 0, lambda r: r.update(seed=2**63), "seed: Input should be less than"),
    "a list of numbers for lists of names": ("session", 0, lambda r: r.update(feedback=[1]), "feedback.0:"),
    "null modalities": ("session", 0, lambda r: r.update(modalities=None), "modalities:"),
    "another format": ("session", 0, lambda r: r.update(format="other"), "not a deixis-session log of version 1"),
    "a belief above 1": ("belief", 4, lambda r: r["belief"].update(duck=1.5), "less than or equal to 1"),
    "a belief that is a string": ("belief", 4, lambda r: r["belief"].update(duck="0.5"), "belief.duck:"),
    "a step that is a string": ("belief", 4, lambda r: r.update(step="5"), "step: Input should be a valid integer"),
    "a negative time": ("observation", 0, lambda r: r.update(t=-1), "t: Input should be greater than or equal"),
    "an observation of null": ("observation", 0, lambda r: r.update(observation=None), "observation:"),
    "an unknown event": ("belief", 2, lambda r: r.update(event="bemief"), "unknown event kind 'bemief'"),
    "a pick with no item": ("trial", 1, lambda r: r.pop("item"), "trial 1 picked None, but step"),
}


@pytest.mark.parametrize("case", list(DAMAGE))
def test_a_malformed_event_is_one_line_naming_the_log_and_the_line(tmp_path, capsys, recorded, case):
    fails_at_its_line(tmp_path, capsys, recorded, *DAMAGE[case])


def fails_at_its_line(tmp_path, capsys, recorded, kind: str, nth: int, change, message: str) -> list[str]:
    """Replay of the log with its ``nth`` ``kind`` event changed fails in one line, naming that line
    and saying ``message``; the lines on standard error."""
    index = index_of(recorded, kind, nth)
    path = write(tmp_path / "log.jsonl", replaced(recorded, index, change))
    status, out, err = replay_cli(capsys, path)
    assert status == 1 and out == ""
    assert len(err) == 1 and err[0].startswith(f"{path}:{index + 1}: ") and message in err[0], err
    return err


@pytest.mark.parametrize(
    ("case", "text", "message"),
    [
        ("NaN", "NaN", "NaN is not a number a log may hold"),
        ("infinity", "-Infinity", "-Infinity is not a number a log may hold"),
        ("an overflowing float", "1e999", "1e999 is too large"),
        ("5,000 digits", "9" * 5000, "not a JSON event"),
        ("deep nesting", "[" * 100_000 + "]" * 100_000, "nested too deeply"),
    ],
)
def test_numbers_and_nesting_that_json_allows_but_a_log_may_not_hold(tmp_path, capsys, recorded, case, text, message):
    index = index_of(recorded, "belief", 3)
    record = json.loads(recorded[index])
    line = json.dumps(record).replace(json.dumps(record["belief"]["duck"]), text, 1)
    path = write(tmp_path / "log.jsonl", [*recorded[:index], line, *recorded[index + 1 :]])
    status, out, err = replay_cli(capsys, path)
    assert status == 1 and len(err) == 1 and err[0].startswith(f"{path}:{index + 1}: ") and message in err[0]


@pytest.mark.parametrize(
    ("case", "line", "message"),
    [
        ("not UTF-8", b'{"event":"error","source":"\xff"}', "not UTF-8 text (byte 28)"),
        ("a JSON array", b"[1, 2]", "not a session event"),
        ("an object with no event", b'{"step": 3}', "not a session event"),
    ],
)
def test_lines_that_are_not_events(tmp_path, capsys, recorded, case, line, message):
    path = tmp_path / "log.jsonl"
    path.write_bytes(b"\n".join([*(x.encode() for x in recorded[:5]), line, *(x.encode() for x in recorded[5:])]))
    status, _, err = replay_cli(capsys, str(path))
    assert status == 1 and len(err) == 1 and err[0].startswith(f"{path}:6: ") and message in err[0]


def test_errors_in_the_logged_domain_name_the_log_not_the_file_it_came_from(tmp_path, capsys, recorded):
    header = json.loads(recorded[0])
    assert header["domain_file"].endswith("domains/pvd.yaml")
    broken = header["domain_text"].replace("\nitems:", "\nitemz:")
    path = write(tmp_path / "log.jsonl", replaced(recorded, 0, lambda r: r.update(domain_text=broken)))
    status, _, err = replay_cli(capsys, path)
    assert status == 1 and len(err) == 1
    assert (
        err[0].startswith(f"{path}:1 (logged domain):")
        and "missing required key 'items'" in err[0]
        and "pvd.yaml" not in err[0]
    )


def test_a_recursive_alias_in_the_logged_domain_is_one_line(tmp_path, capsys, recorded):
    path = write(tmp_path / "log.jsonl", replaced(recorded, 0, lambda r: r.update(domain_text="a: &x [*x]\n")))
    status, _, err = replay_cli(capsys, path)
    assert status == 1 and len(err) == 1 and err[0].startswith(f"{path}:1 (logged domain)")


def delete(kind, nth, **fields):
    def damage(lines):
        index = index_of(lines, kind, nth, **fields)
        return [*lines[:index], *lines[index + 1 :]]

    return damage


def duplicate(kind, nth, **fields):
    def damage(lines):
        index = index_of(lines, kind, nth, **fields)
        return [*lines[: index + 1], *lines[index:]]

    return damage


def swap_with_previous(kind, nth):
    def damage(lines):
        index = index_of(lines, kind, nth)
        return [*lines[: index - 1], lines[index], lines[index - 1], *lines[index + 1 :]]

    return damage


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (delete("belief", 6), "after step 6"),
        (delete("trial", 0, status="picked"), "trial 2 started while trial 1 is under way"),
        (delete("action", 0, action_kind="pick"), "picked"),
        (duplicate("action", 0), "had its action"),
        (duplicate("session", 0), "no events after it"),
        (duplicate("trial", 0, status="started"), "trial 1 started while trial 1 is under way"),
        (swap_with_previous("observation", 0), "an observation for step"),
        (swap_with_previous("action", 0), "an action for step"),
    ],
)
def test_lines_deleted_duplicated_or_out_of_order_are_named(tmp_path, capsys, recorded, damage, message):
    path = write(tmp_path / "log.jsonl", damage(recorded))
    status, out, err = replay_cli(capsys, path)
    assert status == 1 and "differs" not in out  # named as damage, before any step is compared
    assert len(err) == 1 and err[0].startswith(f"{path}:") and message in err[0], err


def test_the_end_event_must_count_the_steps_logged(tmp_path, capsys, recorded):
    path = write(
        tmp_path / "log.jsonl", replaced(recorded, len(recorded) - 1, lambda r: r.update(steps=r["steps"] + 1))
    )
    status, _, err = replay_cli(capsys, path)
    assert status == 1 and len(err) == 1 and err[0].startswith(f"{path}:{len(recorded)}: the 'end' event counts")


def test_a_log_that_does_not_start_with_a_session(tmp_path, capsys, recorded):
    status, _, err = replay_cli(capsys, write(tmp_path / "log.jsonl", recorded[1:]))
    assert status == 1 and err == [
        f"{tmp_path / 'log.jsonl'}:1: the log must begin with a 'session' event, not 'trial'"
    ]
    (tmp_path / "empty.jsonl").write_text("\n\n")
    status, _, err = replay_cli(capsys, str(tmp_path / "empty.jsonl"))
    assert status == 1 and err == [f"{tmp_path / 'empty.jsonl'}: not a session log (no 'session' event)"]


def test_reading_has_bounds_on_lines_and_on_the_file(tmp_path, capsys, recorded, monkeypatch):
    path = write(tmp_path / "log.jsonl", recorded)
    longest = max(range(len(recorded)), key=lambda i: len(recorded[i]))
    monkeypatch.setattr(log_module, "MAX_LINE_BYTES", len(recorded[longest]) - 1)
    lines = list(read_lines(path))
    assert [line.number for line in lines if line.problem] == [longest + 1]
    assert "a line longer than" in lines[longest].problem
    assert len(lines) == len(recorded)  # the rest of the long line is skipped, not read as lines
    monkeypatch.setattr(log_module, "MAX_LOG_BYTES", 1000)
    status, _, err = replay_cli(capsys, path)
    assert status == 1 and err == [
        f"deixis: error: {path}: {os.path.getsize(path):,} bytes, more than a log may have (1,000)"
    ]


@pytest.mark.parametrize("kind", ["a device", "a FIFO", "a directory"])
def test_only_a_regular_file_is_read_as_a_log(tmp_path, capsys, kind):
    path = {"a device": "/dev/zero", "a FIFO": str(tmp_path / "fifo"), "a directory": str(tmp_path)}[kind]
    if kind == "a FIFO":
        os.mkfifo(path)
    status, _, err = replay_cli(capsys, path)
    assert status == 1 and len(err) == 1 and err[0].startswith(f"deixis: error: cannot read the log {path}: ")


# the fuzzer --------------------------------------------------------------------------------------

REPLAYED = {  # the fields replay reads: any null, string, NaN or out-of-range number in one must fail
    "session": ("domain_text", "feedback", "modalities", "policy", "seed"),
    "trial": ("trial", "status", "t"),
    "observation": ("step", "t", "observation"),
    "belief": ("step", "trial", "t", "belief"),
    "action": ("step", "trial", "t", "action"),
    "end": ("steps",),
}
BAD_VALUES = (None, "x", math.nan, math.inf, 1e300, -1, 10**30)
MUST_STAY = {"belief", "trial", "session", "end"}  # kinds whose loss, copy or move must fail


@st.composite
def damaged_logs(draw, lines: list[str]):
    """(damaged lines, the 1-based line made unreadable or None, whether the replay must fail, what was done)."""
    kinds = [json.loads(line)["event"] for line in lines]
    how = draw(st.sampled_from(["truncate", "flip", "delete", "duplicate", "swap", "field", "garbage"]))
    i = draw(st.integers(0, len(lines) - 2 if how == "swap" else len(lines) - 1))
    middle = i < len(lines) - 1  # not the last line
    if how == "truncate":
        cut = draw(st.integers(1, len(lines[i]) - 1))
        return [*lines[:i], lines[i][:cut], *lines[i + 1 :]], i + 1, middle, f"line {i + 1} cut at {cut}"
    if how == "flip":
        raw = bytearray(lines[i].encode())
        at = draw(st.integers(0, len(raw) - 1))
        raw[at] ^= draw(st.integers(1, 255))
        text = raw.decode("utf-8", errors="surrogateescape")
        try:
            json.loads(raw.decode("utf-8"))
            unreadable = b"\n" in raw  # only a line feed splits a log line; a carriage return is JSON's space
        except ValueError:
            unreadable = True
        what = f"line {i + 1} byte {at} flipped"
        # a new line break at the start leaves a blank line (skipped) and the damage on the next
        first = i + 2 if raw[at] == ord("\n") and not raw[:at].strip() else i + 1
        return [*lines[:i], text, *lines[i + 1 :]], first if unreadable else None, middle and unreadable, what
    if how == "delete":
        record = json.loads(lines[i])
        gone = kinds[i] in MUST_STAY or (kinds[i] == "action" and record["action"]["kind"] != "wait")
        return [*lines[:i], *lines[i + 1 :]], None, middle and gone, f"line {i + 1} ({kinds[i]}) deleted"
    if how == "duplicate":
        return (
            [*lines[: i + 1], *lines[i:]],
            None,
            kinds[i] in MUST_STAY | {"action"},
            f"line {i + 1} ({kinds[i]}) twice",
        )
    if how == "swap":
        moved = {kinds[i], kinds[i + 1]} & MUST_STAY and lines[i] != lines[i + 1]
        what = f"lines {i + 1} and {i + 2} ({kinds[i]}, {kinds[i + 1]}) swapped"
        return [*lines[:i], lines[i + 1], lines[i], *lines[i + 2 :]], None, bool(moved), what
    if how == "garbage":
        junk = draw(st.text(st.characters(blacklist_categories=("Cs",)), min_size=1, max_size=40))
        junk = junk.replace("\n", " ").replace("\r", " ").strip() or "}"
        return [*lines[:i], junk, *lines[i:]], i + 1, True, f"{junk!r} inserted at line {i + 1}"
    record = json.loads(lines[i])
    key = draw(st.sampled_from(sorted(record)))
    value = draw(st.sampled_from(BAD_VALUES))
    target, field, must = record, key, key in REPLAYED.get(kinds[i], ())
    if key == "belief":
        target, field = record["belief"], draw(st.sampled_from(sorted(record["belief"])))
    elif key in ("observation", "action") and draw(st.booleans()):
        target, field = record[key], draw(st.sampled_from(sorted(record[key])))
        number = isinstance(value, float | int) and not math.isnan(value) and not math.isinf(value)
        must = (
            not (field == "time" and number)
            and not (field == "item" and value is None and target["kind"] == "wait")
            and not (field == "source" and isinstance(value, str))  # who made it: any name reads alike
        )
    target[field] = value
    changed = json.dumps(record)  # NaN and infinity written as JSON does not allow
    must = must or (isinstance(value, float) and not math.isfinite(value))
    what = f"line {i + 1} ({kinds[i]}): {key}{'.' + str(field) if target is not record else ''} = {value!r}"
    return [*lines[:i], changed, *lines[i + 1 :]], None, middle and must, what


def test_replay_of_damaged_logs_never_tracebacks_and_never_passes_a_damaged_middle(recorded, tmp_path_factory):
    """Truncated, flipped, deleted, duplicated, swapped, nulled, NaN'd and junk lines of a real log."""
    folder = tmp_path_factory.mktemp("fuzz")
    tried = {"inputs": 0, "failed as required": 0}

    @settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(damaged_logs(recorded))
    def check(case: tuple) -> None:
        lines, unreadable, must_fail, what = case
        path = folder / "damaged.jsonl"
        path.write_bytes(("\n".join(lines) + "\n").encode("utf-8", errors="surrogateescape"))
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            status = main(["replay", str(path)])  # an exception here is the traceback a person would see
        errors = [line for line in err.getvalue().splitlines() if "torn last line" not in line]
        tried["inputs"] += 1
        assert status in (0, 1) and "Traceback" not in err.getvalue()
        assert len(errors) <= 1 + sum(line.startswith('{"event":"session"') for line in lines), errors
        assert all(line.startswith(str(path)) for line in errors), errors
        if must_fail:
            assert status == 1, (what, out.getvalue(), err.getvalue())
            tried["failed as required"] += 1
        if unreadable is not None and unreadable < len(lines):
            assert any(line.startswith(f"{path}:{unreadable}: ") for line in errors), errors

    started = time.perf_counter()
    check()
    assert time.perf_counter() - started < 60
    assert tried["inputs"] >= 150 and tried["failed as required"] > 100


def test_control_characters_from_a_log_are_shown_not_sent_to_the_terminal(tmp_path, capsys, recorded):
    index = index_of(recorded, "belief", 2)
    path = write(tmp_path / "log.jsonl", replaced(recorded, index, lambda r: r["belief"].update({"\x1b[2J": "x"})))
    status, _, err = replay_cli(capsys, path)
    assert status == 1 and len(err) == 1 and "\x1b" not in err[0] and "\\x1b[2J" in err[0]


def test_a_belief_missing_an_item_or_with_one_too_many_names_just_those(tmp_path, capsys, recorded):
    at = index_of(recorded, "belief")
    missing = replaced(recorded, at, lambda r: r["belief"].pop("duck"))
    status, out, _ = replay_cli(capsys, write(tmp_path / "missing.jsonl", missing))
    assert status == 1 and out.rstrip().endswith("belief differs: the logged belief lacks duck")
    extra = replaced(recorded, at, lambda r: r["belief"].update(ghost=0.0))
    status, out, _ = replay_cli(capsys, write(tmp_path / "extra.jsonl", extra))
    assert status == 1 and out.rstrip().endswith(
        "belief differs: the logged belief has 'ghost', not an item of the model"
    )
