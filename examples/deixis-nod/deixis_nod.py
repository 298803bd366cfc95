"""deixis-nod: head nods and shakes as answers to the robot's last question.

A third-party observation modality for Deixis, packaged as one module with one
entry-point line. It reads observations of kind ``nod`` whose payload is
``{"direction": "yes"}`` (a nod) or ``{"direction": "no"}`` (a head shake), and it
adds the chat commands ``/nod`` and ``/shake`` to every text source.

The model
---------
A nod answers the robot's last question ``q = (kind, j)`` the way a spoken "yes"
does in PVD's response model (thesis 7.4-7.8, docs/model.md §3.3). The person reads a
question about item ``j`` as being about item ``k`` with the feedback kind's
interpretation ``Pr(k | j)`` (row ``j`` of ``CompiledFeedback.interpretation``: exact
for point and highlight, spread over nearby items for look). With
``r = Pr(i_d | j)``, the probability that, to the person, the question is about
the item they want:

- a step carries a head gesture with probability ``p_nod``;
- the gesture is right for the person's reading with probability ``reliability``
  (they nod when they read the question as being about ``i_d``, shake otherwise);

so, per step,

    Pr(nod   | i_d, q) = p_nod · (r · reliability + (1 − r) · (1 − reliability))
    Pr(shake | i_d, q) = p_nod − Pr(nod | i_d, q)
    Pr(none  | i_d, q) = 1 − p_nod

"No head gesture" has the same probability for every item, so silence carries no
evidence (a person who does not nod has not said no). With no question pending
(none asked yet, the last one older than ``window_s``, or a kind this model has no
interpretation for), a head gesture is a back-channel nod: it comes with
probability ``p_unprompted``, nod or shake alike, the same for every item, and so
carries no evidence either. If several head gestures fall in one step, the last
one is the person's answer.

Assumptions worth knowing
-------------------------
- The framework multiplies modality likelihoods (docs/model.md §3), so a nod and a
  spoken "yes" to the same question count as two independent answers, each with
  its own reading of the question. When people nod *while* saying yes, the two
  are correlated and the product is overconfident; lower ``reliability`` (or
  ``p_nod``) if your data show that.
- The parameters are per step, like the response modality's ``p_r``; the
  defaults are placeholders for a one-turn-per-step chat, not values measured in
  the thesis (which has no head-gesture model). At 14 Hz a person nods in very
  few steps after a question: lower ``p_nod`` or set ``window_s``.
- A detector that confuses nods and shakes lowers ``reliability``; one that
  misses gestures lowers ``p_nod`` (missed gestures cost nothing but time).

The simulated person
--------------------
``deixis simulate`` and ``deixis study`` ask each modality how a simulated person makes
its observations (``Modality.behaviour``). A person does not nod in 30 % of the steps
after a question, as the per-step model above would have it: ``NodAnswers`` nods once per
question, as an answer. With ``person.p_answer`` it answers a question with a head gesture,
``person.reaction_s`` after the question is over; the gesture is a nod when the person
read the question as being about the item it wants (the same reading its spoken answer
uses) and a shake otherwise, right with ``person.p_right``. These are the person's
parameters, not the robot's model, and they are assumptions (the thesis has no head
gestures); the README's study shows what they give.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from dialog import (
    Action,
    BatchContext,
    ChatCommand,
    CompileContext,
    CompiledModality,
    Modality,
    Observation,
    Outcomes,
    StepContext,
    World,
    hookimpl,
)
from dialog.modality import Behaviour

if TYPE_CHECKING:
    from dialog.model import DialogModel

__version__ = "0.1.0"

KIND = "nod"
DIRECTIONS = ("yes", "no")


class NodPersonConfig(BaseModel):
    """How the simulated person nods (``deixis simulate``; the robot's model does not read it)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    p_answer: float = Field(
        0.8, ge=0.0, le=1.0, description="Probability that the person answers a question with a head gesture."
    )
    reaction_s: float = Field(
        0.5, ge=0.0, description="Seconds from the end of the question to the gesture (as a spoken answer's)."
    )
    p_right: float = Field(
        0.95,
        ge=0.0,
        le=1.0,
        description="Probability that the gesture is right for the person's reading (as the detector sees it).",
    )


class NodConfig(BaseModel):
    """The ``modalities.nod`` section of a domain file."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    p_nod: float = Field(
        0.3,
        ge=0.0,
        le=1.0,
        description="Probability that a step with a pending question has a head gesture.",
    )
    reliability: float = Field(
        0.95,
        ge=0.0,
        le=1.0,
        description="Probability that the gesture is right for the person's reading of the question.",
    )
    p_unprompted: float = Field(
        0.02,
        ge=0.0,
        le=1.0,
        description="Probability of a (back-channel) head gesture with no question pending.",
    )
    window_s: float | None = Field(
        None, gt=0.0, description="Seconds a question stays pending; None: until the next question."
    )
    person: NodPersonConfig = Field(default_factory=NodPersonConfig, description="The simulated person's nods.")


def nod(direction: str, time: float = 0.0, source: str = "") -> Observation:
    """A head-gesture observation: ``direction`` is ``"yes"`` (a nod) or ``"no"`` (a shake)."""
    if direction not in DIRECTIONS:
        raise ValueError(f"a nod's direction is 'yes' or 'no', not {direction!r}")
    return Observation(KIND, {"direction": direction}, time, source)


class CompiledNod(CompiledModality):
    """The model above, bound to one world and its feedback kinds.

    A nod is an answer: in a chat, where nods come only inside the person's turns, the
    robot expects one in the reply to its question and at no other step
    (``answers_questions``), and plans with the exact chances of a nod, a shake or none
    (``discrete_outcomes``).
    """

    answers_questions = True

    def __init__(self, config: NodConfig, context: CompileContext):
        self.config, self.world = config, context.world
        c, n = config, context.world.n
        # table[s, j, i] = Pr(nod | i_d = i, q = (kinds[s], j)), from Pr(read as i | about j);
        # the last slot is "no question pending": a back-channel nod, the same for every item.
        self.kinds = tuple(context.feedback)
        answers = [
            c.p_nod * (f.interpretation * c.reliability + (1.0 - f.interpretation) * (1.0 - c.reliability))
            for f in context.feedback.values()
        ]
        self.table = np.stack([*answers, np.full((n, n), c.p_unprompted / 2)])
        self.slot = {kind: s for s, kind in enumerate(self.kinds)}
        self.unprompted = len(self.kinds)

    def _slot(self, ctx: StepContext) -> int:
        """The table slot of the pending question, or ``unprompted``."""
        q, window = ctx.question, self.config.window_s
        if q is None or (window is not None and ctx.since_question >= window):
            return self.unprompted
        return self.slot.get(q.kind, self.unprompted)

    def outcomes(self, ctx: StepContext) -> tuple[np.ndarray, np.ndarray, float]:
        """``Pr(nod | i_d)`` and ``Pr(shake | i_d)`` over the items, and ``Pr(no gesture)``."""
        s = self._slot(ctx)
        total = self.config.p_unprompted if s == self.unprompted else self.config.p_nod
        asked = 0 if ctx.question is None or s == self.unprompted else ctx.question.item
        p_nod = self.table[s, asked]
        return p_nod, total - p_nod, 1.0 - total

    def likelihood(self, observations: Sequence[Observation], ctx: StepContext) -> np.ndarray:
        p_nod, p_shake, p_none = self.outcomes(ctx)
        if not observations:
            return np.full(self.world.n, p_none)
        direction = observations[-1].data.get("direction")
        if direction not in DIRECTIONS:
            raise ValueError(f"a nod's direction is 'yes' or 'no', not {direction!r}")
        return p_nod if direction == "yes" else p_shake

    def sample(self, item: int, ctx: StepContext, rng: np.random.Generator) -> list[Observation]:
        p_nod, p_shake, _ = self.outcomes(ctx)
        u = rng.random()
        if u < p_nod[item]:
            return [nod("yes")]
        if u < p_nod[item] + p_shake[item]:
            return [nod("no")]
        return []

    def _batch_outcomes(self, batch: BatchContext) -> np.ndarray:
        """(m, 3, n): the rows of no gesture, a nod and a shake, per context row of ``batch``."""
        c = self.config
        # batch.kind == -1 (no question) picks the appended last entry, the unprompted slot
        slots = np.array([self.slot.get(k, self.unprompted) for k in batch.kinds] + [self.unprompted])
        s = slots[batch.kind]
        if c.window_s is not None:
            s = np.where(batch.since < c.window_s, s, self.unprompted)
        pending = s != self.unprompted
        p_nod = self.table[s, np.where(pending, batch.item, 0)]  # (m, n)
        total = np.where(pending, c.p_nod, c.p_unprompted)[:, None]
        return np.stack([np.broadcast_to(1.0 - total, p_nod.shape), p_nod, total - p_nod], axis=1)

    def sample_likelihoods(self, items: np.ndarray, batch: BatchContext, rng: np.random.Generator) -> np.ndarray:
        """The planners' batch sampler: ``sample`` then ``likelihood`` for every row at once."""
        p_none, p_nod, p_shake = np.moveaxis(self._batch_outcomes(batch), 1, 0)
        rows = np.arange(len(items))
        u = rng.random(len(items))[:, None]
        own_nod, own_shake = p_nod[rows, items][:, None], p_shake[rows, items][:, None]
        return np.where(u < own_nod, p_nod, np.where(u < own_nod + own_shake, p_shake, p_none))

    def discrete_outcomes(self, batch: BatchContext) -> Outcomes:
        """No gesture, a nod or a shake in every context row, with the probabilities above."""
        rows = self._batch_outcomes(batch)
        return Outcomes(rows, rows)


class NodAnswers(Behaviour):
    """The simulated person's nods: one head gesture per question, as its answer (``NodPersonConfig``)."""

    def __init__(self, config: NodPersonConfig, durations: dict[str, float]):
        self.config, self.durations = config, durations  # each question kind's duration_s

    def robot_acted(self, action: Action, time: float, reading: int | None) -> None:
        c = self.config
        if reading is None or self.rng.random() >= c.p_answer:
            return
        yes = (reading == self.desired) == (self.rng.random() < c.p_right)  # right for its reading, or not
        self.plan(nod("yes" if yes else "no", time + self.durations[action.kind] + c.reaction_s, "sim"))


def _command(name: str, direction: str, help: str) -> ChatCommand:
    def parse(args: Sequence[str], world: World) -> tuple[Observation, int]:
        return nod(direction), 0  # takes no arguments; what follows is speech or another command

    return ChatCommand(name, f"/{name}", help, parse)


class Nod(Modality):
    name = "nod"
    reads = (KIND,)
    spatial = False
    Config = NodConfig
    description = "Head nods and shakes: yes/no to the last question, through its interpretation (deixis-nod)."

    def commands(self) -> Sequence[ChatCommand]:
        return (
            _command("nod", "yes", "a head nod: yes to the robot's last question"),
            _command("shake", "no", "a head shake: no to the robot's last question"),
        )

    def compile(self, config: NodConfig, context: CompileContext) -> CompiledModality:
        return CompiledNod(config, context)

    def behaviour(self, compiled: CompiledModality, model: DialogModel) -> Behaviour:
        assert isinstance(compiled, CompiledNod)
        return NodAnswers(compiled.config.person, {k: f.duration_s for k, f in model.feedback.items()})


@hookimpl
def register_modalities(register):
    register(Nod())
