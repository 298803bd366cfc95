"""Recovery: logs of a simulated person whose parameters are known and unlike the robot's defaults
(a noisier pointer, a person who rarely answers) give fitted values whose 99 % intervals hold the
truth in at least 19 of 20 seeds, for every parameter. The person behaves exactly as the model
says (``ModelPerson``), so the truth is the model's own parameter; the robot plans with its
defaults throughout."""

from __future__ import annotations

import math
import time

import numpy as np
import yaml

from dialog.actions import PICK, WAIT, Action
from dialog.context import Question, StepContext
from dialog.domain import load_domain
from dialog.domain.load import parse_domain, read_domain_file
from dialog.fit.fitting import fit_logs
from dialog.model import DialogModel, compile_model
from dialog.sim.log import run_logged
from dialog.sim.runner import RunSpec


class ModelPerson:
    """A simulated person of known parameters for the fit's tests: it behaves exactly as the robot's
    observation model says a person does, with values of its own (``truth``), so that what a fit
    should recover is known. At each decision epoch (the start of a trial, every wait, every question)
    each modality samples one step's observations with its ``sample`` (an arrival with its p, a ray
    with angle |N(0, σ²)|, one word), due when the epoch's action is over: the arrival probabilities
    are per epoch, as the fit estimates them. A modality that answers questions speaks only in the
    reply to one (an answer with p_r, read through the question's interpretation): each question is
    answered at most once, as the fit's p_r counts them (docs/fitting.md)."""

    def __init__(self, truth: DialogModel):
        self.truth = truth
        self.rng = np.random.default_rng(0)
        self.due: list = []
        self.at = math.inf
        self.desired = 0
        self.question: tuple[Question, float] | None = None  # the robot's last question, when asked

    def meet(self, rng: np.random.Generator) -> None:
        """Every participant is alike."""

    def _draw(self, time: float, ctx: StepContext, reply: bool = False) -> None:
        made = []
        for modality in self.truth.modalities.values():
            if reply or not modality.answers_questions:
                made += modality.sample(self.desired, ctx, self.rng)
        self.due, self.at = made, time

    def start_trial(self, desired: int, time: float) -> None:
        self.desired, self.question = desired, None
        self._draw(time, StepContext())

    def observations(self, until: float) -> list:
        if until + 1e-9 < self.at:
            return []
        made, self.due, self.at = self.due, [], math.inf
        return made

    def robot_acted(self, action: Action, time: float) -> None:
        domain = self.truth.domain
        if action.kind == PICK:
            self.due, self.at = [], math.inf
        elif action.kind == WAIT:  # the last question is still q (docs/model.md §2)
            at = time + domain.actions.wait.duration_s
            asked = self.question
            self._draw(at, StepContext() if asked is None else StepContext(asked[0], at - asked[1]))
        else:
            assert action.item is not None
            self.question = (Question(action.kind, action.item), time)
            duration = self.truth.feedback[action.kind].duration_s
            self._draw(time + duration, StepContext(self.question[0], duration), reply=True)

    def next_time(self) -> float:
        return self.at


TRUTH = {
    "gesture": {"sigma": 0.12, "p_g": 0.6},  # the robot's pvd default: 0.06, 0.3
    "gaze": {"sigma": 0.05, "p_g": 0.5},  # 0.02, 0.8
    "language": {"alpha": 0.6, "p_l": 0.5},  # 0.2, 0.95
    "response": {"p_r": 0.3, "p_rc": 0.9},  # 0.6, 0.999
}
TRIALS = 200
SEEDS = 20
# 19 of 20 inside is what a 99 % interval promises (inside 20 × 0.99 = 19.8 times on average; 19 or
# more with probability 0.98); a 95 % one holds the truth 19 or more times in 20 only with 0.74
LEVEL = 0.99


def robot_text() -> str:
    """PVD with the unigram language (its one-word samples are the model exactly, 4.3.3) and a wide
    gesture threshold (so that a noisy ray is seldom "no gesture", which would cut its tail)."""
    data = yaml.safe_load(read_domain_file("pvd")[0])
    data["modalities"]["language"] = {"model": "unigram", "alpha": 0.2, "p_l": 0.95}
    data["modalities"]["gesture"]["threshold"] = 0.6
    return yaml.safe_dump(data, sort_keys=False)


def truth_model(text: str):
    data = yaml.safe_load(text)
    for name, values in TRUTH.items():
        data["modalities"][name].update(values)
    return compile_model(parse_domain(yaml.safe_dump(data), "<truth>"))


def test_fitted_intervals_hold_the_truth_in_19_of_20_seeds(tmp_path):
    started = time.perf_counter()
    text = robot_text()
    path = tmp_path / "robot.yaml"
    path.write_text(text)
    domain = load_domain(path)
    person = ModelPerson(truth_model(text))
    names = [f"{m}.{p}" for m, values in TRUTH.items() for p in values]
    inside = {name: 0 for name in names}
    for seed in range(SEEDS):
        log = tmp_path / f"seed{seed}.jsonl"
        run_logged(RunSpec(domain, seed=seed), TRIALS, str(log), (str(path), text), person=person)
        result = fit_logs([str(log)], params=names, holdout=0.0, level=LEVEL)
        for slot in result.estimate.slots:
            ci = result.intervals[slot.name]
            truth = TRUTH[slot.plugin][slot.parameter.name]
            inside[slot.name] += ci is not None and ci[0] <= truth <= ci[1]
    assert {name: count for name, count in inside.items() if count < SEEDS - 1} == {}
    assert time.perf_counter() - started < 60
