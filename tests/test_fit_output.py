"""The fitted domain file: each value in the scalar that held it, comments and layout kept; a
value the file did not set added to its section in the section's style; no section at all: the
document written out again; the result always a domain that validates."""

from __future__ import annotations

import pytest
import yaml

from dialog.domain import DomainError, load_domain
from dialog.domain.load import read_domain_file
from dialog.fit.output import MovedPaths, check_at, fitted_text, in_place, number

BLOCK = """\
name: small  # a comment that stays
items:
  - {id: a, words: [left]}
  - {id: b, words: [right]}
modalities:
  language:
    model: unigram
    alpha: 0.2  # eq. 4.5
  response: {model: pvd, p_r: 0.6}
"""


def test_values_replace_their_scalars_and_the_rest_is_untouched():
    text = fitted_text(
        BLOCK,
        {("modalities", "language", "alpha"): 0.125, ("modalities", "response", "p_r"): 0.25},
        ["from a.jsonl"],
        "<test>",
    )
    assert text == "# from a.jsonl\n" + BLOCK.replace("alpha: 0.2", "alpha: 0.125").replace("p_r: 0.6", "p_r: 0.25")


def test_a_value_the_file_left_to_its_default_is_added_in_the_sections_style():
    text = fitted_text(
        BLOCK,
        {("modalities", "language", "p_l"): 0.5, ("modalities", "response", "p_rc"): 0.9},
        [],
        "<test>",
    )
    assert "    alpha: 0.2  # eq. 4.5\n    p_l: 0.5\n" in text
    assert "response: {model: pvd, p_r: 0.6, p_rc: 0.9}" in text


def test_a_plugin_without_a_section_gets_the_document_written_out_again():
    without = BLOCK.replace("  response: {model: pvd, p_r: 0.6}\n", "")
    text = fitted_text(without, {("modalities", "response", "p_rc"): 0.9}, ["from a.jsonl"], "<test>")
    assert text.startswith("# from a.jsonl\n# (written out again: the original's comments are not kept)\n")
    assert "  response:\n    p_rc: 0.9\n" in text and "a comment that stays" not in text


def test_a_shipped_domain_stays_valid(tmp_path):
    text, file = read_domain_file("pvd")
    values = {("modalities", "gaze", "sigma"): 0.1616, ("feedback", "look", "w1"): 2.5}
    out = tmp_path / "pvd.yaml"
    out.write_text(fitted_text(text, values, ["fitted"], str(out)))
    domain = load_domain(out)
    assert domain.modalities["gaze"]["sigma"] == pytest.approx(0.1616)
    assert domain.feedback["look"]["w1"] == 2.5
    assert domain.modalities["gesture"] == load_domain("pvd").modalities["gesture"]


def test_numbers_are_floats_in_yaml():
    assert (number(3.0), number(0.000123456789), number(1e-11)) == ("3.0", "0.000123457", "1e-11")


def test_values_added_to_an_empty_flow_mapping_stay_yaml(tmp_path):
    text = BLOCK.replace("language:\n    model: unigram\n    alpha: 0.2  # eq. 4.5\n", "language: {}\n")
    values = {("modalities", "language", "alpha"): 0.5, ("modalities", "language", "p_l"): 0.25}
    fitted = fitted_text(text, values, [], "<test>")
    assert "  language: {alpha: 0.5, p_l: 0.25}\n" in fitted
    assert in_place("a: {b: {c: 1,\n  }}\n", {("a", "b", "d"): 2.0}) == (
        "a: {b: {c: 1, d: 2.0,\n  }}\n",  # after the last value: a trailing comma stays where it was
        False,
    )


def test_values_added_after_a_nested_block_go_before_its_first_key():
    text = "a:\n  b:\n    c: 1\n    n:\n      x: 1\n  e: 2\n"
    fitted, _ = in_place(text, {("a", "b", "d"): 2.0})
    assert fitted == "a:\n  b:\n    d: 2.0\n    c: 1\n    n:\n      x: 1\n  e: 2\n"
    assert yaml.safe_load(fitted)["a"]["b"] == {"d": 2.0, "c": 1, "n": {"x": 1}}


def test_the_header_cannot_add_a_key_or_hold_what_yaml_may_not():
    header = ["from /tmp/y\nrate_hz: 2\n#.jsonl", "and e\x1b[31m.jsonl\u2028x\ufffe"]
    fitted = fitted_text(BLOCK, {}, header, "<test>")  # BLOCK's domain, valid
    assert fitted.startswith(
        "# from /tmp/y\\nrate_hz: 2\\n#.jsonl\n# and e\\x1b[31m.jsonl\\u2028x\\ufffe\n" + BLOCK.splitlines()[0]
    )
    assert "rate_hz" not in yaml.safe_load(fitted)


def test_only_a_path_that_no_longer_resolves_gets_the_hint_on_relative_paths(tmp_path):
    text, original = read_domain_file("kitchen")  # its transition's counts: a file beside it
    elsewhere = tmp_path / "kitchen.yaml"  # written where no counts are
    elsewhere.write_text(text)
    with pytest.raises(MovedPaths):
        check_at(text, str(elsewhere), original)
    with pytest.raises(DomainError) as caught:
        check_at(text.replace("name: kitchen", "name: [kitchen]", 1), str(elsewhere), original)
    assert not isinstance(caught.value, MovedPaths)
