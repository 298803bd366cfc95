"""Why an observation carried no evidence, in words a person at the terminal understands.

The filter finds the observations that favoured no item over another
(``StepResult.uninformative``) and those no modality of the session reads
(``StepResult.ignored``); this says why, so the transcript and ``deixis script`` can tell the
person what the robot did not understand instead of dropping it silently. Of the observations
no modality reads, those a person said or typed (words in a domain without language, ``yes``
with nothing to read answers) are told as no evidence; a source's streamed ray of a kind
nothing reads is the source's business, reported as an error.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from dialog.context import StepContext
from dialog.observation import Observation, item_words

if TYPE_CHECKING:
    from dialog.filter import StepResult
    from dialog.model import DialogModel


def moved_nothing(step: StepResult) -> tuple[Observation, ...]:
    """The observations of a step to tell the person moved nothing, in the step's order."""
    told = [o for o in step.ignored if _from_a_person(o)] + list(step.uninformative)
    return tuple(sorted(told, key=lambda o: o.time))


def _from_a_person(observation: Observation) -> bool:
    return observation.kind == "speech" or bool(observation.typed)


def said(observation: Observation) -> str:
    """The observation as the person typed it (``/point wrench``), or its words, or ``/KIND``."""
    if observation.typed:
        return observation.typed
    if observation.kind == "speech":
        return " ".join(str(w) for w in observation.data.get("words", ()))
    return f"/{observation.kind}"


def no_evidence_reason(observation: Observation, model: DialogModel, ctx: StepContext, taken: bool = False) -> str:
    """A short reason: nothing here reads it, unknown words, an answer with nothing to read it or
    no question pending, or the general case; ``taken``: the observation is the person's turn
    all the same (``dialog.turns.heard_in``: a word of an item's vocabulary, a point at an item)."""
    world = model.world
    read = {kind for kinds in model.reads.values() for kind in kinds}
    if observation.kind not in read:
        if observation.kind == "speech":
            return "this session has no language modality"
        return f"no modality of this session reads {observation.kind!r} observations"
    if observation.kind == "speech":
        words = [str(w) for w in observation.data.get("words", ())]
        answers = [w for w in words if w in world.response_words]
        known = item_words([observation], world)
        if not known and not answers:
            return "no word the robot knows"
        if answers and not known:
            if not any(m.answers_questions and "speech" in model.reads[name] for name, m in model.modalities.items()):
                return "an answer, but this session has no response modality"
            if ctx.question is None:
                return "an answer, but no question is pending"
    if taken:
        return "it favours no item over another, but the robot takes it as the request"
    return "it favours no item over another"
