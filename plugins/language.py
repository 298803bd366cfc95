"""The ``language`` modality: the base utterance l_b (docs/model.md §3.1, §3.2).

Two models, chosen per domain with ``model``:

- ``unigram``, FETCH's smoothed bag of words (eq. 4.4, 4.5);
- ``pragmatic``, PVD's soft-max speaker over a literal listener (eq. 7.2, 7.3).

Words outside the domain's vocabulary and response words carry no evidence and are
dropped (docs/model.md decision). An utterance with no word left is "no base utterance".
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from math import comb
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from dialog import hookimpl
from dialog.context import BatchContext, StepContext
from dialog.modality import CompileContext, CompiledModality, Modality, Outcomes, frozen
from dialog.observation import Observation, speech, words_of
from dialog.sampling import sample_cumulative
from dialog.world import World


class LanguageConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    model: Literal["unigram", "pragmatic"] = Field("unigram", description="FETCH unigram or PVD pragmatic speaker.")
    p_l: float = Field(0.95, ge=0.0, le=1.0, description="Probability that a step has a base utterance.")
    alpha: float = Field(0.2, gt=0.0, description="Smoothing: FETCH's alpha (0.2) or the literal listener's (0.02).")
    theta: float = Field(15.0, ge=0.0, description="Pragmatic speaker's soft-max rationality (PVD: 15).")
    max_words: int = Field(3, ge=1, le=6, description="Pragmatic utterance set U: at most this many words.")


def base_words(observations: Sequence[Observation], world: World) -> list[str]:
    """The words of l_b: in the vocabulary and not response words."""
    response = world.positive_words | world.negative_words
    return [w for w in words_of(observations) if w in world.word_index and w not in response]


def base_word_rows(world: World) -> dict[str, int]:
    """Word -> row of the word matrix, for the words that may be in l_b (not response words)."""
    response = world.positive_words | world.negative_words
    return {w: k for w, k in world.word_index.items() if w not in response}


def _rows_of(observations: Sequence[Observation], rows: dict[str, int]) -> list[int]:
    """The rows of the base utterance's words, in order (as ``base_words``, without the strings)."""
    return [rows[w] for o in observations if o.kind == "speech" for w in o.data.get("words", ()) if w in rows]


def one_word_outcomes(world: World, probability: np.ndarray, likelihood: np.ndarray, p_l: float) -> Outcomes:
    """The planners' observations of a base utterance, all of them: nothing (``1 - p_l``),
    or one word (4.3.3) drawn with ``probability[w, i]`` (V, n) and read with
    ``likelihood[w]``. Words that refer to the same items are one outcome: they move the
    belief alike, so their probabilities add."""
    _, word_class = np.unique(world.word_matrix, axis=0, return_inverse=True)
    word_class = word_class.ravel()
    classes = int(word_class.max()) + 1
    first = np.zeros(classes, dtype=int)
    first[word_class[::-1]] = np.arange(len(word_class))[::-1]  # a word of each class
    class_probability = np.zeros((classes, world.n))
    np.add.at(class_probability, word_class, probability)
    nothing = np.full((1, world.n), 1.0 - p_l)
    prob = np.concatenate([nothing, p_l * class_probability])[None]
    lik = np.concatenate([nothing, likelihood[first]])[None]
    return Outcomes(frozen(prob), frozen(lik))


class UnigramLanguage(CompiledModality):
    """``Pr(l_b | i) = p_l Π p(w | i)``, ``p(w | i) = (1[w ∈ vocab(i)] + α) / (|vocab(i)| + α|words|)``."""

    depends_on_context = False

    def __init__(self, config: LanguageConfig, world: World):
        self.world, self.p_l = world, config.p_l
        sizes = world.word_matrix.sum(axis=0)  # |vocab(i)|
        self.word_probs = (world.word_matrix + config.alpha) / (sizes + config.alpha * len(world.vocabulary))
        self.log_word_probs = np.log(self.word_probs)  # (V, n)
        self._cumulative = np.ascontiguousarray(np.cumsum(self.word_probs, axis=0).T)  # (n, V), per item
        # compiled once for log_likelihood: the rows of l_b's words, read-only constant vectors
        self._rows = base_word_rows(world)
        with np.errstate(divide="ignore"):
            self._log_p_l = float(np.log(config.p_l))
        self._log_first = frozen(self._log_p_l + self.log_word_probs)  # p_l times a first word
        self._none = frozen(np.full(world.n, np.log1p(-config.p_l) if config.p_l < 1 else -np.inf))

    def log_likelihood(self, observations: Sequence[Observation], ctx: StepContext) -> np.ndarray:
        rows = _rows_of(observations, self._rows)
        if not rows:
            return self._none
        if len(rows) > 4:  # a long utterance: one gather and one sum
            return self._log_p_l + self.log_word_probs[rows].sum(axis=0)
        log = self._log_first[rows[0]]
        for row in rows[1:]:
            log = log + self.log_word_probs[row]
        return log

    def sample(self, item: int, ctx: StepContext, rng: np.random.Generator) -> list[Observation]:
        if rng.random() >= self.p_l:
            return []
        w = int(np.searchsorted(self._cumulative[item], rng.random() * self._cumulative[item, -1]))
        return [speech([self.world.vocabulary[min(w, len(self.world.vocabulary) - 1)]])]

    def sample_likelihoods(self, items: np.ndarray, batch: BatchContext, rng: np.random.Generator) -> np.ndarray:
        """One-word utterances, as FETCH's planner sampled them (4.3.3)."""
        w = sample_cumulative(self._cumulative[items], 1, rng)
        spoke = rng.random(len(items)) < self.p_l
        out = np.where(spoke[:, None], self.p_l * self.word_probs[w], 1.0 - self.p_l)
        return out

    def discrete_outcomes(self, batch: BatchContext) -> Outcomes:
        """Exactly what ``sample_likelihoods`` draws from, listed (the same for every context)."""
        if self._outcomes is None:
            self._outcomes = one_word_outcomes(self.world, self.word_probs, self.p_l * self.word_probs, self.p_l)
        return self._outcomes

    _outcomes: Outcomes | None = None


def utterance_counts(class_sizes: Sequence[int], contains: Sequence[bool], max_words: int) -> Counter:
    """Count utterances of 1..max_words word classes by (a, s) for one item.

    ``a`` is how many of the utterance's words refer to the item (``l_b(i)``) and ``s``
    the total referent count (``|l_b|``); classes may repeat (a multiset). The count of
    ways to take ``t`` classes from a group of ``g`` interchangeable ones is C(g+t-1, t).
    """
    groups = Counter(zip(class_sizes, contains, strict=True))
    table: Counter = Counter({(0, 0, 0): 1})  # (words, a, s) -> count
    for (size, member), g in groups.items():
        grown: Counter = Counter()
        for (k, a, s), count in table.items():
            for t in range(0, max_words - k + 1):
                grown[(k + t, a + t * int(member), s + t * size)] += count * comb(g + t - 1, t)
        table = grown
    counts: Counter = Counter()
    for (k, a, s), c in table.items():
        if k >= 1:  # utterances of different lengths may share (a, s): add, never overwrite
            counts[(a, s)] += c
    return counts


class PragmaticLanguage(CompiledModality):
    """PVD's speaker: ``Pr(l_b | i_d) = p_l exp(θ Pr_lex(i_d | l_b)) / Σ_{u∈U} exp(θ Pr_lex(i_d | u))``.

    ``Pr_lex(i | l_b) = ((1-α) l_b(i) + α) / ((1-α)|l_b| + α|I|)`` (eq. 7.2). ``U`` is
    every utterance of one to ``max_words`` words, words with the same referents
    counting once since they make the same utterance vector (docs/model.md §3.2).
    """

    depends_on_context = False

    def __init__(self, config: LanguageConfig, world: World):
        self.world, self.p_l, self.alpha, self.theta = world, config.p_l, config.alpha, config.theta
        refers = world.word_matrix  # (V, n)
        classes, word_class = np.unique(refers, axis=0, return_inverse=True)
        sizes = classes.sum(axis=1).astype(int)
        self.log_normaliser = np.empty(world.n)
        for i in range(world.n):
            counts = utterance_counts(sizes, classes[:, i] > 0, config.max_words)
            terms = [(c, self.theta * self._lex(a, s)) for (a, s), c in counts.items()]
            top = max(t for _, t in terms)
            self.log_normaliser[i] = top + np.log(sum(c * np.exp(t - top) for c, t in terms))
        # single-word utterances, for sampling (the planners' one-word samples, 4.3.3): a class
        # of U with probability ∝ exp(θ Pr_lex), then one of its words uniformly, so synonyms
        # share their class's weight instead of multiplying it
        single = self.theta * self._lex(refers, refers.sum(axis=1, keepdims=True))  # (V, n)
        self.single_word_likelihood = self.p_l * np.exp(single - self.log_normaliser)
        synonyms = np.bincount(word_class.ravel())[word_class.ravel()]  # words in each word's class
        choice = np.exp(single - single.max(axis=0)) / synonyms[:, None]
        self._cumulative = np.ascontiguousarray(np.cumsum(choice / choice.sum(axis=0), axis=0).T)  # (n, V)
        # compiled once for log_likelihood, as UnigramLanguage's: the rows of l_b's words, constants
        self._rows = base_word_rows(world)
        with np.errstate(divide="ignore"):
            self._log_p_l = float(np.log(config.p_l))
        self._none = frozen(np.full(world.n, np.log1p(-config.p_l) if config.p_l < 1 else -np.inf))

    def _lex(self, a, s):
        n = self.world.n
        return ((1 - self.alpha) * a + self.alpha) / ((1 - self.alpha) * s + self.alpha * n)

    def literal_listener(self, words: Sequence[str]) -> np.ndarray:
        """``Pr_lex(i | l_b)`` for every item; uniform for an empty utterance."""
        if not words:
            return np.full(self.world.n, 1.0 / self.world.n)
        counts = self.world.word_matrix[[self.world.word_index[w] for w in words]].sum(axis=0)
        return self._lex(counts, counts.sum())

    def log_likelihood(self, observations: Sequence[Observation], ctx: StepContext) -> np.ndarray:
        rows = _rows_of(observations, self._rows)
        if not rows:
            return self._none
        counts = self.world.word_matrix[rows].sum(axis=0)
        return self._log_p_l + self.theta * self._lex(counts, counts.sum()) - self.log_normaliser

    def sample(self, item: int, ctx: StepContext, rng: np.random.Generator) -> list[Observation]:
        if rng.random() >= self.p_l:
            return []
        w = int(np.searchsorted(self._cumulative[item], rng.random()))
        return [speech([self.world.vocabulary[min(w, len(self.world.vocabulary) - 1)]])]

    def sample_likelihoods(self, items: np.ndarray, batch: BatchContext, rng: np.random.Generator) -> np.ndarray:
        w = sample_cumulative(self._cumulative[items], 1, rng, normalised=True)
        spoke = rng.random(len(items)) < self.p_l
        return np.where(spoke[:, None], self.single_word_likelihood[w], 1.0 - self.p_l)

    def discrete_outcomes(self, batch: BatchContext) -> Outcomes:
        """Exactly what ``sample_likelihoods`` draws from, listed (the same for every context)."""
        if self._outcomes is None:
            choice = np.diff(self._cumulative, axis=1, prepend=0.0).T  # (V, n): Pr(word | item)
            self._outcomes = one_word_outcomes(self.world, choice, self.single_word_likelihood, self.p_l)
        return self._outcomes

    _outcomes: Outcomes | None = None


class Language(Modality):
    name = "language"
    reads = ("speech",)
    Config = LanguageConfig
    description = "Base utterance: FETCH unigram (4.4-4.5) or PVD pragmatic speaker (7.2-7.3)."

    def compile(self, config: LanguageConfig, context: CompileContext) -> CompiledModality:
        if config.model == "unigram":
            return UnigramLanguage(config, context.world)
        return PragmaticLanguage(config, context.world)


@hookimpl
def register_modalities(register):
    register(Language())
