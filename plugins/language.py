"""The ``language`` modality: the base utterance l_b (docs/model.md §3.1, §3.2).

Two models, chosen per domain with ``model``:

- ``unigram``, FETCH's smoothed bag of words (eq. 4.4, 4.5);
- ``pragmatic``, PVD's soft-max speaker over a literal listener (eq. 7.2, 7.3).

Words outside the domain's vocabulary and response words carry no evidence and are
dropped (docs/model.md decision). An utterance with no word left is "no base utterance".

Nothing here is |words| × |items|: which words refer to which items is kept as sparse lists
both ways, so a 100,000-word vocabulary costs memory and time linear in the words items have.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

from dialog import hookimpl
from dialog.context import BatchContext, StepContext
from dialog.fit.terms import FitParameter, Records, arrival_log_likelihood
from dialog.modality import CompileContext, CompiledModality, Modality, Outcomes, frozen
from dialog.observation import Observation, speech
from dialog.world import World
from plugins.utterances import MAX_WORDS, UtteranceSetTooLarge, WordClasses, listener, normaliser, word_classes
from plugins.vocabulary import ItemWords, WordSampler, gather

TABLE_CELLS = 1 << 20  # one-word likelihood rows are tabulated when words (or classes) × items is at most this


class LanguageConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    model: Literal["unigram", "pragmatic"] = Field("unigram", description="FETCH unigram or PVD pragmatic speaker.")
    p_l: float = Field(0.95, ge=0.0, le=1.0, description="Probability that a step has a base utterance.")
    alpha: float = Field(
        0.2,
        gt=0.0,
        description="Smoothing, finite and > 0: FETCH's alpha (0.2) or the literal listener's (0.02), which is at "
        "most 1 (beyond it eq. 7.2's weights turn negative).",
    )
    theta: float = Field(15.0, ge=0.0, description="Pragmatic speaker's soft-max rationality, finite (PVD: 15).")
    max_words: int = Field(
        3,
        ge=1,
        le=MAX_WORDS,
        description=f"Pragmatic utterance set U: at most this many words, 1 to {MAX_WORDS} (the thesis's "
        "planning bound, 7.3.2; U is counted exactly, which longer utterances would make intractable).",
    )

    @field_validator("alpha")
    @classmethod
    def _listener_alpha(cls, alpha: float, info: ValidationInfo) -> float:
        if info.data.get("model") == "pragmatic" and alpha > 1:
            raise ValueError(f"the literal listener's alpha is at most 1 (eq. 7.2), not {alpha}")
        return alpha


def base_word_rows(world: World) -> dict[str, int]:
    """Word -> its row (index in the vocabulary), for the words that may be in l_b (not response words)."""
    response = world.positive_words | world.negative_words
    return {w: k for k, w in enumerate(world.vocabulary) if w not in response}


def _rows_of(observations: Sequence[Observation], rows: dict[str, int]) -> list[int]:
    """The rows of the base utterance's words (in the vocabulary, not response words), in order."""
    return [rows[w] for o in observations if o.kind == "speech" for w in o.data.get("words", ()) if w in rows]


def _likelihood_rows(build, count: int, n: int):
    """``build(np.arange(count))`` tabulated when small (a gather then), else None (built per call)."""
    return build(np.arange(count)) if count * n <= TABLE_CELLS else None


def _sampled_rows(table: np.ndarray | None, build, drawn: np.ndarray, spoke: np.ndarray, p_l: float) -> np.ndarray:
    """The likelihood rows of one-word samples: ``drawn``'s rows (a gather from ``table``, which
    ends with the row of no utterance, or ``build(drawn)``), and ``1 - p_l`` where none was spoken."""
    if table is not None:
        return table.take(np.where(spoke, drawn, len(table) - 1), axis=0)
    rows = build(drawn)
    rows[~spoke] = 1.0 - p_l
    return rows


def _with_silence(table: np.ndarray | None, p_l: float) -> np.ndarray | None:
    """``table`` with the row of no utterance (``1 - p_l`` for every item) appended."""
    return None if table is None else np.concatenate([table, np.full((1, table.shape[1]), 1.0 - p_l)])


def one_word_outcomes(
    world: World, classes: WordClasses, sampler: WordSampler, class_rows, p_l: float
) -> Outcomes | None:
    """The planners' observations of a base utterance, all of them: nothing (``1 - p_l``), or one
    word (4.3.3) as ``sampler`` draws it, read with ``class_rows(c)`` (``p_l Pr(word of c | ·)``).
    Words that refer to the same items are one outcome: they move the belief alike, so their
    probabilities add. None when the words × items table is too large to list."""
    words = len(world.vocabulary)
    if words * world.n > TABLE_CELLS:
        return None
    count = len(classes.members)
    by_class = np.zeros((count, world.n))
    np.add.at(by_class, classes.word_class, sampler.probabilities())
    nothing = np.full((1, world.n), 1.0 - p_l)
    probability = np.concatenate([nothing, p_l * by_class])[None]
    likelihood = np.concatenate([nothing, class_rows(np.arange(count))])[None]
    return Outcomes(frozen(probability), frozen(likelihood))


class UnigramLanguage(CompiledModality):
    """``Pr(l_b | i) = p_l Π p(w | i)``, ``p(w | i) = (1[w ∈ vocab(i)] + α) / (|vocab(i)| + α|words|)``.

    ``log p(w | i)`` takes two values per item, in and out of its vocabulary, and their difference
    ``log((1 + α) / α)`` is the same for every item, so an utterance of k words is
    ``log p_l + k·log p_out(i) + (its words in vocab(i))·log((1 + α) / α)``.
    """

    depends_on_context = False

    def __init__(self, config: LanguageConfig, world: World):
        self.world, self.p_l = world, config.p_l
        self.words = ItemWords.of(world)
        size = np.diff(self.words.item_ptr)  # |vocab(i)|, at least 1
        vocabulary = len(world.vocabulary)
        # in logs, so that neither a huge nor a tiny alpha overflows or underflows into NaN
        denominator = np.logaddexp(np.log(size), np.log(config.alpha) + np.log(vocabulary))
        self._log_out = np.log(config.alpha) - denominator  # (n,)
        self._log_in = np.log1p(config.alpha) - denominator
        self._log_gain = float(np.log1p(config.alpha) - np.log(config.alpha))
        owner = np.repeat(np.arange(world.n), size)
        self._sampler = WordSampler(self.words, np.ones(vocabulary), np.exp(self._log_out), np.exp(self._log_in[owner]))
        self._rows = base_word_rows(world)
        with np.errstate(divide="ignore"):
            self._log_p_l = float(np.log(config.p_l))
        self._none = frozen(np.full(world.n, np.log1p(-config.p_l) if config.p_l < 1 else -np.inf))
        self._table = _with_silence(_likelihood_rows(self._word_rows, vocabulary, world.n), config.p_l)
        # small domains: log p(w | ·) rows made once, so that an utterance is a gather and a sum
        self._log_words = _likelihood_rows(self._log_word_rows, vocabulary, world.n)

    def word_probability(self, word: str) -> np.ndarray:
        """``p(w | i)`` for every item (eq. 4.5)."""
        log = self._log_out.copy()
        log[self.words.referents([self.world.word_index[word]])] += self._log_gain
        return np.exp(log)

    def log_likelihood(self, observations: Sequence[Observation], ctx: StepContext) -> np.ndarray:
        rows = _rows_of(observations, self._rows)
        if not rows:
            return self._none
        if self._log_words is not None:
            return self._log_p_l + (self._log_words[rows[0]] if len(rows) == 1 else self._log_words[rows].sum(axis=0))
        hits = np.bincount(self.words.referents(rows), minlength=self.world.n)
        return self._log_p_l + len(rows) * self._log_out + hits * self._log_gain

    def _log_word_rows(self, words: np.ndarray) -> np.ndarray:
        """``log p(w | ·)`` for each word: rows (len(words), n)."""
        rows = np.tile(self._log_out, (len(words), 1))
        owner, items = gather(self.words.word_ptr, self.words.word_item, words)
        rows[owner, items] = self._log_in[items]
        return rows

    def _word_rows(self, words: np.ndarray) -> np.ndarray:
        """``p_l p(w | ·)`` for each word: rows (len(words), n)."""
        return self.p_l * np.exp(self._log_word_rows(words))

    def sample(self, item: int, ctx: StepContext, rng: np.random.Generator) -> list[Observation]:
        if rng.random() >= self.p_l:
            return []
        (w,) = self._sampler.draw(np.array([item]), np.array([rng.random()]))
        return [speech([self.world.vocabulary[w]])]

    def sample_likelihoods(self, items: np.ndarray, batch: BatchContext, rng: np.random.Generator) -> np.ndarray:
        """One-word utterances, as FETCH's planner sampled them (4.3.3)."""
        k = len(items)
        u = rng.random(2 * k)  # the words' uniform numbers, then the arrivals' (the same as two calls)
        w = self._sampler.draw(items, u[:k])
        return _sampled_rows(self._table, self._word_rows, w, u[k:] < self.p_l, self.p_l)

    def discrete_outcomes(self, batch: BatchContext) -> Outcomes | None:
        """Exactly what ``sample_likelihoods`` draws from, listed (the same for every context)."""
        if not self._listed:
            classes = classes_of(self.world, self.words)
            first = np.zeros(len(classes.members), dtype=int)
            first[classes.word_class[::-1]] = np.arange(len(classes.word_class))[::-1]  # a word of each class
            rows = lambda c: self._word_rows(first[c])  # noqa: E731
            self._outcomes = one_word_outcomes(self.world, classes, self._sampler, rows, self.p_l)
            self._listed = True
        return self._outcomes

    _listed = False  # listed once; None (too many to list) is remembered too
    _outcomes: Outcomes | None = None


class PragmaticLanguage(CompiledModality):
    """PVD's speaker: ``Pr(l_b | i_d) = p_l exp(θ Pr_lex(i_d | l_b)) / Σ_{u∈U} exp(θ Pr_lex(i_d | u))``.

    ``Pr_lex(i | l_b) = ((1-α) l_b(i) + α) / ((1-α)|l_b| + α|I|)`` (eq. 7.2). ``U`` is the set of
    utterance vectors of one to ``max_words`` words, each counted once (plugins/utterances.py).
    """

    depends_on_context = False

    def __init__(self, config: LanguageConfig, world: World):
        self.world, self.p_l, self.alpha, self.theta = world, config.p_l, config.alpha, config.theta
        self.words = ItemWords.of(world)
        self.classes = classes_of(world, self.words)
        norm = normaliser(self.classes, config.max_words, config.alpha, config.theta)
        self._peak, self._log_rest = norm.peak, norm.log_rest  # log Z_i = θ peak_i + log_rest_i
        self._sampler = self._one_word_speaker()
        self._rows = base_word_rows(world)
        with np.errstate(divide="ignore"):
            self._log_p_l = float(np.log(config.p_l))
        self._none = frozen(np.full(world.n, np.log1p(-config.p_l) if config.p_l < 1 else -np.inf))
        self._table = _with_silence(_likelihood_rows(self._class_rows, len(self.classes.members), world.n), config.p_l)
        self._refers = _likelihood_rows(self._referent_rows, len(world.vocabulary), world.n)  # small domains

    def _referent_rows(self, words: np.ndarray) -> np.ndarray:
        """1 where word w refers to item i: rows (len(words), n), the word matrix of small domains."""
        rows = np.zeros((len(words), self.world.n))
        owner, items = gather(self.words.word_ptr, self.words.word_item, words)
        rows[owner, items] = 1.0
        return rows

    def _counts(self, rows: Sequence[int]) -> np.ndarray:
        """``l_b(i)`` for every item: how many of the words refer to it."""
        if self._refers is not None:
            return self._refers[rows[0]] if len(rows) == 1 else self._refers[rows].sum(axis=0)
        return np.bincount(self.words.referents(rows), minlength=self.world.n)

    def _one_word_speaker(self) -> WordSampler:
        """One-word samples (the planners', 4.3.3): a class c with probability ∝ exp(θ Pr_lex(i | c)),
        then one of its words uniformly, so synonyms share their class's weight (a word weighs its
        class's weight over the class's words). Item i's own words weigh exp(θ Pr_lex(1, |c|)),
        every other word exp(θ Pr_lex(0, |c|)), the same for all items; each is scaled to the
        item's heaviest word, so that no θ overflows."""
        cls, n, theta, alpha = self.classes, self.world.n, self.theta, self.alpha
        synonyms = np.bincount(cls.word_class)[cls.word_class]  # the words in each word's class
        size = cls.sizes[cls.word_class]
        heaviest = listener(0, int(cls.sizes.min()), n, alpha)  # the heaviest word that does not refer
        base = np.exp(theta * (listener(0, size, n, alpha) - heaviest)) / synonyms
        owner = np.repeat(np.arange(n), np.diff(self.words.item_ptr))
        own_lex = listener(1, size[self.words.item_word], n, alpha)
        best = np.full(n, -np.inf)
        np.maximum.at(best, owner, own_lex)  # every item has a word: finite
        own = np.exp(theta * (own_lex - best[owner])) / synonyms[self.words.item_word]
        return WordSampler(self.words, base, np.exp(theta * (heaviest - best)), own)

    def _class_rows(self, classes: np.ndarray) -> np.ndarray:
        """``p_l Pr(c | ·)`` for each one-word class c: rows (len(classes), n)."""
        n, size = self.world.n, self.classes.sizes[classes]
        exponent = listener(0, size[:, None], n, self.alpha) - self._peak[None, :]
        owner, items = gather(self.classes.member_ptr, self.classes.member_item, classes)
        exponent[owner, items] = listener(1, size[owner], n, self.alpha) - self._peak[items]
        return self.p_l * np.exp(self.theta * exponent - self._log_rest[None, :])

    def literal_listener(self, words: Sequence[str]) -> np.ndarray:
        """``Pr_lex(i | l_b)`` for every item; uniform for an empty utterance."""
        if not words:
            return np.full(self.world.n, 1.0 / self.world.n)
        counts = self._counts([self.world.word_index[w] for w in words])
        return listener(counts, counts.sum(), self.world.n, self.alpha)

    def log_likelihood(self, observations: Sequence[Observation], ctx: StepContext) -> np.ndarray:
        rows = _rows_of(observations, self._rows)
        if not rows:
            return self._none
        counts = self._counts(rows)
        lex = listener(counts, counts.sum(), self.world.n, self.alpha)
        return self._log_p_l + self.theta * (lex - self._peak) - self._log_rest

    def sample(self, item: int, ctx: StepContext, rng: np.random.Generator) -> list[Observation]:
        if rng.random() >= self.p_l:
            return []
        (w,) = self._sampler.draw(np.array([item]), np.array([rng.random()]))
        return [speech([self.world.vocabulary[w]])]

    def sample_likelihoods(self, items: np.ndarray, batch: BatchContext, rng: np.random.Generator) -> np.ndarray:
        k = len(items)
        u = rng.random(2 * k)  # the words' uniform numbers, then the arrivals' (the same as two calls)
        c = self.classes.word_class[self._sampler.draw(items, u[:k])]
        return _sampled_rows(self._table, self._class_rows, c, u[k:] < self.p_l, self.p_l)

    def discrete_outcomes(self, batch: BatchContext) -> Outcomes | None:
        """Exactly what ``sample_likelihoods`` draws from, listed (the same for every context)."""
        if not self._listed:
            self._outcomes = one_word_outcomes(self.world, self.classes, self._sampler, self._class_rows, self.p_l)
            self._listed = True
        return self._outcomes

    _listed = False  # listed once; None (too many to list) is remembered too
    _outcomes: Outcomes | None = None


def classes_of(world: World, words: ItemWords) -> WordClasses:
    """The word classes of the world's vocabulary (plugins/utterances.py)."""
    rows = np.split(words.item_word, words.item_ptr[1:-1])
    return word_classes([r.tolist() for r in rows], len(world.vocabulary))


class LanguageTerms:
    """``deixis fit``'s terms for the base utterance. Per trial: the steps with no base utterance,
    and for each utterance ``l_b(i)``, how many of its words refer to each item (the base words
    the filter keeps, ``_rows_of``).

    - unigram (eq. 4.4, 4.5): ``log Pr = U log p_l + E log(1 − p_l) + H_i log(1 + α) + (K − H_i) log α
      − K log(|vocab(i)| + α|words|)`` with U utterances (E steps without one) of K words in all,
      H_i of them in vocab(i);
    - pragmatic (eq. 7.2, 7.3): each utterance's ``log p_l + θ (Pr_lex(i | l_b) − peak_i) − log_rest_i``,
      the normaliser over U counted again for each α and θ tried (``plugins/utterances.py``).

    The arrival factors (``p_l``, ``1 − p_l``) are the same for every item; p_l is estimated as the
    planner uses it (docs/model.md §5c), from the waits that did and did not bring a base utterance
    (``arrival_log_likelihood``), so the ``U log p_l + E log(1 − p_l)`` above is replaced by that.
    """

    uses_feedback = False

    def __init__(self, config: LanguageConfig, world: World, records: Records):
        self.config, self.count, self.n = config, len(records), world.n
        words = ItemWords.of(world)
        self.size = np.diff(words.item_ptr).astype(float)  # |vocab(i)|
        self.vocabulary = len(world.vocabulary)
        self.classes = classes_of(world, words) if config.model == "pragmatic" else None
        rows_of, refers = base_word_rows(world), {}
        trial, counts, lengths = [], [], []
        for t, groups in enumerate(records.trials):
            for _, observations in groups:
                rows = _rows_of(observations, rows_of)
                if not rows:
                    continue
                hits = np.zeros(world.n)
                for row in rows:
                    if row not in refers:
                        refers[row] = words.referents([row])
                    hits[refers[row]] += 1
                trial.append(t)
                counts.append(hits)
                lengths.append(len(rows))
        self.trial = np.array(trial, dtype=int)
        self.counts = np.array(counts).reshape(len(trial), world.n)  # l_b(i) per utterance
        self.lengths = np.array(lengths, dtype=float)
        self.words = np.bincount(self.trial, weights=self.lengths, minlength=self.count)
        self.hits = np.zeros((self.count, world.n))
        np.add.at(self.hits, self.trial, self.counts)
        self.waits, self.spoke = records.epochs_with(
            lambda ctx, observations: bool(_rows_of(observations, rows_of)), lambda kind: kind == "wait"
        )

    def _arrivals(self, p_l: float) -> np.ndarray:
        return arrival_log_likelihood(self.waits, self.spoke, p_l)

    def log_likelihood(self, values, interpretations) -> np.ndarray:
        alpha, p_l = values["alpha"], values["p_l"]
        if self.config.model == "unigram":
            denominator = np.log(self.size + alpha * self.vocabulary)  # (n,)
            log_in, log_out = np.log1p(alpha) - denominator, np.log(alpha) - denominator
            words = self.hits * log_in + (self.words[:, None] - self.hits) * log_out
            return words + self._arrivals(p_l)[:, None]
        assert self.classes is not None
        theta = self.config.theta
        norm = normaliser(self.classes, self.config.max_words, alpha, theta)
        lex = listener(self.counts, self.lengths[:, None], self.n, alpha)
        rows = theta * (lex - norm.peak[None, :]) - norm.log_rest[None, :]
        total = np.zeros((self.count, self.n))
        np.add.at(total, self.trial, rows)
        return total + self._arrivals(p_l)[:, None]


class Language(Modality):
    name = "language"
    reads = ("speech",)
    Config = LanguageConfig
    description = "Base utterance: FETCH unigram (4.4-4.5) or PVD pragmatic speaker (7.2-7.3)."

    def compile(self, config: LanguageConfig, context: CompileContext) -> CompiledModality:
        if config.model == "unigram":
            return UnigramLanguage(config, context.world)
        return PragmaticLanguage(config, context.world)

    def fit_parameters(self, config: LanguageConfig) -> Sequence[FitParameter]:
        """α and p_l, within the options' own bounds (α of the literal listener at most 1). The
        pragmatic speaker's θ is left as configured: with α it is weakly identified by the few
        words a trial has (both run to their bounds on the logs we tried), and the thesis set it."""
        return (
            FitParameter("alpha", 1e-6, 1.0 if config.model == "pragmatic" else 100.0),
            FitParameter("p_l", 0.0, 1.0),
        )

    def fit_terms(self, config: LanguageConfig, context: CompileContext, records: Records) -> LanguageTerms:
        return LanguageTerms(config, context.world, records)

    def check_domain(self, domain, config: LanguageConfig):
        """A pragmatic domain whose utterance set is too large to count within budget is refused here."""
        if config.model != "pragmatic":
            return
        world = World(domain, None)
        try:
            normaliser(classes_of(world, ItemWords.of(world)), config.max_words, config.alpha, config.theta)
        except UtteranceSetTooLarge as exc:
            yield (), str(exc)


@hookimpl
def register_modalities(register):
    register(Language())
