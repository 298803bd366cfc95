"""The thesis's orderings and what a study says it ran, on hand-made trial tables.

Conditions of 100 trials; accuracy in points: the variance of a mean of 100·correct is
p(1 − p)·100²·n / (n − 1) / n. Times alternate mean ± 1 s, a variance of the mean of (100 / 99) / 100.
"""

from __future__ import annotations

import numpy as np

from dialog.domain import load_domain
from dialog.sim.report import summarise
from dialog.sim.runner import RunSpec, Trials
from dialog.sim.study import ConditionResult, check_ordering, get_study, run_description
from dialog.sim.tables import study_markdown

N = 100


def table(correct: int, mean_time: float) -> Trials:
    desired = np.arange(N) % 6
    picked = np.where(np.arange(N) < correct, desired, (desired + 1) % 6)
    times = mean_time + np.where(np.arange(N) % 2 == 0, -1.0, 1.0)
    return Trials(desired, picked, times, np.zeros(N, dtype=int))


def pvd_results(cells: dict[str, tuple[int, float]]) -> list[ConditionResult]:
    study = get_study("pvd")
    spec = RunSpec(load_domain("pvd"), person="realistic", clock="heard", seed=3)
    out = []
    for condition in study.conditions:
        trials = table(*cells[condition.name])
        out.append(ConditionResult(condition, spec, trials, summarise(trials, 6)))
    return out


def test_the_pvd_orderings_are_judged_by_their_intervals():
    """Accuracy: physical − control = 20 ± 1.96·√(24.24 + 16.16) = [7.5, 32.5]; mr − physical =
    15 ± 1.96·√(16.16 + 4.80) = [6.0, 24.0]. Time: mr − physical = −4 ± 1.96·√0.0202: all clear."""
    study = get_study("pvd")
    accuracy, fastest = study.orderings
    results = pvd_results({"control": (60, 8.0), "physical": (80, 9.0), "mr": (95, 5.0)})
    shown, verdict = check_ordering(accuracy, results)
    assert verdict == "reproduced" and "physical − control: +20.00 pts [+7.54, +32.46]" in shown
    assert check_ordering(fastest, results)[1] == "reproduced"
    slow_mr = pvd_results({"control": (60, 8.0), "physical": (80, 5.0), "mr": (95, 9.0)})
    assert check_ordering(fastest, slow_mr)[1] == "not reproduced"
    close = pvd_results({"control": (60, 8.0), "physical": (62, 9.0), "mr": (95, 5.0)})  # 2 ± 13.5 points
    assert check_ordering(accuracy, close)[1] == "not reproduced"


def test_as_fast_as_means_not_clearly_slower():
    fetch = get_study("fetch")
    as_fast = next(o for o in fetch.orderings if "as fast" in o.text)
    spec = RunSpec(load_domain("fetch"), seed=0)

    def results(pomdp_time: float) -> list[ConditionResult]:
        out = []
        for condition in fetch.conditions:
            trials = table(90, pomdp_time if condition.name == "pomdp" else 5.0)
            out.append(ConditionResult(condition, spec, trials, summarise(trials, 6)))
        return out

    assert check_ordering(as_fast, results(5.0))[1] == "reproduced"  # the same: an interval around 0
    assert check_ordering(as_fast, results(4.0))[1] == "reproduced"  # faster
    assert check_ordering(as_fast, results(6.0))[1] == "not reproduced"  # clearly slower


def test_a_study_says_what_it_ran_and_prints_its_rules():
    results = pvd_results({"control": (60, 8.0), "physical": (80, 9.0), "mr": (95, 5.0)})
    study = get_study("pvd")
    described = run_description(study, results)
    assert described.startswith("Simulated: 100 trials per condition (5 simulated people of 18 trials and one of 10)")
    assert "the realistic person, seed 3" in described and "first word the robot hears" in described
    text = study_markdown(study, results, [])
    assert "Verdicts: *agrees*" in text and "Rule: an ordering is reproduced" in text
    assert "| accuracy: control < physical < mixed reality |" in text
