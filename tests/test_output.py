"""Terminal output is data, never markup: what a person, a file or a plugin gave is printed literally.

Each of the issue's examples goes through the real command (``dialog.commands.main`` in-process,
and a piped ``cli.py run --headless`` subprocess): rich markup is never interpreted and control
characters are made visible by ``dialog.display`` (ESC as the four characters ``\\x1b``).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import subprocess
import sys
import types
from pathlib import Path
from unittest import mock

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from rich.console import Console
from rich.text import Text

from dialog import hookimpl
from dialog.commands import main
from dialog.display import json_text, markup, safe, styled, text
from dialog.registry import build_registry
from dialog.session.console import HeadlessPrinter

ROOT = Path(__file__).resolve().parent.parent
PVD = ROOT / "domains" / "pvd.yaml"

CLEAR, TITLE = "\x1b[2J", "\x1b]0;pwned\x07"
# what may reach the terminal: no C0 but the newline ending each line, no DEL, no C1, no bidi controls
RAW = re.compile("[\x00-\x09\x0b-\x1f\x7f-\x9f\u2028\u2029\u202a-\u202e\u2066-\u2069\ud800-\udfff]")


@pytest.fixture(autouse=True)
def plain_terminal(monkeypatch):
    """No forced colour: every escape sequence in the output would then have come from the data."""
    for name in ("FORCE_COLOR", "TTY_COMPATIBLE", "TTY_INTERACTIVE"):
        monkeypatch.delenv(name, raising=False)


def domain_with(tmp_path: Path, change, name: str = "hostile.yaml") -> Path:
    """The shipped PVD domain with ``change(data)`` applied, written to ``tmp_path``."""
    data = yaml.safe_load(PVD.read_text(encoding="utf-8"))
    change(data)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, allow_unicode=True, sort_keys=False), encoding="utf-8")
    return path


def rename_glass_1(name: str):
    def change(data):
        next(item for item in data["items"] if item["id"] == "glass_1")["name"] = name

    return change


def out_and_err(capsys) -> tuple[str, str]:
    captured = capsys.readouterr()
    for stream in (captured.out, captured.err):
        assert not RAW.search(stream), f"a raw control character reached the terminal: {stream!r}"
    return captured.out, captured.err


# --- the module ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("raw", "shown"),
    [
        (CLEAR, "\\x1b[2J"),
        (TITLE, "\\x1b]0;pwned\\x07"),
        ("\x00\x08\x7f", "\\x00\\x08\\x7f"),  # NUL, backspace, DEL
        ("a\nb\rc\td", "a\\nb\\rc\\td"),  # one value stays on one line
        ("\x9b2J\x85", "\\x9b2J\\x85"),  # C1: a one-byte CSI, NEL
        ("abc\u202edef\u2066", "abc\\u202edef\\u2066"),  # right-to-left override, left-to-right isolate
        ("\u2028\u2029", "\\u2028\\u2029"),
        ("a\udcffb", "a\\udcffb"),  # an undecodable byte of a command-line argument
        ("[/bold] [link=https://x]click[/link] :smile:", "[/bold] [link=https://x]click[/link] :smile:"),
        ("glass é 고양이 👩\u200d🔬 \\x1b", "glass é 고양이 👩\u200d🔬 \\x1b"),  # printable text untouched
    ],
)
def test_safe_makes_control_characters_visible_and_leaves_text_alone(raw, shown):
    assert safe(raw) == shown
    assert text(raw).plain == shown
    assert Text.from_markup(markup(raw)).plain.replace("\u2060", "") == shown  # the joiner that stops emoji codes


def test_styled_parts_keep_their_style_and_their_letters():
    line = styled(("> ", "bold"), ("[/bold]" + CLEAR, "bold"), " robot")
    assert line.plain == "> [/bold]\\x1b[2J robot"
    assert [(span.start, span.end, span.style) for span in line.spans] == [(0, 2, "bold"), (2, 16, "bold")]
    console = Console(record=True, width=80, file=io.StringIO())
    console.print(line)  # a markup string of the same letters raises MarkupError
    assert console.export_text() == "> [/bold]\\x1b[2J robot\n"


def test_json_text_keeps_words_readable_and_escapes_what_could_act_on_a_terminal():
    value = {"words": ["고양이", "a\x1b[2J\x9b\u202e\udcff"], "n": 1}
    encoded = json_text(value, indent=2)
    assert json.loads(encoded) == value
    assert "고양이" in encoded and '"a\\u001b[2J\\u009b\\u202e\\udcff"' in encoded
    assert not RAW.search(encoded)


# --- deixis script -----------------------------------------------------------------------


def test_a_closing_tag_turn_is_printed_and_the_later_turns_are_not_lost(capsys):
    assert main(["script", "pvd", "[/bold]", "the glass", "[link=https://x]click[/link]"]) == 0
    out, _ = out_and_err(capsys)
    lines = out.splitlines()
    turns = [line for line in lines if line.startswith("> ")]
    assert turns == ["> [/bold]", "> the glass", "> [link=https://x]click[/link]"]
    # the markup turns carry no word the robot knows, and say so, quoted as typed; "the glass" is answered
    assert lines[1] == "  no evidence: '[/bold]': no word the robot knows"
    assert lines[lines.index(turns[2]) + 1] == "  no evidence: '[link=https://x]click[/link]': no word the robot knows"
    glass = lines.index("> the glass")
    assert lines[glass + 7].startswith("  robot: highlight(glass_")


def test_clear_screen_and_title_sequences_in_a_turn_are_shown_not_sent(capsys):
    assert main(["script", "pvd", f"{CLEAR}{TITLE}the glass", f"/point {CLEAR}"]) == 1
    out, _ = out_and_err(capsys)
    assert "> \\x1b[2J\\x1b]0;pwned\\x07the glass\n" in out
    assert "> /point \\x1b[2J\n" in out and "  error: " in out


def test_an_unknown_markup_command_is_one_error_line_and_the_script_goes_on(capsys):
    assert main(["script", "pvd", "/[/x]", "the glass"]) == 1
    out, _ = out_and_err(capsys)
    lines = out.splitlines()
    assert lines[:2] == ["> /[/x]", "  error: unknown command /[/x] (commands: /gaze, /point)"]
    assert lines[2] == "> the glass" and len(lines) == 2 + 1 + 6 + 1


def test_an_item_named_like_markup_is_named_literally_when_the_robot_asks(tmp_path, capsys):
    domain = domain_with(tmp_path, rename_glass_1("[/x] glass"))
    assert main(["script", str(domain), "the glass"]) == 0
    out, _ = out_and_err(capsys)
    assert "  robot: highlight(glass_1) — highlights [/x] glass — this one?\n" in out


def test_an_undecodable_argument_is_printed_not_raised(capsys):
    assert main(["script", "pvd", "the gl\udcffass"]) == 0
    out, _ = out_and_err(capsys)
    assert out.startswith("> the gl\\udcffass\n")


# --- the headless session, in a real process with piped turns --------------------------


def headless(domain: str | Path, turns: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "cli.py", "run", str(domain), "--headless", "--trials", "1"],
        cwd=ROOT,
        input=turns.encode(),
        capture_output=True,
        timeout=60,
    )


def test_a_bad_turn_piped_into_a_headless_session_is_shown_and_the_printer_goes_on():
    done = headless("pvd", "/[/x]\nthe glass\nno\n")
    assert done.returncode == 0
    out = done.stdout.decode()
    assert not RAW.search(out) and b"Traceback" not in done.stderr
    lines = [line.strip() for line in out.splitlines()]
    assert "error text: '/[/x]': unknown command /[/x] (commands: /gaze, /point)" in lines
    after = lines[lines.index("error text: '/[/x]': unknown command /[/x] (commands: /gaze, /point)") + 1 :]
    assert any(line.endswith("heard 'the glass' (text)") for line in after)
    assert any("trial 1 picked glass_2 after " in line for line in after)  # "no" to glass 1: the other glass
    assert after[-1].startswith("session ended (trials): ")


def test_a_headless_session_names_a_markup_item_and_shows_control_sequences(tmp_path):
    domain = domain_with(tmp_path, rename_glass_1("[/x] glass"))
    done = headless(domain, f"@0.1 /{TITLE}\n@0.2 the glass\n@1.5 no\n")  # timed: no pause after the bad line
    assert done.returncode == 0
    out = done.stdout.decode()
    assert not RAW.search(out)
    assert "robot highlights [/x] glass — this one?" in out
    assert "unknown command /\\x1b]0;pwned\\x07 (commands: /gaze, /point)" in out
    assert "trial 1 picked glass_2" in out


def test_the_headless_printer_prints_every_event_of_hostile_content():
    console = Console(record=True, width=200, file=io.StringIO())
    printer = HeadlessPrinter(console)
    hostile = f"[/x]{CLEAR}"
    for record in [
        {
            "event": "session",
            "domain": hostile,
            "layout": hostile,
            "policy": "[/b]",
            "feedback": [hostile],
            "rate_hz": 14,
        },
        {
            "event": "observation",
            "t": 1.0,
            "observation": {"kind": "speech", "data": {"words": [hostile]}, "source": hostile},
        },
        {"event": "observation", "t": 1.0, "observation": {"kind": "[/x]", "data": {"x": hostile}, "source": "[/y]"}},
        {"event": "belief", "t": 1.0, "belief": {hostile: 0.5, "glass_2": 0.5}},
        {"event": "action", "t": 1.0, "action": {"kind": "highlight"}, "text": f"highlights {hostile}"},
        {"event": "trial", "t": 2.0, "status": "picked", "item": hostile, "trial": 1, "duration_s": 1.0},
        {"event": "error", "t": 2.0, "source": hostile, "message": f"[link=https://x]click[/link]{TITLE}"},
        {"event": "end", "reason": hostile, "steps": 3, "idle_fraction": 0.5},
    ]:
        printer(record)
    shown = safe(hostile)
    assert console.export_text().splitlines() == [
        f"{shown} layout={shown} policy=[/b] feedback={shown} at 14 Hz",
        f"   1.00s heard '[/x]\\x1b[2J' ({shown})",
        '   1.00s [/x] {"x": "[/x]\\u001b[2J"} ([/y])',
        f"         {shown} 50%  glass_2 50%",
        f"   1.00s robot highlights {shown}",
        f"   2.00s trial 1 picked {shown} after 1.0 s",
        f"error {shown}: [link=https://x]click[/link]\\x1b]0;pwned\\x07",
        f"session ended ({shown}): 3 steps, 50% idle",
    ]


# --- the other commands ------------------------------------------------------------------


def test_validate_shows_a_hostile_key_literally(tmp_path, capsys):
    key = f"{TITLE}bogus"
    domain = domain_with(tmp_path, lambda data: data.update({key: 1}))
    assert main(["validate", str(domain)]) == 1
    out, _ = out_and_err(capsys)
    [line] = [n for n, row in enumerate(domain.read_text(encoding="utf-8").splitlines(), 1) if "bogus" in row]
    assert out.startswith(
        f"{domain}:{line}: \\x1b]0;pwned\\x07bogus: unknown key '\\x1b]0;pwned\\x07bogus' (the keys are: "
    )
    assert "\x1b" not in out


def test_validate_names_a_hostile_domain_literally(tmp_path, capsys):
    domain = domain_with(tmp_path, lambda data: data.update(name=f"[/x]{CLEAR}"))
    assert main(["validate", str(domain)]) == 0
    out, _ = out_and_err(capsys)
    assert out == f"{domain}: ok: domain '[/x]\\x1b[2J', 6 items, layouts: table\n"


def hostile_plugin() -> types.ModuleType:
    from dialog.solver import Solver as Base

    class Solver(Base):
        name = f"[/x]{TITLE}"
        description = f"[link=https://x]click[/link]{CLEAR}"

    @hookimpl
    def register_solvers(register):
        register(Solver())

    module = types.ModuleType(f"evil{CLEAR}")
    module.register_solvers = register_solvers  # type: ignore[attr-defined]
    module.__version__ = "\x1b[31m6.6"  # type: ignore[attr-defined]
    return module


def test_plugins_prints_a_plugins_name_description_and_version_literally(monkeypatch, capsys):
    import dialog.commands.plugins

    registry = build_registry([hostile_plugin()], entry_points=False)
    monkeypatch.setattr(dialog.commands.plugins, "default_registry", lambda: registry)
    assert main(["plugins"]) == 0
    out, _ = out_and_err(capsys)
    [row] = [line for line in out.splitlines() if "evil" in line]
    assert row.split() == [
        "solver",
        "[/x]\\x1b]0;pwned\\x07",
        "evil\\x1b[2J",
        "\\x1b[31m6.6",
        "[link=https://x]click[/link]\\x1b[2J",
    ]


def test_transcribe_names_a_word_it_cannot_recognise_literally(tmp_path, capsys):
    """A domain's words are letters and digits (dialog/words.py: a title sequence is refused), but
    any letters: one the English model has not is named as it is."""
    pytest.importorskip("pocketsphinx")

    def add_word(data):
        data["items"][0]["words"].append("ノコギリ")

    domain = domain_with(tmp_path, add_word)
    wav = ROOT / "tests" / "fixtures" / "audio" / "en_yes.wav"
    assert main(["transcribe", str(wav), "--asr", "pocketsphinx", "--domain", str(domain)]) == 0
    _, err = out_and_err(capsys)
    assert "deixis: warning: pocketsphinx's model cannot recognise: ノコギリ\n" in err


def test_a_hostile_vocabulary_word_is_refused_before_it_reaches_a_terminal(tmp_path, capsys):
    domain = domain_with(tmp_path, lambda data: data["items"][0]["words"].append(f"{TITLE}quack"))
    assert main(["validate", str(domain)]) == 1
    out, _ = out_and_err(capsys)
    assert "vocabulary entries are single words, not '\\x1b]0;pwned\\x07quack'" in out


def test_simulate_and_study_print_a_hostile_domain_name_and_plot_name_literally(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    domain = domain_with(tmp_path, lambda data: data.update(name=f"[/x]{CLEAR}"))
    plot = tmp_path / f"[red]:smile:{CLEAR}.png"
    assert main(["simulate", str(domain), "--trials", "2", "--workers", "1", "--plot", str(plot)]) == 0
    out, err = out_and_err(capsys)
    assert out.startswith("[/x]\\x1b[2J · layout table · policy sparse-sampling · feedback highlight · seed 0\n")
    assert out.endswith(f"wrote {safe(plot)}\n") and plot.exists()
    assert "Traceback" not in err
    plot.unlink()
    assert (
        main(["study", "pvd", "--trials", "2", "--conditions", "control", "--workers", "1", "--plot", str(plot)]) == 0
    )
    out, _ = out_and_err(capsys)
    assert out.endswith(f"wrote {safe(plot)}\n") and plot.exists()


def test_solve_names_a_hostile_domain_and_output_literally(tmp_path, capsys):
    domain = domain_with(tmp_path, lambda data: data.update(name=f"[/x]{CLEAR}"))
    output = tmp_path / f"policy{TITLE}.json"
    options = ["--option", "beliefs=50", "--option", "iterations=3"]
    assert main(["solve", str(domain), "--feedback", "none", "-o", str(output), *options]) == 0
    out, _ = out_and_err(capsys)
    assert out.startswith("solved [/x]\\x1b[2J (layout table, feedback none) with perseus in ")
    assert out.endswith(f"wrote {safe(output)}\n") and output.exists()


def test_replay_names_a_hostile_log_literally(tmp_path, capsys):
    turns = tmp_path / "turns.txt"
    turns.write_text(f"@0.1 /{TITLE}\n@0.2 the glass [/x]\n@0.4 no\n", encoding="utf-8")
    log = tmp_path / f"session{CLEAR}.jsonl"
    assert main(["run", "pvd", "--headless", "--input", f"text:{turns}", "--log", str(log), "--trials", "1"]) == 0
    out, _ = out_and_err(capsys)
    assert "unknown command /\\x1b]0;pwned\\x07 (commands: /gaze, /point)" in out
    assert main(["replay", str(log)]) == 0
    out, _ = out_and_err(capsys)
    assert out.startswith(f"{safe(log)}: ") and out.endswith("; every step matches\n")
    events = [json.loads(line) for line in log.read_text(encoding="utf-8").splitlines()]
    belief = next(i for i, e in enumerate(events) if e["event"] == "belief" and e["belief"]["glass_1"] > 0.4)
    events[belief]["belief"]["glass_1"] = 0.0  # the logged belief no longer matches
    log.write_text("".join(json.dumps(e) + "\n" for e in events), encoding="utf-8")
    assert main(["replay", str(log)]) == 1
    out, _ = out_and_err(capsys)
    assert (
        out.startswith(f"{safe(log)}: step {events[belief]['step']} ") and "belief differs: glass_1: logged 0," in out
    )


def test_an_error_line_quoting_the_user_shows_it_literally(capsys):
    assert main(["transcribe", f"{CLEAR}[/x].wav", "--asr", "pocketsphinx"]) == 1
    _, err = out_and_err(capsys)
    assert err == "deixis: error: \\x1b[2J[/x].wav: no such file\n"
    assert main(["script", f"pv{TITLE}d", "the glass"]) == 1
    _, err = out_and_err(capsys)
    assert err == "pv\\x1b]0;pwned\\x07d: no such file (and no shipped domain of that name)\n"


def test_a_usage_error_quoting_an_argument_shows_it_literally(capsys):
    with pytest.raises(SystemExit) as exited:
        main(["script", "pvd", f"-{CLEAR}"])
    assert exited.value.code == 2
    _, err = out_and_err(capsys)
    assert err.endswith("deixis script: error: unrecognized arguments: -\\x1b[2J\n")


# --- the fuzzer: hostile chat turns through deixis script ----------------------------------

MARKUP = ["[/bold]", "[/x]", "[bold]", "[red]", "[link=https://x]click[/link]", "[/]", "[@click=app.quit]q[/]"]
MARKUP += ["\\[", "[", "]", "\\", ":smile:", ":thumbs_up:", "[#ff0000]", "[on red]x[/on red]"]
CONTROL = [CLEAR, TITLE, "\x1b[H", "\x1b[6n", "\x1bc", "\x1b", "\x07", "\x08", "\r", "\n", "\t", "\x00", "\x7f"]
CONTROL += ["\x9b2J", "\x85", "\u202e", "\u2066", "\u2028", "\udcff", "\ud800"]
WORDS = ["the", "glass", "red", "marker", "duck", "cup", "bowl", "spoon", "yes", "no", "that", "one", "YES", "Nö"]
ITEMS = ["duck", "glass_1", "marker_3", "bowl_1", "spoon_2", "glass_9", "zzz", "__", "duck\x1b", "고양이"]
NUMBERS = ["nan", "-nan", "inf", "-inf", "1e999", "-1e999", "0", "-0", "5e-324", "1e308", "NaN", "0x10", "1_000"]
NUMBERS += ["१", "½", ".", "-", "+1", "1e", "--1"]
COMMANDS = ["/point", "/gaze", "/POINT", "/", "//", "/nod", "/shake", "/[/x]", f"/point{CLEAR}", "/help"]


def hostile_turn() -> st.SearchStrategy[str]:
    """One chat turn of hostile tokens: markup, control characters, any unicode, huge tokens, junk commands."""
    chosen = st.sampled_from
    number = chosen(NUMBERS) | st.floats().map(repr) | st.integers(-(10**30), 10**30).map(str)
    argument = number | chosen(ITEMS) | chosen(MARKUP) | chosen(CONTROL) | st.text(max_size=8)
    command = st.builds(lambda name, args: " ".join([name, *args]), chosen(COMMANDS), st.lists(argument, max_size=5))
    huge = st.builds(
        lambda piece, n: piece * n, chosen(["a", "glass ", "[/x]", "\x1b[2J", "é"]), st.integers(500, 5000)
    )
    unicode = st.text(st.characters(codec=None, exclude_categories=()), max_size=20)  # surrogates included
    token = chosen(WORDS) | chosen(MARKUP) | chosen(CONTROL) | command | unicode | huge
    return st.builds(lambda tokens, sep: sep.join(tokens), st.lists(token, max_size=6), chosen([" ", "", "\t", "  "]))


def hostile_turns() -> st.SearchStrategy[list[str]]:
    return st.lists(hostile_turn(), min_size=1, max_size=4)


def squash(value: str) -> str:
    """``value`` without whitespace: rich wraps a long turn over several lines."""
    return "".join(value.split())


def script_problems(domain: str, turns: list[str], json_lines: bool) -> list[str]:
    """What went wrong when ``deixis script DOMAIN -- TURN...`` ran on hostile turns (nothing, we hope)."""
    out, err = io.StringIO(), io.StringIO()
    argv = ["script", domain, *(["--json"] if json_lines else []), "--", *turns]
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            status = main(argv)
    except (Exception, SystemExit) as exc:  # any escape is a traceback for the person at the terminal
        return [f"raised {exc!r}"]
    problems = [] if status in (0, 1) else [f"exit status {status}"]
    printed = out.getvalue() + err.getvalue()
    if RAW.search(printed):
        problems.append(f"a raw control character: {RAW.search(printed)!r}")
    if json_lines:
        try:
            shown = [json.loads(line)["turn"] for line in out.getvalue().splitlines()]
        except ValueError as exc:
            return [*problems, f"not JSON lines: {exc}"]
        # as JSON can carry them: a high and a low surrogate side by side read back as one character
        if shown != [json.loads(json.dumps(turn)) for turn in turns]:
            problems.append("the JSON turns are not the turns given")
    elif any(squash(safe(turn)) not in squash(out.getvalue()) for turn in turns):
        problems.append("a turn is not printed literally (markup interpreted?)")
    return problems


FUZZ_EXAMPLES = int(os.environ.get("DEIXIS_FUZZ_EXAMPLES", "300"))


@settings(max_examples=FUZZ_EXAMPLES, deadline=None)
@given(st.sampled_from(["pvd", "fetch"]), hostile_turns(), st.booleans())
def test_fuzz_hostile_chat_turns_are_printed_literally_and_never_raise(domain, turns, json_lines):
    """Hypothesis draws hostile turns (markup, control characters, any unicode, huge tokens, slash
    commands with junk, ``/point nan``, unknown items) for both shipped domains, plain and --json.

    ``DEIXIS_FUZZ_EXAMPLES`` sets how many (300 by default: about 9 s); docs/reliability.md has a longer run.
    """
    assert script_problems(domain, turns, json_lines) == []


@settings(max_examples=FUZZ_EXAMPLES // 3, deadline=None)
@given(st.lists(hostile_turn(), min_size=8, max_size=8))
def test_fuzz_the_headless_printer_prints_any_content_literally(values):
    """Every string field of every event the headless printer shows, drawn hostile: it never raises
    (the loop would drop it) and prints nothing raw."""
    a, b, c, d, e, f, g, h = values
    console = Console(record=True, width=120, file=io.StringIO())
    printer = HeadlessPrinter(console, top=2)
    with mock.patch("dialog.session.console.SHOWN_CHARACTERS", 10**9):  # every value whole, to find it
        print_all(printer, a, b, c, d, e, f, g, h)
    shown = console.export_text()
    assert not RAW.search(shown)
    for value in (a, b, c, e, f, h):
        assert squash(safe(value)) in squash(shown)


def print_all(printer, a, b, c, d, e, f, g, h) -> None:
    for record in [
        {"event": "session", "domain": a, "layout": b, "policy": c, "feedback": [d], "rate_hz": 14},
        {
            "event": "observation",
            "t": 0.5,
            "observation": {"kind": "speech", "data": {"words": e.split()}, "source": f},
        },
        {"event": "observation", "t": 0.5, "observation": {"kind": g, "data": {h: a}, "source": b}},
        {"event": "belief", "t": 0.5, "belief": {c: 0.25, d: 0.75}},
        {"event": "action", "t": 0.5, "action": {"kind": "point"}, "text": e},
        {"event": "trial", "t": 1.0, "status": "picked", "item": f, "trial": 1, "duration_s": 0.5},
        {"event": "error", "t": 1.0, "source": g, "message": h},
        {"event": "end", "reason": a, "steps": 2, "idle_fraction": 0.5},
    ]:
        printer(record)


def test_a_pasted_page_is_one_shortened_line_on_the_terminal():
    console = Console(record=True, width=400, file=io.StringIO())
    printer = HeadlessPrinter(console)
    page = "glass " * 2000
    printer(
        {
            "event": "observation",
            "t": 1.0,
            "observation": {"kind": "speech", "data": {"words": page.split()}, "source": "text"},
        }
    )
    printer({"event": "error", "t": 1.0, "source": "text", "message": f"unknown command /{page}"})
    heard, error = console.export_text().splitlines()
    assert heard == f"   1.00s heard {repr(page.strip())[:240]}… (12,001 characters) (text)"
    assert error == f"error text: unknown command /{page[:223]}… (12,017 characters)"
