"""A policy's discounted return under the POMDP's own generative model (docs/model.md §2, §3).

Each episode draws i_d uniformly and starts from the uniform belief with no question. Every
step the policy decides and acts (``dialog.turns.decide_and_act``); a pick ends the episode;
a question sets q and its observation comes at once (``since_question = 0``), a wait
advances the clock by its duration — the same time model as ``Pomdp.child_contexts``. Then
every modality the planning model expects (``Pomdp.expected``: all of them with every
modality streamed) makes the step's observations with ``sample(i_d, ctx, rng)`` and
``BeliefFilter.step`` updates the belief. The return is ``Σ_t γ^t R(i_d, a_t)``; an episode
still going after ``horizon`` decisions is cut off there. Episode e draws its randomness from
``default_rng([seed, e])``, so two policies see the same desired items and, while they act
alike, the same observations (common random numbers).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dialog.actions import PICK, WAIT
from dialog.filter import BeliefFilter
from dialog.pomdp import Pomdp
from dialog.turns import decide_and_act


@dataclass(frozen=True)
class Returns:
    """Per-episode discounted returns, whether the pick was right, and decisions taken."""

    returns: np.ndarray
    correct: np.ndarray
    steps: np.ndarray

    @property
    def mean(self) -> float:
        return float(self.returns.mean())

    @property
    def stderr(self) -> float:
        """Standard error of the mean return."""
        return float(self.returns.std(ddof=1) / np.sqrt(len(self.returns))) if len(self.returns) > 1 else 0.0

    @property
    def accuracy(self) -> float:
        return float(self.correct.mean())


def simulate_return(pomdp: Pomdp, policy, episodes: int, seed: int = 0, horizon: int = 100) -> Returns:
    """Mean discounted return of ``policy`` over ``episodes`` simulated trials."""
    model = pomdp.model
    index = {action: a for a, action in enumerate(pomdp.actions)}
    wait_s = model.domain.actions.wait.duration_s
    returns, correct, steps = (
        np.zeros(episodes),
        np.zeros(episodes, dtype=bool),
        np.zeros(episodes, dtype=int),
    )
    filt = BeliefFilter(model, sensors=pomdp.sensors)
    for e in range(episodes):
        rng = np.random.default_rng([seed, e])
        desired = int(rng.integers(pomdp.n))
        filt.reset()
        now, discount = 0.0, 1.0
        for t in range(horizon):
            action = decide_and_act(model, filt, policy, None, now).action
            returns[e] += discount * pomdp.reward_matrix[index[action], desired]
            steps[e] = t + 1
            if action.kind == PICK:
                correct[e] = action.item == desired
                break
            if action.kind == WAIT:
                now += wait_s
            ctx = filt.context(now)
            observations = [o for modality in pomdp.expected(ctx) for o in modality.sample(desired, ctx, rng)]
            filt.step(observations, now)
            discount *= pomdp.discount
    return Returns(returns, correct, steps)
