"""Sparse sampling (Kearns, Mansour & Ng) on the exact belief MDP (thesis 4.3.3).

``V_d(b) = max_a Q_d(b, a)``, ``Q_d(b, pick i) = R(b, pick i)`` (terminal),
``Q_d(b, a) = R(b, a) + γ · (1/n) Σ_k V_{d-1}(b'_k)`` for wait and the questions, where
each of the ``n`` (width) samples draws ``i ~ b`` and an observation ``o ~ O(· | i, q')``
and ``b'_k ∝ O(o | ·, q') b`` exactly; ``V_1(b) = max_a R(b, a)``. FETCH used d = 2,
n = 10. Every level of the tree is expanded as one array operation: all beliefs of a
level, all their non-terminal actions and all their samples at once.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from dialog.belief import Belief
from dialog.context import BatchContext, StepContext
from dialog.pomdp import Pomdp
from dialog.solver import Decision, Policy, Solver, values_dict


class SparseSamplingConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    depth: int = Field(2, ge=1, le=6, description="Tree depth d in actions (FETCH: 2).")
    width: int = Field(10, ge=1, le=100_000, description="Observations sampled per action node, n (FETCH: 10).")


def sample_items(probs: np.ndarray, repeats: int, rng: np.random.Generator) -> np.ndarray:
    """For each belief row (m, n), ``repeats`` draws of i ~ b: shape (m * repeats,)."""
    cumulative = np.cumsum(probs, axis=1)
    u = rng.random((len(probs), repeats)) * cumulative[:, -1:]
    draws = (cumulative[:, None, :] < u[:, :, None]).sum(axis=2)
    return np.minimum(draws, probs.shape[1] - 1).reshape(-1)


class SparseSamplingPolicy(Policy):
    def __init__(self, pomdp: Pomdp, depth: int, width: int, rng: np.random.Generator):
        self.pomdp, self.depth, self.width, self.rng = pomdp, depth, width, rng

    def q_values(self, probs: np.ndarray, batch: BatchContext, depth: int) -> np.ndarray:
        """Q_depth(b, a) for each belief row (m, n): (m, A)."""
        p = self.pomdp
        q = p.rewards(probs)
        if depth <= 1:
            return q
        m, n, a_nt, w = len(probs), p.n, len(p.nonterminal), self.width
        parents = np.repeat(probs, a_nt * w, axis=0) if a_nt * w > 1 else probs
        items = sample_items(probs, a_nt * w, self.rng)
        children_ctx = p.child_contexts(batch, w)
        posterior = parents * p.sample_likelihoods(items, children_ctx, self.rng)
        total = posterior.sum(axis=1, keepdims=True)
        # an observation impossible under the belief (underflow) leaves the belief as it was
        posterior = np.where(total > 0, posterior / np.where(total > 0, total, 1.0), parents)
        child_v = self.q_values(posterior, children_ctx, depth - 1).max(axis=1)
        q[:, p.nonterminal] += p.discount * child_v.reshape(m, a_nt, w).mean(axis=2)
        return q

    def decide(self, belief: Belief, ctx: StepContext) -> Decision:
        batch = BatchContext.repeat(ctx, 1, self.pomdp.kinds)
        q = self.q_values(belief.probs[None, :], batch, self.depth)[0]
        best = int(np.argmax(q))
        return Decision(self.pomdp.actions[best], values_dict(self.pomdp, q))


class SparseSampling(Solver):
    name = "sparse-sampling"
    Config = SparseSamplingConfig
    description = "Online sparse-sampling tree on the exact belief (Kearns et al.; FETCH d=2, n=10)."

    def solve(self, pomdp: Pomdp, config: SparseSamplingConfig, rng: np.random.Generator) -> Policy:
        return SparseSamplingPolicy(pomdp, config.depth, config.width, rng)
