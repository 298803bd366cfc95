"""Observation modalities: the plugin interface (docs/model.md §3).

A modality reads observations of the kinds in ``reads`` and turns one step's
worth of them into a likelihood vector over the items, ``Pr(o_m | i_d = k)`` for
every item ``k`` (an empty list is the observation "nothing of this kind", which
has its own probability). It can also sample observations for a desired item, which
the planners and the simulated person need. A modality may own chat commands
(``/point``), which then work in every text source.

Third-party modalities implement ``likelihood`` (linear, non-negative) and
``sample``; the built-in ones also implement ``log_likelihood`` (so that sharp
Gaussians never underflow) and a vectorised ``sample_likelihoods``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict

from dialog.context import BatchContext, StepContext
from dialog.observation import Observation

if TYPE_CHECKING:
    from dialog.domain.schema import Domain
    from dialog.feedback import CompiledFeedback
    from dialog.fit.terms import FitParameter, Records, Terms
    from dialog.world import World


def frozen(array: np.ndarray) -> np.ndarray:
    """``array``, made read-only (a constant row a modality returns again and again), for chaining."""
    array.setflags(write=False)
    return array


class NoOptions(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


@dataclass(frozen=True)
class CompileContext:
    """What a modality may use when it is compiled: the world and the feedback kinds."""

    world: World
    feedback: Mapping[str, CompiledFeedback]


class ChatCommandError(ValueError):
    """A chat command with bad arguments; the message is shown to the user."""


@dataclass(frozen=True)
class ChatCommand:
    """``/name ARGS``: ``parse(args, world)`` returns the observation and how many args it used."""

    name: str
    usage: str
    help: str
    parse: Callable[[Sequence[str], World], tuple[Observation, int]]


@dataclass(frozen=True, eq=False)
class Outcomes:
    """Every observation a discrete modality can make in each of m contexts, as arrays
    broadcastable to (m, K, n): ``likelihood[r, k, i] = Pr(o_k | i_d = i)`` as the belief
    update uses it, and ``probability[r, k, i]``, the chance the planner gives o_k when the
    person wants i (the same array, unless the planner's samples are a simplification of
    the model, as the one-word utterances of 4.3.3 are). ``probability`` sums to 1 over k."""

    probability: np.ndarray
    likelihood: np.ndarray


class Commands(dict[str, ChatCommand]):
    """The chat commands of a model's modalities, by name; ``dormant`` names, for each command an
    installed modality the model does not use would add, that modality (``/tap`` without ``tap``)."""

    dormant: dict[str, str]

    def __init__(self) -> None:
        super().__init__()
        self.dormant = {}


class CompiledModality:
    """A modality bound to one world and configuration. Subclass and override.

    ``depends_on_context`` is False for a modality whose observations do not depend
    on the last question or its age; the planners then sample it once per desired
    item and share the sample across the actions they compare.

    ``answers_questions`` is True for a modality whose observations are the person's
    answers to the robot's questions (the response, a head nod): in a session where it
    arrives only in turns, the planner expects it in the reply to a question and at no
    other step (``dialog.sensors``, docs/model.md §5c).
    """

    name: str = ""
    depends_on_context: bool = True
    answers_questions: bool = False

    def likelihood(self, observations: Sequence[Observation], ctx: StepContext) -> np.ndarray:
        """``Pr(o | i_d = k)`` for every item k; ``observations`` are this step's, of the kinds read."""
        return np.exp(self.log_likelihood(observations, ctx))

    def log_likelihood(self, observations: Sequence[Observation], ctx: StepContext) -> np.ndarray:
        with np.errstate(divide="ignore"):
            return np.log(self.likelihood(observations, ctx))

    def sample(self, item: int, ctx: StepContext, rng: np.random.Generator) -> list[Observation]:
        """One step's observations of this modality from a person who wants ``item``."""
        raise NotImplementedError

    def sample_likelihoods(self, items: np.ndarray, batch: BatchContext, rng: np.random.Generator) -> np.ndarray:
        """For each row r, sample an observation of a person who wants ``items[r]`` in the
        context ``batch.row(r)``; return the (m, n) likelihood vectors of those observations.

        The planners call this; the default loops over ``sample`` and ``likelihood``.
        """
        rows = []
        for r, item in enumerate(items):
            ctx = batch.row(r)
            rows.append(self.likelihood(self.sample(int(item), ctx, rng), ctx))
        return np.stack(rows) if rows else np.empty((0, 0))

    def discrete_outcomes(self, batch: BatchContext) -> Outcomes | None:
        """Every observation this modality can make in the contexts of ``batch``, for planners
        that take an exact expectation instead of sampling; None (the default) when its
        observations are continuous or too many to list."""
        return None


class Modality:
    """The plugin object registered with ``register_modalities``."""

    name: ClassVar[str]
    reads: ClassVar[tuple[str, ...]]
    spatial: ClassVar[bool] = False
    Config: ClassVar[type[BaseModel]] = NoOptions
    description: ClassVar[str] = ""

    def commands(self) -> Sequence[ChatCommand]:
        """Chat commands the modality adds to every text source (``/point``); none by default."""
        return ()

    def compile(self, config: Any, context: CompileContext) -> CompiledModality:
        raise NotImplementedError

    def check_domain(self, domain: Domain, config: Any) -> Iterable[tuple[tuple[Any, ...], str]]:
        """Checks of a domain file beyond ``Config`` (phase two of ``deixis validate``): yield
        ``(key_path, message)`` pairs, the key path below this plugin's section. None by default."""
        return ()

    # Fitting (``deixis fit``, docs/fitting.md): optional. A modality that lists no parameters is
    # left as the domain has it; one that lists some but keeps the default ``fit_terms`` is fitted
    # by recompiling it for every set of values the optimiser tries (correct, only slower).

    def fit_parameters(self, config: Any) -> Sequence[FitParameter]:
        """The options of this modality's section that ``deixis fit`` may estimate; none by default."""
        return ()

    def fit_terms(self, config: Any, context: CompileContext, records: Records) -> Terms:
        """The log-likelihood of the logged evidence as a function of the ``fit_parameters``."""
        from dialog.fit.terms import Recompiled

        return Recompiled(self, config, context, records)
