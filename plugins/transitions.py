"""Transition models: ``static`` (i_d fixed within a trial, 4.3.1) and ``sticky`` (eq. 3.7)."""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from dialog import hookimpl
from dialog.transition import CompiledTransition, Transition
from dialog.world import World


class Static(Transition):
    name = "static"
    description = "The desired item stays fixed for the trial (FETCH, PVD)."

    def compile(self, config, world: World) -> CompiledTransition:
        return StaticTransition()


class StaticTransition(CompiledTransition):
    identity = True

    def predict(self, probs: np.ndarray) -> np.ndarray:
        return probs


class StickyConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    stay: float = Field(
        0.9995, ge=0.0, le=1.0, description="c: probability of staying per step (chapter 3: 0.9995 at 14 Hz)."
    )


class StickyTransition(CompiledTransition):
    """``p(x_t | x_{t-1}) = c`` if the same, ``(1 - c) / (|X| - 1)`` otherwise (eq. 3.7)."""

    def __init__(self, stay: float, n: int):
        self.stay, self.n = stay, n
        # nothing moves: say so, and the filter skips the round trip through probabilities,
        # which would turn an item's exp(-5000) into a zero for good
        self.identity = stay == 1.0 or n == 1

    def predict(self, probs: np.ndarray) -> np.ndarray:
        if self.n == 1:
            return probs
        move = (1.0 - self.stay) / (self.n - 1)
        return self.stay * probs + move * (probs.sum() - probs)


class Sticky(Transition):
    name = "sticky"
    Config = StickyConfig
    description = "The referenced item may switch: stay with probability c (eq. 3.7)."

    def compile(self, config: StickyConfig, world: World) -> CompiledTransition:
        return StickyTransition(config.stay, world.n)


@hookimpl
def register_transitions(register):
    register(Static())
    register(Sticky())
