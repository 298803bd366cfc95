"""A simulated person of known parameters for the fit's tests: it behaves exactly as the robot's
observation model says a person does, with values of its own (``truth``), so that what a fit
should recover is known. At each decision epoch (the start of a trial, every wait, every question)
each modality samples one step's observations with its ``sample`` (an arrival with its p, a ray
with angle |N(0, σ²)|, one word), due when the epoch's action is over: the arrival probabilities
are per epoch, as the fit estimates them. A modality that answers questions speaks only in the
reply to one (an answer with p_r, read through the question's interpretation): each question is
answered at most once, as the fit's p_r counts them (docs/fitting.md)."""

from __future__ import annotations

import math

import numpy as np

from dialog.actions import PICK, WAIT, Action
from dialog.context import Question, StepContext
from dialog.model import DialogModel


class ModelPerson:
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
