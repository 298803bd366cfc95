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

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from dialog.actions import PICK, WAIT, Action
from dialog.context import BatchContext, StepContext
from dialog.guard import PluginFault
from dialog.modality import CompiledModality, Outcomes
from dialog.model import DialogModel
from dialog.sampling import sample_items
from dialog.sensors import Sensors

# the most joint outcomes of one step a planner enumerates: a chat's answer has 3, speech from a
# microphone with the shipped domains 12-15; a large vocabulary's hundreds are cheaper sampled
MAX_EXACT_OUTCOMES = 64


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
        r = np.broadcast_to(self.constant_rewards, (len(probs), len(self.actions))).copy()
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

    def child_contexts(self, parent: BatchContext, width: int) -> BatchContext:
        """Contexts after each expanded action, ``width`` rows each, for every parent row.

        Row order: parent-major, then action, then sample (m, A_nt, width). A single
        parent (the root of a planning tree) is cached: it recurs at every decision.
        """
        if len(parent) == 1:
            key = (int(parent.kind[0]), int(parent.item[0]), float(parent.since[0]), width)
            cached = self._root_children.get(key)
            if cached is None:
                cached = self._root_children[key] = self._child_contexts(parent, width)
                if len(self._root_children) > 4096:
                    self._root_children.clear()
            return cached
        return self._child_contexts(parent, width)

    @cached_property
    def _root_children(self) -> dict[tuple, BatchContext]:
        return {}

    @cached_property
    def _shared_contexts(self) -> dict[int, BatchContext]:
        return {}

    def _child_contexts(self, parent: BatchContext, width: int) -> BatchContext:
        kind, item, asks = self._child_context_arrays
        wait_s = self.model.domain.actions.wait.duration_s
        m, a = len(parent), len(kind)
        shape = (m, a, width)
        new_kind = np.where(asks[None, :], kind[None, :], parent.kind[:, None])
        new_item = np.where(asks[None, :], item[None, :], parent.item[:, None])
        new_since = np.where(asks[None, :], 0.0, parent.since[:, None] + wait_s)
        return BatchContext(
            self.kinds,
            np.broadcast_to(new_kind[:, :, None], shape).reshape(-1),
            np.broadcast_to(new_item[:, :, None], shape).reshape(-1),
            np.broadcast_to(new_since[:, :, None], shape).reshape(-1),
        )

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

    def _sampled(self, name: str, modality: CompiledModality, items, batch: BatchContext, rng) -> np.ndarray | None:
        """A modality's ``sample_likelihoods`` rows, guarded as the filter guards its likelihoods:
        None (and the modality disabled for the session) when it raises, overruns or returns
        rows of the wrong shape, NaN, infinite or negative."""
        faults = self.model.faults
        try:
            rows = faults.call(name, modality.sample_likelihoods, items, batch, rng)
        except PluginFault as fault:
            faults.disable(name, f"sampling for the planner {fault}")
            return None
        problem = _bad_rows(rows, (len(items), self.n))
        if problem:
            faults.disable(name, f"sampled likelihoods {problem}")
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
        faults = self.model.faults
        try:
            outcomes = faults.call(name, modality.discrete_outcomes, batch)
        except PluginFault as fault:
            faults.disable(name, f"listing its outcomes {fault}")
            return None
        if outcomes is None:
            return None
        problem = _bad_outcomes(outcomes, len(batch), self.n)
        if problem:
            faults.disable(name, f"listed outcomes {problem}")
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
        m, a_x, n = len(probs), len(self.expanded), self.n
        items = sample_items(probs, width, rng)  # (m * width,)
        children = self.child_contexts(batch, width)
        per_action_items = np.broadcast_to(items.reshape(m, 1, width), (m, a_x, width)).reshape(-1)
        shared_ctx = self._shared_contexts.get(m * width)
        if shared_ctx is None:
            shared_ctx = self._shared_contexts[m * width] = BatchContext.repeat(StepContext(), m * width, self.kinds)
        likelihood = np.ones((m, a_x, width, n))
        replies = None
        for name, modality, always in self.planned:
            if not always:  # an answer in turns: only in the reply to a question
                replies = self.replies(children) if replies is None else replies
                if replies.any():
                    rows = self._sampled(name, modality, per_action_items[replies], children.take(replies), rng)
                    if rows is not None:
                        likelihood.reshape(-1, n)[replies] *= rows
            elif modality.depends_on_context:
                rows = self._sampled(name, modality, per_action_items, children, rng)
                if rows is not None:
                    likelihood *= rows.reshape(m, a_x, width, n)
            else:
                rows = self._sampled(name, modality, items, shared_ctx, rng)
                if rows is not None:
                    likelihood *= rows.reshape(m, 1, width, n)
        posterior = (probs[:, None, None, :] * likelihood).reshape(-1, n)
        return _normalised(posterior, probs, a_x * width), children

    def enumerate_children(self, probs: np.ndarray, batch: BatchContext) -> tuple[np.ndarray, np.ndarray, BatchContext]:
        """Every posterior after every expanded action, with its probability: the exact
        expectation over the planned modalities' outcomes (``exact`` must hold).

        Returns the posteriors (m * A_x * K, n), parent-major, their weights (m * A_x, K)
        (each row sums to 1: ``Pr(o_k | b) = Σ_i b(i) Pr(o_k | i)``) and their contexts. K is
        the product of the planned modalities' outcome counts; in a row where a modality is
        not expected (not the reply to a question) its only outcome is "nothing". A modality
        that fails while listing is left out (and disabled), as in sampling.
        """
        m, a_x, n = len(probs), len(self.expanded), self.n
        rows = self.child_contexts(batch, 1)  # (m * A_x) rows, one per action
        probability = np.ones((m * a_x, 1, n))
        likelihood = np.ones((m * a_x, 1, n))
        for name, modality, always in self.planned:
            outcomes = self._outcomes(name, modality, rows)
            if outcomes is None:
                continue
            p = np.broadcast_to(outcomes.probability, (m * a_x, *np.shape(outcomes.probability)[1:]))
            lik = np.broadcast_to(outcomes.likelihood, p.shape)
            if not always:  # in the rows that are not a reply: one outcome, nothing, certain
                quiet = ~self.replies(rows)
                if quiet.any():
                    p, lik = p.copy(), lik.copy()
                    p[quiet], lik[quiet] = 0.0, 1.0
                    p[quiet, 0] = 1.0
            probability = (probability[:, :, None, :] * p[:, None, :, :]).reshape(m * a_x, -1, n)
            likelihood = (likelihood[:, :, None, :] * lik[:, None, :, :]).reshape(m * a_x, -1, n)
        k = probability.shape[1]
        parent = np.repeat(probs, a_x, axis=0)  # (m * A_x, n)
        weights = np.einsum("rki,ri->rk", probability, parent)
        posterior = (parent[:, None, :] * likelihood).reshape(-1, n)
        children = self.child_contexts(batch, k)
        return _normalised(posterior, probs, a_x * k), weights, children


def _bad_rows(rows: object, shape: tuple[int, int]) -> str | None:
    """Why sampled likelihood rows are unusable (shape, NaN, infinite, negative), or None."""
    if not isinstance(rows, np.ndarray):
        return f"were a {type(rows).__name__}, not an array of shape {shape}"
    if rows.shape != shape:
        return f"had shape {rows.shape}, expected {shape}"
    if rows.size and not (np.isfinite(rows).all() and rows.min() >= 0):
        return "were NaN, infinite or negative"
    return None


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


def _normalised(posterior: np.ndarray, probs: np.ndarray, per_parent: int) -> np.ndarray:
    """Posterior rows normalised in place; a row impossible under its belief (underflow, or an
    outcome of probability zero) is left as its parent belief (row r's parent: r // per_parent)."""
    total = posterior.sum(axis=1, keepdims=True)
    impossible = total[:, 0] <= 0
    if impossible.any():
        posterior[impossible] = probs[np.flatnonzero(impossible) // per_parent]
        total[impossible] = 1.0
    posterior /= total
    return posterior


def compile_pomdp(model: DialogModel, sensors: Sensors | None = None) -> Pomdp:
    """The POMDP of ``model`` as a session with ``sensors`` observes it (None: all streamed)."""
    return Pomdp(model, sensors)  # type: ignore[arg-type]
