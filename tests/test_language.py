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
    expected = {
        "bowl": (Fraction(1, 15), Fraction(1, 20), Fraction(2, 5)),
        "expo": (Fraction(1, 15), Fraction(3, 10), Fraction(1, 15)),
        "green": (Fraction(1, 15), Fraction(3, 10), Fraction(1, 15)),
        "marker": (Fraction(2, 5), Fraction(3, 10), Fraction(1, 15)),
        "red": (Fraction(2, 5), Fraction(1, 20), Fraction(2, 5)),
    }
    for word, row in expected.items():
        assert unigram.word_probability(word) == pytest.approx([float(p) for p in row], rel=1e-12)
    # each item's word distribution sums to one: 2·2/5 + 3·1/15 = 1, 3·3/10 + 2·1/20 = 1
    assert sum(unigram.word_probability(w) for w in expected) == pytest.approx([1, 1, 1], rel=1e-12)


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

# The utterance set U of the two-item domain, by hand. A vector (x, y) counts the words that refer to
# a and to b; the classes are r = (1, 0), g = (0, 1), m = (1, 1). p r's, q g's and t m's make
# (p + t, q + t), so (x, y) takes at least max(x, y) words (t = min(x, y)), and with at most three
# words U is every (x, y) with 1 <= max(x, y) <= 3: 15 vectors. ("r g" is "m": as multisets of
# classes there are 3 + 6 + 10 = 19, and counting those would weigh four vectors twice.)
HAND_U = [(x, y) for x in range(4) for y in range(4) if 1 <= max(x, y) <= 3]


def lex(a: int, s: int, n_items: int = 2, alpha: float = 0.02) -> float:
    """Eq. 7.2 written out: ((1 - α) l_b(i) + α) / ((1 - α) |l_b| + α |I|)."""
    return ((1 - alpha) * a + alpha) / ((1 - alpha) * s + alpha * n_items)


@pytest.fixture(scope="module")
def pragmatic(build):
    return build(PRAGMATIC).modalities["language"]


def test_utterance_set_is_a_set_of_vectors_by_hand(build):
    assert len(HAND_U) == 15
    # θ = 0: every utterance weighs exp(0) = 1, so Z = |U| = 15 and a one-word utterance has
    # probability p_l / 15 = 1/150 for both items (the multiset count would give 1/190)
    flat = build(PRAGMATIC.replace("theta: 15", "theta: 0")).modalities["language"]
    for words in (["red"], ["marker"], ["red", "blue", "expo"]):
        assert probs(flat, words) == pytest.approx([1 / 150, 1 / 150], rel=1e-12)


def test_speaker_eq_7_3_hand_normaliser(pragmatic):
    z_a = sum(math.exp(15 * lex(x, x + y)) for x, y in HAND_U)  # item a counts x of x + y referents
    z_b = sum(math.exp(15 * lex(y, x + y)) for x, y in HAND_U)  # b counts y; U is symmetric, so z_b = z_a
    assert z_b == pytest.approx(z_a, rel=1e-15)
    expected = [0.1 * math.exp(15 * 1.98 / 2.98) / z_a, 0.1 * math.exp(15 * 1.0 / 2.98) / z_b]
    assert probs(pragmatic, ["red", "marker"]) == pytest.approx(expected, rel=1e-10)
    assert probs(pragmatic, ["the", "red", "expo", "please"]) == pytest.approx(expected, rel=1e-10)
    # one word: "blue" -> lex (0.02/1.02, 1/1.02)
    expected = [0.1 * math.exp(15 * 0.02 / 1.02) / z_a, 0.1 * math.exp(15 / 1.02) / z_b]
    assert probs(pragmatic, ["blue"]) == pytest.approx(expected, rel=1e-10)
    assert probs(pragmatic, ["yes", "the"]) == pytest.approx([0.9, 0.9], rel=1e-12)  # 1 - p_l


# Three items whose classes overlap: "plastic" names the duck and the marker, "red" the marker and
# the cup. Classes D = (1,0,0), M = (0,1,0), P = (1,1,0), R = (0,1,1), C = (0,0,1) over (duck, marker, cup).
OVERLAP = """
name: overlap
items:
  - {id: duck, words: [duck, plastic]}
  - {id: marker, words: [marker, plastic, red]}
  - {id: cup, words: [cup, red]}
modalities:
  language: {model: pragmatic, p_l: 0.1, alpha: 0.02, theta: 15, max_words: MAX}
"""
# U with at most two words, written out. One word: the five classes. Two words: the 15 pairs of
# classes make 12 vectors, since D+M = P, M+C = R (both one word already) and P+C = D+R = (1,1,1).
OVERLAP_U2 = [
    (1, 0, 0), (0, 1, 0), (1, 1, 0), (0, 1, 1), (0, 0, 1),  # D M P R C
    (2, 0, 0), (2, 1, 0), (1, 1, 1), (1, 0, 1),  # DD DP DR(=PC) DC
    (0, 2, 0), (1, 2, 0), (0, 2, 1),  # MM MP MR
    (2, 2, 0), (1, 2, 1),  # PP PR
    (0, 2, 2), (0, 1, 2), (0, 0, 2),  # RR RC CC
]  # fmt: skip
CLASS = {"duck": (1, 0, 0), "marker": (0, 1, 0), "plastic": (1, 1, 0), "red": (0, 1, 1), "cup": (0, 0, 1)}


def vectors_by_brute_force(max_words: int) -> set[tuple[int, ...]]:
    """Every multiset of 1..max_words of OVERLAP's words, kept once per vector it makes."""
    found = set()
    for k in range(1, max_words + 1):
        for words in combinations_with_replacement(CLASS, k):
            found.add(tuple(sum(CLASS[w][i] for w in words) for i in range(3)))
    return found


def speaker(u_set, words: list[str]) -> list[float]:
    """p_l exp(θ Pr_lex(i | words)) / Σ_{u ∈ U} exp(θ Pr_lex(i | u)), for the three OVERLAP items."""
    said = [sum(CLASS[w][i] for w in words) for i in range(3)]
    out = []
    for i in range(3):
        z = sum(math.exp(15 * lex(u[i], sum(u), 3)) for u in u_set)
        out.append(0.1 * math.exp(15 * lex(said[i], sum(said), 3)) / z)
    return out


def test_overlapping_classes_two_words_by_hand(build):
    assert len(OVERLAP_U2) == len(set(OVERLAP_U2)) == 17 and set(OVERLAP_U2) == vectors_by_brute_force(2)
    language = build(OVERLAP.replace("MAX", "2")).modalities["language"]
    for words in (["plastic"], ["duck", "marker"], ["red", "duck"], ["cup", "cup", "cup"]):
        assert probs(language, words) == pytest.approx(speaker(OVERLAP_U2, words), rel=1e-10)


@pytest.mark.parametrize("max_words", [1, 2, 3])
def test_overlapping_classes_against_brute_force(build, max_words):
    u_set = vectors_by_brute_force(max_words)
    language = build(OVERLAP.replace("MAX", str(max_words))).modalities["language"]
    for words in (["plastic"], ["duck", "red"], ["marker", "marker", "cup"]):
        assert probs(language, words) == pytest.approx(speaker(u_set, words), rel=1e-10)
    # the speaker's distribution over U sums to p_l: one utterance per vector
    representatives = {}
    for k in range(1, max_words + 1):
        for words in combinations_with_replacement(CLASS, k):
            representatives.setdefault(tuple(sum(CLASS[w][i] for w in words) for i in range(3)), list(words))
    total = sum(probs(language, words) for words in representatives.values())
    assert total == pytest.approx([0.1] * 3, rel=1e-10)


def test_literal_listener_eq_7_2(pragmatic):
    # "red marker": l_b = (2, 1), |l_b| = 3: ((0.98·2 + 0.02) / (0.98·3 + 0.04), (0.98 + 0.02) / 2.98)
    assert pragmatic.literal_listener(["red", "marker"]) == pytest.approx([1.98 / 2.98, 1.0 / 2.98], rel=1e-12)
    assert pragmatic.literal_listener(["expo"]) == pytest.approx([0.5, 0.5], rel=1e-12)  # (1, 1) over 2
    assert pragmatic.literal_listener(["blue"]) == pytest.approx([0.02 / 1.02, 1.0 / 1.02], rel=1e-12)
    assert pragmatic.literal_listener([]) == pytest.approx([0.5, 0.5], rel=1e-12)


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
    """Σ_{u ∈ U} Pr(u | i) = p_l: one representative utterance per distinct vector of 1..3 classes."""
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
    # {x} {x,y} {x,y,z} {y} {z}; "cup" is {z} too. {x} + {y} = {x,y}, and {x,y} + {z} = {x} + {y} + {z}...
    classes = {"red": (1, 0, 0), "pen": (1, 1, 0), "tall": (1, 1, 1), "blue": (0, 1, 0), "green": (0, 0, 1)}
    representatives: dict[tuple, list[str]] = {}
    for k in (1, 2, 3):
        for words in combinations_with_replacement(classes, k):
            representatives.setdefault(tuple(map(sum, zip(*(classes[w] for w in words), strict=True))), list(words))
    assert len(representatives) < 5 + 15 + 35  # the multisets of classes make fewer vectors
    total = sum(probs(language, words) for words in representatives.values())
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


# --- at the limits (docs/reliability.md) ------------------------------------------------------------


def test_a_huge_theta_puts_all_the_speaker_on_the_best_utterance(build):
    """θ = 1e300: Z_a is dominated by a's best vector in U. Pr_lex(a | x a-words, 0 b-words) is
    (0.98x + 0.02) / (0.98x + 0.04): 1/1.02, 1.98/2, 2.96/2.98 for x = 1, 2, 3, so "red red red" is
    the peak, alone: Pr = p_l · exp(0) / 1 = 0.1 exactly, and every other utterance has probability 0."""
    sharp = build(PRAGMATIC.replace("theta: 15", "theta: 1.0e+300")).modalities["language"]
    assert lex(3, 3) > lex(2, 2) > lex(1, 1)
    best = probs(sharp, ["red", "red", "red"])
    assert best[0] == pytest.approx(0.1, rel=1e-12) and best[1] == 0.0
    for words in (["red"], ["blue", "red"], ["marker"], ["red"] * 5):
        log = sharp.log_likelihood([speech(words)], CTX)
        assert not np.any(np.isnan(log)) and not np.any(log == np.inf)
    rows = sharp.sample_likelihoods(np.arange(2), BatchContext.repeat(CTX, 2, ()), np.random.default_rng(0))
    assert np.all(np.isfinite(rows)) and np.all(rows >= 0)


@pytest.mark.parametrize(
    "alpha, expected",
    [
        # α = 1e308: (1[w ∈ vocab] + α) / (|vocab| + 5α) is 1/5 for every word and item
        (1.0e308, [0.95 / 5] * 3),
        # α = 1e-300: 1/|vocab| in the vocabulary (a: 1/2, b: 1/3, c: 1/2), α/|vocab| outside
        (1.0e-300, [0.95 / 2, 0.95 * 1e-300 / 3, 0.95 / 2]),
    ],
)
def test_unigram_alpha_at_its_extremes(build, alpha, expected):
    language = build(UNIGRAM.replace("{model: unigram}", f"{{model: unigram, alpha: {alpha}}}")).modalities["language"]
    assert probs(language, ["red"]) == pytest.approx(expected, rel=1e-12)


def test_unigram_alpha_below_the_floats_stays_finite_in_logs(build):
    tiny = build(UNIGRAM.replace("{model: unigram}", "{model: unigram, alpha: 5.0e-324}")).modalities["language"]
    log = tiny.log_likelihood([speech(["green"])], CTX)  # green is b's only: a and c have log(α / 2)
    assert log == pytest.approx(
        [
            math.log(0.95) + math.log(5e-324) - math.log(2),
            math.log(0.95 / 3),
            math.log(0.95) + math.log(5e-324) - math.log(2),
        ],
        rel=1e-12,
    )


@pytest.mark.parametrize(
    "option, message",
    [
        ("{model: pragmatic, alpha: 1.5}", "modalities.language.alpha: the literal listener's alpha is at most 1"),
        ("{model: pragmatic, theta: .inf}", "modalities.language.theta: should be a finite number, not"),
        ("{model: unigram, alpha: .nan}", "modalities.language.alpha: should be a finite number, not"),
        ("{model: pragmatic, max_words: 4}", "modalities.language.max_words: Input should be less than or equal to 3"),
    ],
)
def test_language_options_past_their_limits_are_refused(option, message):
    from dialog.domain import DomainError, parse_domain

    with pytest.raises(DomainError) as info:
        parse_domain(UNIGRAM.replace("{model: unigram}", option))
    assert message in str(info.value)


def test_an_utterance_set_past_the_budget_is_refused_at_validation_and_compile(build, monkeypatch):
    """The exact count of U has a work budget; past it the domain is refused with the budget named,
    at validation (so that a file that validates compiles) and at compile."""
    import plugins.utterances
    from dialog.domain import DomainError, parse_domain
    from dialog.model import ModelError

    monkeypatch.setattr(plugins.utterances, "SEARCH_BUDGET", 10)
    text = OVERLAP.replace("MAX", "3")
    with pytest.raises(DomainError) as info:
        parse_domain(text)
    assert "modalities.language: the items' words overlap in too many ways" in str(info.value)
    assert "within 10 steps" in str(info.value)
    with pytest.raises(
        ModelError,
        match=r"modality 'language' \(plugin plugins.language\) failed to compile the domain: the items' words",
    ):
        build(text)
    parse_domain(OVERLAP.replace("MAX", "1"))  # one word: no collisions to search for


def test_a_large_vocabulary_is_not_words_by_items():
    """100,000 words over 2,000 items, 50 each: a words × items matrix would be 1.6 GB; the language
    models hold their word lists only (the 100,000 word rows and item lists, a few MB)."""
    import random
    import tracemalloc

    from dialog.domain.schema import Domain
    from dialog.model import compile_model

    rng = random.Random(7)
    items = [{"id": f"i{i}", "words": [f"w{k}" for k in rng.sample(range(100_000), 50)]} for i in range(2000)]
    for options in ({}, {"model": "pragmatic", "max_words": 1}):
        domain = Domain.model_validate({"name": "big", "items": items, "modalities": {"language": options}})
        tracemalloc.start()
        language = compile_model(domain).modalities["language"]
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert peak < 60_000_000, peak  # measured: 14 MB (unigram), 27 MB (pragmatic)
        rows = language.sample_likelihoods(np.arange(5), BatchContext.repeat(CTX, 5, ()), np.random.default_rng(0))
        assert rows.shape == (5, 2000) and np.all(np.isfinite(rows))


@pytest.mark.parametrize("name", ["fetch", "pvd", "kitchen"])
def test_a_word_drawn_by_counting_is_the_word_the_binary_search_draws(name):
    """``WordSampler.draw`` counts each item's own words below x in a padded table when it is small
    (``_padded_rows``); the binary search it replaces gives the same word for every uniform,
    including uniforms that fall exactly on a word's start."""
    from dialog.domain import load_domain
    from dialog.model import compile_model

    model = compile_model(load_domain(name))
    sampler = model.modalities["language"]._sampler
    assert sampler._padded is not None
    rng = np.random.default_rng(11)
    items = rng.integers(0, model.world.n, 20_000)
    u = rng.random(20_000)
    starts = sampler._start[sampler.words.item_ptr[items[:500]]] / sampler._total[items[:500]]
    u[:500] = np.clip(starts, 0.0, np.nextafter(1.0, 0.0))  # on a start exactly
    counted = sampler.draw(items, u)
    sampler._padded = None  # this model's sampler searches from here on
    np.testing.assert_array_equal(counted, sampler.draw(items, u))
