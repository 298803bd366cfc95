"""The n-gram counts and their smoothed estimates (dialog.ngram): hand counts, never zero, the file."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dialog.ngram import CountsError, NgramCounts, NgramModel, perplexity

A, B, C, D = range(4)
# the corpus of the hand counts below; item d never occurs
TINY = [[A, B, C], [A, B, C], [A, B, A], [C, A]]


def tiny() -> NgramCounts:
    return NgramCounts.from_sequences(TINY, "tiny", ["a", "b", "c", "d"])


def test_counts_by_hand():
    counts = tiny()
    # a: 1 + 1 + 2 + 1, b: once in each of the first three, c: 1 + 1 + 0 + 1
    assert counts.unigram.tolist() == [5, 3, 3, 0]
    # ab three times, bc twice, ba once, ca once
    expected = np.zeros((4, 4), dtype=int)
    expected[A, B], expected[B, C], expected[B, A], expected[C, A] = 3, 2, 1, 1
    assert (counts.bigram == expected).all()
    assert counts.trigram == {(A, B, C): 2, (A, B, A): 1}


def test_estimates_by_hand():
    model = NgramModel.estimate(tiny())
    # discounts n1 / (n1 + 2 n2): unigrams 5, 3, 3 have no singleton (0.5 then); bigrams 3, 2, 1, 1:
    # 2 / (2 + 2); trigrams 2, 1: 1 / (1 + 2)
    assert model.discounts == pytest.approx((0.5, 0.5, 1 / 3))
    # p1(w) = (max(c - 0.5, 0) + 0.5 * 3 seen / 4 items) / 11
    p1 = np.array([4.5 + 0.375, 2.5 + 0.375, 2.5 + 0.375, 0.375]) / 11
    assert model.unigram == pytest.approx(p1, rel=1e-12)
    # after b: c(b .) = 3 over 2 kinds (c twice, a once): (max(c - 0.5, 0) + 0.5 * 2 * p1) / 3
    p2_b = np.array([0.5 + p1[A], p1[B], 1.5 + p1[C], p1[D]]) / 3
    assert model.bigram[B] == pytest.approx(p2_b, rel=1e-12)
    # after a: b three times, one kind: (2.5 + 0.5 p1(b)) / 3 for b, 0.5 p1(w) / 3 for the rest
    p2_a = 0.5 * p1 / 3
    p2_a[B] += 2.5 / 3
    assert model.bigram[A] == pytest.approx(p2_a, rel=1e-12)
    # d was never followed by anything: the unigram
    assert model.bigram[D] == pytest.approx(p1, rel=1e-12)
    # after a b: c twice, a once (D3 = 1/3, 2 kinds): (max(c - 1/3, 0) + 2/3 * p2(w | b)) / 3
    p3_ab = (np.array([2 / 3, 0.0, 5 / 3, 0.0]) + (2 / 3) * p2_b) / 3
    assert model.trigram_row(A, B) == pytest.approx(p3_ab, rel=1e-12)
    # b c was never followed by anything: the bigram after c
    assert model.trigram_row(B, C) == pytest.approx(model.bigram[C], rel=1e-12)


def test_predict_uses_as_much_history_as_the_order_allows():
    model = NgramModel.estimate(tiny())
    assert model.predict(1, [A, B]) is model.unigram
    assert model.predict(2, []) is model.unigram  # nothing handed over yet: the unigram
    assert model.predict(2, [C, A]) == pytest.approx(model.bigram[A])
    assert model.predict(3, [A]) == pytest.approx(model.bigram[A])  # one item: the trigram's bigram
    assert model.predict(3, [C, A, B]) == pytest.approx(model.trigram_row(A, B))


def test_every_item_seen_gives_eq_3_8_exactly():
    counts = NgramCounts.from_sequences([[0, 1, 1, 2, 2, 2]], "d", ["x", "y", "z"])
    assert NgramModel.estimate(counts).unigram == pytest.approx([1 / 6, 2 / 6, 3 / 6], rel=1e-12)


def test_an_empty_corpus_is_uniform():
    model = NgramModel.estimate(NgramCounts.from_sequences([], "d", ["x", "y"]))
    assert model.trigram_row(1, 0) == pytest.approx([0.5, 0.5])


@settings(max_examples=150, deadline=None)
@given(
    st.integers(1, 6).flatmap(
        lambda n: st.tuples(st.just(n), st.lists(st.lists(st.integers(0, n - 1), max_size=8), max_size=12))
    )
)
def test_smoothing_never_gives_zero_and_every_row_sums_to_one(case):
    n, sequences = case
    model = NgramModel.estimate(NgramCounts.from_sequences(sequences, "d", [f"i{k}" for k in range(n)]))
    trigram = np.array([[model.trigram_row(a, b) for b in range(n)] for a in range(n)])
    for table in (model.unigram, model.bigram, trigram):
        assert (table > 0).all()
        assert table.sum(axis=-1) == pytest.approx(np.ones(table.shape[:-1]), rel=1e-12)


def test_perplexity_of_a_sequence():
    model = NgramModel.estimate(NgramCounts.from_sequences([[0, 1]], "d", ["x", "y"]))
    # every item seen once: p1 = (1/2, 1/2); bigram after x: only y, D = 1 (one singleton), so
    # p2(. | x) = (0 + 1 * 1 * p1) / 1 = p1: each prediction is 1/2, the perplexity 2
    assert perplexity(model, 2, [[0, 1]]) == pytest.approx(2.0)


def test_the_file_round_trips(tmp_path):
    counts = tiny()
    counts.source = {"corpus": "tiny.txt"}
    path = tmp_path / "tiny.counts.json"
    counts.write(path)
    again = NgramCounts.read(path)
    assert again.items == counts.items and again.domain == "tiny" and again.source == {"corpus": "tiny.txt"}
    assert (again.unigram == counts.unigram).all() and (again.bigram == counts.bigram).all()
    assert again.trigram == counts.trigram
    # one row per history: b then (a 1, c 2); a b then (a 1, c 2)
    data = json.loads(path.read_text())
    assert [B, A, 1, C, 2] in data["bigram"] and data["trigram"] == [[A, B, A, 1, C, 2]]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"format": "something else"}, "not a counts file"),
        ({"version": 99}, "version 99"),
        ({"unigram": [1, 2]}, "malformed counts file"),
        ({"bigram": [[0, 1]]}, "pairs are incomplete"),
        ({"trigram": [[0, 1, 9, 1]]}, "an index or a length"),
        ({"bigram": [[-1, 0, 1]]}, "an index or a length"),
        ({"trigram": [[0, 1, 2, 0]]}, "not positive"),
    ],
)
def test_a_malformed_file_is_one_clear_error(tmp_path, change, message):
    data = {**tiny().to_json(), **change}
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(CountsError, match=message):
        NgramCounts.read(path)


def test_a_missing_or_broken_file(tmp_path):
    with pytest.raises(CountsError, match="no counts file"):
        NgramCounts.read(tmp_path / "none.json")
    (tmp_path / "broken.json").write_text("{not json")
    with pytest.raises(CountsError, match="is not JSON"):
        NgramCounts.read(tmp_path / "broken.json")


def test_mismatch_names_the_domain_and_the_items():
    counts = tiny()
    assert counts.mismatch("tiny", ["a", "b", "c", "d"]) is None
    assert "made for domain 'tiny', not 'other'" in counts.mismatch("other", ["a", "b", "c", "d"])
    assert "another order" in counts.mismatch("tiny", ["b", "a", "c", "d"])
    problem = counts.mismatch("tiny", ["a", "b", "c", "e"])
    assert "no counts for e" in problem and "items the domain lacks: d" in problem
