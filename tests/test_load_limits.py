"""Loading has limits: what is not a file, too large, too deep or expands too far is one line, fast.

The fixtures in ``tests/fixtures/bad_domains/`` (the alias bomb, a recursive alias, 500 nested
lists, a 5,000-digit integer, ``!!float abc``, Latin-1 bytes, NaN and out-of-range numbers) are
checked line by line in ``test_validate.py``; here are the inputs a fixture cannot hold (a FIFO,
a device, a 300-character name, files beyond the size limits) and the time the bounded ones take.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from dialog.commands import main
from dialog.domain import DomainError, parse_domain
from dialog.domain.errors import Problem
from dialog.domain.limits import MAX_DEPTH, MAX_FILE_BYTES, MAX_NUMBER_CHARS
from dialog.domain.yamltree import read_document
from dialog.world import World

BAD = Path(__file__).resolve().parent / "fixtures" / "bad_domains"
ONE_ITEM = "name: shop\nitems:\n  - id: apple\n    words: [apple]\n"


def validate(capsys, *files: str) -> tuple[int, list[str]]:
    status = main(["validate", *files])
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return status, out.splitlines()


def test_a_fifo_is_refused_without_blocking(tmp_path, capsys):
    fifo = tmp_path / "domain.yaml"
    os.mkfifo(fifo)  # nobody writes to it: opening it to read would block for ever
    assert validate(capsys, str(fifo)) == (1, [f"{fifo}: not a regular file (a FIFO); a domain is a YAML file"])


def test_devices_and_directories_are_refused(tmp_path, capsys):
    status, lines = validate(capsys, "/dev/zero", "/dev/null", str(tmp_path))
    assert status == 1
    assert lines == [
        "/dev/zero: not a regular file (a character device); a domain is a YAML file",
        "/dev/null: not a regular file (a character device); a domain is a YAML file",
        f"{tmp_path}: not a regular file (a directory); a domain is a YAML file",
    ]


def test_a_file_name_too_long_for_the_file_system(tmp_path, capsys):
    name = str(tmp_path / ("x" * 300 + ".yaml"))  # NAME_MAX is 255 bytes
    assert validate(capsys, name) == (1, [f"{name}: cannot read the file: File name too long"])


def test_a_missing_file_that_is_no_shipped_name(capsys):
    assert validate(capsys, "no-such-domain") == (
        1,
        ["no-such-domain: no such file (and no shipped domain of that name)"],
    )


def test_a_file_over_the_size_limit_is_refused_before_it_is_read(tmp_path, capsys):
    big = tmp_path / "big.yaml"
    big.write_text(ONE_ITEM + "#" * MAX_FILE_BYTES)
    size = big.stat().st_size
    assert validate(capsys, str(big)) == (
        1,
        [f"{big}: the file is {size:,} bytes or more (the limit is 4,194,304 bytes, 4 MiB)"],
    )


def test_text_over_the_size_limit_is_refused_too():
    """``parse_domain`` (a logged domain's text, for one) has the same bound as a file."""
    text = ONE_ITEM + "#" * MAX_FILE_BYTES
    with pytest.raises(DomainError) as caught:
        parse_domain(text, "session.jsonl")
    assert [str(p) for p in caught.value.problems] == [
        f"session.jsonl: the text is {len(text):,} characters long (the limit is 4,194,304)"
    ]


def test_more_values_than_the_limit_stops_the_parser(monkeypatch):
    """The parser stops at the value past the limit (1,000 here: the real one takes seconds to reach)."""
    monkeypatch.setattr("dialog.domain.yamltree.MAX_VALUES", 1000)
    # the root mapping, two keys and their values: the list is value 5, its entries 6 on
    text = "name: shop\nitems: [" + "0, " * 994 + "\n" + "0, " * 10 + "]\n"
    with pytest.raises(DomainError) as caught:
        read_document(text, "wide.yaml")
    assert [str(p) for p in caught.value.problems] == ["wide.yaml:3: more than 1,000 values (the limit is 1,000)"]
    read_document("name: shop\nitems: [" + "0, " * 995 + "]\n", "wide.yaml")  # exactly 1,000


def test_aliases_may_not_nest_past_the_depth_limit(capsys):
    """Each anchor nests 20 levels, within the limit; the alias puts one inside the other: 40."""
    inner = "[" * 20 + "x" + "]" * 20
    text = f"name: d\na: &a {inner}\nitems: {'[' * 20}*a{']' * 20}\n"
    with pytest.raises(DomainError) as caught:
        parse_domain(text, "nested.yaml")
    assert [str(p) for p in caught.value.problems] == [
        f"nested.yaml:2: a: aliases nest values more than {MAX_DEPTH} levels deep (the limit is {MAX_DEPTH})"
    ]


def test_a_merge_key_bomb_is_measured_like_an_alias_bomb():
    """``<<`` copies a mapping's keys into another: nine copies a level, eight levels, 9^8 keys."""
    lines = ["m0: &m0 {k: 1}"] + [f"m{i}: &m{i} {{<<: [{', '.join([f'*m{i - 1}'] * 9)}]}}" for i in range(1, 9)]
    with pytest.raises(DomainError) as caught:
        parse_domain("\n".join(lines) + "\n", "merge.yaml")
    (problem,) = caught.value.problems
    assert problem.message.startswith("aliases expand the document to") and problem.message.endswith(
        "values or more (the limit is 1,000,000)"
    )


def test_the_bounded_inputs_are_refused_fast(capsys):
    """The alias bomb ran past 150 s and 4.5 GB before the limits; each fixture now takes well under a second."""
    for name in ("alias_bomb", "recursive_alias", "deep_nesting", "huge_integer"):
        start = time.monotonic()
        status, lines = validate(capsys, str(BAD / f"{name}.yaml"))
        assert status == 1 and len(lines) == 1, lines
        assert time.monotonic() - start < 5, name


def test_a_number_at_the_length_limit_is_read():
    number = "1" * MAX_NUMBER_CHARS
    assert read_document(f"seed: {number}\n", "n.yaml")[0] == {"seed": int(number)}
    with pytest.raises(DomainError):
        read_document(f"seed: {number}1\n", "n.yaml")


def test_nesting_at_the_depth_limit_is_read_and_one_more_level_is_not():
    # depth counts nodes from the root mapping (1): "x"'s list is 2, the k-th nested list 1 + k,
    # and the scalar inside n nested lists 2 + n
    def nested(n: int) -> str:
        return "x: " + "[" * n + "1" + "]" * n + "\n"

    data, _, problems = read_document(nested(MAX_DEPTH - 2), "deep.yaml")
    assert problems == [] and list(data) == ["x"]
    with pytest.raises(DomainError) as caught:
        read_document(nested(MAX_DEPTH - 1), "deep.yaml")
    assert [str(p) for p in caught.value.problems] == [
        f"deep.yaml:1: nested more than {MAX_DEPTH} levels deep (the limit is {MAX_DEPTH})"
    ]


def test_control_characters_in_names_are_printed_as_escapes(tmp_path, capsys):
    path = tmp_path / "bad\x1b[2Jname.yaml"
    path.write_text("name: shop\n\x1b]0;title\x07: 1\nitems: [{id: a, words: [a]}]\n")
    status, lines = validate(capsys, str(path))
    assert status == 1
    assert "\x1b" not in "\n".join(lines) and "\\x1b[2J" in lines[0]
    assert str(Problem("f\x1b.yaml", 1, "a\u202eb", "m")) == "f\\x1b.yaml:1: a\\u202eb: m"


def test_a_hundred_thousand_words_load_in_linear_time():
    """Item words were deduplicated with a list's ``in``: 100,000 words took 24 s of 30."""

    def seconds(n: int) -> float:
        words = ", ".join(f"w{k}" for k in range(n))
        text = f"name: big\nitems:\n  - id: a\n    words: [{words}]\n  - id: b\n    words: [b]\n"
        start = time.perf_counter()
        world = World(parse_domain(text), None)
        assert len(world.vocabulary) == n + 1 and world.word_matrix.shape == (n + 1, 2)
        return time.perf_counter() - start

    small, large = seconds(20_000), seconds(100_000)
    # five times the words: about five times the time when linear, twenty-five when quadratic
    assert large < 12 * small, (small, large)


def test_characters_yaml_does_not_allow_are_one_line_with_their_column():
    for text, line, code, column in (("name: a\x07b\n", 1, "0007", 8), ("name: a\nitems: [\ud800]\n", 2, "D800", 9)):
        with pytest.raises(DomainError) as caught:
            parse_domain(text, "chars.yaml")
        assert [str(p) for p in caught.value.problems] == [
            f"chars.yaml:{line}: the character U+{code} (column {column}) is not allowed in YAML text"
        ]
