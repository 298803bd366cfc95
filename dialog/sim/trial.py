"""One simulated trial: a person asks, the robot decides at its decision epochs, until a pick.

The clock starts at the onset of the person's first word (4.4: "from the time the human
begins the request"). The robot takes part from the first observation that reaches it
(7.4: a trial "began when the robot heard the user speak"): it does not ask about a
uniform belief before the person has said or shown anything. It then runs as the live
loop does, with the same ``BeliefFilter``, policy and
``dialog.acting.carry_out``, but jumps from one decision epoch to the next instead of ticking at the
domain's ``rate_hz``:

- a ``wait`` lasts the domain's ``actions.wait.duration_s``; a question its kind's
  ``duration_s`` (the robot is busy while it asks) and then up to its ``answer_wait_s``
  of listening, cut short at the first live tick that brings a spoken yes or no; then
  the robot decides again;
- before each decision the filter takes in everything the person made since the
  last one, in one step. While the robot asked, and some modality reads the
  question's age (gaze is ignored for 1 s after a question, 7.3.2), it takes them in
  one step per live tick that has observations, stamped with that tick's time, so
  that the modalities see the context the live loop would have given them;
- steps with no observation are skipped: for the static transition and modalities
  whose "nothing observed" likelihood is the same for every item (every built-in one)
  they leave the belief as it is. Otherwise (chapter 3's drifting transition, or a
  plugin whose silence is evidence) the trial steps at every live tick, as the live
  loop does.

A pick ends the trial at the decision time plus ``actions.pick.duration_s``; with no pick
by ``timeout_s`` (30 s, 7.4.3) the trial times out, lasts ``timeout_s`` and is wrong.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dialog.acting import carry_out
from dialog.actions import PICK
from dialog.context import Question, StepContext
from dialog.filter import BeliefFilter
from dialog.model import DialogModel
from dialog.observation import Observation, answered
from dialog.pomdp import Pomdp
from dialog.sim.person import SimulatedPerson


@dataclass(frozen=True)
class TrialResult:
    desired: int
    picked: int  # -1 when the trial timed out
    time_s: float
    questions: int

    @property
    def timed_out(self) -> bool:
        return self.picked < 0

    @property
    def correct(self) -> bool:
        return self.picked == self.desired


def silence_is_neutral(model: DialogModel) -> bool:
    """Whether a step with no observation leaves every belief as it is (then it can be skipped)."""
    if not model.transition.identity:
        return False
    contexts = [StepContext()] + [StepContext(Question(kind, 0), 0.0) for kind in model.feedback]
    contexts += [StepContext(Question(kind, 0), math.inf) for kind in model.feedback]
    for ctx in contexts:
        for modality in model.modalities.values():
            try:
                values = np.asarray(modality.log_likelihood([], ctx), dtype=float)
            except Exception:  # a broken plugin: let the filter report it, tick by tick
                return False
            if values.shape != (model.world.n,) or not np.all(np.isfinite(values)) or np.ptp(values) > 1e-12:
                return False
    return True


def reads_question_age(model: DialogModel, tries: int = 50) -> bool:
    """Whether some modality's likelihood of an observation changes with the question's age."""
    rng = np.random.default_rng(0)
    ages = (0.0, 0.1, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 5.0, 10.0, math.inf)
    for kind in model.feedback:
        for modality in model.modalities.values():
            for _ in range(tries):
                try:
                    observations = modality.sample(0, StepContext(Question(kind, 0), 0.0), rng)
                    if not observations:
                        continue
                    rows = [
                        np.asarray(modality.log_likelihood(observations, StepContext(Question(kind, 0), a)))
                        for a in ages
                    ]
                except Exception:  # a broken plugin: take the careful path
                    return True
                if any(not np.array_equal(rows[0], row) for row in rows[1:]):
                    return True
                break
    return False


class TrialRunner:
    """Runs trials of one model and policy; made once per worker, used for many trials."""

    def __init__(self, model: DialogModel, pomdp: Pomdp, policy, timeout_s: float):
        self.model, self.pomdp, self.policy, self.timeout_s = model, pomdp, policy, timeout_s
        self.tick = 1.0 / model.domain.rate_hz
        self.every_tick = not silence_is_neutral(model)
        self.ticks_while_asking = reads_question_age(model)

    def run(self, person: SimulatedPerson, desired: int) -> TrialResult:
        model, policy = self.model, self.policy
        filt = BeliefFilter(model)
        person.start_trial(desired, 0.0)
        now = previous = min(person.next_time(), self.timeout_s)
        questions, asking = 0, False
        while True:
            self._take_in(
                filt,
                person.observations(now),
                previous,
                now,
                per_tick=asking and self.ticks_while_asking,
            )
            if now >= self.timeout_s:
                return TrialResult(desired, -1, self.timeout_s, questions)
            action = policy.decide(filt.belief, filt.context(now)).action
            carry_out(model, filt, action, now)
            person.robot_acted(action, now)
            if action.kind == PICK:
                end = min(now + self.pomdp.duration(action), self.timeout_s)
                return TrialResult(desired, int(action.item), end, questions)
            asking = action.is_question
            questions += asking
            if asking:
                previous = now = self._listen(filt, person, now, model.feedback[action.kind])
            else:
                previous, now = now, now + self.pomdp.duration(action)

    def _listen(self, filt: BeliefFilter, person: SimulatedPerson, asked_at: float, feedback) -> float:
        """Take in what comes while the robot asks and then listens for the answer, as the
        live loop does; return when the robot decides again: when the question is over if
        a yes or no came while it was asked, else at the first live tick that brings one,
        or when its ``answer_wait_s`` is over."""
        question_end = min(asked_at + feedback.duration_s, self.timeout_s)
        during = person.observations(question_end)
        self._take_in(filt, during, asked_at, question_end, self.ticks_while_asking)
        if answered(during, self.model.world):
            return question_end  # answered while being asked
        t, deadline = question_end, min(question_end + feedback.answer_wait_s, self.timeout_s)
        while t < deadline:
            previous, t = t, min(t + self.tick, deadline)
            observations = person.observations(t)
            self._take_in(filt, observations, previous, t, self.ticks_while_asking)
            if answered(observations, self.model.world):
                break
        return t

    def _take_in(
        self,
        filt: BeliefFilter,
        observations: list[Observation],
        start: float,
        end: float,
        per_tick: bool,
    ) -> None:
        """Step the filter with the observations made in ``(start, end]`` (see the module's docstring)."""
        if not self.every_tick:
            if not observations:
                return
            if not per_tick:
                filt.step(observations, end)
                return
        groups: dict[float, list[Observation]] = {}
        if self.every_tick:
            first, last = math.floor(start / self.tick) + 1, math.floor(end / self.tick + 1e-9)
            groups = {k * self.tick: [] for k in range(first, last + 1)}
        for o in observations:
            groups.setdefault(self._tick_of(o.time, end), []).append(o)
        for t in sorted(groups):
            filt.step(groups[t], t)

    def _tick_of(self, time: float, end: float) -> float:
        """The live tick that would take in an observation made at ``time`` (never after ``end``)."""
        return min(math.ceil(time / self.tick - 1e-9) * self.tick, end)
