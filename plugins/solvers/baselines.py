"""The user studies' baseline policies (docs/model.md §4; thesis 3.4.3 and 4.4).

- ``no-feedback``: never asks; picks the most likely item once its belief passes a
  threshold (0.7, as in 3.4.3), and waits otherwise.
- ``always-ask``: asks about the most likely item with the cheapest enabled feedback
  kind until its belief passes 0.95, then picks it; with no kind enabled it waits.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from dialog.actions import PICK, WAIT, Action
from dialog.belief import Belief
from dialog.context import StepContext
from dialog.pomdp import Pomdp
from dialog.solver import Decision, Policy, Solver


class ThresholdConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    threshold: float = Field(0.7, gt=0.0, le=1.0, description="Pick once the top belief reaches this.")


class AlwaysAskConfig(ThresholdConfig):
    threshold: float = Field(0.95, gt=0.0, le=1.0, description="Ask until the top belief reaches this, then pick.")


class ThresholdPolicy(Policy):
    def __init__(self, threshold: float, ask_kind: str | None):
        self.threshold, self.ask_kind = threshold, ask_kind

    def decide(self, belief: Belief, ctx: StepContext) -> Decision:
        top = belief.argmax
        if belief.probs[top] >= self.threshold:
            return Decision(Action(PICK, top))
        if self.ask_kind is None:
            return Decision(Action(WAIT))
        return Decision(Action(self.ask_kind, top))


class NoFeedback(Solver):
    name = "no-feedback"
    Config = ThresholdConfig
    description = "Baseline: never ask; pick once the top belief passes 0.7."

    def solve(self, pomdp: Pomdp, config: ThresholdConfig, rng: np.random.Generator) -> Policy:
        return ThresholdPolicy(config.threshold, None)


class AlwaysAsk(Solver):
    name = "always-ask"
    Config = AlwaysAskConfig
    description = "Baseline: ask about the top item (cheapest kind) until it passes 0.95."

    def solve(self, pomdp: Pomdp, config: AlwaysAskConfig, rng: np.random.Generator) -> Policy:
        feedback = pomdp.model.feedback
        cheapest = max(feedback, key=lambda k: (feedback[k].reward, -feedback[k].duration_s)) if feedback else None
        return ThresholdPolicy(config.threshold, cheapest)
