"""A single decision made fast (issue 14) must decide as before: the same draws in the same order
and the same Q values, but for rounding.

Sparse sampling's Q values are compared with a plain level-by-level implementation written here
(every draw made by the modalities themselves, in the planner's order; products, sums, maxima and
means with plain numpy), within a relative 1e-12 (``Q_RTOL``: the planner multiplies the factors the
actions share into the prior first, so its products round differently; a likelihood lost or a draw
changed moves a Q value by far more), on random beliefs and contexts, one root and many rows at once (as the
lockstep simulator calls it), at 6 and 30 items, and with the last level's blocks made small so
that a level is cut both ways (by parents and by actions). The shortcuts are checked against the
general paths they stand for: a last level's tops against the full level's rows, its distinct rows
against its blocks, one root's item draws against the many-row draws, numpy's own row reductions
against the columns', one uniform call for a word and its arrival against two, the answers' table
against their rows, a level's contexts kept in runs against their rows, and one copy of a block's rows
turned across reduced against the rows; and a table that is not one is a plugin's fault.
"""

from __future__ import annotations

import numpy as np
import pytest

import dialog.pomdp as pomdp_module
from dialog.belief import Belief
from dialog.context import BatchContext, Question, StepContext
from dialog.domain import load_domain, parse_domain
from dialog.model import compile_model
from dialog.pomdp import Pomdp, compile_pomdp
from dialog.rowwise import row_max, row_max_sum, row_min, row_sum
from dialog.sampling import sample_items
from dialog.sensors import Sensors
from dialog.solver import solver_policy

WIDTH = 10
# the Q values' rounding: the planner's products are the plain tree's in another order (eq. 4.3)
Q_RTOL = 1e-12


def plain_level(pomdp: Pomdp, probs: np.ndarray, batch: BatchContext, rng: np.random.Generator):
    """The sampled level after every expanded action, normalised, and its contexts: i ~ b per parent
    and sample, then each planned modality's rows in the planned order (shared by the actions when
    the modality reads no context, only in the replies when it answers in turns)."""
    m, n, a_x = len(probs), pomdp.n, len(pomdp.expanded)
    cumulative = np.cumsum(probs, axis=1)
    u = rng.random((m, WIDTH)) * cumulative[:, -1:]
    items = np.minimum((cumulative[:, None, :] < u[:, :, None]).sum(axis=2), n - 1).reshape(-1)
    contexts = pomdp.child_contexts(batch, WIDTH)
    replies = (contexts.kind >= 0) & (contexts.since == 0.0)
    draw = (np.arange(m)[:, None, None] * WIDTH + np.zeros((1, a_x, 1), int) + np.arange(WIDTH)).reshape(-1)
    product = np.ones((m, a_x, WIDTH, n))
    for _, modality, always in pomdp.planned:
        if not always:
            rows = modality.sample_likelihoods(items[draw][replies], contexts.take(replies), rng)
            product.reshape(-1, n)[replies] *= rows
        elif modality.depends_on_context:
            product *= modality.sample_likelihoods(items[draw], contexts, rng).reshape(m, a_x, WIDTH, n)
        else:
            quiet = BatchContext.repeat(StepContext(), m * WIDTH, pomdp.kinds)
            product *= modality.sample_likelihoods(items, quiet, rng).reshape(m, 1, WIDTH, n)
    product *= probs[:, None, None, :]
    rows = product.reshape(-1, n)
    total = rows.sum(axis=1)
    parents = np.repeat(probs, a_x * WIDTH, axis=0)
    posterior = np.where((total > 0)[:, None], rows / np.where(total > 0, total, 1.0)[:, None], parents)
    return posterior, contexts


def plain_q(pomdp: Pomdp, probs: np.ndarray, batch: BatchContext, depth: int, rng: np.random.Generator):
    """Q_depth(b, a) = R(b, a) + γ mean_k V_{depth-1}(b'_k) for wait and the questions, R for the picks,
    V_1 = max_a R(b, a); -inf for a wait that does not pay."""
    m, n = probs.shape
    gain, wrong = pomdp.reward_correct - pomdp.reward_wrong, pomdp.reward_wrong
    q = np.tile(pomdp.constant_rewards, (m, 1))
    q[:, 1 : 1 + n] = probs * gain + wrong
    if depth > 1:
        posterior, contexts = plain_level(pomdp, probs, batch, rng)
        if depth == 2:
            rest = pomdp.constant_rewards[pomdp.expanded].max()
            values = np.maximum(posterior.max(axis=1) * gain + wrong, rest)
        else:
            values = plain_q(pomdp, posterior, contexts, depth - 1, rng).max(axis=1)
        q[:, pomdp.expanded] += pomdp.discount * values.reshape(m, len(pomdp.expanded), WIDTH).mean(axis=2)
    if not pomdp.waiting_pays:
        q[:, 0] = -np.inf
    return q


@pytest.fixture(scope="module")
def fetch():
    return compile_model(load_domain("fetch"), layout="ambiguous")


def row_of_items(n: int) -> str:
    """A domain of n items in a row, each a kind and a colour, with PVD's answers and gaze."""
    kinds, colours = ["cup", "bowl", "spoon", "glass", "box"], ["red", "blue", "green", "white"]
    lines = ["name: row", "items:"]
    for i in range(n):
        kind, colour = kinds[i % 5], colours[(i // 5) % 4]
        lines.append(f"  - {{id: item_{i}, words: [{kind}, {colour}], attributes: {{colour: {colour}, type: {kind}}}}}")
    lines += ["layouts:", "  table:", "    items:"]
    lines += [f"      item_{i}: [{i * 0.08 - 1.2:.2f}, 0.6, 0.0]" for i in range(n)]
    lines += ["    person: {head: [0, 3, 0.9], hand: [0.2, 2.5, 0.5]}", "    robot: {face: [0, 0, 0.9]}"]
    lines += ["modalities:", "  language: {model: unigram}", "  response: {model: pvd}"]
    lines += ["  gesture: {sigma: 0.06, p_g: 0.3}", "  gaze: {sigma: 0.02, p_g: 0.8}"]
    return "\n".join([*lines, "feedback:", "  highlight: {}", "  point: {}"])


@pytest.fixture(scope="module")
def thirty():
    return compile_model(parse_domain(row_of_items(30)))


def contexts(kinds: tuple[str, ...], n: int) -> list[StepContext]:
    """No question; a question just asked (its reply is the next step); one asked a while ago."""
    return [StepContext(), StepContext(Question(kinds[0], n - 1), 0.0), StepContext(Question(kinds[-1], 1), 2.5)]


def random_rows(kinds: tuple[str, ...], n: int, m: int, rng: np.random.Generator):
    """m random beliefs (some items at zero) in random contexts: a lockstep block's decisions."""
    probs = rng.dirichlet(np.full(n, 0.4), size=m)
    probs[rng.random((m, n)) < 0.15] = 0.0
    probs[:, 0] += 1e-3  # no row all zero
    probs /= probs.sum(axis=1, keepdims=True)
    kind = rng.integers(-1, len(kinds), m)
    batch = BatchContext(kinds, kind, rng.integers(0, n, m), rng.choice([0.0, 0.4, 3.0, np.inf], m))
    return probs, batch


@pytest.mark.parametrize("block_cells", [1 << 16, 1000, 300])
@pytest.mark.parametrize("which", ["fetch", "fetch, answers in turns", "thirty"])
def test_sparse_sampling_s_q_values_are_the_plain_trees(fetch, thirty, which, block_cells, monkeypatch):
    """Depth 2 (the last level as tops, in blocks) and depth 3 (a full level, then tops), for one
    root in each kind of context and for many rows at once."""
    monkeypatch.setattr(pomdp_module, "LEVEL_BLOCK_CELLS", block_cells)
    model = thirty if which == "thirty" else fetch
    sensors = None
    if "turns" in which:  # the answer a masked factor, only in the replies; the rest streamed
        sensors = Sensors.with_modes(model, {"language": "streamed", "response": "turns", "gesture": "streamed"})
    pomdp = compile_pomdp(model, sensors)
    assert not pomdp.exact
    n, kinds = model.world.n, pomdp.kinds
    rng = np.random.default_rng(11)
    for depth in (2, 3) if which != "thirty" else (2,):
        policy = solver_policy(pomdp, "sparse-sampling", {"depth": depth, "width": WIDTH}, 0)
        cases = [(rng.dirichlet(np.full(n, 0.5))[None, :], pomdp.root_batch(ctx)) for ctx in contexts(kinds, n)]
        cases.append(random_rows(kinds, n, 9 if depth == 2 else 3, rng))
        for seed, (probs, batch) in enumerate(cases):
            policy.reseed(np.random.default_rng(seed))
            q = policy.q_values(probs, batch, depth)
            np.testing.assert_allclose(q, plain_q(pomdp, probs, batch, depth, np.random.default_rng(seed)), rtol=Q_RTOL)


@pytest.mark.parametrize("block_cells", [1 << 16, 700])
def test_a_last_level_s_tops_are_the_full_level_s(thirty, block_cells, monkeypatch):
    """``sampled_tops`` (the rows' maxima and totals, block by block) against ``sampled_level``'s
    rows reduced afterwards, on random beliefs, from the same draws."""
    monkeypatch.setattr(pomdp_module, "LEVEL_BLOCK_CELLS", block_cells)
    pomdp = compile_pomdp(thirty)
    rng = np.random.default_rng(3)
    for m in (1, 4):
        probs, batch = random_rows(pomdp.kinds, thirty.world.n, m, rng)
        tops = pomdp.sampled_tops(probs, batch, WIDTH, np.random.default_rng(m))
        level = pomdp.sampled_level(probs, batch, WIDTH, np.random.default_rng(m))
        np.testing.assert_array_equal(tops.total, level.total)
        np.testing.assert_array_equal(tops.maxima, level.unnormalised.max(axis=1))
        np.testing.assert_array_equal(tops.top(), level.posteriors().max(axis=1))


def test_one_root_draws_its_items_as_a_batch_s_first_row_does():
    """One belief row takes a binary search of its cumulative row, more take a count per row; the
    first row of a batch draws from the same uniform numbers, so it must draw the same items."""
    rng = np.random.default_rng(5)
    for n in (1, 2, 6, 40):
        for _ in range(50):
            probs = rng.dirichlet(np.full(n, 0.3))
            probs[rng.random(n) < 0.3] = 0.0
            probs[-1] += 0.01  # a zero weight at either end, or in between, is never drawn but the last
            one = sample_items(probs[None, :], 25, np.random.default_rng(7))
            two = sample_items(np.stack([probs, probs[::-1]]), 25, np.random.default_rng(7))
            np.testing.assert_array_equal(one, two[:25])
            assert probs[one].min() > 0


class Uniforms:
    """A generator whose uniform numbers are given: ties with the cumulative weights, on purpose."""

    def __init__(self, values: list[float]):
        self.values = np.array(values)

    def random(self, shape):
        return np.resize(self.values, shape)


def test_a_draw_at_a_cumulative_weight_counts_the_weights_below_it():
    """u × total equal to a cumulative weight draws the first item of weight reaching it (the
    number of weights strictly below), never an item of weight zero, on either path."""
    probs = np.array([0.25, 0.0, 0.25, 0.5])  # cumulative 0.25, 0.25, 0.5, 1.0
    u = [0.0, 0.25, 0.5, 0.75, 1.0]
    one = sample_items(probs[None, :], 5, Uniforms(u))  # type: ignore[arg-type]
    two = sample_items(np.stack([probs, probs]), 5, Uniforms(u + u))  # type: ignore[arg-type]
    np.testing.assert_array_equal(one, [0, 0, 2, 3, 3])  # by hand: weights below 0, 0.25, 0.5, 0.75, 1: 0, 0, 2, 3, 3
    np.testing.assert_array_equal(two, [0, 0, 2, 3, 3] * 2)


@pytest.mark.parametrize("n", [1, 2, 5, 7, 8, 12, 33])
def test_row_reductions_are_numpy_s_on_few_rows_and_on_many(n):
    rng = np.random.default_rng(n)
    for rows in (1, 3, 40, 400):
        x = rng.random((rows, n)) * rng.random((rows, 1)) ** 6
        np.testing.assert_array_equal(row_max(x), np.maximum.reduce(x, axis=-1))
        np.testing.assert_array_equal(row_min(x), np.minimum.reduce(x, axis=-1))
        np.testing.assert_array_equal(row_sum(x), np.add.reduce(x, axis=-1))
        np.testing.assert_array_equal(row_sum(x > 0.3), (x > 0.3).sum(axis=-1))
        cube = x.reshape(rows, 1, n)
        np.testing.assert_array_equal(row_sum(cube), np.add.reduce(cube, axis=-1))
        for got, expected in zip(
            row_max_sum(x), (np.maximum.reduce(x, axis=-1), np.add.reduce(x, axis=-1)), strict=True
        ):
            np.testing.assert_array_equal(got, expected)  # across (n, rows) below 8 items, else as above


@pytest.mark.parametrize("model_name", ["fetch", "pvd"])
@pytest.mark.parametrize("tabulated", [True, False])
def test_a_sampled_word_s_rows_are_its_draw_then_its_arrival(model_name, tabulated):
    """Unigram (FETCH) and pragmatic (PVD) one-word samples: one call for 2k uniform numbers stands
    for k for the words and then k for whether each step had an utterance at all."""
    model = compile_model(load_domain(model_name))
    language = model.modalities["language"]
    if not tabulated:
        language._table = None  # the rows built per call, as for a large vocabulary
    items = np.random.default_rng(0).integers(0, model.world.n, 300)
    batch = BatchContext.repeat(StepContext(), len(items), model.feedback_kinds)
    rows = language.sample_likelihoods(items, batch, np.random.default_rng(1))
    rng = np.random.default_rng(1)
    words = language._sampler.draw(items, rng.random(len(items)))
    spoke = rng.random(len(items)) < language.p_l
    if model_name == "pvd":
        expected = language._class_rows(language.classes.word_class[words])
    else:
        expected = language._word_rows(words)
    expected[~spoke] = 1.0 - language.p_l
    np.testing.assert_array_equal(rows, expected)
    assert 0 < spoke.sum() < len(items)


def test_a_ray_s_rows_where_it_observes_are_its_full_rows_there_with_the_same_draws(thirty):
    """``sample_likelihood_rows`` leaves out the rows a ray is ignored in (just after a question);
    ``sample_likelihoods`` has ones there; both draw the same numbers in the same order."""
    gaze = thirty.modalities["gaze"]
    kinds = tuple(thirty.feedback)
    rng = np.random.default_rng(4)
    batch = BatchContext(
        kinds, rng.integers(-1, len(kinds), 400), rng.integers(0, 30, 400), rng.choice([0.0, 3.0], 400)
    )
    items = rng.integers(0, 30, 400)
    full = gaze.sample_likelihoods(items, batch, np.random.default_rng(9))
    rows, seen = gaze.sample_likelihood_rows(items, batch, np.random.default_rng(9))
    assert seen is not None and 0 < seen.sum() < 400
    np.testing.assert_array_equal(rows, full[seen])
    assert np.all(full[~seen] == 1.0)


@pytest.mark.parametrize("mask", ["every row", np.ones(3, bool), np.zeros(10_000, int)])
def test_a_mask_that_is_not_one_boolean_per_row_disables_its_modality(mask):
    model = compile_model(parse_domain(row_of_items(30)))  # its own: the test breaks its gaze
    gaze = model.modalities["gaze"]
    gaze.sample_likelihood_rows = lambda items, batch, rng: (np.ones((len(items), 30)), mask)  # type: ignore[method-assign]
    policy = solver_policy(compile_pomdp(model), "sparse-sampling", {"depth": 2, "width": WIDTH}, 0)
    decision = policy.decide(Belief.uniform(model.item_ids), StepContext())
    assert decision.action is not None
    assert "mask" in model.faults.disabled["gaze"].problem


@pytest.mark.parametrize("m", [1, 3])
def test_a_level_s_distinct_rows_are_its_blocks_rows(thirty, m, monkeypatch):
    """``_distinct_tops`` (each (sample, table row) pair made once, the gaze's rows on their own)
    against ``_blocked_tops`` on the same factors, bit for bit, and its Q values against the plain
    tree's; the answers' table gives far fewer distinct rows than rows."""
    monkeypatch.setattr(pomdp_module, "LEVEL_BLOCK_CELLS", 2000)
    monkeypatch.setattr(pomdp_module, "DISTINCT_MIN_ITEMS", 1)
    pomdp = compile_pomdp(thirty)
    rng = np.random.default_rng(8)
    for seed in range(4):
        probs, batch = random_rows(pomdp.kinds, thirty.world.n, m, rng)
        factors, shape, _ = pomdp._sampled_factors(probs, batch, WIDTH, np.random.default_rng(seed))
        shared, rest = pomdp_module._shared_product(factors, probs[:, None, None, :])
        (table,) = [factor for factor in rest if factor.places is not None]
        assert any(factor.mask is not None for factor in rest)  # the gaze, where it observes
        distinct = pomdp_module._distinct_tops(shared, rest, shape)
        assert distinct is not None
        blocked = pomdp_module._blocked_tops(shared, rest, shape)
        np.testing.assert_array_equal(distinct[0], blocked[0])
        np.testing.assert_array_equal(distinct[1], blocked[1])
        sample = np.broadcast_to(np.arange(m * WIDTH).reshape(m, 1, WIDTH), shape[:3]).reshape(-1)
        pairs = np.unique(sample * len(table.rows) + table.places)
        assert len(pairs) < 0.8 * len(table.places)
        policy = solver_policy(pomdp, "sparse-sampling", {"depth": 2, "width": WIDTH}, 0)
        policy.reseed(np.random.default_rng(seed))
        q = policy.q_values(probs, batch, 2)
        np.testing.assert_allclose(q, plain_q(pomdp, probs, batch, 2, np.random.default_rng(seed)), rtol=Q_RTOL)


def test_the_answers_table_gives_the_answers_rows_with_the_same_draws(thirty, monkeypatch):
    """``sample_likelihood_table``'s rows are ``sample_likelihoods``', from the same uniform numbers;
    with no table (too many cells) it draws nothing and says so."""
    import plugins.response as response

    answers = thirty.modalities["response"]
    rng = np.random.default_rng(2)
    probs, batch = random_rows(tuple(thirty.feedback), 30, 500, rng)
    items = rng.integers(0, 30, 500)
    one, two = np.random.default_rng(6), np.random.default_rng(6)
    table, index = answers.sample_likelihood_table(items, batch, one)
    np.testing.assert_array_equal(table[index], answers.sample_likelihoods(items, batch, two))
    assert one.random() == two.random()
    assert len(table) < 3 * (len(batch.kinds) * 30 + 1)  # the same rows once (no answer, to every question)
    monkeypatch.setattr(response, "OUTCOME_TABLE_CELLS", 0)
    three = np.random.default_rng(6)
    assert answers.sample_likelihood_table(items, batch, three) is None
    assert three.random() == np.random.default_rng(6).random()


def test_contexts_in_runs_are_their_groups_rows_repeated_and_answers_read_them_alike(thirty):
    """``BatchContext.runs``: each group's context for ``repeats`` rows, its arrays made when read;
    the answers' table from the groups is the table from the rows, from the same uniform numbers."""
    answers = thirty.modalities["response"]
    rng = np.random.default_rng(4)
    _, groups = random_rows(tuple(thirty.feedback), 30, 60, rng)
    runs = BatchContext.runs(groups, 7)
    assert len(runs) == 420 and runs.repeats == 7 and runs.groups is groups
    rows = BatchContext(groups.kinds, groups.kind.repeat(7), groups.item.repeat(7), groups.since.repeat(7))
    items = rng.integers(0, 30, 420)
    one, two = np.random.default_rng(8), np.random.default_rng(8)
    for got, expected in zip(
        answers.sample_likelihood_table(items, runs, one),
        answers.sample_likelihood_table(items, rows, two),
        strict=True,
    ):
        np.testing.assert_array_equal(got, expected)
    assert one.random() == two.random()
    for name in ("kind", "item", "since"):
        np.testing.assert_array_equal(getattr(runs, name), getattr(rows, name))
    taken = runs.take(np.arange(420) % 3 == 0)
    assert taken.groups is None and taken.row(1) == rows.row(3)


def _answers_table(table, index):
    return lambda items, batch, rng: (table(len(items)), index(len(items)))


@pytest.mark.parametrize(
    ("table", "expected"),
    [
        (lambda items, batch, rng: "rows", "(table, index)"),
        (_answers_table(lambda k: np.ones((3, 30)), lambda k: np.zeros(k)), "integers"),
        (_answers_table(lambda k: np.ones((3, 30)), lambda k: np.zeros(k - 1, int)), "integers"),
        (_answers_table(lambda k: np.ones((3, 30)), lambda k: np.full(k, 3)), "outside"),
        (_answers_table(lambda k: np.ones((3, 30)), lambda k: np.full(k, -1)), "outside"),
        (_answers_table(lambda k: -np.ones((3, 30)), lambda k: np.zeros(k, int)), "negative"),
        (_answers_table(lambda k: np.ones((3, 29)), lambda k: np.zeros(k, int)), "shape"),
        (_answers_table(lambda k: np.full((3, 30), np.inf), lambda k: np.zeros(k, int)), "infinite"),
    ],
)
def test_a_table_that_is_not_rows_and_places_in_them_disables_its_modality(table, expected, monkeypatch):
    monkeypatch.setattr(pomdp_module, "LEVEL_BLOCK_CELLS", 2000)  # a level of more than a block: a table
    model = compile_model(parse_domain(row_of_items(30)))  # its own: the test breaks its answers
    model.modalities["response"].sample_likelihood_table = table  # type: ignore[method-assign]
    policy = solver_policy(compile_pomdp(model), "sparse-sampling", {"depth": 2, "width": WIDTH}, 0)
    decision = policy.decide(Belief.uniform(model.item_ids), StepContext())
    assert decision.action is not None
    assert expected in model.faults.disabled["response"].problem
