"""The language modality against hand-derived values: FETCH unigram (4.4, 4.5), PVD speaker (7.2, 7.3)."""

from __future__ import annotations

import math
from collections import Counter
from fractions import Fraction
from itertools import combinations_with_replacement

import numpy as np
import pytest

from dialog.context import BatchContext, StepContext
from dialog.observation import speech
from plugins.language import utterance_counts

CTX = StepContext()

# Three items, |words| = 5 (bowl, expo, green, marker, red); |vocab(a)| = 2, |vocab(b)| = 3, |vocab(c)| = 2.
UNIGRAM = """
name: unigram
items:
  - {id: a, words: [red, marker]}
  - {id: b, words: [green, marker, expo]}
  - {id: c, words: [red, bowl]}
modalities:
  language: {model: unigram}
"""

# Two items; "marker" and "expo" refer to both, so they are one word class:
# the classes are r = {a} (red), g = {b} (blue), m = {a, b} (marker, expo).
PRAGMATIC = """
name: pragmatic
items:
  - {id: a, words: [red, marker, expo]}
  - {id: b, words: [blue, marker, expo]}
modalities:
  language: {model: pragmatic, p_l: 0.1, alpha: 0.02, theta: 15}
"""


def probs(modality, words):
    observations = [speech(words)] if words is not None else []
    return np.exp(modality.log_likelihood(observations, CTX))


# --- unigram ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def unigram(build):
    return build(UNIGRAM).modalities["language"]


def p_word(in_vocab: bool, vocab_size: int) -> Fraction:
    """Eq. 4.5 with alpha = 1/5 and |words| = 5: (1[w in vocab] + 1/5) / (|vocab| + 5/5)."""
    alpha, words = Fraction(1, 5), 5
    return (int(in_vocab) + alpha) / (vocab_size + alpha * words)


def test_word_probabilities_eq_4_5(unigram):
    # a: in-vocabulary (1 + 1/5) / 3 = 2/5, otherwise (1/5) / 3 = 1/15; b: 3/10 and 1/20; c as a.
    assert p_word(True, 2) == Fraction(2, 5) and p_word(False, 2) == Fraction(1, 15)
    assert p_word(True, 3) == Fraction(3, 10) and p_word(False, 3) == Fraction(1, 20)
    vocabulary = ("bowl", "expo", "green", "marker", "red")
    expected = {
        "bowl": (Fraction(1, 15), Fraction(1, 20), Fraction(2, 5)),
        "expo": (Fraction(1, 15), Fraction(3, 10), Fraction(1, 15)),
        "green": (Fraction(1, 15), Fraction(3, 10), Fraction(1, 15)),
        "marker": (Fraction(2, 5), Fraction(3, 10), Fraction(1, 15)),
        "red": (Fraction(2, 5), Fraction(1, 20), Fraction(2, 5)),
    }
    for k, word in enumerate(vocabulary):
        assert unigram.word_probs[k] == pytest.approx([float(p) for p in expected[word]], rel=1e-12)
    # each item's word distribution sums to one: 2·2/5 + 3·1/15 = 1, 3·3/10 + 2·1/20 = 1
    assert unigram.word_probs.sum(axis=0) == pytest.approx([1, 1, 1], rel=1e-12)


def test_utterance_eq_4_4_drops_unknown_and_response_words(unigram):
    # "the" and "please" are not in the vocabulary, "yes" is a response word: l_b = [red, marker]
    p_l = Fraction(95, 100)
    a = p_l * Fraction(2, 5) * Fraction(2, 5)  # 0.95 · 4/25
    b = p_l * Fraction(1, 20) * Fraction(3, 10)  # 0.95 · 3/200
    c = p_l * Fraction(2, 5) * Fraction(1, 15)  # 0.95 · 2/75
    got = probs(unigram, ["the", "red", "marker", "please", "yes"])
    assert got == pytest.approx([float(a), float(b), float(c)], rel=1e-12)
    assert probs(unigram, ["red", "marker"]) == pytest.approx(got, rel=1e-12)


def test_repeated_word_counts_twice(unigram):
    p_l = Fraction(95, 100)
    expected = [p_l * Fraction(2, 5) ** 2, p_l * Fraction(1, 20) ** 2, p_l * Fraction(2, 5) ** 2]
    assert probs(unigram, ["red", "red"]) == pytest.approx([float(e) for e in expected], rel=1e-12)


@pytest.mark.parametrize("words", [None, [], ["the", "um"], ["yes"], ["no", "thanks"]])
def test_no_base_utterance_is_one_minus_p_l(unigram, words):
    assert probs(unigram, words) == pytest.approx([0.05, 0.05, 0.05], rel=1e-12)


def test_unigram_p_l_option(build):
    language = build(UNIGRAM.replace("{model: unigram}", "{model: unigram, p_l: 0.5, alpha: 1.0}")).modalities[
        "language"
    ]
    # alpha = 1: p(green | b) = (1 + 1) / (3 + 5) = 1/4; p(green | a) = 1 / (2 + 5) = 1/7
    assert probs(language, ["green"]) == pytest.approx([0.5 / 7, 0.5 / 4, 0.5 / 7], rel=1e-12)
    assert probs(language, []) == pytest.approx([0.5] * 3, rel=1e-12)


def classify_rows(rows: np.ndarray, candidates: dict) -> Counter:
    """How many rows equal each candidate likelihood vector (each row must equal exactly one)."""
    names = list(candidates)
    table = np.array([candidates[k] for k in names])
    matches = np.all(np.isclose(rows[:, None, :], table[None], rtol=1e-12, atol=0), axis=2)
    assert np.all(matches.sum(axis=1) == 1)
    return Counter(dict(zip(names, matches.sum(axis=0).tolist(), strict=True)))


def binomial_tolerance(p: float, n: int, sds: float = 5.0) -> float:
    return sds * math.sqrt(p * (1 - p) / n)


def test_unigram_sample_matches_word_probabilities(unigram):
    rng = np.random.default_rng(1)
    n, item = 20_000, 1  # b: green, marker, expo at 0.95 · 3/10, the others at 0.95 · 1/20
    counts: Counter = Counter()
    for _ in range(n):
        observations = unigram.sample(item, CTX, rng)
        counts[tuple(observations[0].data["words"]) if observations else ()] += 1
    expected = {
        (): 0.05,
        ("green",): 0.285,
        ("marker",): 0.285,
        ("expo",): 0.285,
        ("bowl",): 0.0475,
        ("red",): 0.0475,
    }
    assert set(counts) == set(expected)
    for outcome, p in expected.items():
        assert counts[outcome] / n == pytest.approx(p, abs=binomial_tolerance(p, n))


def test_unigram_sample_likelihoods_rows(unigram):
    rng = np.random.default_rng(2)
    n = 20_000
    items = np.full(n, 2)  # c: red and bowl at 0.95 · 2/5, the others at 0.95 · 1/15
    rows = unigram.sample_likelihoods(items, BatchContext.repeat(CTX, n, ()), rng)
    assert rows.shape == (n, 3)
    # "expo" and "green" both belong to b only: the same likelihood row, one outcome
    candidates = {"": np.full(3, 0.05)} | {w: probs(unigram, [w]) for w in ("bowl", "expo", "marker", "red")}
    counts = classify_rows(rows, candidates)
    expected = {"": 0.05, "red": 0.38, "bowl": 0.38, "expo": 2 * 0.95 / 15, "marker": 0.95 / 15}
    for outcome, p in expected.items():
        assert counts[outcome] / n == pytest.approx(p, abs=binomial_tolerance(p, n))


# --- pragmatic speaker -----------------------------------------------------------------------------

# U for item a with classes r = {a}, g = {b}, m = {a, b}, counted by hand as (l_b(a), |l_b|):
#   1 word:  r (1,1)  g (0,1)  m (1,2)
#   2 words: rr (2,2)  rg (1,2)  rm (2,3)  gg (0,2)  gm (1,3)  mm (2,4)
#   3 words: rrr (3,3)  rrg (2,3)  rrm (3,4)  rgg (1,3)  rgm (2,4)  rmm (3,5)
#            ggg (0,3)  ggm (1,4)  gmm (2,5)  mmm (3,6)
# 3 + 6 + 10 = 19 multisets of 3 classes.
HAND_U_A = {
    (1, 1): 1, (0, 1): 1, (1, 2): 2,
    (2, 2): 1, (2, 3): 2, (0, 2): 1, (1, 3): 2, (2, 4): 2,
    (3, 3): 1, (3, 4): 1, (3, 5): 1, (0, 3): 1, (1, 4): 1, (2, 5): 1, (3, 6): 1,
}  # fmt: skip


def lex(a: int, s: int, n_items: int = 2, alpha: float = 0.02) -> float:
    """Eq. 7.2 written out: ((1 - α) l_b(i) + α) / ((1 - α) |l_b| + α |I|)."""
    return ((1 - alpha) * a + alpha) / ((1 - alpha) * s + alpha * n_items)


@pytest.fixture(scope="module")
def pragmatic(build):
    return build(PRAGMATIC).modalities["language"]


def test_utterance_set_counted_by_hand():
    assert sum(HAND_U_A.values()) == 19
    # classes r (size 1, refers to a), g (size 1, not a), m (size 2, refers to a)
    assert utterance_counts([1, 1, 2], [True, False, True], 3) == Counter(HAND_U_A)
    # at most one word: the three classes themselves
    assert utterance_counts([1, 1, 2], [True, False, True], 1) == Counter({(1, 1): 1, (0, 1): 1, (1, 2): 1})


def brute_force_counts(classes: list[frozenset], item: str, max_words: int) -> Counter:
    """Every multiset of 1..max_words word classes, by (l_b(item), |l_b|)."""
    counts: Counter = Counter()
    for k in range(1, max_words + 1):
        for multiset in combinations_with_replacement(range(len(classes)), k):
            a = sum(item in classes[c] for c in multiset)
            s = sum(len(classes[c]) for c in multiset)
            counts[(a, s)] += 1
    return counts


@pytest.mark.parametrize("max_words", [1, 2, 3, 4])
def test_utterance_counts_match_brute_force(max_words):
    # a 3-item domain with five classes, two of the same size and membership for item "x"
    vocab = {
        "x": ["red", "pen", "tall"],
        "y": ["blue", "pen", "tall"],
        "z": ["green", "tall", "cup"],
    }
    refers: dict[str, set] = {}
    for item, words in vocab.items():
        for w in words:
            refers.setdefault(w, set()).add(item)
    classes = sorted({frozenset(r) for r in refers.values()}, key=sorted)  # {x} {x,y} {x,y,z} {y} {z}
    assert len(classes) == 5
    for item in vocab:
        sizes = [len(c) for c in classes]
        members = [item in c for c in classes]
        assert utterance_counts(sizes, members, max_words) == brute_force_counts(classes, item, max_words)
    assert sum(brute_force_counts(classes, "x", 3).values()) == 5 + 15 + 35  # C(5,1) + C(6,2) + C(7,3)


def test_literal_listener_eq_7_2(pragmatic):
    # "red marker": l_b = (2, 1), |l_b| = 3: ((0.98·2 + 0.02) / (0.98·3 + 0.04), (0.98 + 0.02) / 2.98)
    assert pragmatic.literal_listener(["red", "marker"]) == pytest.approx([1.98 / 2.98, 1.0 / 2.98], rel=1e-12)
    assert pragmatic.literal_listener(["expo"]) == pytest.approx([0.5, 0.5], rel=1e-12)  # (1, 1) over 2
    assert pragmatic.literal_listener(["blue"]) == pytest.approx([0.02 / 1.02, 1.0 / 1.02], rel=1e-12)
    assert pragmatic.literal_listener([]) == pytest.approx([0.5, 0.5], rel=1e-12)


def test_speaker_eq_7_3_hand_normaliser(pragmatic):
    z_a = sum(c * math.exp(15 * lex(a, s)) for (a, s), c in HAND_U_A.items())
    z_b = z_a  # b's classes mirror a's: g = {b}, r = {a}, m = {a, b}
    expected = [0.1 * math.exp(15 * 1.98 / 2.98) / z_a, 0.1 * math.exp(15 * 1.0 / 2.98) / z_b]
    assert probs(pragmatic, ["red", "marker"]) == pytest.approx(expected, rel=1e-10)
    assert probs(pragmatic, ["the", "red", "expo", "please"]) == pytest.approx(expected, rel=1e-10)
    # one word: "blue" -> lex (0.02/1.02, 1/1.02)
    expected = [0.1 * math.exp(15 * 0.02 / 1.02) / z_a, 0.1 * math.exp(15 / 1.02) / z_b]
    assert probs(pragmatic, ["blue"]) == pytest.approx(expected, rel=1e-10)
    assert probs(pragmatic, ["yes", "the"]) == pytest.approx([0.9, 0.9], rel=1e-12)  # 1 - p_l


def test_speaker_max_words_one(build):
    language = build(PRAGMATIC.replace("theta: 15}", "theta: 15, max_words: 1}")).modalities["language"]
    # U = {r, g, m}: lex(1,1) = 1/1.02, lex(0,1) = 0.02/1.02, lex(1,2) = 1/2
    z = math.exp(15 / 1.02) + math.exp(15 * 0.02 / 1.02) + math.exp(15 * 0.5)
    assert probs(language, ["red"]) == pytest.approx(
        [0.1 * math.exp(15 / 1.02) / z, 0.1 * math.exp(15 * 0.02 / 1.02) / z], rel=1e-10
    )
    # with one-word utterances only, the speaker's distribution over U sums to p_l
    total = sum(probs(language, [w]) for w in ("red", "blue", "marker"))
    assert total == pytest.approx([0.1, 0.1], rel=1e-10)


def test_speaker_sums_to_p_l_over_u(build):
    """Σ_{u ∈ U} Pr(u | i) = p_l: one representative word per class, every multiset of 1..3 classes."""
    model = build(
        """
name: three
items:
  - {id: x, words: [red, pen, tall]}
  - {id: y, words: [blue, pen, tall]}
  - {id: z, words: [green, tall, cup]}
modalities:
  language: {model: pragmatic, p_l: 0.3}
"""
    )
    language = model.modalities["language"]
    representatives = [
        "red",
        "pen",
        "tall",
        "blue",
        "green",
    ]  # {x} {x,y} {x,y,z} {y} {z}; "cup" is {z} too
    total = np.zeros(3)
    for k in (1, 2, 3):
        for multiset in combinations_with_replacement(representatives, k):
            total += probs(language, list(multiset))
    assert total == pytest.approx([0.3, 0.3, 0.3], rel=1e-10)
    assert probs(language, ["cup"]) == pytest.approx(probs(language, ["green"]), rel=1e-12)


@pytest.fixture(scope="module")
def mild_speaker(build):
    """θ = 2, p_l = 1/2: every one-word class is said often enough to count."""
    return build(PRAGMATIC.replace("p_l: 0.1, alpha: 0.02, theta: 15", "p_l: 0.5, alpha: 0.02, theta: 2")).modalities[
        "language"
    ]


# one-word utterances for item a under θ = 2: r = (1,1), g = (0,1), m = (1,2)
MILD_WEIGHTS = {"r": math.exp(2 / 1.02), "g": math.exp(2 * 0.02 / 1.02), "m": math.exp(2 * 0.5)}


def test_pragmatic_sample_follows_the_one_word_speaker(mild_speaker):
    """One-word samples: a class u with probability ∝ exp(θ Pr_lex(i | u)); synonyms share a class.

    Drawing per word instead would give m = {marker, expo} twice its weight (0.40 instead of 0.25).
    """
    rng = np.random.default_rng(3)
    n, item = 20_000, 0
    counts: Counter = Counter()
    for _ in range(n):
        observations = mild_speaker.sample(item, CTX, rng)
        counts[observations[0].data["words"][0] if observations else ""] += 1
    total = sum(MILD_WEIGHTS.values())
    word_class = {"red": "r", "blue": "g", "marker": "m", "expo": "m"}
    by_class: Counter = Counter()
    for word, c in counts.items():
        by_class[word_class.get(word, "")] += c
    expected = {"": 0.5} | {k: 0.5 * w / total for k, w in MILD_WEIGHTS.items()}
    for outcome, p in expected.items():
        assert by_class[outcome] / n == pytest.approx(p, abs=binomial_tolerance(p, n)), outcome


def test_pragmatic_sample_likelihoods_rows(mild_speaker):
    rng = np.random.default_rng(4)
    n = 20_000
    rows = mild_speaker.sample_likelihoods(np.full(n, 0), BatchContext.repeat(CTX, n, ()), rng)
    candidates = {"": np.full(2, 0.5)} | {w: probs(mild_speaker, [w]) for w in ("red", "blue", "marker")}
    counts = classify_rows(rows, candidates)
    weights = {"red": MILD_WEIGHTS["r"], "blue": MILD_WEIGHTS["g"], "marker": MILD_WEIGHTS["m"]}
    total = sum(weights.values())
    expected = {"": 0.5} | {k: 0.5 * w / total for k, w in weights.items()}
    for outcome, p in expected.items():
        assert counts[outcome] / n == pytest.approx(p, abs=binomial_tolerance(p, n)), outcome
