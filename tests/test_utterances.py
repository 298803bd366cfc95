"""The pragmatic speaker's utterance set U and its normaliser (plugins/utterances.py) against hand
counts and against listing U by brute force: every multiset of word classes, kept once per vector."""

from __future__ import annotations

import math
import random
from itertools import combinations_with_replacement

import numpy as np
import pytest

from plugins.utterances import (
    UtteranceSetTooLarge,
    collisions,
    listener,
    minimal_larger_sides,
    normaliser,
    numerator,
    word_classes,
)

# Items duck (0), marker (1), cup (2); the vocabulary (sorted) cup, duck, marker, plastic, red.
# Classes: P = plastic {duck, marker}, R = red {marker, cup}, C = cup, D = duck, M = marker,
# numbered largest first: P R C D M.
OVERLAP_ROWS = [[1, 3], [2, 3, 4], [0, 4]]
NAMES = "PRCDM"


@pytest.fixture(scope="module")
def overlap():
    classes = word_classes(OVERLAP_ROWS, 5)
    assert classes.members == ((0, 1), (1, 2), (2,), (0,), (1,))
    return classes


def named(multiset) -> str:
    return "".join(NAMES[c] for c in multiset)


def test_collisions_by_hand(overlap):
    """D + M = P, M + C = R, and P + C = D + R = (1, 1, 1); with three words nothing new: every
    other pair of multisets with one vector shares a class with another side (D + M + C and P + C)."""
    for max_words in (2, 3):
        found = {(named(p), named(q)) for p, q in collisions(overlap, max_words)}
        assert found == {("P", "DM"), ("R", "CM"), ("PC", "RD")}
    assert collisions(overlap, 1) == set()  # one class never makes another's vector


def test_the_numerator_by_hand(overlap):
    """The larger sides (more words; at equal length the one with more of the first class) are DM,
    CM and PC (P comes first): minimal, c = -1. Their three-class lcms that share a class: CDM
    (divisible by CM and DM) and PCM (by PC and CM), c = 2 - 1 = 1."""
    minimal = minimal_larger_sides(collisions(overlap, 3))
    assert sorted(named(m) for m in minimal) == ["CM", "DM", "PC"]
    assert sorted((named(m), c) for m, c in numerator(minimal, 3)) == [
        ("CDM", 1), ("CM", -1), ("DM", -1), ("PC", -1), ("PCM", 1)
    ]  # fmt: skip
    assert sorted((named(m), c) for m, c in numerator(minimal, 2)) == [("CM", -1), ("DM", -1), ("PC", -1)]


def test_the_size_of_u_by_hand(overlap):
    """θ = 0: Z = |U|. Multisets of 1..3 of the 5 classes: 5 + 15 + 35 = 55. Not standing for a
    vector: DM, CM, PC and their multiples of three words, 3 · 5 = 15 less the two counted twice
    (CDM, PCM): 3 + 13 = 16. |U| = 55 - 16 = 39, as listing U by brute force finds."""
    assert len(brute_force_u(OVERLAP_ROWS, 5, 3)) == 39
    flat = normaliser(overlap, 3, 0.02, 0.0)
    assert flat.log_rest == pytest.approx([math.log(39)] * 3, rel=1e-14)


def brute_force_u(item_rows, n_words: int, max_words: int) -> set[tuple[int, ...]]:
    n = len(item_rows)
    vectors = {tuple(int(w in rows) for rows in item_rows) for w in range(n_words) if any(w in r for r in item_rows)}
    listed = sorted(vectors)
    found = set()
    for k in range(1, max_words + 1):
        for multiset in combinations_with_replacement(listed, k):
            found.add(tuple(sum(v[i] for v in multiset) for i in range(n)))
    return found


@pytest.mark.parametrize("seed", range(6))
def test_random_domains_against_brute_force(seed):
    """log Z_i = θ peak_i + log_rest_i, both against U listed by brute force, θ from 0 to 1e300."""
    rng = random.Random(seed)
    for _ in range(15):
        n, n_words, max_words = rng.randint(1, 6), rng.randint(1, 10), rng.randint(1, 3)
        rows = [sorted(rng.sample(range(n_words), rng.randint(1, min(n_words, 4)))) for _ in range(n)]
        used = sorted({w for r in rows for w in r})
        rows = [[used.index(w) for w in r] for r in rows]  # every word names an item
        alpha, theta = rng.choice([0.02, 0.5, 1.0]), rng.choice([0.0, 15.0, 1e4, 1e300])
        result = normaliser(word_classes(rows, len(used)), max_words, alpha, theta)
        u_set = brute_force_u(rows, len(used), max_words)
        peak = [max(listener(u[i], sum(u), n, alpha) for u in u_set) for i in range(n)]
        rest = [
            math.log(sum(math.exp(theta * (listener(u[i], sum(u), n, alpha) - peak[i])) for u in u_set))
            for i in range(n)
        ]
        np.testing.assert_allclose(result.peak, peak, rtol=1e-15)
        np.testing.assert_allclose(result.log_rest, rest, rtol=1e-12, atol=1e-12)


def test_the_search_gives_up_past_its_budget(overlap):
    with pytest.raises(UtteranceSetTooLarge, match="exactly within 5 steps"):
        collisions(overlap, 3, budget=5)
