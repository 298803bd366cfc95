"""Transition models: the belief's time update within a request, and the prior between requests.

Two jobs, one plugin (docs/plugins.md, "Transition model"):

- ``predict(probs)``, the time update ``bel⁻ = Σ p(x_t | x_{t-1}) bel`` (eq. 2.2), every step of a
  request: ``static`` (nothing moves) or ``sticky`` (eq. 3.7);
- ``prior(history)``, the belief a new request starts from, given the items handed over so far
  (the context models of eq. 3.8-3.10: ``unigram``, ``bigram``, ``trigram``). The caller keeps the
  history; the transition is stateless, so replaying a log or running trials in parallel needs
  nothing but the list of items handed over.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any, ClassVar, cast

import numpy as np
from pydantic import BaseModel

from dialog.belief import Belief
from dialog.modality import NoOptions

if TYPE_CHECKING:
    from dialog.domain.schema import Domain
    from dialog.world import World

COUNTS_KEY = "transition.counts"  # the key a context model's counts file is named at, relative to the domain's folder


class CompiledTransition:
    """``predict(probs)`` maps a belief (n,) to the predicted belief (n,).

    ``identity`` is True when nothing moves (the ``static`` model of a FETCH or PVD
    trial), so the belief keeps its log-space precision.
    """

    identity: bool = False

    def predict(self, probs: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def prior(self, history: Sequence[int]) -> np.ndarray | None:
        """The distribution (n,) a request starts from, given the item indices handed over so far.

        ``history`` is oldest first, the last item handed over last; it may be empty (the first
        request). None means "no knowledge of what comes next": the uniform prior (``static``,
        ``sticky`` and any transition that does not override this). ``trial_prior`` makes the belief.
        """
        return None

    def describe_prior(self, history: Sequence[int]) -> str:
        """Which prior ``prior(history)`` is, in a few words, for the belief bars and the log."""
        return "uniform"


def trial_prior(transition: CompiledTransition, item_ids: Sequence[str], history: Sequence[int]) -> Belief:
    """The belief a request starts from: ``transition.prior(history)``, or uniform when it has none."""
    probs = transition.prior(history)
    return Belief.uniform(item_ids) if probs is None else Belief.from_probs(item_ids, cast(Sequence[float], probs))


class Transition:
    name: ClassVar[str]
    Config: ClassVar[type[BaseModel]] = NoOptions
    description: ClassVar[str] = ""

    def compile(self, config: Any, world: World) -> CompiledTransition:
        raise NotImplementedError

    def check_domain(self, domain: Domain, config: Any) -> Iterable[tuple[tuple[Any, ...], str]]:
        """Checks of a domain file beyond ``Config`` (phase two of ``deixis validate``): yield
        ``(key_path, message)`` pairs, the key path below this plugin's section. None by default."""
        return ()
