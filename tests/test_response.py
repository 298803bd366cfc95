"""The response modality against hand-derived values: FETCH table 4.1 / eq. 4.6, PVD eq. 7.4-7.8."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest

from dialog.context import BatchContext, Question, StepContext
from dialog.modality import CompileContext
from dialog.observation import speech
from plugins.response import Response, ResponseConfig

DOMAIN = """
name: answers
items:
  - {id: a, words: [red, marker]}
  - {id: b, words: [green, marker]}
  - {id: c, words: [bowl]}
modalities:
  response: {}
"""

# a non-exact reading (a look): row j is Pr(k | question about j)
LOOK = [[0.7, 0.3, 0.0], [0.2, 0.6, 0.2], [0.0, 0.25, 0.75]]
NO_QUESTION = StepContext()


def ask(kind: str, item: int, since: float = 0.5) -> StepContext:
    return StepContext(Question(kind, item), since)


@pytest.fixture(scope="module")
def world(build):
    return build(DOMAIN).world


@pytest.fixture(scope="module")
def compile_response(world, feedback):
    kinds = {"point": feedback("point", np.eye(3)), "look": feedback("look", LOOK)}

    def compile_(**options):
        return Response().compile(ResponseConfig(**options), CompileContext(world, kinds))

    return compile_


def probs(modality, words, ctx):
    observations = [speech(words)] if words is not None else []
    return np.exp(modality.log_likelihood(observations, ctx))


# --- FETCH: table 4.1, eq. 4.6 ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def fetch(compile_response):
    return compile_response(model="fetch")


def test_fetch_exact_question(fetch):
    ctx = ask("point", 0)
    # i_r = i_d: positive 0.99, negative 0.01; i_r != i_d: 0.01, 0.99; times p_l = 0.95
    assert probs(fetch, ["yes"], ctx) == pytest.approx([0.95 * 0.99, 0.95 * 0.01, 0.95 * 0.01], rel=1e-12)
    assert probs(fetch, ["nope"], ctx) == pytest.approx([0.95 * 0.01, 0.95 * 0.99, 0.95 * 0.99], rel=1e-12)
    # every response word is a factor; other words are not the response's business
    assert probs(fetch, ["yes", "the", "red", "yeah"], ctx) == pytest.approx(
        [0.95 * 0.99**2, 0.95 * 0.01**2, 0.95 * 0.01**2], rel=1e-12
    )
    assert probs(fetch, ["yes", "no"], ctx) == pytest.approx([0.95 * 0.99 * 0.01] * 3, rel=1e-12)
    assert probs(fetch, ["the", "other", "one"], ask("point", 2)) == pytest.approx(
        [0.95 * 0.99, 0.95 * 0.99, 0.95 * 0.01], rel=1e-12
    )


@pytest.mark.parametrize("words", [None, [], ["red", "marker"]])
def test_fetch_no_response_is_one_minus_p_l(fetch, words):
    assert probs(fetch, words, ask("point", 1)) == pytest.approx([0.05] * 3, rel=1e-12)
    assert probs(fetch, words, NO_QUESTION) == pytest.approx([0.05] * 3, rel=1e-12)


def test_fetch_no_question_is_one_half(fetch):
    assert probs(fetch, ["yes"], NO_QUESTION) == pytest.approx([0.95 * 0.5] * 3, rel=1e-12)
    assert probs(fetch, ["no", "nope"], NO_QUESTION) == pytest.approx([0.95 * 0.25] * 3, rel=1e-12)


def test_fetch_non_exact_reading(fetch):
    # asked about b with a look: r = (0.2, 0.6, 0.2); Pr(positive) = r · 0.99 + (1 - r) · 0.01
    p_pos = [0.2 * 0.99 + 0.8 * 0.01, 0.6 * 0.99 + 0.4 * 0.01, 0.2 * 0.99 + 0.8 * 0.01]
    assert p_pos == pytest.approx([0.206, 0.598, 0.206], rel=1e-12)
    ctx = ask("look", 1)
    assert probs(fetch, ["sure"], ctx) == pytest.approx([0.95 * 0.206, 0.95 * 0.598, 0.95 * 0.206], rel=1e-12)
    assert probs(fetch, ["not"], ctx) == pytest.approx([0.95 * 0.794, 0.95 * 0.402, 0.95 * 0.794], rel=1e-12)


def test_fetch_certain_answers_stay_finite(compile_response):
    """p_right = 1, p_wrong = 0: a "no" rules the asked item out, and nothing becomes NaN."""
    certain = compile_response(model="fetch", p_right=1.0, p_wrong=0.0)
    ctx = ask("point", 0)
    no = certain.log_likelihood([speech(["no"])], ctx)
    assert not np.any(np.isnan(no))
    assert np.exp(no) == pytest.approx([0.0, 0.95, 0.95], abs=1e-15)
    yes = certain.log_likelihood([speech(["yes"])], ctx)
    assert not np.any(np.isnan(yes))
    assert np.exp(yes) == pytest.approx([0.95, 0.0, 0.0], abs=1e-15)


def test_fetch_unknown_question_kind_is_no_question(fetch):
    assert probs(fetch, ["yes"], ask("highlight", 0)) == pytest.approx([0.95 * 0.5] * 3, rel=1e-12)


# --- PVD: eq. 7.4-7.8 ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def pvd(compile_response):
    return compile_response(model="pvd")


def test_pvd_exact_question_eq_7_7(pvd):
    ctx = ask("point", 2)
    # yes: p_r p_rc = 0.6 · 0.999 = 0.5994 at i_d = j, p_r (1 - p_rc) = 0.0006 elsewhere
    assert probs(pvd, ["yes"], ctx) == pytest.approx([0.0006, 0.0006, 0.5994], rel=1e-9)
    assert probs(pvd, ["no"], ctx) == pytest.approx([0.5994, 0.5994, 0.0006], rel=1e-9)
    assert probs(pvd, [], ctx) == pytest.approx([0.4] * 3, rel=1e-12)  # 1 - p_r
    assert probs(pvd, ["yes", "wait", "no"], ctx) == pytest.approx(probs(pvd, ["no"], ctx), rel=1e-12)  # the last word


def test_pvd_non_exact_reading_eq_7_8(pvd):
    ctx = ask("look", 1)  # r = (0.2, 0.6, 0.2)
    yes = [
        0.6 * (0.2 * 0.999 + 0.8 * 0.001),
        0.6 * (0.6 * 0.999 + 0.4 * 0.001),
        0.6 * (0.2 * 0.999 + 0.8 * 0.001),
    ]
    no = [
        0.6 * (0.2 * 0.001 + 0.8 * 0.999),
        0.6 * (0.6 * 0.001 + 0.4 * 0.999),
        0.6 * (0.2 * 0.001 + 0.8 * 0.999),
    ]
    assert yes == pytest.approx([0.12036, 0.35988, 0.12036], rel=1e-12)
    assert no == pytest.approx([0.47964, 0.24012, 0.47964], rel=1e-12)
    assert probs(pvd, ["yeah"], ctx) == pytest.approx(yes, rel=1e-12)
    assert probs(pvd, ["nope"], ctx) == pytest.approx(no, rel=1e-12)
    # eq. 7.8 as written, Pr_l(j) = Pr_l(j | j) at i_d = j: 0.6 (0.6 · 0.999 + 0.4 · 0.001)
    assert probs(pvd, ["yes"], ctx)[1] == pytest.approx(0.6 * (0.6 * 0.999 + 0.4 * 0.001), rel=1e-12)


def test_pvd_no_question(pvd):
    assert probs(pvd, ["yes"], NO_QUESTION) == pytest.approx([0.3] * 3, rel=1e-12)
    assert probs(pvd, ["no"], NO_QUESTION) == pytest.approx([0.3] * 3, rel=1e-12)
    assert probs(pvd, None, NO_QUESTION) == pytest.approx([0.4] * 3, rel=1e-12)


def test_pvd_options(compile_response):
    pvd = compile_response(model="pvd", p_r=0.5, p_rc=0.9)
    ctx = ask("look", 0)  # r = (0.7, 0.3, 0)
    assert probs(pvd, ["yes"], ctx) == pytest.approx(
        [0.5 * (0.7 * 0.9 + 0.3 * 0.1), 0.5 * (0.3 * 0.9 + 0.7 * 0.1), 0.5 * 0.1], rel=1e-12
    )


# --- sampling ---------------------------------------------------------------------------------------


def classify_rows(rows: np.ndarray, candidates: dict) -> Counter:
    """How many rows equal each candidate likelihood vector (each row must equal exactly one)."""
    names = list(candidates)
    table = np.array([candidates[k] for k in names])
    matches = np.all(np.isclose(rows[:, None, :], table[None], rtol=1e-12, atol=0), axis=2)
    assert np.all(matches.sum(axis=1) == 1)
    return Counter(dict(zip(names, matches.sum(axis=0).tolist(), strict=True)))


def tolerance(p: float, n: int) -> float:
    return 5 * math.sqrt(p * (1 - p) / n)


@pytest.mark.parametrize(
    "model, ctx, item, expected",
    [
        ("fetch", ask("point", 0), 0, {"yes": 0.95 * 0.99, "no": 0.95 * 0.01, "": 0.05}),
        ("fetch", ask("look", 1), 2, {"yes": 0.95 * 0.206, "no": 0.95 * 0.794, "": 0.05}),
        ("fetch", NO_QUESTION, 1, {"yes": 0.475, "no": 0.475, "": 0.05}),
        ("pvd", ask("point", 0), 0, {"yes": 0.5994, "no": 0.0006, "": 0.4}),
        ("pvd", ask("look", 1), 1, {"yes": 0.35988, "no": 0.24012, "": 0.4}),
        ("pvd", NO_QUESTION, 2, {"yes": 0.3, "no": 0.3, "": 0.4}),
    ],
)
def test_sample_frequencies(compile_response, model, ctx, item, expected):
    response = compile_response(model=model)
    rng = np.random.default_rng(11)
    n = 20_000
    counts: Counter = Counter()
    for _ in range(n):
        observations = response.sample(item, ctx, rng)
        counts[" ".join(observations[0].data["words"]) if observations else ""] += 1
    assert set(counts) <= set(expected)
    for outcome, p in expected.items():
        assert counts[outcome] / n == pytest.approx(p, abs=tolerance(p, n)), outcome


@pytest.mark.parametrize("model", ["fetch", "pvd"])
def test_sample_likelihoods_rows_are_the_likelihoods_of_the_answers(compile_response, model):
    response = compile_response(model=model)
    rng = np.random.default_rng(12)
    ctx = ask("look", 1)
    n = 20_000
    items = np.arange(n) % 3
    rows = response.sample_likelihoods(items, BatchContext.repeat(ctx, n, ("point", "look")), rng)
    outcomes = {word: probs(response, [word] if word else [], ctx) for word in ("yes", "no", "")}
    for item in range(3):
        mine = rows[items == item]
        counts = classify_rows(mine, outcomes)
        for word, likelihood in outcomes.items():
            p = likelihood[item]  # the person who wants ``item`` says ``word`` with its own likelihood
            assert counts[word] / len(mine) == pytest.approx(p, abs=tolerance(p, len(mine))), (
                item,
                word,
            )


def test_pvd_rounding_never_makes_a_negative_probability(world, feedback):
    """An interpretation row a hair above 1 (normalisation rounding) with p_rc = 1: Pr(no) is 0, not < 0."""
    above = np.nextafter(1.0, 2.0)
    kinds = {"look": feedback("look", [[above, 0.0, 0.0], [0.0, above, 0.0], [0.0, 0.0, above]])}
    pvd = Response().compile(ResponseConfig(model="pvd", p_rc=1.0), CompileContext(world, kinds))
    ctx = ask("look", 0)
    no = pvd.log_likelihood([speech(["no"])], ctx)
    assert not np.any(np.isnan(no)) and no[0] == -np.inf
    assert np.exp(no[1:]) == pytest.approx([0.6, 0.6], rel=1e-12)
    rows = pvd.sample_likelihoods(
        np.zeros(50, dtype=int), BatchContext.repeat(ctx, 50, ("look",)), np.random.default_rng(0)
    )
    assert np.all(rows >= 0)


# --- at the limits (docs/reliability.md) ------------------------------------------------------------


@pytest.mark.parametrize("p_r, p_rc", [(0.0, 0.999), (1.0, 1.0), (1.0, 0.0), (0.6, 0.0), (0.6, 1.0)])
def test_pvd_probabilities_at_their_edges(compile_response, p_r, p_rc):
    """Pr(yes | i_d) = p_r (r p_rc + (1 - r)(1 - p_rc)), r exact (a point at a); zeros are -inf, never NaN."""
    pvd = compile_response(model="pvd", p_r=p_r, p_rc=p_rc)
    ctx = ask("point", 0)
    yes = [p_r * p_rc, p_r * (1 - p_rc), p_r * (1 - p_rc)]
    cases = [(["yes"], yes), (["no"], [p_r - y for y in yes]), (None, [1 - p_r] * 3)]
    for words, expected in cases:
        log = pvd.log_likelihood([speech(words)] if words else [], ctx)
        assert not np.any(np.isnan(log)) and not np.any(log == np.inf)
        assert np.exp(log) == pytest.approx(expected, abs=1e-15)
    rows = pvd.sample_likelihoods(
        np.arange(3), BatchContext.repeat(ctx, 3, ("point", "look")), np.random.default_rng(1)
    )
    assert np.all(np.isfinite(rows)) and np.all(rows >= 0)


@pytest.mark.parametrize("p_l", [0.0, 1.0])
def test_fetch_p_l_at_its_edges(compile_response, p_l):
    fetch = compile_response(model="fetch", p_l=p_l)
    for words, expected in ((["yes", "yes"], [p_l * 0.99**2, p_l * 0.01**2, p_l * 0.01**2]), (None, [1 - p_l] * 3)):
        log = fetch.log_likelihood([speech(words)] if words else [], ask("point", 0))
        assert not np.any(np.isnan(log)) and not np.any(log == np.inf)
        assert np.exp(log) == pytest.approx(expected, abs=1e-15)


def test_no_question_needs_no_items_by_items_table(build):
    """Rows sampled with no question pending are constants: 3,000 items hold no 3,000 × 3,000 table
    (72 MB a table; the old code made four)."""
    import tracemalloc

    items = "\n".join(f"  - {{id: i{k}, words: [w{k}]}}" for k in range(3000))
    model = build(f"name: big\nitems:\n{items}\nmodalities:\n  response: {{}}\n")
    response = model.modalities["response"]
    tracemalloc.start()
    rows = response.sample_likelihoods(
        np.arange(10), BatchContext.repeat(NO_QUESTION, 10, ()), np.random.default_rng(2)
    )
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 2_000_000  # the ten rows are 240 kB
    # fetch, p_l = 0.95, nothing asked: a yes or a no is 0.95 · 0.5 for every item, no answer 0.05
    assert set(np.unique(rows)) <= {0.475, 0.05}
    assert np.all(rows == rows[:, :1])
