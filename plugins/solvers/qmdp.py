"""QMDP: act as if i_d becomes known after one step (Littman, Cassandra & Kaelbling).

With i_d known the best the robot can do is pick it at once, so the underlying MDP's
``V(i) = R_correct``, and ``Q(b, a) = Σ_i b(i) Q(i, a)`` with ``Q(i, pick j) = R(i, pick j)``
and ``Q(i, a) = R(a) + γ R_correct`` for wait and the questions. QMDP never values
information, so it never asks while a question costs more than waiting: it waits
until the top belief is high enough to pick.
"""

from __future__ import annotations

import numpy as np

from dialog.belief import Belief
from dialog.context import StepContext
from dialog.pomdp import Pomdp
from dialog.solver import Decision, Policy, Solver, best_index, values_dict


class QmdpPolicy(Policy):
    def __init__(self, pomdp: Pomdp):
        self.pomdp = pomdp
        q = pomdp.reward_matrix.copy()  # Q[a, i]
        q[pomdp.nonterminal] += pomdp.discount * pomdp.reward_correct
        self.q_matrix = q

    def decide(self, belief: Belief, ctx: StepContext) -> Decision:
        q = self.q_matrix @ belief.probs
        return Decision(self.pomdp.actions[best_index(q, belief.probs, self.pomdp.actions)], values_dict(self.pomdp, q))


class Qmdp(Solver):
    name = "qmdp"
    description = "QMDP: Q-values of the fully observable MDP, weighted by the belief."

    def solve(self, pomdp: Pomdp, config, rng: np.random.Generator) -> Policy:
        return QmdpPolicy(pomdp)
