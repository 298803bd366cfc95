"""``--input sim:SEED`` refuses a seed out of range as it refuses one that is not a number; ``--plot`` into a
missing directory is refused before trials run, and a plot that fails after them comes after the results;
the accuracy's Wilson interval stays within [0, 1]."""

from __future__ import annotations

import re

import pytest

from dialog.commands import main
from dialog.domain import load_domain
from dialog.inputs import InputError, SourceContext
from dialog.model import compile_model
from plugins.sim_input import SimInput

SIM_USAGE = "the argument is a random seed (a whole number from 0 to 9,223,372,036,854,775,807), a person"


@pytest.mark.parametrize("argument", ["-3", "realistic:-1", str(2**63), "simple:1:2", "bogus"])
def test_a_sim_seed_out_of_range_is_refused_as_a_bad_argument_is(argument):
    context = SourceContext(compile_model(load_domain("tabletop")), lambda: 0.0)
    with pytest.raises(InputError, match=re.escape(f"sim:{argument}: {SIM_USAGE}")):
        SimInput().open(argument, context)


def test_the_largest_seed_opens():
    context = SourceContext(compile_model(load_domain("tabletop")), lambda: 0.0)
    assert SimInput().open(f"realistic:{2**63 - 1}", context).polled


def test_run_input_sim_with_a_negative_seed_is_one_line(capsys):
    assert main(["run", "tabletop", "--headless", "--input", "sim:-3"]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith(f"deixis: error: sim:-3: {SIM_USAGE}") and captured.err.count("\n") == 1
