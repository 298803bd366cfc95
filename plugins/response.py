"""The ``response`` modality: yes/no answers to the robot's last question (docs/model.md §3.3).

The person reads a question about item ``j`` as being about ``k`` with the feedback
kind's interpretation ``Pr(k | j)`` (exact for point and highlight). With
``r = Pr(i_d | j)`` the probability that the question is, to the person, about i_d:

- ``fetch`` (Table 4.1, eq. 4.6): each response word is positive with probability
  ``r·0.99 + (1-r)·0.01``; ``Pr(l_r) = p_l Π p(u)``, or ``1 - p_l`` with no response.
  With no question asked, each word is positive or negative with probability 0.5.
- ``pvd`` (7.4-7.8): a response comes with probability p_r and is right for the
  person's reading with p_rc: ``Pr(yes) = p_r (r·p_rc + (1-r)(1-p_rc))``,
  ``Pr(no) = p_r - Pr(yes)``, ``Pr(none) = 1 - p_r``. A step's response is its last
  response word.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal, NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from dialog import hookimpl
from dialog.context import BatchContext, StepContext
from dialog.fit.terms import FitParameter, Records, arrival_log_likelihood, sum_by_trial
from dialog.modality import CompileContext, CompiledModality, Modality, Outcomes, frozen
from dialog.observation import Observation, speech, words_of
from dialog.world import World

# up to this many cells (kinds × n × n) the sampler keeps a table of every answer's row (3 × that)
OUTCOME_TABLE_CELLS = 1 << 18


class ResponseConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    model: Literal["fetch", "pvd"] = Field("fetch", description="FETCH's table 4.1 or PVD's reading model.")
    p_l: float = Field(0.95, ge=0.0, le=1.0, description="fetch: probability that a step has a response.")
    p_right: float = Field(0.99, ge=0.0, le=1.0, description="fetch: Pr(positive | asked about i_d) (table 4.1).")
    p_wrong: float = Field(0.01, ge=0.0, le=1.0, description="fetch: Pr(positive | asked about another item).")
    p_r: float = Field(0.6, ge=0.0, le=1.0, description="pvd: probability that a response comes.")
    p_rc: float = Field(0.999, ge=0.0, le=1.0, description="pvd: probability that a response is right.")


class _AnswerRows(NamedTuple):
    yes: np.ndarray  # log Pr(positive | i_d, q)
    no: np.ndarray  # log Pr(negative | i_d, q)
    first_yes: np.ndarray  # with FETCH's log p_l added (0 for PVD)
    first_no: np.ndarray


class CompiledResponse(CompiledModality):
    answers_questions = True

    def __init__(self, config: ResponseConfig, context: CompileContext):
        self.config, self.world = config, context.world
        # yes[kind][j, i] = Pr(positive response | i_d = i, q = (kind, j))
        self.yes: dict[str, np.ndarray] = {}
        for kind, feedback in context.feedback.items():
            r = feedback.interpretation  # r[j, i] = Pr(person reads "about j" as "about i")
            if config.model == "fetch":
                self.yes[kind] = r * config.p_right + (1 - r) * config.p_wrong
            else:
                self.yes[kind] = config.p_r * (r * config.p_rc + (1 - r) * (1 - config.p_rc))
        self._tables: dict[tuple[str, ...], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._flat: dict[tuple[str, ...], tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]] = {}
        # for log_likelihood: the log rows of the answers to each question asked, made on first
        # use (a full table would be n × n per kind and per answer), and read-only constants
        self._answer_rows: dict[tuple[str | None, int], _AnswerRows] = {}
        with np.errstate(divide="ignore"):
            self._log_p_l = float(np.log(config.p_l)) if config.model == "fetch" else 0.0
        p_none = config.p_l if config.model == "fetch" else config.p_r
        self._none = frozen(np.full(self.world.n, np.log1p(-p_none) if p_none < 1 else -np.inf))

    def _negative(self, p_pos):
        """Pr(negative | ·) from Pr(positive | ·): 1 - p (fetch, per word), p_r - p (pvd)."""
        if self.config.model == "fetch":
            return 1.0 - p_pos
        return np.maximum(self.config.p_r - p_pos, 0.0)  # never a rounding error below zero

    def _yes(self, ctx: StepContext) -> np.ndarray | None:
        """Pr(positive | i_d) for every item, or None when no question is pending."""
        q = ctx.question
        if q is None or q.kind not in self.yes:
            return None
        return self.yes[q.kind][q.item]

    def _unasked(self) -> float:
        """Pr(positive) when no question is pending: the same for every item."""
        return 0.5 if self.config.model == "fetch" else self.config.p_r / 2

    def _polarities(self, observations: Sequence[Observation]) -> list[bool]:
        pos, neg = self.world.positive_words, self.world.negative_words
        return [w in pos for w in words_of(observations) if w in pos or w in neg]

    def log_likelihood(self, observations: Sequence[Observation], ctx: StepContext) -> np.ndarray:
        answers = self._polarities(observations)
        if not answers:
            return self._none
        rows = self._rows(ctx)
        if self.config.model == "pvd":
            return rows.yes if answers[-1] else rows.no  # a step's response is its last answer word
        # fetch (eq. 4.6): p_l Π p(u); only the words said are factors, so 0 · log(0) never appears
        k = sum(answers)
        m = len(answers) - k
        log = rows.first_yes if k else rows.first_no
        more_yes, more_no = (k - 1, m) if k else (0, m - 1)
        if more_yes:
            log = log + more_yes * rows.yes
        if more_no:
            log = log + more_no * rows.no
        return log

    def _rows(self, ctx: StepContext) -> _AnswerRows:
        """The log rows of the answers for the question pending (the same for every item if none)."""
        q = ctx.question
        key = (q.kind, q.item) if q is not None and q.kind in self.yes else (None, 0)
        rows = self._answer_rows.get(key)
        if rows is None:
            p_pos = self.yes[key[0]][key[1]] if key[0] is not None else np.full(self.world.n, self._unasked())
            with np.errstate(divide="ignore"):
                yes, no = np.log(p_pos), np.log(self._negative(p_pos))
            rows = _AnswerRows(*(frozen(r) for r in (yes, no, self._log_p_l + yes, self._log_p_l + no)))
            self._answer_rows[key] = rows
        return rows

    def _outcome_rows(self, p_pos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Likelihood rows of a positive, a negative and no answer, given Pr(positive | i_d) rows."""
        c = self.config
        if c.model == "fetch":
            return c.p_l * p_pos, c.p_l * (1 - p_pos), np.full_like(p_pos, 1 - c.p_l)
        return p_pos, self._negative(p_pos), np.full_like(p_pos, 1 - c.p_r)

    def sample(self, item: int, ctx: StepContext, rng: np.random.Generator) -> list[Observation]:
        yes = self._yes(ctx)
        p_pos = self._unasked() if yes is None else yes[item]
        pos, neg, _ = self._outcome_rows(np.array([p_pos]))
        u = rng.random()
        if u < pos[0]:
            return [speech([self.world.domain.response_words.positive[0]])]
        if u < pos[0] + neg[0]:
            return [speech([self.world.domain.response_words.negative[0]])]
        return []

    def sample_likelihoods(self, items: np.ndarray, batch: BatchContext, rng: np.random.Generator) -> np.ndarray:
        """One-word responses (4.3.3): each row is the likelihood of yes, no or nothing.

        With no question pending an answer says nothing about the item, so those rows are constants
        (no n × n table for them, which a 10,000-item domain could not hold). With few items every
        row comes from one table of the rows of each answer to each question (and to none).
        """
        tabled = self.sample_likelihood_table(items, batch, rng)
        if tabled is not None:
            table, index = tabled
            return table.take(index, axis=0)
        u = rng.random(len(items))
        n = self.world.n
        asked = batch.kind >= 0
        (yes,), (no,), (none,) = self._outcome_rows(np.array([self._unasked()]))
        rows = np.empty((len(items), n))
        if not asked.all():
            said = u[~asked]
            rows[~asked] = np.where(said < yes, yes, np.where(said < yes + no, no, none))[:, None]
        if asked.any():
            positive, either, negative = self._batch_tables(batch.kinds)
            kind, about = batch.kind[asked], batch.item[asked]
            pos, both = positive[kind, about], either[kind, about]  # (m, n)
            r, wanted = np.arange(len(kind)), items[asked]
            said_yes = (u[asked] < pos[r, wanted])[:, None]
            said_no = (u[asked] < both[r, wanted])[:, None]
            rows[asked] = np.where(said_yes, pos, np.where(said_no, negative[kind, about], none))
        return rows

    def sample_likelihood_table(
        self, items: np.ndarray, batch: BatchContext, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """``sample_likelihoods``' rows as a table and their places in it, when every answer's row to
        every question (and to none) fits one table (``_flat_tables``): each row a distinct one, so
        that the planners reduce a row they meet twice (no answer, the same to every question) once."""
        n = self.world.n
        if len(batch.kinds) * n * n > OUTCOME_TABLE_CELLS:
            return None
        u = rng.random(len(items))
        bounds, (table, place) = self._flat_tables(batch.kinds)
        first_cell, first_row = self._questions(batch, len(bounds[0]) // n - 1)
        # the outcome, 0 yes, 1 no, 2 none (u < Pr(yes), else u < Pr(yes or no)), then its row; the
        # comparisons added as bytes (0 to 2), an eighth of the memory of integers
        outcome = np.add.reduce(u >= bounds.take(first_cell + items, axis=1), axis=0, dtype=np.int8)
        return table, place.take(first_row + outcome)

    def _questions(self, batch: BatchContext, unasked: int) -> tuple[np.ndarray, np.ndarray]:
        """Per row of ``batch``, where its question's cells begin in ``_flat_tables`` (question × n)
        and its rows (question × 3); the question is ``unasked`` where none is pending. Worked out
        once per group where the rows come in groups (a planner's level), and kept with the batch:
        a planner's levels recur."""
        found = batch.derived.get(self)
        if found is None:
            n, groups = self.world.n, batch if batch.groups is None else batch.groups
            question = np.where(groups.kind >= 0, groups.kind * n + groups.item, unasked)
            cells, rows = question * n, question * 3
            if groups is not batch:
                cells, rows = cells.repeat(batch.repeats), rows.repeat(batch.repeats)
            found = batch.derived[self] = (cells, rows)
        return found

    def _flat_tables(self, kinds: tuple[str, ...]) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """``_batch_tables`` with the unasked question appended as the last, flattened: Pr(yes) and
        Pr(yes or no) per (question, item) cell as the two rows of one array, and the rows of a yes,
        a no and none per question, as the distinct rows (read-only) and each one's place among them."""
        tables = self._flat.get(kinds)
        if tables is None:
            positive, either, negative = self._batch_tables(kinds)
            n = self.world.n
            (yes,), (no,), (none,) = self._outcome_rows(np.array([self._unasked()]))
            pos = np.concatenate([positive.reshape(-1, n), np.full((1, n), yes)])
            both = np.concatenate([either.reshape(-1, n), np.full((1, n), yes + no)])
            neg = np.concatenate([negative.reshape(-1, n), np.full((1, n), no)])
            rows = np.stack([pos, neg, np.full_like(pos, none)], axis=1).reshape(-1, n)
            distinct, place = np.unique(rows, axis=0, return_inverse=True)
            flat = np.stack([pos.reshape(-1), both.reshape(-1)])
            tables = self._flat[kinds] = (flat, (frozen(distinct), place.reshape(-1)))
        return tables

    def discrete_outcomes(self, batch: BatchContext) -> Outcomes:
        """No answer, a yes or a no (one-word responses, 4.3.3) in every context row: exact."""
        (yes,), (no,), (none,) = self._outcome_rows(np.array([self._unasked()]))
        rows = np.empty((len(batch), 3, self.world.n))
        rows[:, 0] = none
        asked = batch.kind >= 0
        rows[~asked, 1], rows[~asked, 2] = yes, no  # no question pending: the same for every item
        if asked.any():
            positive, _, negative = self._batch_tables(batch.kinds)
            kind, about = batch.kind[asked], batch.item[asked]
            rows[asked, 1], rows[asked, 2] = positive[kind, about], negative[kind, about]
        return Outcomes(rows, rows)

    def _batch_tables(self, kinds: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Likelihood tables of a positive answer, of any answer and of a negative one, as
        (kinds, n, n) indexed by (kind, item asked about)."""
        cached = self._tables.get(kinds)
        if cached is None:
            p_pos = np.stack([self.yes[k] for k in kinds]) if kinds else np.empty((0, self.world.n, self.world.n))
            positive, negative, _ = self._outcome_rows(p_pos)
            cached = self._tables[kinds] = (positive, positive + negative, negative)
        return cached


class ResponseTerms:
    """``deixis fit``'s terms for the response (eq. 4.6; 7.7, 7.8 with Pr(k | j) of 7.4-7.6).

    Each answered step's question (kind, item) and answer words, as the filter reads them (PVD: a
    step's last answer word; FETCH: every one), give the item-dependent factors: PVD
    ``p_rc`` or ``1 − p_rc`` for the person's reading of the question, FETCH ``p_right`` or
    ``p_wrong`` per word. The interpretations are those of the feedback kinds' values being
    tried, so a look's w0 and w1 are fitted from the answers to looks.

    **Decision** (docs/fitting.md): the arrival probability (PVD p_r, FETCH p_l) is estimated per
    question, ``Y log p + (A − Y) log(1 − p)`` for A questions of which Y were answered before the
    robot asked again, not per step: it is the chance that a question gets an answer ("a response
    comes with probability p_r", 7.3.2), and the filter's "no answer" factor, common to every
    item, carries no evidence about the item. Counting every silent step as a question unanswered would
    teach the robot that asking never pays. Answers with no question pending favour no item and
    are left out.
    """

    uses_feedback = True

    def __init__(self, config: ResponseConfig, world: World, kinds: Sequence[str], records: Records):
        self.model, self.count, self.n = config.model, len(records), world.n
        self.kinds = tuple(kinds)
        trial, kind, about, yes, no = [], [], [], [], []  # one row per step answering a question
        for t, groups in enumerate(records.trials):
            for ctx, observations in groups:
                answers = self._polarities(world, observations)
                q = ctx.question
                if not answers or q is None or q.kind not in self.kinds:
                    continue
                if config.model == "pvd":
                    answers = answers[-1:]
                trial.append(t)
                kind.append(self.kinds.index(q.kind))
                about.append(q.item)
                yes.append(sum(answers))
                no.append(len(answers) - sum(answers))
        self.trial, self.kind, self.about = np.array(trial, int), np.array(kind, int), np.array(about, int)
        self.yes, self.no = np.array(yes, float), np.array(no, float)
        self.asked, self.answered = self._questions(records, world)

    def _questions(self, records: Records, world: World) -> tuple[np.ndarray, np.ndarray]:
        """Per trial: the questions asked (epochs a question opened, ended by a decision), and how
        many of them were answered before the robot asked again (an answer in any later epoch, as
        the filter reads it with its question, docs/model.md §5d)."""
        asked, answered = np.zeros(self.count), np.zeros(self.count)
        for t, (groups, epochs, openers) in enumerate(
            zip(records.trials, records.epochs, records.openers, strict=True)
        ):
            questions = [e for e, kind in enumerate(openers) if kind in self.kinds]
            asked[t] = len(questions)
            got = set()
            for (ctx, observations), e in zip(groups, epochs, strict=True):
                if e >= 0 and ctx.question is not None and self._polarities(world, observations):
                    before = [q for q in questions if q <= e]
                    if before:
                        got.add(before[-1])
            answered[t] = len(got)
        return asked, answered

    @staticmethod
    def _polarities(world: World, observations) -> list[bool]:
        positive, negative = world.positive_words, world.negative_words
        return [w in positive for w in words_of(observations) if w in positive or w in negative]

    def _reading(self, interpretations) -> np.ndarray:
        """``Pr(i_d | j)`` for every answered step's question (rows, n)."""
        rows = np.zeros((len(self.trial), self.n))
        for k, name in enumerate(self.kinds):
            mine = self.kind == k
            if mine.any():
                rows[mine] = interpretations[name][self.about[mine]]
        return rows

    def _arrivals(self, p: float) -> np.ndarray:
        return arrival_log_likelihood(self.asked, self.answered, p)

    def log_likelihood(self, values, interpretations) -> np.ndarray:
        r = self._reading(interpretations)
        with np.errstate(divide="ignore"):
            if self.model == "pvd":
                p_rc = values["p_rc"]
                right = np.where(self.yes[:, None] > 0, p_rc, 1 - p_rc)  # Pr(the answer | read as i_d)
                answered = np.log(r * right + (1 - r) * (1 - right))
                arrivals = self._arrivals(values["p_r"])
            else:
                p_right, p_wrong = values["p_right"], values["p_wrong"]
                p_pos = r * p_right + (1 - r) * p_wrong
                yes = np.where(self.yes[:, None] > 0, self.yes[:, None] * np.log(p_pos), 0.0)
                answered = yes + np.where(self.no[:, None] > 0, self.no[:, None] * np.log1p(-p_pos), 0.0)
                arrivals = self._arrivals(values["p_l"])
        return sum_by_trial(self.trial, answered, self.count) + arrivals[:, None]


class Response(Modality):
    name = "response"
    reads = ("speech",)
    Config = ResponseConfig
    description = "Response utterance l_r: yes/no to the last question (table 4.1; 7.4-7.8)."

    def compile(self, config: ResponseConfig, context: CompileContext) -> CompiledModality:
        return CompiledResponse(config, context)

    def fit_parameters(self, config: ResponseConfig) -> Sequence[FitParameter]:
        names = ("p_r", "p_rc") if config.model == "pvd" else ("p_l", "p_right", "p_wrong")
        return tuple(FitParameter(name, 0.0, 1.0) for name in names)

    def fit_terms(self, config: ResponseConfig, context: CompileContext, records: Records) -> ResponseTerms:
        return ResponseTerms(config, context.world, tuple(context.feedback), records)


@hookimpl
def register_modalities(register):
    register(Response())
