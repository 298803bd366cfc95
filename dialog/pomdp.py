"""The MSF-POMDP compiled from a DialogModel (docs/model.md §2; thesis 2.4, 4.3.1, 7.3.1).

State ``(i_d, q)``: the belief covers i_d, q is known (mixed observability). Actions
are ``wait``, ``pick(i)`` (terminal) and ``KIND(i)`` for every enabled feedback kind,
in that order. A question sets ``q := (KIND, i)`` deterministically; i_d never moves
within a trial. Observations are the product of the modalities' (eq. 4.3, 7.1).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from dialog.actions import PICK, WAIT, Action
from dialog.context import BatchContext, StepContext
from dialog.model import DialogModel
from dialog.sampling import sample_items


@dataclass(eq=False)
class Pomdp:
    model: DialogModel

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
        """Per non-terminal action: its kind index (-1 for wait), item, and whether it asks."""
        kinds, items = [], []
        for index in self.nonterminal:
            action = self.actions[index]
            kinds.append(-1 if action.kind == WAIT else self.kinds.index(action.kind))
            items.append(action.item or 0)
        kind = np.array(kinds)
        return kind, np.array(items), kind >= 0

    def child_contexts(self, parent: BatchContext, width: int) -> BatchContext:
        """Contexts after each non-terminal action, ``width`` rows each, for every parent row.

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

    def sample_likelihoods(self, items: np.ndarray, batch: BatchContext, rng: np.random.Generator) -> np.ndarray:
        """The joint observation likelihood rows (m, n) for sampled observations (eq. 4.3, 7.1)."""
        total = np.ones((len(items), self.n))
        for modality in self.model.modalities.values():
            total *= modality.sample_likelihoods(items, batch, rng)
        return total

    def sample_children(
        self, probs: np.ndarray, batch: BatchContext, width: int, rng: np.random.Generator
    ) -> tuple[np.ndarray, BatchContext]:
        """Sampled posteriors after every non-terminal action: ``width`` per action and belief row.

        For each belief row, ``width`` desired items ``i ~ b`` are drawn and shared by all
        its actions (common random numbers), as are the samples of every modality that
        does not depend on the question; the others are sampled per action. Returns the
        normalised posteriors (m * A_nt * width, n), parent-major, and their contexts.
        """
        m, a_nt, n = len(probs), len(self.nonterminal), self.n
        items = sample_items(probs, width, rng)  # (m * width,)
        children = self.child_contexts(batch, width)
        per_action_items = np.broadcast_to(items.reshape(m, 1, width), (m, a_nt, width)).reshape(-1)
        shared_ctx = self._shared_contexts.get(m * width)
        if shared_ctx is None:
            shared_ctx = self._shared_contexts[m * width] = BatchContext.repeat(StepContext(), m * width, self.kinds)
        likelihood = np.ones((m, a_nt, width, n))
        for modality in self.model.modalities.values():
            if modality.depends_on_context:
                likelihood *= modality.sample_likelihoods(per_action_items, children, rng).reshape(m, a_nt, width, n)
            else:
                likelihood *= modality.sample_likelihoods(items, shared_ctx, rng).reshape(m, 1, width, n)
        posterior = (probs[:, None, None, :] * likelihood).reshape(-1, n)
        total = posterior.sum(axis=1, keepdims=True)
        impossible = total[:, 0] <= 0
        if impossible.any():  # an observation impossible under the belief (underflow) leaves it as it was
            posterior[impossible] = probs[np.flatnonzero(impossible) // (a_nt * width)]
            total[impossible] = 1.0
        posterior /= total
        return posterior, children


def compile_pomdp(model: DialogModel) -> Pomdp:
    return Pomdp(model)
