"""The one place a belief is updated: a time update, then a measurement update, per step (or,
in a live session, a measurement update alone for what arrives after its period's step).

Script runs, the live loop, the simulator and replay all step a ``BeliefFilter``.
It also keeps the known part of the state, the last question q, and hands every
modality a ``StepContext``. A modality that raises, returns garbage (NaN, negative, the
wrong shape) or overruns its time budget is reported by name and taken out of the filter
and the planner alike (``dialog.guard``, the model's ``faults``); the session goes on.

Given the session's ``Sensors``, a modality that does not stream is not asked on a step
without its observations: its absence is not evidence (docs/model.md §5c). Observations
that moved no item's likelihood relative to another (an unknown word, a "no" with no
question pending) are returned as ``uninformative``, so front ends can say so.

An observation is read in the context of the moment it was made (docs/model.md §5d): one
that carries ``made_at`` (``dialog.observation.MADE_AT``: a word's onset, earlier than the
step that takes it in by the recogniser's delay) is given the question that was pending
then; any other was made when it is taken in. A step's observations are grouped by that
question and each modality is asked once per group. When every observation was made under
the question pending now (always, with no second question), that is one call with the
step's context, exactly as before.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from dialog.belief import Belief, ImpossibleEvidence, InvalidEvidence
from dialog.context import Question, StepContext
from dialog.guard import PluginFault
from dialog.modality import CompiledModality
from dialog.model import DialogModel
from dialog.observation import Observation, made_at
from dialog.rowwise import row_max, row_sum
from dialog.sensors import Sensors


@dataclass(frozen=True)
class FilterError:
    source: str  # the plugin (modality) name, or "filter"
    message: str

    def __str__(self) -> str:
        return f"{self.source}: {self.message}"


@dataclass(frozen=True)
class StepResult:
    belief: Belief
    errors: tuple[FilterError, ...] = ()
    ignored: tuple[Observation, ...] = ()  # observations no modality reads
    uninformative: tuple[Observation, ...] = ()  # observations that favoured no item over another
    evidence: tuple[Observation, ...] = ()  # the others that some modality read: they moved the belief
    # of the uninformative ones, those a modality says refer to an item all the same (``refers_to_an_item``)
    referring: tuple[Observation, ...] = ()


def check_likelihood(values: object, n: int, log: bool) -> str | None:
    """Why a modality's output is unusable, or None when it is fine."""
    array = np.asarray(values, dtype=float) if not isinstance(values, np.ndarray) else values
    if array.shape != (n,):
        return f"returned shape {array.shape}, expected ({n},)"
    if np.any(np.isnan(array)):
        return "returned NaN"
    if log:
        if np.any(array == np.inf):
            return "returned +inf log-likelihood"
    elif np.any(array < 0) or np.any(np.isinf(array)):
        return "returned a negative or infinite likelihood"
    return None


@dataclass
class BeliefFilter:
    model: DialogModel
    belief: Belief = None  # type: ignore[assignment]
    question: Question | None = None
    question_time: float = float("-inf")
    sensors: Sensors | None = None  # None: every modality streams (asked on every step)
    # this trial's questions, oldest first: (time asked, question); an observation made before the
    # last one is read with the question pending when it was made (docs/model.md §5d)
    asked_times: list[float] = field(default_factory=list, repr=False, compare=False)
    asked_questions: list[Question] = field(default_factory=list, repr=False, compare=False)
    # compiled once from the model: per modality (name, modality, the kinds it reads, whether it
    # has its own log_likelihood), and every kind some modality reads
    # (name, modality, kinds read, has its own log_likelihood, has its own refers_to_an_item)
    _modalities: list[tuple[str, CompiledModality, frozenset[str], bool, bool]] = field(
        init=False, repr=False, compare=False
    )
    _read: frozenset[str] = field(init=False, repr=False, compare=False)
    # the silences read in the period's step (a streamed modality with no observation), by
    # modality: a measurement update that brings that modality's observations takes it back
    _silences: dict[str, np.ndarray] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.belief is None:
            self.belief = Belief.uniform(self.model.item_ids)
        reads = self.model.reads
        self._modalities = [
            (
                name,
                modality,
                frozenset(reads[name]),
                type(modality).log_likelihood is not _base_log_likelihood,
                getattr(modality.refers_to_an_item, "__func__", None) is not _base_refers,  # the base says no
            )
            for name, modality in self.model.modalities.items()
        ]
        self._read = frozenset().union(*(kinds for _, _, kinds, _, _ in self._modalities))
        self.use_sensors(self.sensors)

    def use_sensors(self, sensors: Sensors | None) -> None:
        """From now on, modalities that do not stream are not asked on a step without their observations."""
        self.sensors = sensors
        self._silent_ok = frozenset(
            () if sensors is None else (name for name in self.model.modalities if not sensors.planned_always(name))
        )

    @property
    def disabled(self) -> set[str]:
        """The plugins taken out of this model's session (``DialogModel.faults``)."""
        return set(self.model.faults.disabled)

    def reset(self, prior: Belief | None = None) -> None:
        """A new trial: the ``prior`` belief (uniform by default), no question asked."""
        self.belief = prior if prior is not None else Belief.uniform(self.model.item_ids)
        self.question = None
        self.question_time = float("-inf")
        self.asked_times.clear()
        self.asked_questions.clear()
        self._silences.clear()

    def asked(self, question: Question | None, now: float) -> None:
        """The robot asked ``question`` at ``now``: q := question (docs/model.md §2)."""
        self.question = question
        self.question_time = now
        if question is not None:
            self.asked_times.append(now)
            self.asked_questions.append(question)

    def context(self, now: float) -> StepContext:
        return StepContext(self.question, now - self.question_time if self.question else float("inf"))

    def context_for(self, observation: Observation, now: float) -> StepContext:
        """The context ``observation`` is read in, taken in at ``now``: the question pending when it
        was made, and that question's age at ``now`` (docs/model.md §5d)."""
        return self._contexts(self._asked_before(observation), now)

    def _asked_before(self, observation: Observation) -> int:
        """How many of this trial's questions had been asked when ``observation`` was made."""
        made = made_at(observation)
        if made is None or made >= self.question_time:
            return len(self.asked_times)
        return bisect.bisect_right(self.asked_times, made)

    def _contexts(self, asked: int, now: float) -> StepContext:
        if asked == len(self.asked_times):
            return self.context(now)
        if asked == 0:
            return StepContext()
        return StepContext(self.asked_questions[asked - 1], now - self.asked_times[asked - 1])

    def _grouped(self, observations: Sequence[Observation], now: float) -> list[tuple[StepContext, list]] | None:
        """The step's observations by the context they were made in, or None when that is the step's
        own context for all of them (the common case, and the only one without a second question)."""
        if not self.asked_times:
            return None
        counts = [self._asked_before(o) for o in observations]
        if all(c == len(self.asked_times) for c in counts):
            return None
        groups: dict[int, list[Observation]] = {}
        for count, observation in zip(counts, observations, strict=True):
            groups.setdefault(count, []).append(observation)
        return [(self._contexts(count, now), group) for count, group in sorted(groups.items())]

    def step(self, observations: Sequence[Observation], now: float = 0.0, *, time_update: bool = True) -> StepResult:
        """Time update, then the measurement update with every modality's log-likelihood.

        With ``time_update=False`` the step is a measurement update alone, of the modalities
        that have observations in it: what a live session does with an observation that arrives
        after its period's step has made the period's one time update (``dialog.session.loop``).
        A streamed modality's silence was read in that step, so it is not read again; and when
        its observation comes in such a step, the silence read in the period's step is taken back
        (its log-likelihood subtracted), so that the period reads as the observation alone, as it
        would have had the observation come in time for the period's step. (An item that silence
        ruled out, a log-likelihood of -inf, stays ruled out.)

        The hot path checks only each vector's shape; NaN and +inf show in the sum (they
        propagate through it), and only then is each modality's vector looked at to find
        and disable the culprit. Linear (third-party) likelihoods are checked one by one.
        """
        errors: list[FilterError] = []
        faults = self.model.faults
        if time_update:
            belief = self._predicted(self.belief)
            self._silences.clear()
        else:
            belief = self.belief
        ctx = self.context(now)
        groups = self._grouped(observations, now)
        n = self.model.world.n
        parts: list[tuple[str, np.ndarray]] = []
        total = None
        informative: set[str] = set()  # kinds some modality read with evidence this step
        referring: set[str] = set()  # kinds a modality read flat, but as referring to an item
        for name, modality, kinds, uses_log, may_refer in self._modalities:
            if name in faults.disabled:
                continue
            mine = [o for o in observations if o.kind in kinds]
            if not mine and (not time_update or name in self._silent_ok):
                continue
            # the modality's observations by the context each was made in (one group: the step's)
            read_in = [(ctx, mine)] if groups is None or not mine else _of_kinds(groups, kinds)
            try:
                values = self._grouped_log_likelihood(name, modality, uses_log, read_in, n)
            except PluginFault as fault:  # a plugin's bug: report it and go on without it
                faults.disable(name, str(fault))
                continue
            if isinstance(values, str):
                faults.disable(name, values)
                continue
            if mine and not _flat(values):
                informative.update(kinds)
            elif mine and may_refer and self._refers(name, modality, read_in):
                referring.update(kinds)
            if name in faults.disabled:  # taken out while asked whether it refers: its values go too
                continue
            if not mine:
                self._silences[name] = values
            elif not time_update and name in self._silences:
                values = values - _taken_back(self._silences.pop(name))
            parts.append((name, values))
            total = values if total is None else total + values
        if total is not None:
            belief = self._updated(belief, total, parts, errors)
        self.belief = belief
        errors += [FilterError(source, message) for source, message in faults.drain()]
        if not observations:
            return StepResult(belief, tuple(errors))
        ignored = tuple(o for o in observations if o.kind not in self._read)
        uninformative = tuple(o for o in observations if o.kind in self._read and o.kind not in informative)
        evidence = tuple(o for o in observations if o.kind in informative)
        referred = tuple(o for o in uninformative if o.kind in referring)
        return StepResult(belief, tuple(errors), ignored, uninformative, evidence, referred)

    def _refers(self, name: str, modality, read_in: list[tuple[StepContext, list[Observation]]]) -> bool:
        """``refers_to_an_item``, asked in the context each observation was read in (as the likelihood
        was), guarded: a plugin that raises, or answers with no bool, is taken out."""
        faults = self.model.faults
        for context, group in read_in:
            try:
                answer = faults.call(name, modality.refers_to_an_item, group, context)
            except PluginFault as fault:
                faults.disable(name, str(fault))
                return False
            if not isinstance(answer, bool | np.bool_):
                faults.disable(name, f"refers_to_an_item returned {type(answer).__name__}, not True or False")
                return False
            if answer:
                return True
        return False

    def _predicted(self, belief: Belief) -> Belief:
        """The time update; a transition plugin that fails is reported and skipped from then on."""
        transition = self.model.transition
        name = self.model.domain.transition.name
        faults = self.model.faults
        if transition.identity or name in faults.disabled:
            return belief
        try:
            return faults.call(name, belief.predicted, transition.predict)
        except PluginFault as fault:
            faults.disable(name, f"time update failed ({fault})", what="transition")
            return belief

    def _updated(self, belief: Belief, total: np.ndarray, parts, errors: list[FilterError]) -> Belief:
        try:
            return belief.updated(total)
        except ImpossibleEvidence as exc:
            errors.append(FilterError("filter", f"{exc}; observation ignored"))
            return belief
        except InvalidEvidence:
            pass
        # NaN or +inf somewhere: find the modalities that returned it, then go on without them
        good = []
        for name, values in parts:
            problem = check_likelihood(values, len(total), log=True)
            if problem:
                self.model.faults.disable(name, problem)
            else:
                good.append(values)
        if not good:
            return belief
        return self._updated(belief, np.sum(good, axis=0), [], errors)

    def _grouped_log_likelihood(self, name, modality, uses_log, read_in, n: int) -> np.ndarray | str:
        """The sum of a modality's log-likelihoods over the groups of its observations (``read_in``),
        each in its own context (observations of different moments are independent given the state)."""
        total: np.ndarray | None = None
        for ctx, mine in read_in:
            values = self.model.faults.call(name, self._log_likelihood, modality, uses_log, mine, ctx, n)
            if isinstance(values, str):
                return values
            total = values if total is None else total + values
        assert total is not None  # ``read_in`` holds a group at least
        return total

    def _log_likelihood(self, modality, uses_log: bool, observations, ctx, n: int) -> np.ndarray | str:
        """A modality's log-likelihood vector, or why it is unusable (its shape; NaN is found later).

        ``uses_log``: the modality has its own ``log_likelihood`` (else its ``likelihood`` is checked).
        """
        if uses_log:
            values = modality.log_likelihood(observations, ctx)
            if not isinstance(values, np.ndarray) or values.dtype.kind != "f":
                values = np.asarray(values, dtype=float)
            return values if values.shape == (n,) else f"returned shape {values.shape}, expected ({n},)"
        values = modality.likelihood(observations, ctx)
        problem = check_likelihood(values, n, log=False)
        if problem:
            return problem
        with np.errstate(divide="ignore"):
            return np.log(np.asarray(values, dtype=float))


def normalised_rows(log: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Many beliefs' measurement updates at once (``Belief.updated``, row by row): ``log`` (m, n),
    each row a log belief plus a step's log-likelihoods, normalised in place as ``_normalise_log``
    does one. Returns it and which rows were possible: a row that is -inf for every item (the
    evidence has probability zero for every item, ``ImpossibleEvidence``) is left as it came, and
    its belief should be kept. For rows of few items the maxima and sums go column by column
    (``dialog.rowwise``). The lockstep simulator updates its trials' beliefs with it."""
    top = row_max(log)
    possible = np.isfinite(top)
    log -= np.where(possible, top, 0.0)[:, None]
    log -= np.log(row_sum(np.exp(log)))[:, None]
    return log, possible


def _taken_back(silence: np.ndarray) -> np.ndarray:
    """A silence's log-likelihood to subtract: 0 where it was -inf (that item stays ruled out)."""
    return np.where(np.isneginf(silence), 0.0, silence)


def _of_kinds(groups: list[tuple[StepContext, list]], kinds) -> list[tuple[StepContext, list[Observation]]]:
    """The groups (a context, the observations made in it) that hold observations of ``kinds``, with those alone."""
    picked = [(ctx, [o for o in group if o.kind in kinds]) for ctx, group in groups]
    return [(ctx, mine) for ctx, mine in picked if mine]


def _flat(values: np.ndarray) -> bool:
    """Whether a log-likelihood row is the same for every item (it favours none over another)."""
    top, bottom = values.max(), values.min()
    return bool(top == bottom or top - bottom < 1e-12)


_base_log_likelihood = CompiledModality.log_likelihood
_base_refers = CompiledModality.refers_to_an_item
