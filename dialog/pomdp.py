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
from dialog.modality import CompiledModality
from dialog.model import DialogModel
from dialog.sampling import sample_items
from dialog.sensors import Sensors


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

    def expected(self, ctx: StepContext) -> list[CompiledModality]:
        """The compiled modalities the planning model expects a step in ``ctx`` to bring."""
        reply = ctx.question is not None and ctx.since_question == 0.0
        return [modality for _, modality, always in self._planned if always or reply]

    @staticmethod
    def replies(batch: BatchContext) -> np.ndarray:
        """The rows of ``batch`` that are the step right after a question (its reply)."""
        return (batch.kind >= 0) & (batch.since == 0.0)

    def sample_likelihoods(self, items: np.ndarray, batch: BatchContext, rng: np.random.Generator) -> np.ndarray:
        """The joint observation likelihood rows (m, n) for sampled observations (eq. 4.3, 7.1)."""
        total = np.ones((len(items), self.n))
        replies = None
        for _, modality, always in self._planned:
            if always:
                total *= modality.sample_likelihoods(items, batch, rng)
                continue
            replies = self.replies(batch) if replies is None else replies
            if replies.any():
                total[replies] *= modality.sample_likelihoods(items[replies], batch.take(replies), rng)
        return total

    @cached_property
    def exact(self) -> bool:
        """Whether every planned modality lists its outcomes, so that a planner can take the
        exact expectation over observations instead of sampling them (docs/decisions.md)."""
        probe = BatchContext.repeat(StepContext(), 1, self.kinds)
        return all(modality.discrete_outcomes(probe) is not None for _, modality, _ in self._planned)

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
        for _, modality, always in self._planned:
            if not always:  # an answer in turns: only in the reply to a question
                replies = self.replies(children) if replies is None else replies
                if replies.any():
                    flat = likelihood.reshape(-1, n)
                    flat[replies] *= modality.sample_likelihoods(per_action_items[replies], children.take(replies), rng)
            elif modality.depends_on_context:
                likelihood *= modality.sample_likelihoods(per_action_items, children, rng).reshape(m, a_x, width, n)
            else:
                likelihood *= modality.sample_likelihoods(items, shared_ctx, rng).reshape(m, 1, width, n)
        posterior = (probs[:, None, None, :] * likelihood).reshape(-1, n)
        return _normalised(posterior, probs, a_x * width), children

    def enumerate_children(self, probs: np.ndarray, batch: BatchContext) -> tuple[np.ndarray, np.ndarray, BatchContext]:
        """Every posterior after every expanded action, with its probability: the exact
        expectation over the planned modalities' outcomes (``exact`` must hold).

        Returns the posteriors (m * A_x * K, n), parent-major, their weights (m * A_x, K)
        (each row sums to 1: ``Pr(o_k | b) = Σ_i b(i) Pr(o_k | i)``) and their contexts. K is
        the product of the planned modalities' outcome counts; in a row where a modality is
        not expected (not the reply to a question) its only outcome is "nothing".
        """
        m, a_x, n = len(probs), len(self.expanded), self.n
        rows = self.child_contexts(batch, 1)  # (m * A_x) rows, one per action
        probability = np.ones((m * a_x, 1, n))
        likelihood = np.ones((m * a_x, 1, n))
        for _, modality, always in self._planned:
            outcomes = modality.discrete_outcomes(rows)
            assert outcomes is not None  # ``exact`` holds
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
