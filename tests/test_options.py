"""Numeric command-line options: each kind checked at parse time, within a stated bound, never a traceback."""

from __future__ import annotations

import argparse
import contextlib
import io
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dialog.bounds import MAX_TRIALS
from dialog.commands import build_parser, main, options
from dialog.sim.runner import default_workers

# what each command needs besides the option under test (only parsed, except where the test runs it)
BASE = {
    "script": ["pvd", "duck"],
    "run": ["pvd", "--headless"],
    "tui": [],
    "simulate": ["fetch", "--trials", "2"],
    "study": ["fetch"],
    "solve": ["pvd", "-o", "policy.json"],
    "context": ["fit", "corpus.jsonl", "--domain", "kitchen", "-o", "counts.json"],
    "serve": ["pvd"],
    "fit": ["log.jsonl", "-o", "fitted.yaml"],
}


def numeric_actions(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    bounded = options.Integer | options.Number
    return [a for a in parser._actions if a.option_strings and (a.type in (int, float) or isinstance(a.type, bounded))]


def commands() -> dict[str, argparse.ArgumentParser]:
    return build_parser()[1]


def command_params():
    return sorted(BASE)


def test_every_command_with_a_numeric_option_is_covered_here():
    assert {name for name, parser in commands().items() if numeric_actions(parser)} == set(BASE)


@pytest.mark.parametrize("command", command_params())
def test_every_numeric_option_has_a_bounded_type(command):
    for action in numeric_actions(commands()[command]):
        assert isinstance(action.type, options.Integer | options.Number), f"{command} {action.option_strings[0]}"


@pytest.mark.parametrize(
    ("kind", "good", "bad"),
    [
        (
            options.seed,
            ["0", "7", str(2**63 - 1), " 12 "],
            ["-1", str(2**63), "1.5", "1e3", "0x10", "abc", "", "9" * 5000],
        ),
        (options.trials, ["1", str(MAX_TRIALS)], ["0", str(MAX_TRIALS + 1), "1000000000", "2.0", "-3"]),
        (options.workers, ["1", "4096"], ["0", "4097", "-1", "two"]),
        (options.rate_hz, ["0.1", "14", "1000", "1e2"], ["1e-300", "0", "-5", "0.09", "1000.5", "inf", "nan", "x"]),
    ],
)
def test_each_kind_of_value_takes_its_range_and_says_it_otherwise(kind, good, bad):
    for text in good:
        assert kind(text) == (int(text) if isinstance(kind, options.Integer) else float(text))
    for text in bad:
        with pytest.raises(argparse.ArgumentTypeError) as refused:
            kind(text)
        assert str(refused.value).startswith("expected ") and str(refused.value).endswith(f"got {text!r}")


def parse(command: str, argv: list[str]) -> tuple[argparse.Namespace | None, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            return commands()[command].parse_intermixed_args(argv), err.getvalue()
        except SystemExit as exit:
            assert exit.code == 2
            return None, err.getvalue()


TEXTS = st.one_of(
    st.integers(-(2**70), 2**70).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["", "nan", "inf", "-inf", "1e-300", "1e308", "0", "-0", "0x1f", "1_000", "٣", "9" * 5000]),
    st.text(max_size=12),
)


@pytest.mark.parametrize("command", sorted(BASE))
def test_random_values_for_every_numeric_option_are_refused_in_one_line_or_within_bounds(command):
    """Every option of a bounded type (run's --rate and --trials join once they have one)."""
    actions = [a for a in numeric_actions(commands()[command]) if not isinstance(a.type, type)]
    tried = []

    @settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(st.sampled_from(actions), TEXTS)
    def check(action, text):
        option = action.option_strings[-1]
        args, err = parse(command, [*BASE[command], f"{option}={text}"])
        tried.append(text)
        assert "Traceback" not in err
        if args is None:
            assert err.splitlines()[-1].startswith(f"deixis {command}: error: argument {option}: expected ")
            return
        value = getattr(args, action.dest)
        assert action.type.low <= value <= action.type.high and math.isfinite(value)

    check()
    assert len(tried) >= 100


def run_quietly(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)  # an exception escaping here is the traceback a person would see
    return status, out.getvalue(), err.getvalue()


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**63 - 1),
    trials=st.integers(1, 3),
    workers=st.one_of(st.integers(1, 4), st.integers(5, options.MAX_WORKERS)),
)
def test_any_value_in_bounds_runs_to_the_end(seed, trials, workers):
    """Values the parser takes do not fail later: the seed reaches numpy's generators, workers the pool."""
    status, out, err = run_quietly(["script", "pvd", "the duck", "--seed", str(seed)])
    assert status == 0 and "robot:" in out and "Traceback" not in err
    argv = ["simulate", "fetch", "--trials", str(trials), "--workers", str(workers), "--seed", str(seed), "--json"]
    status, out, err = run_quietly(argv)
    assert status == 0 and f'"trials": {trials}' in out and "Traceback" not in err
    capped = workers > default_workers()
    warning = f"deixis: warning: --workers {workers} capped at the {default_workers()} cores of this machine"
    assert (warning in err.splitlines()) == capped


def test_the_largest_seed_reaches_the_study_and_the_solver(tmp_path):
    seed = str(2**63 - 1)
    status, out, err = run_quietly(["study", "fetch", "--trials", "1", "--conditions", "pomdp", "--seed", seed])
    assert status == 0 and "pomdp" in out and "Traceback" not in err
    argv = ["solve", "pvd", "--feedback", "none", "-o", str(tmp_path / "p.json"), "--seed", seed]
    status, out, err = run_quietly([*argv, "--option", "beliefs=100", "--option", "iterations=3"])
    assert status == 0 and "wrote" in out and "Traceback" not in err
