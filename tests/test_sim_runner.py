"""Simulated trials: time accounting, determinism across workers and executors, the studies' conditions."""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

from dialog.actions import Action
from dialog.domain import load_domain
from dialog.model import compile_model
from dialog.pomdp import compile_pomdp
from dialog.sim.config import SimulationConfig
from dialog.sim.person import SimulatedPerson
from dialog.sim.report import wilson
from dialog.sim.runner import RunSpec, run_trials
from dialog.sim.study import check_claims, get_study, run_study
from dialog.sim.trial import TrialRunner, silence_is_neutral
from dialog.solver import Decision, Policy


class Scripted(Policy):
    """Decides from a list of actions, then waits; records when it was asked."""

    def __init__(self, actions):
        self.actions, self.times = list(actions), []

    def decide(self, belief, ctx):
        self.times.append(ctx)
        return Decision(self.actions.pop(0) if self.actions else Action("wait"))


@pytest.fixture(scope="module")
def fetch():
    return compile_model(load_domain("fetch"), "unambiguous")


def person(model, seed=0, **sections):
    return SimulatedPerson(model, SimulationConfig.model_validate(sections), np.random.default_rng(seed))


def test_the_robot_starts_at_the_first_evidence_and_time_adds_up(fetch):
    """Time runs from the first word; the robot acts from the first thing it understands (7.4),
    on the live loop's ticks."""
    wait, point = fetch.domain.actions.wait.duration_s, fetch.feedback["point"].duration_s
    policy = Scripted([Action("wait"), Action("point", 2), Action("wait"), Action("pick", 2)])
    runner = TrialRunner(fetch, compile_pomdp(fetch), policy, 30.0)
    request = {"p_deictic_only": 0.0, "p_relational": 0.0}
    p = person(fetch, gesture={"p_point": 0.0}, speech={"word_error_rate": 0.0}, request=request)
    result = runner.run(p, 2)
    tick = 1 / fetch.domain.rate_hz

    def on_tick(t):
        return math.ceil(t / tick - 1e-9) * tick

    # "hand me the" carries no evidence: the first item word (the 4th, at 2.5 words/s, then 1 s
    # to recognise) opens the trial, at the tick that takes it in
    addressed = on_tick(4 / 2.5 + 1.0)
    question_end = addressed + wait + point
    # the answer: 0.5 s to start, one word at 2.5 words/s, 1 s to recognise, heard at the next tick
    heard = on_tick(question_end + 0.5 + 1 / 2.5 + 1.0)
    assert result.time_s == pytest.approx(heard + wait)
    assert result.questions == 1 and result.correct and not result.timed_out
    assert len(policy.times) == 4 and policy.times[2].question is not None


def test_a_trial_with_no_pick_times_out_at_30_s_and_is_wrong(fetch):
    runner = TrialRunner(fetch, compile_pomdp(fetch), Scripted([]), 30.0)
    result = runner.run(person(fetch), 0)
    assert result.timed_out and not result.correct and result.time_s == 30.0


def test_silence_is_neutral_for_the_static_domains_but_not_for_a_drifting_belief(fetch):
    assert silence_is_neutral(fetch)
    assert not silence_is_neutral(compile_model(load_domain("tabletop")))


def test_same_seed_same_numbers_with_one_or_two_workers():
    spec = RunSpec(load_domain("fetch"), "ambiguous", seed=11)
    one = run_trials(spec, 36, workers=1)
    two = run_trials(spec, 36, workers=2)
    for field in ("desired", "picked", "time_s", "questions"):
        np.testing.assert_array_equal(getattr(one, field), getattr(two, field))
    assert np.array_equal(one.desired, np.arange(36) % 6)  # items cycled evenly
    other = run_trials(RunSpec(load_domain("fetch"), "ambiguous", seed=12), 36, workers=1)
    assert not np.array_equal(one.time_s, other.time_s)


@pytest.mark.skipif(
    importlib.util.find_spec("ray") is None,
    reason="Ray is not installed (pip install 'deixis[ray]')",
)
def test_ray_gives_the_same_numbers_as_the_local_pool():
    import ray

    spec = RunSpec(load_domain("fetch"), "unambiguous", seed=3)
    local = run_trials(spec, 24, workers=1)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        remote = run_trials(spec, 24, workers=2, executor="ray")
    finally:
        ray.shutdown()
    np.testing.assert_array_equal(local.picked, remote.picked)
    np.testing.assert_array_equal(local.time_s, remote.time_s)


def test_wilson_interval_matches_its_formula_at_the_edges():
    low, high = wilson(0, 10)
    assert low == 0.0 and high == pytest.approx(0.2775, abs=1e-4)
    low, high = wilson(95, 100)
    assert low == pytest.approx(0.8882, abs=1e-4) and high == pytest.approx(0.9785, abs=1e-4)


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        (
            "fetch",
            {(layout, c) for layout in ("ambiguous", "unambiguous") for c in ("no-feedback", "always-ask", "pomdp")},
        ),
        ("pvd", {(None, "control"), (None, "physical"), (None, "mr")}),
    ],
)
def test_a_study_runs_every_condition_and_checks_every_claim(name, expected):
    study = get_study(name)
    results = run_study(study, study.conditions, 6, seed=0, workers=1)
    assert {r.condition.key for r in results} == expected
    assert all(r.summary.trials == 6 for r in results)
    checks = check_claims(study, results)
    assert len(checks) == len(study.claims)
    questions = {r.condition.name: r.summary.mean_questions for r in results}
    assert questions.get("no-feedback", 0) == 0 and questions.get("control", 0) == 0
