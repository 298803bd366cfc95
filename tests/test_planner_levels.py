"""The planner's levels: what makes a decision fast must not change what it decides.

The root's next level is listed once and reused, a depth-1 value reads each row's largest
posterior without normalising the rows, and a sampled modality's rows are checked for sign as
they come and for infinities in the level's totals. Each is checked here against the plain
computation it replaces, bit for bit where the arithmetic is the same.
"""

from __future__ import annotations

import numpy as np
import pytest

from dialog.belief import Belief
from dialog.context import BatchContext, Question, StepContext
from dialog.domain import load_domain
from dialog.modality import CompiledModality
from dialog.model import compile_model
from dialog.pomdp import Children, compile_pomdp
from dialog.sensors import Sensors
from dialog.solver import solver_policy


@pytest.fixture(scope="module")
def pvd():
    return compile_model(load_domain("pvd"))


def beliefs(n: int, count: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).dirichlet(np.full(n, 0.5), size=count)


@pytest.mark.parametrize("ctx", [StepContext(), StepContext(Question("highlight", 2), 0.0)])
def test_the_root_s_listed_level_is_the_general_level_bit_for_bit(pvd, ctx):
    """A root (one belief) takes the cached outcomes and the one-row arithmetic; two copies of it
    in one batch take the general path. The posteriors and the weights must agree exactly."""
    pomdp = compile_pomdp(pvd, Sensors.chat(pvd))
    probs = beliefs(pvd.world.n, 1)
    root = pomdp.root_batch(ctx)
    for _ in range(2):  # the second time from the cache
        posterior, weights, _ = pomdp.enumerate_children(probs, root)
        general, general_weights, _ = pomdp.enumerate_children(np.repeat(probs, 2, axis=0), root.take(np.array([0, 0])))
        half = len(general) // 2
        np.testing.assert_array_equal(posterior, general[:half])
        np.testing.assert_array_equal(weights, general_weights[: len(weights)])


def test_a_rows_top_is_its_normalised_maximum_and_an_impossible_row_keeps_its_parent():
    parents = np.array([[0.5, 0.3, 0.2], [0.1, 0.1, 0.8]])
    u = np.array([[0.1, 0.7, 0.3], [0.0, 0.0, 0.0], [1e-300, 3e-300, 2e-300], [0.2, 0.2, 0.6]])
    level = Children(u.copy(), u.sum(axis=1), parents, 2, BatchContext.repeat(StepContext(), 4, ()))
    top = level.top()
    normalised = Children(u.copy(), u.sum(axis=1), parents, 2, level.contexts).posteriors()
    np.testing.assert_array_equal(top, normalised.max(axis=1))
    assert top[1] == 0.5  # the impossible row (parent 0) is its parent's belief: its top is 0.5
    np.testing.assert_array_equal(normalised[1], parents[0])
    assert top[0] == pytest.approx(7 / 11) and top[3] == pytest.approx(0.6)  # by hand: 0.7 / 1.1, 0.6 / 1


@pytest.mark.parametrize("chat", [False, True])
def test_the_planner_s_q_is_the_expectation_over_its_published_children(pvd, chat):
    """Q(b, a) = R(b, a) + γ E[V_1(b')] written out from ``sample_children`` / ``enumerate_children``
    and the reward model, against the policy's ``q_values`` on the same seed."""
    sensors = Sensors.chat(pvd) if chat else None
    pomdp = compile_pomdp(pvd, sensors)
    policy = solver_policy(pomdp, "sparse-sampling", {"depth": 2, "width": 10}, 0)
    correct, wrong = pomdp.reward_correct, pomdp.reward_wrong
    rest = pomdp.constant_rewards[pomdp.expanded]
    for probs in beliefs(pvd.world.n, 4, seed=3):
        row = probs[None, :]
        batch = pomdp.root_batch(StepContext())
        policy.rng = np.random.default_rng(9)
        q = policy.q_values(row, batch, 2)[0]
        a_x = len(pomdp.expanded)
        if chat:
            posterior, weights, _ = pomdp.enumerate_children(row, batch)
            v1 = np.maximum(posterior.max(axis=1) * (correct - wrong) + wrong, rest.max()).reshape(weights.shape)
            expected = (v1 * weights).sum(axis=1)
        else:
            posterior, _ = pomdp.sample_children(row, batch, 10, np.random.default_rng(9))
            v1 = np.maximum(posterior.max(axis=1) * (correct - wrong) + wrong, rest.max())
            expected = v1.reshape(a_x, 10).mean(axis=1)
        reference = pomdp.rewards(row)[0]
        reference[pomdp.expanded] += pomdp.discount * expected
        if not pomdp.waiting_pays:
            reference[0] = -np.inf
        np.testing.assert_array_equal(q, reference)


class Glaring(CompiledModality):
    """Streams a flat likelihood, but samples +inf for the first item (an overflow in exp)."""

    depends_on_context = False

    def __init__(self, n: int):
        self.n = n

    def log_likelihood(self, observations, ctx):
        return np.zeros(self.n)

    def sample_likelihoods(self, items, batch, rng):
        rows = np.ones((len(items), self.n))
        rows[:, 0] = np.inf
        return rows


def test_an_infinite_sample_is_found_in_the_level_s_totals_and_the_modality_taken_out(pvd):
    """Signs are checked per modality as its rows come, infinities once in the level's totals:
    an infinite row still disables its modality by name, and the level is made without it."""
    model = compile_model(load_domain("pvd"))
    model.modalities["glare"] = Glaring(model.world.n)
    pomdp = compile_pomdp(model)
    probs = beliefs(model.world.n, 1, seed=5)
    batch = pomdp.root_batch(StepContext())
    posterior, _ = pomdp.sample_children(probs, batch, 10, np.random.default_rng(1))
    assert model.faults.drain() == [("glare", "sampled likelihoods were NaN, infinite or negative; modality disabled")]
    assert np.isfinite(posterior).all()
    without = compile_pomdp(compile_model(load_domain("pvd")))  # the same draws, with no such modality
    expected, _ = without.sample_children(probs, without.root_batch(StepContext()), 10, np.random.default_rng(1))
    np.testing.assert_array_equal(posterior, expected)
    decision = solver_policy(pomdp, "sparse-sampling", {}, 0).decide(
        Belief.from_probs(model.item_ids, probs[0]), StepContext()
    )
    assert decision.action in pomdp.actions  # and the planner goes on without it


def test_a_negative_sample_is_caught_as_it_comes(pvd):
    model = compile_model(load_domain("pvd"))
    glaring = Glaring(model.world.n)
    glaring.sample_likelihoods = lambda items, batch, rng: -np.ones((len(items), model.world.n))  # type: ignore[method-assign]
    model.modalities["glare"] = glaring
    pomdp = compile_pomdp(model)
    pomdp.sample_children(beliefs(model.world.n, 1), pomdp.root_batch(StepContext()), 10, np.random.default_rng(1))
    assert model.faults.drain() == [("glare", "sampled likelihoods were NaN, infinite or negative; modality disabled")]
