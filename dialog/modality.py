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

The simulated people (``dialog.sim``) make speech, pointing and gaze themselves; for any
other modality they ask ``Modality.behaviour`` how a person makes its observations over a
trial (a ``Behaviour``), which by default draws from the modality's own ``sample``.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict

from dialog.context import BatchContext, Question, StepContext
from dialog.observation import Observation

if TYPE_CHECKING:
    from dialog.actions import Action
    from dialog.domain.schema import Domain
    from dialog.feedback import CompiledFeedback
    from dialog.fit.terms import FitParameter, Records, Terms
    from dialog.model import DialogModel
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
    """The chat commands of a model's modalities, by name; ``owners`` names the modality that
    added each, and ``dormant``, for each command an installed modality the model does not use
    would add, that modality (``/tap`` without ``tap``).

    ``claims`` maps a name to the installed modality it belongs to (``Registry.command_claims``:
    the first to list it, built-ins first); another modality's command of that name is left out
    (the registry reported it), so a plugin never takes ``/point`` over, used with gesture or not.
    """

    owners: dict[str, str]
    dormant: dict[str, str]

    def __init__(self, claims: Mapping[str, str] | None = None) -> None:
        super().__init__()
        self.owners = {}
        self.dormant = {}
        self.claims = dict(claims or {})

    def add(self, command: ChatCommand, modality: str) -> None:
        """``command`` of ``modality``, unless its name is claimed by another; the first to add a name keeps it."""
        if command.name not in self and self.claims.get(command.name, modality) == modality:
            self[command.name] = command
            self.owners[command.name] = modality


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

    def refers_to_an_item(self, observations: Sequence[Observation], ctx: StepContext) -> bool:
        """Whether this step's observations, though they favour no item over another, show the
        person referring to an item all the same: a ray at the only item of a one-item domain, or
        at items that stand in one line from the person. Such a step is the person's turn and
        opens the trial (``dialog.turns.heard_in``), as a word of an item's vocabulary does.
        Called only for observations whose likelihoods came out flat; the default: they do not."""
        return False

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

    def sample_likelihood_rows(
        self, items: np.ndarray, batch: BatchContext, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """``sample_likelihoods``, but a modality that observes nothing in some rows (a gaze ignored
        just after a question) may leave them out: the rows of the rows in ``mask`` only, the
        others' likelihood 1 for every item, and ``mask`` (None: every row, the default). The
        planners multiply only the rows given, so a large level skips the ones, with the same
        numbers. It must draw from ``rng`` exactly as ``sample_likelihoods`` does."""
        return self.sample_likelihoods(items, batch, rng), None

    def sample_likelihood_table(
        self, items: np.ndarray, batch: BatchContext, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """``sample_likelihoods`` as a table and each row's place in it, ``(table, index)``: row r is
        ``table[index[r]]``, for a modality whose samples are a few rows again and again (an answer:
        yes, no or nothing to each question). The planners then take a level's rows from the table
        block by block, while they are in the cache, and reduce the rows they find twice once. None
        (the default): no table, and the planners call ``sample_likelihood_rows``; so it must draw
        nothing from ``rng`` before it returns None, and otherwise draw exactly as
        ``sample_likelihoods`` does."""
        return None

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

    def behaviour(self, compiled: CompiledModality, model: DialogModel) -> Behaviour:
        """How a simulated person makes this modality's observations (``deixis simulate``, ``deixis
        study``, ``--input sim``): by default ``compiled.sample`` at every tick of the domain's rate."""
        return SampledBehaviour(compiled, model.domain.rate_hz)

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


# --- the simulated person's side of a modality --------------------------------------------


class Behaviour:
    """How a simulated person makes one modality's observations through a trial. Subclass it.

    The person calls ``start_trial`` when it begins asking for ``desired`` (with a generator of
    that trial's own, so that trials do not depend on each other or on the workers),
    ``robot_acted`` when the robot begins an action (``reading``: the item the person took a
    question to be about, drawn from the feedback kind's interpretation; None for a wait), and
    ``observations(until)`` for what it has made up to ``until`` and not given yet, each stamped
    with the time it was made; ``next_time()`` says when the next one comes (inf: none planned),
    so a simulation can skip the ticks in between.

    This class keeps a plan: ``plan(observation)`` schedules an observation at its ``time``, and
    ``observations`` and ``next_time`` give what is planned. A behaviour that answers questions
    plans in ``robot_acted``; one that streams overrides ``observations`` and ``next_time``.
    """

    desired: int = -1
    rng: np.random.Generator

    def start_trial(self, desired: int, time: float, rng: np.random.Generator) -> None:
        """A new trial: the person wants ``desired`` from ``time``; what was planned is dropped."""
        self.desired, self.rng = desired, rng
        self._planned: list[tuple[float, int, Observation]] = []

    def robot_acted(self, action: Action, time: float, reading: int | None) -> None:
        """The robot began ``action`` at ``time``; nothing by default."""

    def plan(self, observation: Observation) -> None:
        """Make ``observation`` at its ``time`` (it is given once ``observations(until)`` reaches it)."""
        heapq.heappush(self._planned, (observation.time, len(self._planned), observation))

    def observations(self, until: float) -> list[Observation]:
        out = []
        while self._planned and self._planned[0][0] <= until:
            out.append(heapq.heappop(self._planned)[2])
        return out

    def next_time(self) -> float:
        return self._planned[0][0] if self._planned else math.inf


class SampledBehaviour(Behaviour):
    """The default: at each tick of the domain's rate, ``sample(desired, ctx, rng)`` for that tick's
    context (the robot's last question and its age), stamped with the tick's time. This is the
    person the modality's own model describes, step by step, as the planners imagine it."""

    def __init__(self, compiled: CompiledModality, rate_hz: float):
        self.compiled, self.rate_hz = compiled, rate_hz

    def start_trial(self, desired: int, time: float, rng: np.random.Generator) -> None:
        super().start_trial(desired, time, rng)
        self.tick = math.ceil(time * self.rate_hz - 1e-9)
        self.question: Question | None = None
        self.asked = 0.0

    def robot_acted(self, action: Action, time: float, reading: int | None) -> None:
        if action.is_question and action.item is not None:
            self.question, self.asked = Question(action.kind, action.item), time

    def observations(self, until: float) -> list[Observation]:
        out: list[Observation] = []
        while self.tick / self.rate_hz <= until + 1e-9:
            now = self.tick / self.rate_hz
            ctx = StepContext() if self.question is None else StepContext(self.question, now - self.asked)
            out += [replace(o, time=now, source="sim") for o in self.compiled.sample(self.desired, ctx, self.rng)]
            self.tick += 1
        return out

    def next_time(self) -> float:
        return self.tick / self.rate_hz


class SimulatedModality:
    """A simulated person's way of making another plugin's modality (kind ``behaviour``,
    ``register_behaviours``): ``name`` is the modality's name. Registered, it replaces that
    modality's own ``Modality.behaviour`` in ``deixis simulate``, ``deixis study`` and ``--input
    sim``, so a person model can be written for a modality its author did not simulate."""

    name: ClassVar[str]  # the modality it makes observations for
    description: ClassVar[str] = ""

    def behaviour(self, compiled: CompiledModality, model: DialogModel) -> Behaviour:
        raise NotImplementedError
