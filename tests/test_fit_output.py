"""The fitted domain file: each value in the scalar that held it, comments and layout kept; a
value the file did not set added to its section in the section's style; no section at all: the
document written out again; the result always a domain that validates."""

from __future__ import annotations

import pytest

from dialog.domain import load_domain
from dialog.domain.load import read_domain_file
from dialog.fit.output import fitted_text, number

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
