"""Transition models for the belief's time update ``bel⁻ = Σ p(x_t | x_{t-1}) bel`` (eq. 2.2)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from pydantic import BaseModel

from dialog.modality import NoOptions

if TYPE_CHECKING:
    from dialog.world import World


class CompiledTransition:
    """``predict(probs)`` maps a belief (n,) to the predicted belief (n,).

    ``identity`` is True when nothing moves (the ``static`` model of a FETCH or PVD
    trial), so the belief keeps its log-space precision.
    """

    identity: bool = False

    def predict(self, probs: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class Transition:
    name: ClassVar[str]
    Config: ClassVar[type[BaseModel]] = NoOptions
    description: ClassVar[str] = ""

    def compile(self, config: Any, world: World) -> CompiledTransition:
        raise NotImplementedError
