"""``--input sim:SEED`` refuses a seed out of range as it refuses one that is not a number; ``--plot`` into a
missing directory is refused before trials run, and a plot that fails after them comes after the results;
the accuracy's Wilson interval stays within [0, 1], and is 0 (1) exactly at no (every) success."""

from __future__ import annotations

import json
import re

import pytest
from hypothesis import given
from hypothesis import strategies as st

from dialog.commands import main
from dialog.domain import load_domain
from dialog.errors import UserError
from dialog.inputs import InputError, SourceContext
from dialog.model import compile_model
from dialog.sim.report import wilson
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


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "fetch", "--trials", "10"],
        ["study", "fetch", "--trials", "10"],
        ["study", "kitchen", "--trials", "10"],
        ["bench", "--quick"],
    ],
)
def test_a_plot_into_a_missing_directory_is_refused_before_anything_runs(argv, tmp_path, capsys):
    target = tmp_path / "missing" / "x.png"
    with pytest.raises(SystemExit) as stop:
        main([*argv, "--plot", str(target)])
    assert stop.value.code == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == (
        f"deixis {argv[0]}: error: argument --plot: '{target}': no such directory '{target.parent}'\n"
    )


def test_a_plot_that_is_a_directory_or_without_matplotlib_is_refused(tmp_path, capsys, monkeypatch):
    with pytest.raises(SystemExit):
        main(["simulate", "fetch", "--trials", "2", "--plot", str(tmp_path)])
    assert capsys.readouterr().err.endswith(f"'{tmp_path}' is a directory, not a file to draw to\n")
    monkeypatch.setattr("importlib.util.find_spec", lambda name: None)
    with pytest.raises(SystemExit):
        main(["simulate", "fetch", "--trials", "2", "--plot", str(tmp_path / "x.png")])
    assert capsys.readouterr().err == (
        "deixis simulate: error: argument --plot: needs matplotlib: pip install 'deixis[plot]'\n"
    )


RESULTS_THEN_PLOT = [
    (["simulate", "fetch", "--trials", "4", "--workers", "1"], "dialog.commands.simulate.plot_participants"),
    (
        ["study", "pvd", "--trials", "2", "--conditions", "control", "--workers", "1"],
        "dialog.commands.study.plot_participants",
    ),
    (["study", "kitchen", "--trials", "20"], "dialog.sim.kitchen_report.plot"),
]


@pytest.mark.parametrize(
    ("argv", "plotter", "output"),
    [
        (argv, plotter, output)
        for argv, plotter in RESULTS_THEN_PLOT
        for output in ("table", "--json", "--markdown")
        if not (output == "--markdown" and argv[0] == "simulate")  # simulate has no --markdown
    ],
)
def test_a_plot_that_fails_after_the_trials_comes_after_their_results(
    argv, plotter, output, tmp_path, capsys, monkeypatch
):

    def full_disk(*args):
        raise UserError(f"cannot write {target}: No space left on device")

    monkeypatch.setattr(plotter, full_disk)
    target = tmp_path / "x.png"
    assert main([*argv, "--plot", str(target)] + [output] * (output != "table")) == 1
    captured = capsys.readouterr()
    assert captured.err == f"deixis: error: cannot write {target}: No space left on device\n"
    if output == "--json":
        assert json.loads(captured.out)
    else:
        assert "95 %" in captured.out and "wrote" not in captured.out  # the table (or Markdown) and its interval


@given(st.integers(1, 10**7).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_the_wilson_interval_holds_the_proportion_within_0_and_1(counts):
    successes, n = counts
    low, high = wilson(successes, n)
    assert 0.0 <= low <= successes / n <= high <= 1.0
    assert (low == 0.0) == (successes == 0) and (high == 1.0) == (successes == n)


def test_simulate_json_with_no_trial_right_has_an_interval_from_exactly_0(capsys):
    """FETCH's simulation has no eye tracker (gaze is off by default): a robot reading only gaze times out each trial."""
    argv = ["simulate", "fetch", "--trials", "3", "--workers", "1", "--modalities", "gaze", "--json"]
    assert main(argv) == 0
    found = json.loads(capsys.readouterr().out)
    assert found["accuracy"] == 0.0 and found["accuracy_ci95"][0] == 0.0
