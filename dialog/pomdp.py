"""The MSF-POMDP compiled from a DialogModel (docs/model.md §2; thesis 2.4, 4.3.1, 7.3.1).

State ``(i_d, q)``: the belief covers i_d, q is known (mixed observability). Actions
are ``wait``, ``pick(i)`` (terminal) and ``KIND(i)`` for every enabled feedback kind,
in that order. A question sets ``q := (KIND, i)`` deterministically; i_d never moves
within a trial. Observations are the product of the modalities' (eq. 4.3, 7.1), each
expected as the session's ``Sensors`` say (docs/model.md §5c): a streamed modality at
every step, one that answers questions in turns only in the reply to a question, the
others never. With every modality streamed (the default) this is the thesis's POMDP.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np

from dialog.actions import PICK, WAIT, Action
from dialog.context import BatchContext, StepContext
from dialog.guard import PluginFault
from dialog.modality import CompiledModality, Outcomes
from dialog.model import DialogModel
from dialog.rowwise import row_max, row_max_sum, row_sum
from dialog.sampling import sample_items
from dialog.sensors import Sensors

# the most joint outcomes of one step a planner enumerates: a chat's answer has 3, speech from a
# microphone with the shipped domains 12-15; a large vocabulary's hundreds are cheaper sampled
MAX_EXACT_OUTCOMES = 64
# the most roots (question, its age) a planner keeps its next level for; one session meets a few hundred
ROOT_CACHE = 4096
# the most row counts a planner keeps the question-free contexts of (the simulator's blocks vary theirs)
SHARED_CACHE = 256
# a planner's last level is multiplied and reduced in blocks of about this many numbers (512 KiB: in the cache)
LEVEL_BLOCK_CELLS = 1 << 16
# a level whose rows are one table's is reduced by its distinct rows when it has at least this many
# items, and at most this many (sample, table row) pairs a row (``_distinct_tops``)
DISTINCT_MIN_ITEMS = 64
DISTINCT_KEYS_PER_ROW = 16
SAMPLING = "sampling for the planner"  # what a sampler was doing, in the message that disables it


@dataclass(eq=False)
class Pomdp:
    model: DialogModel
    sensors: Sensors = None  # type: ignore[assignment]  # None: every modality streamed

    def __post_init__(self) -> None:
        if self.sensors is None:
            self.sensors = Sensors.streaming(self.model)

    @cached_property
    def n(self) -> int:
        return self.model.world.n

    @cached_property
    def kinds(self) -> tuple[str, ...]:
        return self.model.feedback_kinds

    @cached_property
    def actions(self) -> tuple[Action, ...]:
        acts = [Action(WAIT)] + [Action(PICK, i) for i in range(self.n)]
        acts += [Action(kind, i) for kind in self.kinds for i in range(self.n)]
        return tuple(acts)

    @cached_property
    def labels(self) -> tuple[str, ...]:
        return tuple(a.label(self.model.item_ids) for a in self.actions)

    @property
    def discount(self) -> float:
        return self.model.domain.discount

    @cached_property
    def picks(self) -> slice:
        return slice(1, 1 + self.n)

    @cached_property
    def nonterminal(self) -> np.ndarray:
        """Indices of wait and the questions: the actions after which the trial goes on."""
        return np.array([0] + list(range(1 + self.n, len(self.actions))))

    @cached_property
    def waiting_pays(self) -> bool:
        """Whether a planner should consider waiting. When no modality streams, a wait brings
        no observation: it is a self-loop that costs ``R_wait`` per step, so with
        ``R_wait < 0`` and ``R_wrong > R_wait / (1 - γ)`` acting now (a pick is worth at
        least ``R_wrong``) beats waiting forever, and any wait followed by an action is worse
        than that action now. Then waiting is dominated and left out (docs/decisions.md)."""
        if self.sensors.waiting_informs:
            return True
        wait = self.model.domain.actions.wait.reward
        return not (wait < 0 and self.reward_wrong * (1 - self.discount) > wait)

    @cached_property
    def expanded(self) -> np.ndarray:
        """The non-terminal actions a planning tree expands: ``nonterminal`` without wait
        when waiting does not pay (``waiting_pays``)."""
        return self.nonterminal if self.waiting_pays else self.nonterminal[1:]

    @cached_property
    def expanded_columns(self) -> slice | np.ndarray:
        """``expanded`` as a slice when its actions are contiguous (the questions, without wait),
        which indexes a row of Q without copying."""
        e = self.expanded
        if len(e) and np.array_equal(e, np.arange(e[0], e[0] + len(e))):
            return slice(int(e[0]), int(e[0]) + len(e))
        return e

    @cached_property
    def constant_rewards(self) -> np.ndarray:
        """R(s, a) for actions whose reward does not depend on i_d (wait and the questions)."""
        r = np.zeros(len(self.actions))
        r[0] = self.model.domain.actions.wait.reward
        for k, kind in enumerate(self.kinds):
            start = 1 + self.n * (k + 1)
            r[start : start + self.n] = self.model.feedback[kind].reward
        return r

    @property
    def reward_correct(self) -> float:
        return self.model.domain.actions.pick.reward_correct

    @property
    def reward_wrong(self) -> float:
        return self.model.domain.actions.pick.reward_wrong

    @cached_property
    def pick_rewards(self) -> np.ndarray:
        """``P[a, i] = R(i_d = i, pick(a))``: +correct on the diagonal, wrong elsewhere."""
        return np.where(np.eye(self.n, dtype=bool), self.reward_correct, self.reward_wrong)

    @cached_property
    def reward_matrix(self) -> np.ndarray:
        """``R[a, i]``: the reward of action a when i_d = i (alpha-vector form)."""
        r = np.repeat(self.constant_rewards[:, None], self.n, axis=1)
        r[self.picks] = self.pick_rewards
        return r

    def rewards(self, probs: np.ndarray) -> np.ndarray:
        """Expected immediate reward R(b, a) for each belief row (m, n) and action: (m, A)."""
        r = self.constant_rewards[None, :].repeat(len(probs), axis=0)
        r[:, self.picks] = probs * (self.reward_correct - self.reward_wrong) + self.reward_wrong
        return r

    def duration(self, action: Action) -> float:
        if action.kind == WAIT:
            return self.model.domain.actions.wait.duration_s
        if action.kind == PICK:
            return self.model.domain.actions.pick.duration_s
        return self.model.feedback[action.kind].duration_s

    @cached_property
    def _child_context_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per expanded action: its kind index (-1 for wait), item, and whether it asks."""
        kinds, items = [], []
        for index in self.expanded:
            action = self.actions[index]
            kinds.append(-1 if action.kind == WAIT else self.kinds.index(action.kind))
            items.append(action.item or 0)
        kind = np.array(kinds)
        return kind, np.array(items), kind >= 0

    def root_batch(self, ctx: StepContext) -> BatchContext:
        """``ctx`` as a batch of one row, the root of a planning tree (cached: it recurs)."""
        batch = self._roots.get(ctx)
        if batch is None:
            if len(self._roots) > ROOT_CACHE:
                self._roots.clear()
            batch = self._roots[ctx] = BatchContext.repeat(ctx, 1, self.kinds)
        return batch

    @cached_property
    def _roots(self) -> dict[StepContext, BatchContext]:
        return {}

    def child_contexts(self, parent: BatchContext, width: int) -> BatchContext:
        """Contexts after each expanded action, ``width`` rows each, for every parent row.

        Row order: parent-major, then action, then sample (m, A_nt, width).
        """
        return self._level(parent, width).contexts

    def _level(self, parent: BatchContext, width: int) -> _Level:
        """The next level's rows after ``parent``: their contexts, and which of them are a reply.
        Kept with ``parent`` (a tree's root, cached by ``root_batch``, and its next levels recur
        at every decision)."""
        key = (self, width)
        level = parent.derived.get(key)
        if level is None:
            level = parent.derived[key] = _Level(self._child_contexts(parent, width), len(parent), width)
        return level

    @cached_property
    def _root_outcomes(self) -> dict[tuple, tuple[np.ndarray, np.ndarray]]:
        return {}

    @cached_property
    def _shared_contexts(self) -> dict[int, BatchContext]:
        return {}

    def _child_contexts(self, parent: BatchContext, width: int) -> BatchContext:
        """The level's contexts, with each parent and action's context once as their ``groups``."""
        kind, item, asks = self._child_context_arrays
        wait_s = self.model.domain.actions.wait.duration_s
        new_kind = np.where(asks[None, :], kind[None, :], parent.kind[:, None]).reshape(-1)
        new_item = np.where(asks[None, :], item[None, :], parent.item[:, None]).reshape(-1)
        new_since = np.where(asks[None, :], 0.0, parent.since[:, None] + wait_s).reshape(-1)
        groups = BatchContext(self.kinds, new_kind, new_item, new_since)
        return groups if width == 1 else BatchContext.runs(groups, width)

    @cached_property
    def _planned(self) -> tuple[tuple[str, CompiledModality, bool], ...]:
        """Per modality the planner expects at all: (name, compiled modality, at every step?)."""
        sensors = self.sensors
        return tuple(
            (name, modality, sensors.planned_always(name))
            for name, modality in self.model.modalities.items()
            if sensors.planned_in_reply(name)
        )

    @property
    def planned(self) -> tuple[tuple[str, CompiledModality, bool], ...]:
        """``_planned`` without the modalities this session took out (``DialogModel.faults``)."""
        disabled = self.model.faults.disabled
        return tuple(p for p in self._planned if p[0] not in disabled) if disabled else self._planned

    def expected(self, ctx: StepContext) -> list[CompiledModality]:
        """The compiled modalities the planning model expects a step in ``ctx`` to bring."""
        reply = ctx.question is not None and ctx.since_question == 0.0
        return [modality for _, modality, always in self.planned if always or reply]

    @staticmethod
    def replies(batch: BatchContext) -> np.ndarray:
        """The rows of ``batch`` that are the step right after a question (its reply)."""
        return (batch.kind >= 0) & (batch.since == 0.0)

    def _sampled(
        self, name: str, modality: CompiledModality, items, batch: BatchContext, rng, check=None
    ) -> np.ndarray | None:
        """A modality's ``sample_likelihoods`` rows, guarded as the filter guards its likelihoods:
        None (and the modality disabled for the session) when it raises, overruns or returns
        rows of the wrong shape, NaN, infinite or negative. ``check`` (default ``_bad_rows``)
        says what is wrong with the rows; the planner's own levels check the sign here and the
        rest on their totals (``_checked_totals``)."""
        rows = self._plugin_call(name, SAMPLING, modality.sample_likelihoods, items, batch, rng)
        if rows is None and name in self.model.faults.disabled:  # it raised or overran, and was named
            return None
        return self._usable(name, rows, len(items), check or _bad_rows)  # a None it returned is its fault

    def _sampled_rows(
        self, name: str, modality: CompiledModality, items, batch: BatchContext, rng
    ) -> tuple[np.ndarray, np.ndarray | None] | None:
        """``_sampled``, through ``sample_likelihood_rows``: the rows of the rows a modality observes
        in and which rows those are (None: all), guarded alike; a mask that is not one boolean per
        row is the plugin's fault too."""
        found = self._sampled_pair(name, modality, "sample_likelihood_rows", "(rows, mask)", items, batch, rng)
        if found is None:
            return None
        faults = self.model.faults
        rows, mask = found
        if mask is not None and not (
            isinstance(mask, np.ndarray) and mask.dtype == bool and mask.shape == (len(items),)
        ):
            faults.disable(name, f"sample_likelihood_rows' mask is not {len(items)} booleans")
            return None
        count = len(items) if mask is None else int(np.count_nonzero(mask))
        rows = self._usable(name, rows, count, _bad_sign)
        return None if rows is None else (rows, mask)

    def _sampled_table(self, name: str, modality: CompiledModality, items, batch: BatchContext, rng) -> _Factor | None:
        """``_sampled``, through ``sample_likelihood_table``: the modality's table of rows and each
        row's place in it, as a factor, or None (no table, or a fault: the modality disabled). What is
        not a pair of a table of (k, n) rows (their signs checked as in ``_sampled``, an infinity in
        the totals) and one integer place in it per row is the plugin's fault."""
        found = self._sampled_pair(name, modality, "sample_likelihood_table", "(table, index)", items, batch, rng)
        if found is None:
            return None
        faults = self.model.faults
        table, index = found
        count = table.shape[0] if isinstance(table, np.ndarray) and table.ndim == 2 else 0
        if self._usable(name, table, count, _bad_sign) is None:
            return None
        if not (isinstance(index, np.ndarray) and index.dtype.kind in "iu" and index.shape == (len(items),)):
            faults.disable(name, f"sample_likelihood_table's index is not {len(items)} integers")
            return None
        # as unsigned numbers of the same size a negative place is past every table: one comparison
        if len(index) and not np.maximum.reduce(index.view(f"u{index.itemsize}")) < count:
            faults.disable(name, f"sample_likelihood_table's index is outside its table of {count} rows")
            return None
        return _Factor(name, table, places=index)

    def _sampled_pair(
        self, name: str, modality: CompiledModality, method: str, pair: str, *args: Any
    ) -> tuple[Any, Any] | None:
        """The pair a modality's sampling ``method`` returns, guarded: None when the plugin raises,
        overruns, returns None (no answer: nothing disabled) or returns what is not a ``pair`` (the
        plugin disabled, saying so)."""
        found = self._plugin_call(name, SAMPLING, getattr(modality, method), *args)
        if found is None:
            return None
        try:
            first, second = found
        except (TypeError, ValueError):  # not a pair
            self.model.faults.disable(name, f"{method} did not return {pair}")
            return None
        return first, second

    def _plugin_call(self, name: str, doing: str, method: Callable[..., Any], *args: Any) -> Any:
        """``method(*args)``, a plugin's; None (and the plugin disabled, saying what it was
        ``doing``) when it raises or overruns."""
        try:
            return self.model.faults.call(name, method, *args)
        except PluginFault as fault:
            self.model.faults.disable(name, f"{doing} {fault}")
            return None

    def _usable(self, name: str, rows: Any, count: int, check: Callable[..., str | None]) -> np.ndarray | None:
        """``rows`` when ``check`` finds nothing wrong with them as (count, n) rows, else None (and
        the plugin disabled, saying what)."""
        problem = check(rows, (count, self.n))
        if problem:
            self.model.faults.disable(name, f"sampled likelihoods {problem}")
            return None
        return rows

    def sample_likelihoods(self, items: np.ndarray, batch: BatchContext, rng: np.random.Generator) -> np.ndarray:
        """The joint observation likelihood rows (m, n) for sampled observations (eq. 4.3, 7.1)."""
        total = np.ones((len(items), self.n))
        replies = None
        for name, modality, always in self.planned:
            if always:
                rows = self._sampled(name, modality, items, batch, rng)
                if rows is not None:
                    total *= rows
                continue
            replies = self.replies(batch) if replies is None else replies
            if replies.any():
                rows = self._sampled(name, modality, items[replies], batch.take(replies), rng)
                if rows is not None:
                    total[replies] *= rows
        return total

    @property
    def exact(self) -> bool:
        """Whether every planned modality lists its outcomes, and there are at most
        ``MAX_EXACT_OUTCOMES`` of them together, so that a planner can take the exact
        expectation over observations instead of sampling them (docs/decisions.md)."""
        return 0 < self.listed_outcomes <= MAX_EXACT_OUTCOMES

    @property
    def listed_outcomes(self) -> int:
        """How many joint outcomes a step's planned modalities list (0: some modality lists none)."""
        key = frozenset(self.model.faults.disabled)
        count = self._listed.get(key)
        if count is None:
            probe = BatchContext.repeat(StepContext(), 1, self.kinds)
            count = 1
            for name, modality, _ in self.planned:
                outcomes = self._outcomes(name, modality, probe)
                count = 0 if outcomes is None else count * np.shape(outcomes.probability)[1]
            if key == frozenset(self.model.faults.disabled):  # nothing failed while listing
                self._listed[key] = count
        return count

    @cached_property
    def _listed(self) -> dict[frozenset[str], int]:
        return {}

    def _outcomes(self, name: str, modality: CompiledModality, batch: BatchContext) -> Outcomes | None:
        """A modality's ``discrete_outcomes``, guarded: None when it has none, and None (with the
        modality disabled) when it raises or lists something that is not a distribution."""
        outcomes = self._plugin_call(name, "listing its outcomes", modality.discrete_outcomes, batch)
        if outcomes is None:
            return None
        problem = _bad_outcomes(outcomes, len(batch), self.n)
        if problem:
            self.model.faults.disable(name, f"listed outcomes {problem}")
            return None
        return outcomes

    def sample_children(
        self, probs: np.ndarray, batch: BatchContext, width: int, rng: np.random.Generator
    ) -> tuple[np.ndarray, BatchContext]:
        """Sampled posteriors after every expanded action: ``width`` per action and belief row.

        For each belief row, ``width`` desired items ``i ~ b`` are drawn and shared by all
        its actions (common random numbers), as are the samples of every modality that
        does not depend on the question; the others are sampled per action. Returns the
        normalised posteriors (m * A_x * width, n), parent-major, and their contexts.
        """
        level = self.sampled_level(probs, batch, width, rng)
        return level.posteriors(), level.contexts

    def sampled_level(self, probs: np.ndarray, batch: BatchContext, width: int, rng: np.random.Generator) -> Children:
        """``sample_children`` before normalising."""
        factors, shape, contexts = self._sampled_factors(probs, batch, width, rng)
        posterior, total = self._checked_product(factors, shape, probs[:, None, None, :], "sampled likelihoods")
        return Children(posterior, total, probs, shape[1] * width, contexts)

    def sampled_tops(self, probs: np.ndarray, batch: BatchContext, width: int, rng: np.random.Generator) -> Tops:
        """``sampled_level`` kept as each row's largest unnormalised posterior and its total (what a
        planner's last level reads): the same draws and numbers, without the level's rows."""
        factors, shape, contexts = self._sampled_factors(probs, batch, width, rng)
        maxima, total = self._checked_tops(factors, shape, probs[:, None, None, :], "sampled likelihoods")
        return Tops(maxima, total, probs, shape[1] * width, contexts)

    def _sampled_factors(
        self, probs: np.ndarray, batch: BatchContext, width: int, rng: np.random.Generator
    ) -> tuple[list[_Factor], tuple[int, int, int, int], BatchContext]:
        """The sampled likelihood factors of the level after ``probs`` (in the planned order, which the
        product keeps), the level's shape (m, A_x, width, n) and its rows' contexts."""
        m, a_x, n = len(probs), len(self.expanded), self.n
        items = sample_items(probs, width, rng)  # (m * width,)
        level = self._level(batch, width)
        shared_ctx = self._shared_contexts.get(m * width)
        if shared_ctx is None:
            if len(self._shared_contexts) > SHARED_CACHE:
                self._shared_contexts.clear()
            shared_ctx = self._shared_contexts[m * width] = BatchContext.repeat(StepContext(), m * width, self.kinds)
        factors: list[_Factor] = []
        drawn = None  # each level row's desired item, made for the first modality that reads the context
        for name, modality, always in self.planned:
            if not always:  # an answer in turns: only in the reply to a question
                if level.any_reply:
                    rows = self._sampled(name, modality, items[level.reply_draw], level.reply_contexts, rng, _bad_sign)
                    if rows is not None:
                        factors.append(_Factor(name, rows, level.replies))
            elif modality.depends_on_context:
                drawn = level.drawn(items) if drawn is None else drawn  # one array for every such modality
                factor = self._context_factor(name, modality, drawn, level.contexts, rng, (m, a_x, width, n))
                if factor is not None:
                    factors.append(factor)
            else:
                rows = self._sampled(name, modality, items, shared_ctx, rng, _bad_sign)
                if rows is not None:
                    factors.append(_Factor(name, rows.reshape(m, 1, width, n)))
        return factors, (m, a_x, width, n), level.contexts

    def _context_factor(
        self,
        name: str,
        modality: CompiledModality,
        items: np.ndarray,
        batch: BatchContext,
        rng: np.random.Generator,
        shape: tuple[int, int, int, int],
    ) -> _Factor | None:
        """A level's factor of a modality that reads the context: in a level of more than a block, its
        table and each row's place in it (``sample_likelihood_table``), else (or without a table) its
        rows where it observes (a ray ignored: none); None when it failed (and is disabled). A
        block's rows are too few for a table to pay for its checks."""
        if math.prod(shape) > LEVEL_BLOCK_CELLS:
            tabled = self._sampled_table(name, modality, items, batch, rng)
            if tabled is not None or name in self.model.faults.disabled:
                return tabled
        found = self._sampled_rows(name, modality, items, batch, rng)
        if found is None:
            return None
        rows, seen = found
        return _Factor(name, rows.reshape(shape) if seen is None else rows, seen)

    def _checked_tops(
        self, factors: list[_Factor], shape: tuple[int, int, int, int], prior: np.ndarray, what: str
    ) -> tuple[np.ndarray, np.ndarray]:
        """``_checked_product``'s rows reduced to each row's maximum and total: a large level block by
        block (``_blocked_tops``), or by its distinct rows (``_distinct_tops``). The same arithmetic
        row by row; a level with an infinite or NaN total takes the full path."""
        m, a_x, width, n = shape
        shared, rest = _shared_product(factors, prior)
        if m * a_x * width * n <= LEVEL_BLOCK_CELLS:  # one block
            posterior = _product(shared, rest, shape)
            maxima, total = row_max_sum(posterior)
        else:
            distinct = _distinct_tops(shared, rest, shape)
            maxima, total = _blocked_tops(shared, rest, shape) if distinct is None else distinct
        if not np.isfinite(total).all():
            posterior, total = self._checked_product(factors, shape, prior, what)
            maxima = row_max(posterior)
        return maxima, total

    def _checked_product(
        self, factors: list[_Factor], shape: tuple[int, ...], prior: np.ndarray, what: str
    ) -> tuple[np.ndarray, np.ndarray]:
        """``prior`` times the factors' product, as rows (shape[:-1] flattened, n), and each row's
        total. The factors' signs were checked as they came; an infinite or NaN factor shows in
        the totals, and then the factors are checked in full, the bad ones disabled and left out."""
        factors = [factor.full(shape) for factor in factors]
        posterior = _product(*_shared_product(factors, prior), shape)
        total = row_sum(posterior)  # ``sum(axis=1)``, bit for bit, faster on few items
        if not np.isfinite(total).all():
            good = []
            for factor in factors:
                problem = _bad_rows(factor.rows, factor.rows.shape)
                if problem:
                    self.model.faults.disable(factor.name, f"{what} {problem}")
                else:
                    good.append(factor)
            if len(good) < len(factors):
                posterior = _product(*_shared_product(good, prior), shape)
                total = row_sum(posterior)
        return posterior, total

    def enumerate_children(self, probs: np.ndarray, batch: BatchContext) -> tuple[np.ndarray, np.ndarray, BatchContext]:
        """Every posterior after every expanded action, with its probability: the exact
        expectation over the planned modalities' outcomes (``exact`` must hold).

        Returns the posteriors (m * A_x * K, n), parent-major, their weights (m * A_x, K)
        (each row sums to 1: ``Pr(o_k | b) = Σ_i b(i) Pr(o_k | i)``) and their contexts. K is
        the product of the planned modalities' outcome counts; in a row where a modality is
        not expected (not the reply to a question) its only outcome is "nothing". A modality
        that fails while listing is left out (and disabled), as in sampling.
        """
        level, weights = self.listed_level(probs, batch)
        return level.posteriors(), weights, level.contexts

    def listed_level(self, probs: np.ndarray, batch: BatchContext) -> tuple[Children, np.ndarray]:
        """``enumerate_children`` before normalising, with the weights."""
        m, a_x, n = len(probs), len(self.expanded), self.n
        probability, likelihood = self._joint_outcomes(batch)
        k = probability.shape[1]
        if m == 1:  # the root: the same numbers as below, bit for bit, without repeating the belief
            weights = np.einsum("rki,i->rk", probability, probs[0])
            posterior = (likelihood * probs[0]).reshape(-1, n)
        else:
            parent = np.repeat(probs, a_x, axis=0)  # (m * A_x, n)
            weights = np.einsum("rki,ri->rk", probability, parent)
            posterior = (parent[:, None, :] * likelihood).reshape(-1, n)
        children = self._level(batch, k).contexts
        return Children(posterior, row_sum(posterior), probs, a_x * k, children), weights

    def _joint_outcomes(self, batch: BatchContext) -> tuple[np.ndarray, np.ndarray]:
        """The planned modalities' outcomes after each expanded action, joined: probabilities and
        likelihoods (m * A_x, K, n). A root's are listed once per set of disabled modalities
        (a modality lists what it can observe in a context: the same for the same context)."""
        if len(batch) != 1:
            return self._join_outcomes(self._level(batch, 1))
        key = (int(batch.kind[0]), int(batch.item[0]), float(batch.since[0]), frozenset(self.model.faults.disabled))
        joint = self._root_outcomes.get(key)
        if joint is None:
            if len(self._root_outcomes) > ROOT_CACHE:
                self._root_outcomes.clear()
            joint = self._join_outcomes(self._level(batch, 1))
            if key[-1] == frozenset(self.model.faults.disabled):  # nothing failed while listing
                self._root_outcomes[key] = joint
        return joint

    def _join_outcomes(self, level: _Level) -> tuple[np.ndarray, np.ndarray]:
        rows = level.contexts  # one per parent and action
        r, n = len(rows), self.n
        probability = np.ones((r, 1, n))
        likelihood = np.ones((r, 1, n))
        for name, modality, always in self.planned:
            outcomes = self._outcomes(name, modality, rows)
            if outcomes is None:
                continue
            p = np.broadcast_to(outcomes.probability, (r, *np.shape(outcomes.probability)[1:]))
            lik = np.broadcast_to(outcomes.likelihood, p.shape)
            if not always:  # in the rows that are not a reply: one outcome, nothing, certain
                quiet = ~level.replies
                if quiet.any():
                    p, lik = p.copy(), lik.copy()
                    p[quiet], lik[quiet] = 0.0, 1.0
                    p[quiet, 0] = 1.0
            probability = (probability[:, :, None, :] * p[:, None, :, :]).reshape(r, -1, n)
            likelihood = (likelihood[:, :, None, :] * lik[:, None, :, :]).reshape(r, -1, n)
        return probability, likelihood


class _Level:
    """The rows of a tree level below ``m`` parents, ``width`` per expanded action: their
    contexts, which of them are the reply to a question, and for each row (and each reply row)
    the index of its desired item among the parents' ``m * width`` draws (shared by the actions)."""

    def __init__(self, contexts: BatchContext, m: int, width: int):
        self.contexts, self.m, self.width = contexts, m, width

    @cached_property
    def replies(self) -> np.ndarray:
        """Which rows are a reply (worked out per group, where the rows come in groups)."""
        groups = self.contexts.groups
        if groups is None:
            return Pomdp.replies(self.contexts)
        return Pomdp.replies(groups).repeat(self.contexts.repeats)

    @cached_property
    def any_reply(self) -> bool:
        return bool(self.replies.any())

    @cached_property
    def reply_contexts(self) -> BatchContext:
        return self.contexts.take(self.replies)

    def drawn(self, draws: np.ndarray) -> np.ndarray:
        """Per row (parent, action, sample), the parents' draw ``parent * width + sample`` of
        ``draws`` (m * width,): the same after every action."""
        m, width = self.m, self.width
        return _for_each_action(draws, m, len(self.contexts) // max(m * width, 1), width)

    @cached_property
    def draw(self) -> np.ndarray:
        """Row (parent, action, sample) draws ``parent * width + sample``."""
        return self.drawn(np.arange(self.m * self.width))

    @cached_property
    def reply_draw(self) -> np.ndarray:
        return self.draw[self.replies]


class _Factor(NamedTuple):
    """One modality's likelihood rows in a level's product: broadcastable to (m, A_x, width, n);
    with ``mask``, rows for the masked rows only (a reply in turns, a ray where it observes); with
    ``places``, a table of rows and each level row's place in it (``sample_likelihood_table``)."""

    name: str
    rows: np.ndarray
    mask: np.ndarray | None = None
    places: np.ndarray | None = None

    def full(self, shape: tuple[int, ...]) -> _Factor:
        """A table's factor as the level's rows (``shape``); any other as it is."""
        if self.places is None:
            return self
        return _Factor(self.name, self.rows.take(self.places, axis=0).reshape(shape))


def _for_each_action(per_sample: np.ndarray, m: int, a_x: int, width: int) -> np.ndarray:
    """Per level row (parent, action, sample), ``per_sample``'s entry ``parent * width + sample``
    (m * width,): the same after each of the a_x actions."""
    rows = np.empty((m, a_x, width), per_sample.dtype)
    rows[...] = per_sample.reshape(m, 1, width)
    return rows.reshape(-1)


def _shared_product(factors: list[_Factor], prior: np.ndarray) -> tuple[np.ndarray, list[_Factor]]:
    """The prior (m, 1, 1, n) times the factors every action of a parent shares (rows (m, 1, width,
    n): a modality that reads no context), multiplied once for the whole level, and the factors
    left (a row for every row, or masked). The product of eq. 4.3 in another order: the same
    numbers but for rounding, for a level of A_x actions a pass over it instead of one a factor."""
    shared, rest = prior, []
    for factor in factors:
        if factor.mask is None and factor.places is None and factor.rows.shape[1] == 1:
            if shared is prior:
                shared = shared * factor.rows
            else:  # the level's own product from the first factor on: in place
                shared *= factor.rows
        else:
            rest.append(factor)
    return shared, rest


def _product(
    shared: np.ndarray, factors: list[_Factor], shape: tuple[int, ...], buffer: np.ndarray | None = None
) -> np.ndarray:
    """``shared`` (``_shared_product``) times the other factors, the per-row ones, then the masked
    ones (each on its rows only), as (prod(shape[:-1]), n) rows: in ``buffer``'s first cells when
    given (a block of a level, reduced at once), else in a new array."""
    n = shape[-1]
    out = None if buffer is None else buffer[: math.prod(shape)].reshape(shape)
    full = [factor for factor in factors if factor.mask is None]
    if full and full[0].places is not None:  # a table's rows taken into the block, then times the rest
        into = None if out is None else out.reshape(-1, n)
        out = full[0].rows.take(full[0].places, axis=0, out=into, mode="clip").reshape(shape)
        out *= shared
    elif full:
        out = np.multiply(full[0].rows, shared, out=out)
    elif out is None:
        out = np.array(np.broadcast_to(shared, shape), order="C")  # C order: the masked rows below are its own
    else:
        np.copyto(out, shared)
    for factor in full[1:]:
        out *= factor.full(shape).rows
    for factor in factors:
        if factor.mask is not None:
            out.reshape(-1, n)[factor.mask] *= factor.rows
    return out.reshape(-1, n)


def _blocked_tops(
    shared: np.ndarray, factors: list[_Factor], shape: tuple[int, int, int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """Each row's maximum and total of ``shared`` times the factors (``_product``), block by block of
    rows (``_blocks``), so that a block's product stays in the cache while it is reduced (one buffer
    for every block)."""
    m, a_x, width, n = shape
    maxima, total = np.empty(m * a_x * width), np.empty(m * a_x * width)
    cuts = [_mask_cuts(factor.mask, width) if factor.mask is not None else None for factor in factors]
    buffer = np.empty(max(LEVEL_BLOCK_CELLS, width * n))
    for parents, actions in _blocks(m, a_x, width * n):
        part = _block_factors(factors, cuts, parents, actions, a_x, width)
        rows = slice(*_block_rows(parents, actions, a_x, width))
        block_shape = (len(range(m)[parents]), len(range(a_x)[actions]), width, n)
        posterior = _product(shared[parents], part, block_shape, buffer)
        maxima[rows], total[rows] = row_max_sum(posterior)
    return maxima, total


def _distinct_tops(
    shared: np.ndarray, factors: list[_Factor], shape: tuple[int, int, int, int]
) -> tuple[np.ndarray, np.ndarray] | None:
    """``_blocked_tops`` of a level whose rows are one table's (``sample_likelihood_table``) times
    ``shared``, but for a few masked rows: the rows of one parent's sample that take the same table
    row are the same numbers, so each is made and reduced once. (No answer is the same row after
    every question, and so is an answer to a point and to a highlight of one item, which the person
    reads alike: at 200 items with PVD's answers, about 1,700 distinct rows of a root's 4,010.) The
    same arithmetic on each row as the blocks'; the rows a masked factor observes are made on their
    own. None where that does not pay: narrow rows, another factor per row, too many (sample, table
    row) pairs, or masked rows more than a quarter of the level."""
    m, a_x, width, n = shape
    full = [factor for factor in factors if factor.mask is None]
    if n < DISTINCT_MIN_ITEMS or len(full) != 1 or full[0].places is None:
        return None
    table, index = full[0].rows, full[0].places
    rows, keys = m * a_x * width, m * width * len(table)
    masks = [factor.mask for factor in factors if factor.mask is not None]
    seen_rows = np.flatnonzero(np.logical_or.reduce(masks)) if masks else np.empty(0, np.intp)
    if keys > DISTINCT_KEYS_PER_ROW * rows or len(seen_rows) > rows // 4:
        return None
    # row (parent, action, sample) reads ``shared``'s row parent * width + sample
    sample = _for_each_action(np.arange(m * width), m, a_x, width)
    key = sample * len(table) + index
    taken = np.zeros(keys, bool)
    taken[key] = True
    distinct = np.flatnonzero(taken)
    place = np.empty(keys, np.intp)
    place[distinct] = np.arange(len(distinct))
    source, table_row = np.divmod(distinct, len(table))
    shared_rows = np.broadcast_to(shared, (m, 1, width, n)).reshape(-1, n)
    maxima, total = np.empty(len(distinct)), np.empty(len(distinct))
    step = max(1, LEVEL_BLOCK_CELLS // n)
    buffer, other = np.empty((step, n)), np.empty((step, n))
    for start in range(0, len(distinct), step):
        part, count = slice(start, start + step), min(step, len(distinct) - start)
        out = table.take(table_row[part], axis=0, out=buffer[:count], mode="clip")
        out *= shared_rows.take(source[part], axis=0, out=other[:count], mode="clip")
        maxima[part], total[part] = row_max(out), row_sum(out)
    where = place.take(key)
    maxima, total = maxima.take(where), total.take(where)
    if len(seen_rows):  # the rows a masked factor observes, each made in full, in the factors' order
        out = table.take(index[seen_rows], axis=0)
        out *= shared_rows.take(sample[seen_rows], axis=0)
        for factor in factors:
            if factor.mask is not None:
                out[factor.mask[seen_rows]] *= factor.rows
        maxima[seen_rows], total[seen_rows] = row_max(out), row_sum(out)
    return maxima, total


def _blocks(m: int, a_x: int, cells: int) -> list[tuple[slice, slice]]:
    """(parents, actions) blocks covering a level of m parents × a_x actions of ``cells`` numbers
    each (width × n), of about ``LEVEL_BLOCK_CELLS`` numbers: whole parents, or some actions of one."""
    per_parent = a_x * cells
    if per_parent <= LEVEL_BLOCK_CELLS:
        step = LEVEL_BLOCK_CELLS // per_parent
        return [(slice(p, min(m, p + step)), slice(0, a_x)) for p in range(0, m, step)]
    step = max(1, LEVEL_BLOCK_CELLS // cells)
    return [(slice(p, p + 1), slice(a, min(a_x, a + step))) for p in range(m) for a in range(0, a_x, step)]


def _block_rows(parents: slice, actions: slice, a_x: int, width: int) -> tuple[int, int]:
    """The level's rows (parent-major, then action, then sample) a block covers: one range."""
    first = (parents.start * a_x + actions.start) * width
    last = ((parents.stop - 1) * a_x + actions.stop) * width
    return first, last


def _mask_cuts(mask: np.ndarray, width: int) -> np.ndarray:
    """For a masked factor (rows for the masked rows only): how many masked rows come before each
    group of ``width`` rows (and after the last), to find a block's share of the factor's rows."""
    return np.concatenate([[0], np.cumsum(mask.reshape(-1, width).sum(axis=1))])


def _block_factors(
    factors: list[_Factor], cuts: list[np.ndarray | None], parents: slice, actions: slice, a_x: int, width: int
) -> list[_Factor]:
    """The factors' parts for one block of a level, broadcastable to the block's shape (a masked factor
    with none of its rows in the block left out)."""
    part = []
    for factor, cut in zip(factors, cuts, strict=True):
        if factor.places is not None:  # a table: the block's places in it
            first, last = _block_rows(parents, actions, a_x, width)
            part.append(factor._replace(places=factor.places[first:last]))
        elif cut is None:  # (m, A_x or 1, width, n)
            rows = factor.rows[parents] if factor.rows.shape[1] == 1 else factor.rows[parents, actions]
            part.append(_Factor(factor.name, rows))
        else:
            assert factor.mask is not None
            first, last = _block_rows(parents, actions, a_x, width)
            begin, end = cut[first // width], cut[last // width]
            if end > begin:  # none of the block's rows observed: nothing to multiply
                part.append(_Factor(factor.name, factor.rows[begin:end], factor.mask[first:last]))
    return part


def _normalised_tops(maxima: np.ndarray, total: np.ndarray, parents: np.ndarray, per_parent: int) -> np.ndarray:
    """Each row's largest normalised posterior from its largest unnormalised one: ``max_i u_i / Σ u``
    is, bit for bit, ``max_i (u_i / Σ u)`` (division by a positive number keeps the order). An
    impossible row (``_impossible``) is its parent's belief, so its top is its parent's."""
    impossible = _impossible(total)
    if impossible is not None:
        maxima[impossible] = parents.max(axis=1)[np.flatnonzero(impossible) // per_parent]
        total = np.where(impossible, 1.0, total)
    return maxima / total


def _impossible(total: np.ndarray) -> np.ndarray | None:
    """Rows impossible under their parent (underflow, or an outcome of probability zero)."""
    if len(total) and np.minimum.reduce(total) > 0:
        return None
    impossible = total <= 0
    return impossible if impossible.any() else None


@dataclass(eq=False)
class Children:
    """A tree level's unnormalised posteriors (rows, n), each row's total, the parents' beliefs
    (row r's parent is ``r // per_parent``) and the rows' contexts."""

    unnormalised: np.ndarray
    total: np.ndarray
    parents: np.ndarray
    per_parent: int
    contexts: BatchContext

    def posteriors(self) -> np.ndarray:
        """The rows normalised in place; an impossible row is left as its parent belief."""
        posterior, total = self.unnormalised, self.total
        impossible = _impossible(total)
        if impossible is not None:
            posterior[impossible] = self.parents[np.flatnonzero(impossible) // self.per_parent]
            total = np.where(impossible, 1.0, total)
        posterior /= total[:, None]
        return posterior

    def top(self) -> np.ndarray:
        """Each row's largest normalised posterior, without normalising the rows (``_normalised_tops``)."""
        return _normalised_tops(row_max(self.unnormalised), self.total, self.parents, self.per_parent)


@dataclass(eq=False)
class Tops:
    """A tree level kept as each row's largest unnormalised posterior and its total, with the
    parents' beliefs (row r's parent is ``r // per_parent``) and the rows' contexts: all that V_1
    of its rows reads (``Pomdp.sampled_tops``)."""

    maxima: np.ndarray
    total: np.ndarray
    parents: np.ndarray
    per_parent: int
    contexts: BatchContext

    def top(self) -> np.ndarray:
        """Each row's largest normalised posterior (``_normalised_tops``)."""
        return _normalised_tops(self.maxima, self.total, self.parents, self.per_parent)


def _bad_sign(rows: object, shape: tuple[int, int]) -> str | None:
    """``_bad_rows`` but for an infinity, which a planner's level finds in its totals: one pass."""
    return _bad_rows(rows, shape, finite=False)


def _bad_rows(rows: object, shape: tuple[int, int], finite: bool = True) -> str | None:
    """Why sampled likelihood rows are unusable (shape, NaN, infinite when ``finite``, negative), or None."""
    if not isinstance(rows, np.ndarray):
        return f"were a {type(rows).__name__}, not an array of shape {shape}"
    if rows.shape != shape:
        return f"had shape {rows.shape}, expected {shape}"
    if not rows.size:
        return None
    usable = np.isfinite(rows).all() and rows.min() >= 0 if finite else np.minimum.reduce(rows, axis=None) >= 0
    return None if usable else "were NaN, infinite or negative"  # NaN compares false


def _bad_outcomes(outcomes: object, m: int, n: int) -> str | None:
    """Why listed outcomes are unusable, or None: arrays broadcastable to (m, K, n), finite and
    non-negative, with probabilities that sum to 1 over K for every row and item."""
    if not isinstance(outcomes, Outcomes):
        return f"were a {type(outcomes).__name__}, not Outcomes"
    try:
        p = np.broadcast_to(outcomes.probability, (m, np.shape(outcomes.probability)[1], n))
        lik = np.broadcast_to(outcomes.likelihood, p.shape)
    except (ValueError, IndexError):
        return f"had shapes {np.shape(outcomes.probability)} and {np.shape(outcomes.likelihood)}, not (m, K, {n})"
    for array in (p, lik):
        if not (np.isfinite(array).all() and array.min() >= 0):
            return "were NaN, infinite or negative"
    if not np.allclose(p.sum(axis=1), 1.0, atol=1e-6):
        return "had probabilities that do not sum to 1"
    return None


def compile_pomdp(model: DialogModel, sensors: Sensors | None = None) -> Pomdp:
    """The POMDP of ``model`` as a session with ``sensors`` observes it (None: all streamed)."""
    return Pomdp(model, sensors)  # type: ignore[arg-type]
