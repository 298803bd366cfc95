"""One simulated trial: a person asks, the robot decides by the rules of a turn, until a pick.

The trial starts at time zero, the end of the experimenter's countdown (4.4.2, 7.4.2): the
simple person begins its first word then, the realistic one begins looking then and speaking
when its eyes have found the item. What a trial's time counts from is its ``clock``:

- ``start``: from time zero (FETCH, 4.4: "from the time the human begins the request"; 4.4.2:
  "the interaction began following a countdown");
- ``heard``: from the tick that takes in the first recognised word, and the robot takes
  nothing in before it (PVD, 7.4.3: "each trial began when the robot heard the user speak").

The trial runs exactly as the live loop runs it with a simulated
person (``dialog.session.loop``, ``--input sim``): on the grid of the domain's
``rate_hz`` ticks, the filter takes in each tick's observations in one step stamped with
the tick's time, and the robot decides when ``dialog.turns`` says it may, through the same
``decide_and_act``. It only jumps over ticks where nothing happens: ticks with no
observation, when such a step leaves the belief as it is (the static transition, and
modalities whose "nothing observed" likelihood is the same for every item, as every
built-in one's is), and with no decision due. Otherwise (chapter 3's drifting transition,
or a plugin whose silence is evidence) it steps at every tick, as the live loop does.

The simulated person streams every modality the domain names (``Sensors.streaming``): the
robot plans with the thesis's model. A pick ends the trial at the decision time plus
``actions.pick.duration_s``; with no pick by ``timeout_s`` (30 s, 7.4.3) the trial times
out, lasts ``timeout_s`` and is wrong. (The live loop has no ``heard`` clock: it opens a trial at
its first evidence, as ``start`` does.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from dialog.actions import Action
from dialog.context import Question, StepContext
from dialog.filter import BeliefFilter
from dialog.model import DialogModel
from dialog.observation import Observation
from dialog.pomdp import Pomdp
from dialog.turns import EPSILON, Floor, TurnRules, decide_and_act, heard_in

CLOCKS = ("start", "heard")
CLOCK_TEXT = {  # what a trial's time counts from, as a report says it
    "start": "times from the end of the countdown",
    "heard": "times from the first word the robot hears, which opens the trial",
}


class Person(Protocol):
    """What a trial needs of a simulated person (``dialog.sim.person``)."""

    def start_trial(self, desired: int, time: float) -> None: ...
    def observations(self, until: float) -> list[Observation]: ...
    def robot_acted(self, action: Action, time: float) -> None: ...
    def next_time(self) -> float: ...


@dataclass(frozen=True)
class TrialResult:
    desired: int
    picked: int  # -1 when the trial timed out
    time_s: float
    questions: int
    errors: tuple[tuple[str, str], ...] = ()  # plugin or policy faults, (source, message), first of each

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


class TrialRunner:
    """Runs trials of one model and policy; made once per worker, used for many trials."""

    def __init__(self, model: DialogModel, pomdp: Pomdp, policy, timeout_s: float):
        self.model, self.pomdp, self.policy, self.timeout_s = model, pomdp, policy, timeout_s
        self.rate_hz = model.domain.rate_hz
        self.rules = TurnRules.of(model, pomdp.sensors, timeout_s)
        self.every_tick = not silence_is_neutral(model)

    def tick_of(self, time: float) -> int:
        """The first tick at or after ``time``."""
        return math.ceil(time * self.rate_hz - EPSILON * self.rate_hz)

    def run(self, person: Person, desired: int, clock: str = "start") -> TrialResult:
        model, world = self.model, self.model.world
        filt = BeliefFilter(model, sensors=self.pomdp.sensors)
        floor = Floor(self.rules, 0.0, timed_from_start=True)
        person.start_trial(desired, 0.0)
        questions, k = 0, 0
        errors: dict[str, str] = {}
        timeout_tick = self.tick_of(self.timeout_s)
        opened = 0.0 if clock == "start" else None  # when the trial's time starts
        while True:
            now = k / self.rate_hz
            observations = person.observations(now)
            if opened is None:  # the robot listens from the first word it hears (7.4.3)
                if any(o.kind == "speech" for o in observations):
                    opened = now
                else:
                    observations = []
            if observations or self.every_tick:
                result = filt.step(observations, now)
                for fault in result.errors:
                    errors.setdefault(fault.source, fault.message)
                floor.heard(heard_in(result, world), now, world)
            if floor.may_decide(now):
                act = decide_and_act(model, filt, self.policy, floor, now)
                for source, message in act.errors:
                    errors.setdefault(source, message)
                person.robot_acted(act.action, now)
                questions += act.action.is_question
            ended = floor.ended(now)
            if ended == "picked":
                assert floor.picked is not None and opened is not None  # a pick follows evidence
                took = min(floor.action_end, self.timeout_s) - opened
                return TrialResult(desired, floor.picked, took, questions, tuple(errors.items()))
            if ended == "timeout":
                return TrialResult(desired, -1, self.timeout_s, questions, tuple(errors.items()))
            k = self._next_tick(k, person, floor, timeout_tick)

    def _next_tick(self, k: int, person: Person, floor: Floor, timeout_tick: int) -> int:
        """The next tick at which something happens: an observation arrives, the robot may
        decide, a pick is done or the trial times out (every tick if silence is evidence)."""
        if self.every_tick:
            return k + 1
        due = [timeout_tick]
        made = person.next_time()
        if made < math.inf:
            due.append(self.tick_of(made))
        decision = floor.next_decision()
        if decision is not None:
            due.append(self.tick_of(decision))
        if floor.picked is not None:
            due.append(self.tick_of(floor.action_end))
        return max(k + 1, min(due))
