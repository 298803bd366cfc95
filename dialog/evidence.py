"""Why an observation carried no evidence, in words a person at the terminal understands.

The filter finds the observations that favoured no item over another
(``StepResult.uninformative``); this says why, so the transcript and ``deixis script``
can tell the person what the robot did not understand instead of dropping it silently.
"""

from __future__ import annotations

from dialog.context import StepContext
from dialog.observation import Observation, item_words
from dialog.world import World


def no_evidence_reason(observation: Observation, world: World, ctx: StepContext) -> str:
    """A short reason: unknown words, an answer with no question pending, or the general case."""
    if observation.kind == "speech":
        words = [str(w) for w in observation.data.get("words", ())]
        answers = [w for w in words if w in world.response_words]
        known = item_words([observation], world)
        if not known and not answers:
            return "no word the robot knows"
        if answers and not known and ctx.question is None:
            return "an answer, but no question is pending"
    return "it favours no item over another"
