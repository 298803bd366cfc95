"""Sparse sampling (Kearns, Mansour & Ng) on the exact belief MDP (thesis 4.3.3).

``V_d(b) = max_a Q_d(b, a)``, ``Q_d(b, pick i) = R(b, pick i)`` (terminal),
``Q_d(b, a) = R(b, a) + γ · (1/n) Σ_k V_{d-1}(b'_k)`` for wait and the questions, where
each of the ``n`` (width) samples draws ``i ~ b`` and an observation ``o ~ O(· | i, q')``
and ``b'_k ∝ O(o | ·, q') b`` exactly; ``V_1(b) = max_a R(b, a)``. FETCH used d = 2,
n = 10. Every level of the tree is expanded as one array operation: all beliefs of a
level, all their non-terminal actions and all their samples at once. The actions of a
node share their samples of i and of the question-independent modalities (common
random numbers), which makes their comparison less noisy at no cost.

When every modality the session's planning model expects lists its outcomes (a chat,
where only the answer to a question is expected, or speech from a microphone), the sum
over samples is replaced by the exact expectation ``Σ_k Pr(o_k | b) V_{d-1}(b'_k)`` over
every outcome (``Pomdp.exact``): the same tree, with no sampling noise, so the robot
does not flip between asking and picking with the seed (docs/decisions.md). Waiting is
left out of the tree when it brings nothing (``Pomdp.waiting_pays``).

A tree's arrays grow as ``(A·n)^(d-1)`` rows of the n items' beliefs (A the actions it
expands, n its branching: the width, or the outcomes it lists). A configuration whose tree
would need more than ``memory_mb`` for one decision is refused, with the estimate, when the
domain is validated and when the policy is made (docs/domains.md, "Limits").
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from dialog.belief import Belief
from dialog.context import BatchContext, StepContext
from dialog.errors import UserError
from dialog.pomdp import Children, Pomdp, Tops
from dialog.rowwise import row_max
from dialog.sampling import sample_items as sample_items  # re-exported: it was defined here
from dialog.solver import Decision, Policy, Solver, best_index, values_dict


class SparseSamplingConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    depth: int = Field(2, ge=1, le=6, description="Tree depth d in actions (FETCH: 2).")
    width: int = Field(10, ge=1, le=100_000, description="Observations sampled per action node, n (FETCH: 10).")
    memory_mb: int = Field(
        1024,
        ge=1,
        le=1_048_576,
        description="The most memory one decision's tree may take (MiB); a larger tree is refused with its estimate.",
    )


BYTES_PER_BELIEF_ROW = 6 * 8  # per item: a level's posteriors, likelihoods and their products (measured: 4.4-5.5)


def tree_bytes(items: int, actions: int, branching: int, depth: int) -> int:
    """The memory one decision's tree takes: every expanded level's belief rows at once."""
    rows = sum((actions * branching) ** level for level in range(1, depth))
    return rows * items * BYTES_PER_BELIEF_ROW


def too_big(items: int, actions: int, branching: int, config: SparseSamplingConfig) -> str | None:
    """Why a tree with these dimensions does not fit the budget, or None."""
    need = tree_bytes(items, actions, branching, config.depth)
    if need <= config.memory_mb * 2**20:
        return None
    return (
        f"a depth-{config.depth} tree over {items:,} items, {actions:,} actions and {branching:,} observations a "
        f"node needs about {_size(need)} per decision, over memory_mb {config.memory_mb:,}: lower depth or width, "
        "enable fewer feedback kinds, or decide with no-feedback"
    )


def _size(count: int) -> str:
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if count >= scale:
            size = count / scale
            return f"{size:.1e} {unit}" if size >= 1e4 else f"{size:,.1f} {unit}"
    return f"{count / 2**10:,.1f} KiB"


class SparseSamplingPolicy(Policy):
    def __init__(self, pomdp: Pomdp, depth: int, width: int, rng: np.random.Generator):
        self.pomdp, self.depth, self.width, self.rng = pomdp, depth, width, rng
        # what every node's value reads: the picks' gain and the other actions' constant rewards
        self._gain, self._wrong = pomdp.reward_correct - pomdp.reward_wrong, pomdp.reward_wrong
        self._rest = pomdp.constant_rewards[pomdp.expanded]
        self._rest_max = self._rest.max() if len(self._rest) else None

    def reseed(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def q_values(self, probs: np.ndarray, batch: BatchContext, depth: int) -> np.ndarray:
        """Q_depth(b, a) for each belief row (m, n): (m, A), -inf for a wait that does not
        pay (``Pomdp.waiting_pays``). Used at the root only."""
        p = self.pomdp
        q = p.rewards(probs)
        if depth > 1 and len(p.expanded):
            q[:, p.expanded_columns] += p.discount * self._expected_child_values(probs, batch, depth)
        if not p.waiting_pays:
            q[:, 0] = -np.inf
        return q

    def values(self, probs: np.ndarray, batch: BatchContext, depth: int) -> np.ndarray:
        """V_depth(b) = max_a Q_depth(b, a) for each belief row, without forming all of Q.

        The picks' rewards are ``b_i (R_correct - R_wrong) + R_wrong``, every other
        action's is a constant, so the best pick is the top belief's.
        """
        if self._tops_only(depth):
            return self._stop_values(row_max(probs))
        best_pick = row_max(probs) * self._gain + self._wrong
        future = self._rest[None, :] + self.pomdp.discount * self._expected_child_values(probs, batch, depth)
        return np.maximum(best_pick, row_max(future))

    def _stop_values(self, top: np.ndarray) -> np.ndarray:
        """V_1 of beliefs whose largest probabilities are ``top``: the best pick, or the best
        constant reward (nothing but picks: no question kind, and waiting does not pay). Made in
        ``top``'s own memory (every caller's is a new array): a last level's rows are many."""
        best_pick = np.multiply(top, self._gain, out=top)
        best_pick += self._wrong
        return best_pick if self._rest_max is None else np.maximum(best_pick, self._rest_max, out=best_pick)

    def _tops_only(self, depth: int) -> bool:
        """Whether V_depth reads each belief's top alone: at depth 1, or with nothing but picks."""
        return depth <= 1 or self._rest_max is None

    def _level_values(self, level: Children | Tops, depth: int) -> np.ndarray:
        """V_depth of a level's posteriors; from each row's top alone (not normalised) where that is
        all it reads (``_tops_only``)."""
        if self._tops_only(depth):
            return self._stop_values(level.top())
        assert isinstance(level, Children)
        return self.values(level.posteriors(), level.contexts, depth)

    def _expected_child_values(self, probs: np.ndarray, batch: BatchContext, depth: int) -> np.ndarray:
        """For each belief row and expanded action, the expected V_{depth-1} of its posteriors:
        (m, A_x), over ``width`` samples, or exactly over every outcome (``Pomdp.exact``). The
        whole level is one batch of m * A_x * width (or * K outcomes) rows."""
        p = self.pomdp
        m, a_x = len(probs), len(p.expanded)
        if p.exact:
            level, weights = p.listed_level(probs, batch)
            values = self._level_values(level, depth - 1).reshape(weights.shape)
            return np.add.reduce(values * weights, axis=1).reshape(m, a_x)
        # a last level is kept as its rows' tops alone (``Pomdp.sampled_tops``: the same numbers)
        sample = p.sampled_tops if self._tops_only(depth - 1) else p.sampled_level
        values = self._level_values(sample(probs, batch, self.width, self.rng), depth - 1)
        # the mean over the samples, as ``mean(axis=2)`` computes it (a sum, then one division)
        return np.add.reduce(values.reshape(m, a_x, self.width), axis=2) / self.width

    def decide(self, belief: Belief, ctx: StepContext) -> Decision:
        q = self.q_values(belief.probs[None, :], self.pomdp.root_batch(ctx), self.depth)[0]
        best = best_index(q, belief.probs, self.pomdp.actions)
        return Decision(self.pomdp.actions[best], values_dict(self.pomdp, q))


class SparseSampling(Solver):
    name = "sparse-sampling"
    Config = SparseSamplingConfig
    description = "Online sparse-sampling tree on the exact belief (Kearns et al.; FETCH d=2, n=10)."

    def solve(self, pomdp: Pomdp, config: SparseSamplingConfig, rng: np.random.Generator) -> Policy:
        branching = pomdp.listed_outcomes if pomdp.exact else config.width
        problem = too_big(pomdp.n, len(pomdp.expanded), branching, config) if len(pomdp.expanded) else None
        if problem:
            raise UserError(f"sparse-sampling: {problem}")
        return SparseSamplingPolicy(pomdp, config.depth, config.width, rng)

    def check_domain(self, domain, config: SparseSamplingConfig):
        """At validation: the domain's own feedback kinds, with waiting, at the configured width."""
        kinds = sum(1 for options in domain.feedback.values() if options.get("enabled", True) is not False)
        items = len(domain.items)
        problem = too_big(items, 1 + kinds * items, config.width, config)
        if problem:
            yield ("width",), problem
