"""The rules of a turn, written once: every loop that decides and acts uses this module.

The live session (``dialog.session.loop``), the simulator (``dialog.sim.trial``), scripted
turns (``dialog.script``), replay and ``dialog.evaluate`` differ only in their clock and
their inputs. The rules (docs/session.md):

- **When the robot may decide.** Once the trial has its first evidence (the robot does
  not ask about a uniform belief before anyone has said or shown anything it understands;
  7.4: a trial "began when the robot heard the user speak"), and whenever its last action
  is over. Observations that favour no item (an unknown word, a "no" with no question
  pending) are shown as such and neither open a trial nor count as the person's turn,
  except speech with a word of an item's vocabulary (``heard_in``): the person asked, even
  where the word favours no item (every item shares it, or the domain has one item).
- **How long an action keeps it busy.** A ``wait`` lasts ``actions.wait.duration_s``; a
  question its kind's ``duration_s`` and then, while the person's evidence streams, up to
  its ``answer_wait_s`` of listening; a pick ``actions.pick.duration_s``, and then the
  trial is over.
- **When an answer counts.** Always: an answer given while the question is still being
  asked counts, and the robot decides once the question is over. While it listens, the
  first spoken yes or no ends the listening.
- **Turns.** When nothing streams (a chat), the person has said all they will until the
  robot acts: after each action the robot waits, with no time limit, for the person's
  next turn, and decides once that turn has come and its action is over.
- **When a trial ends.** With a pick, once the pick is carried out; with no pick after
  ``timeout_s``, if the session has a timeout (the studies' 30 s, thesis 7.4.3; an
  interactive session has none).
- **What the next trial starts from.** A pick hands an item over; the next trial's belief
  starts from the transition's prior given the items handed over so far (``Handovers``: the
  context models of thesis 3.8-3.10; uniform for ``static`` and ``sticky``).

``decide_and_act`` is the one decide-and-act step: it asks the policy (a policy that
raises or returns an action the model does not have is reported, and the robot waits; one
that overruns a live session's budget is taken out, and the session stops), updates the
known part of the state through ``dialog.acting.carry_out`` (in a live session a feedback
plugin whose ``perform`` fails is named once, and its questions stay their line of text)
and tells the ``Floor`` what the robot is now busy with. Every plugin call goes through the
model's guard (``dialog.guard``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from operator import methodcaller
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from dialog.acting import InvalidAction, carry_out, checked_action
from dialog.actions import PICK, WAIT, Action
from dialog.belief import Belief
from dialog.guard import PluginFault, PluginOverrun
from dialog.model import component_label
from dialog.observation import Observation, answered, item_words
from dialog.solver import Decision

if TYPE_CHECKING:
    from dialog.filter import BeliefFilter, StepResult
    from dialog.model import DialogModel
    from dialog.sensors import Sensors

EPSILON = 1e-9  # seconds: times closer than this are the same time (a tick of a fake clock)


def heard_in(step: StepResult, world: Any) -> tuple[Observation, ...]:
    """What of a filter step is the person's turn for ``Floor.heard``: the observations that
    moved the belief, speech that names an item's word though it moved nothing, and what a
    modality says refers to an item though it moved nothing (a ray at the only item:
    ``CompiledModality.refers_to_an_item``). Without them a domain of one item, or of items the
    words or rays cannot tell apart, would never open a trial."""
    named = tuple(
        o for o in step.uninformative if o.kind == "speech" and o not in step.referring and item_words([o], world)
    )
    return step.evidence + named + step.referring


@dataclass(frozen=True)
class TurnRules:
    """The durations and the session's kind of turn-taking, from a model and its sensors."""

    wait_s: float
    pick_s: float
    question_s: Mapping[str, float]
    listen_s: Mapping[str, float]
    turn_based: bool
    timeout_s: float | None = None
    streamed: tuple[str, ...] = ()  # the modalities that stream, for ``Floor.waiting_for``
    # kinds that are an answer in themselves (a head nod: a modality that answers questions and
    # reads no speech); a spoken answer is one of the response words (``answered``)
    answer_kinds: frozenset[str] = frozenset()

    @classmethod
    def of(cls, model: DialogModel, sensors: Sensors, timeout_s: float | None = None) -> TurnRules:
        actions = model.domain.actions
        return cls(
            actions.wait.duration_s,
            actions.pick.duration_s,
            MappingProxyType({k: f.duration_s for k, f in model.feedback.items()}),
            MappingProxyType({k: f.answer_wait_s for k, f in model.feedback.items()}),
            sensors.turn_based,
            timeout_s,
            tuple(name for name in model.modalities if sensors.planned_always(name)),
            frozenset(
                kind
                for name, compiled in model.modalities.items()
                if compiled.answers_questions
                for kind in model.reads[name]
                if kind != "speech"
            ),
        )


class Floor:
    """One trial's turn-taking: who has the floor, and until when the robot is busy.

    ``started`` is when the trial began; the timeout counts from it when ``timed_from_start``
    (the simulator, whose person starts speaking then), else from the first observation (a
    live person, who may start speaking long after the trial began).
    """

    def __init__(self, rules: TurnRules, started: float, timed_from_start: bool = False):
        self.rules, self.started, self.timed_from_start = rules, started, timed_from_start
        self.addressed_at: float | None = None  # the trial's first observation
        self.heard_at = -math.inf  # the last observation
        self.decided_at = -math.inf  # the last decision
        self.action_end = started  # when the robot's last action is carried out
        self.busy_until = started  # when it may decide again (inf: when the person's turn comes)
        self.listening = False  # a question's answer is awaited in a listening window
        self.awaiting_turn = False  # the robot acted and waits for the person's next turn
        self.picked: int | None = None
        self.last: Action | None = None

    # what happens -------------------------------------------------------------------
    def heard(self, observations: Sequence[Observation], now: float, world: Any) -> None:
        """The person's observations (``heard_in``) were taken in at ``now``."""
        if not observations:
            return
        if self.addressed_at is None:
            self.addressed_at = now
        self.heard_at = now
        if self.awaiting_turn:  # the person's turn has come: decide once the action is over
            self.awaiting_turn = False
            self.busy_until = self.action_end
        if self.listening and (  # the answer ends the listening
            answered(observations, world) or any(o.kind in self.rules.answer_kinds for o in observations)
        ):
            self.listening = False
            self.busy_until = max(now, self.action_end)

    def acted(self, action: Action, now: float) -> None:
        """The robot began ``action`` at ``now``."""
        rules = self.rules
        self.decided_at, self.last, self.listening = now, action, False
        if action.kind == WAIT:
            self.action_end = self.busy_until = now + rules.wait_s
        elif action.kind == PICK:
            self.picked = action.item
            self.action_end = now + rules.pick_s
            self.busy_until = math.inf
            return
        else:
            self.action_end = now + rules.question_s[action.kind]
            self.listening = not rules.turn_based
            self.busy_until = self.action_end + rules.listen_s[action.kind]
        if rules.turn_based:
            self.awaiting_turn, self.busy_until = True, math.inf

    # what the loops ask ---------------------------------------------------------------
    @property
    def addressed(self) -> bool:
        return self.addressed_at is not None

    def may_decide(self, now: float) -> bool:
        return self.addressed and self.picked is None and now >= self.busy_until - EPSILON

    def next_decision(self) -> float | None:
        """When the robot will decide if nothing more is heard (None: only once something is)."""
        if not self.addressed or self.picked is not None or math.isinf(self.busy_until):
            return None
        return self.busy_until

    def ended(self, now: float) -> str | None:
        """``picked`` once a pick is carried out, ``timeout`` past the timeout, else None."""
        if self.picked is not None:
            return "picked" if now >= self.action_end - EPSILON else None
        if self.timeout_at is not None and now >= self.timeout_at - EPSILON:
            return "timeout"
        return None

    @property
    def timeout_at(self) -> float | None:
        if self.rules.timeout_s is None:
            return None
        if self.timed_from_start:
            return self.started + self.rules.timeout_s
        return None if self.addressed_at is None else self.addressed_at + self.rules.timeout_s

    def responded(self, now: float) -> bool:
        """Whether the robot has acted on everything it heard and that action is over. A wait
        decided after the last thing heard counts at once: it waits for more, and with the input
        over (what the loop asks this for) nothing more comes, so the robot would wait for good."""
        if self.decided_at < self.heard_at:
            return False
        return now >= self.action_end - EPSILON or (self.last is not None and self.last.kind == WAIT)

    def waiting_for(self) -> str:
        """What the robot waits for, in words (the decision panel, the headless printer)."""
        if not self.addressed:
            return "a request"
        if self.picked is not None:
            return "the pick to be done"
        asked = self.last is not None and self.last.is_question
        if self.awaiting_turn:
            return "your answer" if asked else "your next turn: say more, point or look"
        if self.listening:
            return "your answer (listening)"
        if self.rules.streamed:
            return f"more evidence ({', '.join(self.rules.streamed)})"
        return "its action to be done"


class Handovers:
    """The items handed over in a session (picks), oldest first, and the prior they give the
    next trial (``CompiledTransition.prior``; a transition that fails there is disabled and
    the trial starts uniform)."""

    def __init__(self, model: DialogModel):
        self.model = model
        self.items: list[int] = []

    def handed(self, item: int) -> None:
        self.items.append(item)

    def prior(self) -> tuple[Belief, str]:
        """The next trial's starting belief and a few words saying which prior it is."""
        model, name = self.model, self.model.domain.transition.name
        faults = model.faults
        uniform = Belief.uniform(model.item_ids)
        if name in faults.disabled:
            return uniform, "uniform"
        history = tuple(self.items)
        try:
            probs = faults.call(name, model.transition.prior, history)
            if probs is None:
                return uniform, "uniform"
            label = faults.call(name, model.transition.describe_prior, history)
            return Belief.from_probs(model.item_ids, probs), str(label)
        except (PluginFault, ValueError) as exc:  # it raised, or its prior is not a distribution
            faults.disable(name, f"prior failed ({exc})", what="transition")
            return uniform, "uniform"


def _finite_values(values: Any) -> dict[str, float] | None:
    """A policy's action values as JSON can hold them: finite numbers by label (others left out)."""
    if not isinstance(values, Mapping):
        return None
    return {str(k): float(v) for k, v in values.items() if isinstance(v, (int, float)) and math.isfinite(v)}


@dataclass(frozen=True)
class Act:
    """What ``decide_and_act`` did: the action, its line of text, every action's value,
    the policy's time, and what went wrong as (source, message) pairs."""

    action: Action
    text: str
    values: dict[str, float] | None = None
    decision_s: float = 0.0
    errors: tuple[tuple[str, str], ...] = ()


def decide_and_act(
    model: DialogModel,
    filt: BeliefFilter,
    policy: Any,
    floor: Floor | None,
    now: float,
    perform: bool = False,
) -> Act:
    """Decide and act at ``now``.

    With ``perform`` the feedback plugin carries a question out (the live session). Both calls
    go through the model's guard (``dialog.guard``): in a live session within its budget.
    """
    started = time.perf_counter()
    action, values = _decided(model, filt, policy, now)
    elapsed = time.perf_counter() - started
    text = carry_out(model, filt, action, now)
    if perform and action.is_question:
        text = _performed(model, action, text)
    if floor is not None:
        floor.acted(action, now)
    errors = model.faults.drain()  # a policy that failed, a plugin taken out while deciding or acting
    return Act(action, text, values, elapsed, tuple(errors))


def _decided(model: DialogModel, filt: BeliefFilter, policy: Any, now: float) -> tuple[Action, dict[str, float] | None]:
    """The policy's action and values; a policy that raises or gives something that is not one of
    the model's actions is reported and the robot waits (once, not every tick). One that overruns
    its budget is taken out (``PluginFaults.disabled``): the live loop then stops the session."""
    who = getattr(policy, "made_by", "policy")  # ``solver_policy`` names its solver and plugin
    faults = model.faults
    if who in faults.disabled:
        return Action(WAIT), None
    try:
        decision = faults.call(
            who, methodcaller("decide", filt.belief, filt.context(now)), policy
        )  # no decide: a fault
    except PluginOverrun as fault:
        faults.disable(who, f"decide {fault}", what="policy")
        return Action(WAIT), None
    except PluginFault as fault:
        faults.report(who, f"decide {fault}", what="policy")
        return Action(WAIT), None
    try:
        if not isinstance(decision, Decision):
            raise InvalidAction(f"decide should give a dialog.solver.Decision, not {decision!r:.80}")
        return checked_action(model, decision.action), _finite_values(decision.values)
    except InvalidAction as exc:
        faults.report(who, str(exc), what="policy")
        return Action(WAIT), None


def _performed(model: DialogModel, action: Action, text: str) -> str:
    """The line of text the feedback plugin's ``perform`` gives for the question ``action``; one
    that raises, overruns or gives something else is named, and its questions stay their line of
    text (``text``, the kind's phrase) for the rest of the session."""
    faults, kind = model.faults, action.kind
    who = component_label(model.registry, "feedback", kind)
    if who in faults.disabled:
        return text
    plugin = model.registry.get("feedback", kind)
    try:
        performed = faults.call(who, plugin.perform, model.feedback[kind], action.item, model.world)
    except PluginFault as fault:
        faults.disable(who, f"perform {fault}", what="feedback")
        return text
    if not isinstance(performed, str):
        problem = f"perform should give the question as a line of text, not {performed!r:.60}"
        faults.disable(who, problem, what="feedback")
        return text
    return performed
