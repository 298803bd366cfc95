"""Many simulated trials in lockstep: the same trials as ``dialog.sim.trial``, as arrays.

``TrialRunner`` runs one trial at a time through Python objects (the person's heap of
words, ``Observation`` objects, ``BeliefFilter.step``, ``Floor``, one planning tree per
decision). Here a block of trials runs tick by tick at once: beliefs are a trials × items
matrix of logs, the simple person (``dialog.sim.person``) is a set of arrays (its words in a
queue per trial, its held gestures, its answers), and so is the realistic one
(``dialog.sim.realistic``: its eyes' plans in ``dialog.sim.eye_plans``, its participants'
offsets, its drifting gestures at the skeleton tracker's rate), the rules of a turn (``dialog.turns.Floor``)
are arrays too, and the planner decides for every trial that may decide at a tick in one
call (sparse sampling's tree is already vectorised over a level's rows: the trials are more
rows, ``SparseSamplingPolicy.q_values``).

It is the same process, step for step: the same tick grid, the same order within a tick
(the person's observations, the filter, the turn, the decision, the person told of it, the
end), the same draws from the same distributions. Only the random streams differ: one
generator per block (``SeedSequence(seed, spawn_key=(start, stop, 3))``) instead of one per
trial, so a trial's numbers are not the per-trial runner's, but their distribution is
(``tests/test_lockstep.py`` compares the two). The runner hands out blocks of ``BLOCK``
trials aligned to its multiples, so the same seed gives the same numbers whatever the
workers; runs of fewer than ``LOCKSTEP_MIN_TRIALS`` go trial by trial.

The belief update uses that the built-in modalities FETCH uses are sums of one term per
observation (eq. 4.3: the words' unigram factors, eq. 4.5; the answers' factors, eq. 4.6;
the rays' Gaussians, eq. 4.7), and that the terms common to every item (``p_l``, ``1 - p_g``)
cancel when the belief is normalised (docs/model.md §5c): each word's and answer's row is
looked up in a table made once from the modality's own ``log_likelihood``, each ray's row
comes from the modality's ``joint_ray_rows``. ``lockstep_problem`` says why a run cannot
go in lockstep (a third-party modality, PVD's pragmatic speaker or last-word responses,
a person other than the simple and the realistic one, gaze the person makes that a tracker
reports, a solver other than sparse sampling and the baselines, a transition that moves the
belief): such a run uses ``TrialRunner``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dialog.context import BatchContext, Question, StepContext
from dialog.filter import normalised_rows
from dialog.model import DialogModel
from dialog.observation import item_words, speech
from dialog.rowwise import row_max, row_min, row_sum
from dialog.sim.arrays import cells, nonzero_2d, run_sums, whole_runs
from dialog.sim.config import SimulationConfig
from dialog.sim.eye_plans import EyePlans
from dialog.sim.participants import participant_rng, participant_size
from dialog.sim.rays import RayMaker, offset_rows
from dialog.sim.realistic import drift_frames, participant_offsets, same_kind
from dialog.sim.speech import Speaker
from dialog.sim.trial import silence_is_neutral
from dialog.solver import TIE
from dialog.turns import EPSILON, TurnRules

BLOCK = 32768  # trials per lockstep block: a tick's array calls shared by many (measured: docs/performance.md)
# fewer trials than this run one by one (``dialog.sim.runner``): the lockstep gains little on them, and
# each keeps its own numbers whatever the size of the run
LOCKSTEP_MIN_TRIALS = 256
# a tick's gesture frames go through the ray model in chunks of about this many, whose arrays stay in the
# cache: the block's trials point together at first (26,000 frames a tick), and then a chunk costs 40 % less
RAY_CHUNK_FRAMES = 4096
EMPTY = -1  # no word
PEOPLE = ("simple", "realistic")  # the simulated people the lockstep has as arrays


def lockstep_problem(model: DialogModel, policy, person: str, clock: str) -> str | None:
    """Why trials of this model, policy and person cannot run in lockstep, or None when they can."""
    from plugins.language import UnigramLanguage
    from plugins.pointing import CompiledRay
    from plugins.response import CompiledResponse
    from plugins.solvers.baselines import ThresholdPolicy
    from plugins.solvers.sparse_sampling import SparseSamplingPolicy

    if person not in PEOPLE:
        return f"the {person} person"
    if type(policy) not in (SparseSamplingPolicy, ThresholdPolicy):
        return f"the policy {type(policy).__name__}"
    if not silence_is_neutral(model):
        return "a step with no observation moves the belief"
    for name, modality in model.modalities.items():  # the built-in classes themselves, not subclasses
        kind = type(modality)
        if kind is UnigramLanguage:
            continue
        if isinstance(modality, CompiledResponse) and kind is CompiledResponse and modality.config.model == "fetch":
            continue
        if isinstance(modality, CompiledRay) and kind is CompiledRay and modality.kind == "gesture":
            continue
        return f"the modality {name!r} ({kind.__name__})"
    config = SimulationConfig.model_validate(model.domain.simulation)
    if config.gaze.enabled and model.world.spatial:
        return "the person's gaze"
    if clock not in ("start", "heard"):
        return f"the clock {clock!r}"
    return None


def lockstep_for(model: DialogModel, policy, config: SimulationConfig, rules: TurnRules, person: str, clock: str):
    """A ``Lockstep`` for these trials, or None when they must run one by one (``lockstep_problem``)."""
    if lockstep_problem(model, policy, person, clock) is not None:
        return None
    return Lockstep(model, policy, config, rules, clock, person)


@dataclass(frozen=True)
class Rows:
    """One row per trial of a block, as ``dialog.sim.runner.Trials`` holds them."""

    desired: np.ndarray
    picked: np.ndarray
    time_s: np.ndarray
    questions: np.ndarray


class WordTable:
    """Every word the person can say or the recogniser report, by code: the domain's words first
    (sorted, as ``Speaker.domain_words``), then the carrier phrases' and out-of-vocabulary words.
    Per code, its row in each speech modality (made with the modality's ``log_likelihood``,
    relative to item 0: what every item shares cancels) and its polarity as an answer."""

    def __init__(self, model: DialogModel, speaker: Speaker, config: SimulationConfig):
        from plugins.language import UnigramLanguage
        from plugins.response import CompiledResponse

        request = config.request
        extra = [*request.carrier.split(), *request.deictic.split(), *request.relational.split()]
        extra += list(speaker.out_of_vocabulary)
        words = list(speaker.domain_words)
        words += [w for w in dict.fromkeys(extra) if w not in set(words)]
        self.words = words
        self.code = {w: k for k, w in enumerate(words)}
        self.domain = len(speaker.domain_words)
        self.oov = np.array([self.code[w] for w in speaker.out_of_vocabulary])
        n = model.world.n
        world = model.world
        self.polarity = np.array(
            [1 if w in world.positive_words else -1 if w in world.negative_words else 0 for w in words]
        )
        # ``heard_in``: a word of an item's vocabulary, read by some modality (one no modality reads is ignored)
        heard = any("speech" in kinds for kinds in model.reads.values())
        self.names_item = np.array([heard and bool(item_words([speech([w])], world)) for w in words])
        self.language = np.zeros((len(words), n))
        self.kinds = model.feedback_kinds
        # answer rows per (kind, item asked about): [kind, item, 0] a positive word's, [..., 1] a negative's
        self.answers = np.zeros((len(self.kinds), n, 2, n))
        positive = world.domain.response_words.positive[0]
        negative = world.domain.response_words.negative[0]
        for modality in model.modalities.values():
            if type(modality) is UnigramLanguage:
                for k, w in enumerate(words):
                    self.language[k] += _relative(modality.log_likelihood([speech([w])], StepContext()))
            elif type(modality) is CompiledResponse:
                for a, kind in enumerate(self.kinds):
                    for j in range(n):
                        ctx = StepContext(Question(kind, j), 0.0)
                        self.answers[a, j, 0] += _relative(modality.log_likelihood([speech([positive])], ctx))
                        self.answers[a, j, 1] += _relative(modality.log_likelihood([speech([negative])], ctx))


def _relative(row: np.ndarray) -> np.ndarray:
    """A log-likelihood row less its first entry (a constant, which normalising removes)."""
    row = np.asarray(row, dtype=float)
    return row - row[0] if np.isfinite(row[0]) else row


class Lockstep:
    """Runs blocks of trials of one model, policy and person (``lockstep_problem`` is None).

    The realistic person (``dialog.sim.realistic``) differs from the simple one here in three things:
    its eyes (``dialog.sim.eye_plans``), which set when each request's speech begins; its pointing at
    the skeleton tracker's rate, with the participant's own offset and a drift within each gesture;
    and its participants, whose offsets come from ``participant_rng`` as the per-trial runner's do.
    """

    def __init__(self, model: DialogModel, policy, config: SimulationConfig, rules: TurnRules, clock: str, person: str):
        from plugins.pointing import CompiledRay
        from plugins.solvers.sparse_sampling import SparseSamplingPolicy

        self.model, self.policy, self.config, self.rules, self.clock = model, policy, config, rules, clock
        self.realistic = person == "realistic"
        world = self.world = model.world
        self.n = world.n
        self.rate_hz = model.domain.rate_hz
        self.timeout_s = config.timeout_s
        self.speaker = Speaker(world, config)
        self.words = WordTable(model, self.speaker, config)
        self.sparse = isinstance(policy, SparseSamplingPolicy)
        self.kinds = self.words.kinds  # ``model.feedback_kinds``, the planner's order
        self.gesture = next((m for m in model.modalities.values() if type(m) is CompiledRay), None)
        g = config.gesture
        self.pointing = RayMaker(world, g, "gesture") if world.spatial and g.enabled else None
        self.frame_period = 1.0 / (config.realistic.gesture.frame_hz if self.realistic else g.frame_hz)
        self.moves_eyes = self.realistic and world.spatial  # eyes whose plans set when speech begins
        if self.moves_eyes:
            kinds = same_kind(world)
            self.others = np.full((self.n, max(map(len, kinds))), EMPTY, dtype=np.int64)
            for i, k in enumerate(kinds):
                self.others[i, : len(k)] = k
        if self.pointing is not None and self.gesture is not None:
            self.ray_origin = tuple(map(float, self.pointing.origin))
        if self.pointing is not None:
            self.horizontal = np.array([basis[0] for basis in self.pointing.bases])
            self.up = np.array([basis[1] for basis in self.pointing.bases])
        self._item_tables()

    def _item_tables(self) -> None:
        """The person's vocabulary per item as codes, with Zipf weights, and each item's landmark."""
        sp, code = self.speaker, self.words.code
        width = max(len(v) for v in sp.vocabularies)
        self.vocab = np.zeros((self.n, width), dtype=np.int64)
        self.weights = np.zeros((self.n, width))
        self.vocab_len = np.array([len(v) for v in sp.vocabularies])
        for i, v in enumerate(sp.vocabularies):
            self.vocab[i, : len(v)] = [code[w] for w in v]
            self.weights[i, : len(v)] = sp.weights[i]
        self.landmark = np.array(
            [EMPTY if k is None else code[sp.vocabularies[k][0]] for k in sp.landmarks], dtype=np.int64
        )
        r = self.config.request
        self.carrier = np.array([code[w] for w in r.carrier.split()])
        self.deictic = np.array([code[w] for w in r.deictic.split()])
        self.relational = np.array([code[w] for w in r.relational.split()])
        self.word_counts = np.cumsum(r.word_counts)
        feedback = self.model.feedback
        self.interpretation = np.stack([feedback[k].interpretation for k in self.kinds]) if self.kinds else None
        self.question_s = np.array([self.rules.question_s[k] for k in self.kinds])
        self.listen_s = np.array([self.rules.listen_s[k] for k in self.kinds])
        if self.pointing is not None:
            self.jitter = self.config.gesture.jitter_sd_per_m * self.pointing.distances

    def tick_of(self, time: float) -> int:
        return math.ceil(time * self.rate_hz - EPSILON * self.rate_hz)

    def run(self, start: int, stop: int, seed: int) -> Rows:
        """Trials ``start`` to ``stop`` in one block: trial k wants item ``k mod n``; the block's
        numbers come from ``SeedSequence(seed, spawn_key=(start, stop, 3))``."""
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(start, stop, 3)))
        if self.sparse:
            self.policy.reseed(rng)
        desired = np.arange(start, stop) % self.n
        return _Block(self, desired, rng, self.pointing_offsets(start, stop, seed)).run()

    def pointing_offsets(self, start: int, stop: int, seed: int) -> np.ndarray:
        """Each trial's participant's pointing offset (trials × 2): the realistic person's, drawn as
        ``RealisticPerson.meet`` draws it from the participant's own generator; the simple person's: none."""
        offsets = np.zeros((stop - start, 2))
        if not self.realistic:
            return offsets
        size = participant_size(self.n)
        for p in range(start // size, (stop - 1) // size + 1):
            pointing = participant_offsets(self.config.realistic, participant_rng(seed, p))[1]
            offsets[max(p * size, start) - start : min((p + 1) * size, stop) - start] = pointing
        return offsets

    def rows(self, indices: range, seed: int) -> np.ndarray:
        """The rows (desired, picked, time_s, questions) of trials ``indices``, in blocks of at most
        ``BLOCK`` aligned to multiples of it (``dialog.sim.runner.chunks`` hands out such blocks)."""
        out = np.empty((len(indices), 4))
        start, stop = indices.start, indices.stop
        at = start
        while at < stop:
            end = min(stop, (at // BLOCK + 1) * BLOCK)
            block = self.run(at, end, seed)
            r = slice(at - start, end - start)
            out[r, 0], out[r, 1], out[r, 2], out[r, 3] = block.desired, block.picked, block.time_s, block.questions
            at = end
        return out


class _Block:
    """The state of one block of trials, and the tick loop that advances it.

    Each kind of event has an array of when it is next due per trial (inf: not before something
    else happens), so that a tick costs a few comparisons over the block and then work only for
    the trials something happens to: ``repeat_at`` (the person repeats the request),
    ``next_word`` (a recognised word arrives), ``g_next`` (a gesture frame is made), ``decide_at``
    (the robot may decide: ``Floor.may_decide``) and ``end_at`` (a pick is carried out).
    """

    def __init__(self, ls: Lockstep, desired: np.ndarray, rng: np.random.Generator, pointing_offset: np.ndarray):
        self.ls, self.rng = ls, rng
        b, n = len(desired), ls.n
        self.b = b
        self.desired = desired
        self.pointing_offset = pointing_offset  # (b, 2): the participant's, held for the session
        self.eyes = None
        if ls.moves_eyes:
            world = ls.world
            targets = np.vstack([world.positions, world.face])
            self.eyes = EyePlans(world.head, targets, ls.config.realistic.gaze, ls.config.gaze.drawn_s, b)
            self.eyes.begin(np.arange(b))
        self.log = np.full((b, n), -np.log(n))
        # the person
        self.speech_end = np.zeros(b)
        self.question_end = np.full(b, -np.inf)
        self.repeat_at = np.full(b, np.inf)
        self.item_words = np.zeros(b, dtype=np.int64)
        capacity = 32
        self.q_time = np.full((b, capacity), np.inf)  # the words' arrivals, in order, per trial
        self.q_word = np.zeros((b, capacity), dtype=np.int64)
        self.q_made = np.zeros((b, capacity))
        self.head = np.zeros(b, dtype=np.int64)
        self.tail = np.zeros(b, dtype=np.int64)
        self.next_word = np.full(b, np.inf)
        self.g_next = np.full((b, 1), np.inf)  # held gestures, a column each (more when they overlap)
        self.g_end = np.full((b, 1), -np.inf)
        self.g_aim = np.zeros((b, 1, 2))
        self.g_drift = np.full((b, 1, 2), np.nan)  # the realistic person's drift at the last frame (none yet)
        # the questions asked: times, kinds, items (the context an answer was made in, §5d)
        self.a_time = np.full((b, 8), np.inf)
        self.a_kind = np.zeros((b, 8), dtype=np.int64)
        self.a_item = np.zeros((b, 8), dtype=np.int64)
        self.asked = np.zeros(b, dtype=np.int64)
        # the floor (dialog.turns.Floor, streamed sensors: never turn-based)
        self.addressed = np.zeros(b, dtype=bool)
        self.action_end = np.zeros(b)
        self.busy_until = np.zeros(b)
        self.decide_at = np.full(b, np.inf)
        self.end_at = np.full(b, np.inf)
        self.listening = np.zeros(b, dtype=bool)
        self.picked = np.full(b, EMPTY, dtype=np.int64)
        self.opened = np.zeros(b) if ls.clock == "start" else np.full(b, np.nan)
        # results
        self.live = np.ones(b, dtype=bool)
        self.result_picked = np.full(b, EMPTY, dtype=np.int64)
        self.result_time = np.zeros(b)
        self.questions = np.zeros(b, dtype=np.int64)
        # one tick's evidence per modality, and what it held (cleared at the rows it touched)
        self.lang = np.zeros((b, n))
        self.resp = np.zeros((b, n))
        self.gest = np.zeros((b, n))
        self.touched = np.zeros(b, dtype=bool)
        self.speech_seen = np.zeros(b, dtype=bool)
        self.named = np.zeros(b, dtype=bool)  # an item's word was heard
        self.answer_seen = np.zeros(b, dtype=bool)
        self.gesture_seen = np.zeros(b, dtype=bool)
        self.near = np.zeros(b, dtype=bool)  # a heeded frame within the gesture's threshold of an item
        self.request(np.arange(b), np.zeros(b), first=True)

    # the person ---------------------------------------------------------------------
    def request(self, rows: np.ndarray, start: np.ndarray, first: bool) -> None:
        """``Speaker.request`` and ``SimulatedPerson._request`` for the trials ``rows``."""
        ls, rng, m = self.ls, self.rng, len(rows)
        if m == 0:
            return
        c = ls.config.request
        items = self.desired[rows]
        u = rng.random((6, m))
        deictic = (u[0] < c.p_deictic_only) if first else np.zeros(m, dtype=bool)
        if first:
            count = 1 + np.searchsorted(ls.word_counts, u[1], side="right")
        else:
            count = self.item_words[rows] + 1
        count = np.minimum(np.minimum(count, 3), ls.vocab_len[items])
        count[deictic] = 0
        # item words without replacement, each ∝ its Zipf weight among those left (Speaker.item_words)
        weights = ls.weights.take(items, axis=0)
        chosen = np.full((m, 3), EMPTY, dtype=np.int64)
        for d in range(int(count.max(initial=0))):
            cumulative = weights.cumsum(axis=1)
            x = u[2 + d] * cumulative[:, -1]
            k = np.minimum(row_sum(cumulative <= x[:, None]), ls.vocab_len[items] - 1)
            take = count > d
            chosen[take, d] = ls.vocab[items[take], k[take]]
            weights[take.nonzero()[0], k[take]] = 0.0
        relational = (ls.landmark[items] != EMPTY) & (u[5] < c.p_relational) & ~deictic
        carrier, rel = len(ls.carrier), len(ls.relational)
        length = np.where(deictic, len(ls.deictic), carrier + count + relational * (rel + 1))
        width = max(len(ls.deictic), carrier + 3 + rel + 1)
        words = np.full((m, width), EMPTY, dtype=np.int64)
        words[:, :carrier] = ls.carrier
        words[deictic, : len(ls.deictic)] = ls.deictic
        r_idx, c_idx = nonzero_2d((np.arange(3)[None, :] < count[:, None]) & ~deictic[:, None])
        words[r_idx, carrier + c_idx] = chosen[r_idx, c_idx]
        phrased = relational.nonzero()[0]  # the landmark phrase after the item words
        at = carrier + count[phrased]
        for j, word in enumerate(ls.relational):
            words[phrased, at + j] = word
        words[phrased, at + rel] = ls.landmark[items[phrased]]
        self.item_words[rows] = count
        referring = np.where(deictic, len(ls.deictic) - 1, carrier)
        lead = referring / ls.config.speech.words_per_s  # the words before the one that refers
        if self.eyes is not None:  # the realistic person names the item when the eyes allow
            start = self.eyes.request(rows, items, ls.others[items], start, start + lead, rng) - lead
        self.say(rows, words, length, start)
        if ls.pointing is not None:
            g = ls.config.gesture
            points = rng.random(m) < g.p_point
            stroke = start + lead + g.onset_s
            self.point(rows[points], stroke[points], g.hold_s)

    def say(self, rows: np.ndarray, words: np.ndarray, length: np.ndarray, start: np.ndarray) -> None:
        """``Speaker.say``: each word after the last, through the recogniser, queued to arrive."""
        s = self.ls.config.speech
        width = words.shape[1]
        heard = self.recognise(words)
        duration = 1.0 / s.words_per_s
        starts = start[:, None] + np.arange(width)[None, :] * duration
        ends = start[:, None] + (np.arange(width)[None, :] + 1) * duration
        keep = (np.arange(width)[None, :] < length[:, None]) & (heard != EMPTY)
        self.push(rows, keep, heard, ends + s.asr_delay_s, starts)
        self.speech_end[rows] = np.maximum(self.speech_end[rows], start + length * duration)
        self._repeat(rows)

    def _repeat(self, rows: np.ndarray) -> None:
        """When the trials ``rows`` repeat the request if nothing more is said or asked."""
        self.repeat_at[rows] = (
            np.maximum(self.speech_end[rows], self.question_end[rows]) + self.ls.config.repeat_after_s
        )

    def recognise(self, words: np.ndarray) -> np.ndarray:
        """``Speaker.recognise`` for every word: itself, dropped (EMPTY), or another word."""
        s = self.ls.config.speech
        table = self.ls.words
        u = self.rng.random((4, *words.shape))
        wrong = u[0] < s.word_error_rate
        dropped = wrong & (u[1] < s.deletion_share)
        inside = words < table.domain  # a domain word: every other domain word may replace it
        others = np.where(inside, table.domain - 1, table.domain)
        replaced = wrong & ~dropped & (u[2] < s.in_vocabulary_share) & (others > 0)
        r = np.minimum((u[3] * others).astype(np.int64), np.maximum(others - 1, 0))
        replacement = np.where(inside & (r >= words), r + 1, r)
        oov = table.oov[np.minimum((u[3] * len(table.oov)).astype(np.int64), len(table.oov) - 1)]
        heard = np.where(replaced, replacement, np.where(wrong, oov, words))
        heard[dropped] = EMPTY
        return np.where(words == EMPTY, EMPTY, heard)

    def push(self, rows, keep, words, arrivals, made) -> None:
        """Queue each row's kept words (in order) behind the trial's others."""
        counts = row_sum(keep)
        need = int((self.tail[rows] + counts).max(initial=0)) + 1  # and one unfilled slot (inf) behind
        if need > self.q_time.shape[1]:
            self._grow(need)
        kept = keep.ravel().nonzero()[0]
        r_idx = kept // keep.shape[1]
        at = cells(self.q_time, rows[r_idx], self.tail[rows][r_idx] + (keep.cumsum(axis=1) - 1).take(kept))
        self.q_time.put(at, arrivals.take(kept))
        self.q_word.put(at, words.take(kept))
        self.q_made.put(at, made.take(kept))
        self.tail[rows] += counts
        self.next_word[rows] = self.q_time.take(cells(self.q_time, rows, self.head[rows]))

    def _grow(self, need: int) -> None:
        size = max(need, 2 * self.q_time.shape[1])
        pad = size - self.q_time.shape[1]
        self.q_time = np.pad(self.q_time, ((0, 0), (0, pad)), constant_values=np.inf)
        self.q_word = np.pad(self.q_word, ((0, 0), (0, pad)))
        self.q_made = np.pad(self.q_made, ((0, 0), (0, pad)))

    def point(self, rows: np.ndarray, stroke: np.ndarray, hold: float) -> None:
        """``RayMaker.segment``: a held gesture at the desired item from ``stroke``, in a free column."""
        if not len(rows):
            return
        free = ~np.isfinite(self.g_next[rows])
        if not free.any(axis=1).all():  # a gesture while another is held: one column more
            self.g_next = np.pad(self.g_next, ((0, 0), (0, 1)), constant_values=np.inf)
            self.g_end = np.pad(self.g_end, ((0, 0), (0, 1)), constant_values=-np.inf)
            self.g_aim = np.pad(self.g_aim, ((0, 0), (0, 1), (0, 0)))
            self.g_drift = np.pad(self.g_drift, ((0, 0), (0, 1), (0, 0)), constant_values=np.nan)
            free = ~np.isfinite(self.g_next[rows])
        column = free.argmax(axis=1)
        aim_sd = self.ls.config.gesture.aim_sd
        aim = self.rng.normal(0.0, aim_sd / np.sqrt(2.0), (len(rows), 2))
        self.g_aim[rows, column] = aim + self.pointing_offset[rows]  # the participant's offset lasts it too
        self.g_drift[rows, column] = np.nan
        end = stroke + hold
        self.g_next[rows, column] = np.where(stroke < end, stroke, np.inf)
        self.g_end[rows, column] = end

    def robot_acted(self, rows: np.ndarray, kind: np.ndarray, item: np.ndarray, now: float) -> None:
        """``SimulatedPerson.robot_acted`` for questions: read, answer for the reading, maybe refine."""
        ls, rng = self.ls, self.rng
        m = len(rows)
        if not m:
            return
        u = rng.random((4, m))
        assert ls.interpretation is not None  # a question was asked: the model has a feedback kind
        cumulative = ls.interpretation[kind, item].cumsum(axis=1)  # (m, n)
        reading = np.minimum(row_sum(cumulative <= (u[0] * cumulative[:, -1])[:, None]), ls.n - 1)
        if self.eyes is not None:
            self.eyes.attend(rows, reading, self.desired[rows], now, rng)
        end = now + ls.question_s[kind]
        self.question_end[rows] = np.maximum(self.question_end[rows], end)
        self._repeat(rows)
        a = ls.config.answer
        respond = u[1] < a.p_respond
        yes = (reading == self.desired[rows]) == (u[2] < a.p_truthful)
        rows, yes, end, refine = rows[respond], yes[respond], end[respond], u[3][respond]
        if not len(rows):
            return
        start = np.maximum(end + a.reaction_s, self.speech_end[rows])
        word = np.where(yes, ls.words.code[ls.speaker.positive], ls.words.code[ls.speaker.negative])
        self.say(rows, word[:, None], np.ones(len(rows), dtype=np.int64), start)
        again = ~yes & (refine < a.p_refine_after_no)
        self.request(rows[again], start[again] + 1.0 / ls.config.speech.words_per_s, first=False)

    def person_leaves(self, rows: np.ndarray) -> None:
        """The robot picked: the person makes nothing more (``SimulatedPerson.done``)."""
        self.next_word[rows] = self.repeat_at[rows] = np.inf
        self.g_next[rows] = np.inf

    # one tick ---------------------------------------------------------------------
    def run(self) -> Rows:
        ls = self.ls
        k = 0
        timeout_tick = ls.tick_of(ls.timeout_s)
        last_tick = ls.tick_of(ls.timeout_s + ls.rules.pick_s)  # a pick decided by the timeout is carried out
        while self.live.any():
            self.tick(k / ls.rate_hz, k >= timeout_tick)
            k += 1
            if k > last_tick + 1:
                raise RuntimeError("lockstep trials ran past their timeout")
        return Rows(self.desired.copy(), self.result_picked, self.result_time, self.questions)

    def tick(self, now: float, timeout: bool) -> None:
        ls = self.ls
        self.repeats(now)
        self.take_words(now)
        self.take_rays(now)
        rows = self.touched.nonzero()[0]
        if len(rows):
            self.touched[rows] = False
            if ls.clock == "heard":
                opening = rows[np.isnan(self.opened[rows]) & self.speech_seen[rows]]
                self.opened[opening] = now
                closed = np.isnan(self.opened[rows])
                if closed.any():  # the robot takes nothing in before the first word it hears (7.4.3)
                    self.clear(rows[closed])
                    rows = rows[~closed]
            self.update(rows, now)
        deciding = (self.decide_at <= now + EPSILON).nonzero()[0]
        if len(deciding):
            self.decide(deciding, now)
        self.end(now, timeout)

    def repeats(self, now: float) -> None:
        """After ``repeat_after_s`` of silence the person repeats the request, one item word more."""
        limit = min(now, self.ls.config.timeout_s)
        while True:
            rows = (self.repeat_at <= limit).nonzero()[0]
            if not len(rows):
                return
            self.request(rows, self.repeat_at[rows], first=False)

    def take_words(self, now: float) -> None:
        """Every word heard by ``now``: its rows in the speech modalities' evidence of this tick."""
        table = self.ls.words
        while True:
            rows = (self.next_word <= now).nonzero()[0]
            if not len(rows):
                return
            slot = self.head[rows]
            at = cells(self.q_time, rows, slot)
            word, made = self.q_word.take(at), self.q_made.take(at)
            self.head[rows] = slot + 1
            self.next_word[rows] = self.q_time.take(at + 1)
            self.touched[rows] = self.speech_seen[rows] = True
            self.named[rows] |= table.names_item[word]
            self.lang[rows] += table.language.take(word, axis=0)
            polarity = table.polarity[word]
            answer = polarity != 0
            if answer.any() and len(table.kinds):  # with no feedback kind no question is ever pending
                a_rows = rows[answer]
                self.answer_seen[a_rows] = True
                # the question pending when the word was made (docs/model.md §5d): asked at or before it
                before = row_sum(self.a_time.take(a_rows, axis=0) <= made[answer][:, None])
                asked = cells(self.a_time, a_rows, np.maximum(before - 1, 0))
                sign = (polarity[answer] < 0).astype(np.int64)
                answers = table.answers  # (kind, item, sign, n)
                pair = (self.a_kind.take(asked) * answers.shape[1] + self.a_item.take(asked)) * 2 + sign
                contribution = answers.reshape(-1, answers.shape[-1]).take(pair, axis=0)
                contribution[before == 0] = 0.0  # no question pending: the same for every item
                self.resp[a_rows] += contribution

    def take_rays(self, now: float) -> None:
        """Every gesture frame made by ``now`` (``Segment.frames``), as rows of the gesture's evidence.

        Rows are gathered with ``take`` (several times faster than fancy indexing on these sizes)."""
        ls = self.ls
        if ls.pointing is None:
            return
        period = ls.frame_period
        # the gestures due, as flat (trial, column) indices
        at = (self.g_next <= now + 1e-9 * period).ravel().nonzero()[0]
        if not len(at):
            return
        nxt, end = self.g_next.ravel()[at], self.g_end.ravel()[at]
        before_end = np.ceil((end - nxt) / period - 1e-9).astype(np.int64)  # the frames it has left
        count = np.minimum(before_end, np.floor((now - nxt) / period + 1e-9).astype(np.int64) + 1)
        # a gesture with no frame left is over (one whose last frame time rounds a hair below its end too)
        self.g_next.put(at, np.where(count < before_end, nxt + period * count, np.inf))
        if not count.all():
            at, count = at[count > 0], count[count > 0]
        trial_of = at // self.g_next.shape[1]
        gesture = np.arange(len(at)).repeat(count)  # each frame's gesture, a gesture's frames in order
        first = count.cumsum() - count  # each gesture's first frame
        trial = trial_of[gesture]
        item = self.desired[trial]
        jitter = ls.jitter[item] / np.sqrt(2.0)
        aim = self.g_aim.reshape(-1, 2).take(at, axis=0).take(gesture, axis=0)
        offsets = aim + self.rng.normal(0.0, 1.0, (len(gesture), 2)) * jitter[:, None]
        if ls.realistic:  # ``HeldGesture.offsets``: the gesture's drift (its held aim has the participant's offset)
            offsets += self.drift(at, count, gesture, first)
        self.touched[trial_of] = True
        modality = ls.gesture
        if modality is None:  # the person points, but nothing reads it
            return
        heeded = None
        ignore = modality.config.ignore_after_question_s
        if ignore > 0:  # a trial's frames are all heeded or all not: those not heeded add nothing
            asked, last = self.last_question(trial_of)
            heeded = now - np.where(asked, self.a_time.take(last), -np.inf) >= ignore
        self.gesture_seen[trial_of if heeded is None else trial_of[heeded]] = True
        for g0, g1 in whole_runs(count, RAY_CHUNK_FRAMES):
            frames = slice(first[g0], first[g1 - 1] + count[g1 - 1])
            self.add_frames(item[frames], offsets[frames], count[g0:g1], trial_of[g0:g1], heeded, g0)

    def add_frames(self, item, offsets, count, trial_of, heeded, g0) -> None:
        """Whole gestures' frames (``count`` each, of trials ``trial_of``) into the gesture's evidence: each
        frame's row of ``joint_ray_rows`` relative to the first item's (what every item shares cancels on
        normalising), summed per trial; gestures ``g0`` on of the tick's, ``heeded`` (None: all) or not."""
        ls, modality = self.ls, self.ls.gesture
        assert ls.pointing is not None and modality is not None
        directions = offset_rows(
            ls.pointing.directions.take(item, axis=0),
            ls.horizontal.take(item, axis=0),
            ls.up.take(item, axis=0),
            offsets,
        )
        rows, far = modality.joint_ray_rows(ls.ray_origin, directions)
        rows -= rows[:, :1]
        rows[far] = 0.0
        if modality.frame_weight != 1.0:
            rows *= modality.frame_weight
        sums = run_sums(rows, count)  # per gesture
        near = np.logical_or.reduceat(~far, count.cumsum() - count)  # ``refers_to_an_item``: a frame near an item
        if heeded is not None:
            sums[~heeded[g0 : g0 + len(count)]] = 0.0
            near &= heeded[g0 : g0 + len(count)]
        self.near[trial_of[near]] = True
        first = np.concatenate(([True], trial_of[1:] != trial_of[:-1])).nonzero()[0]  # ``trial_of`` is sorted
        if len(first) < len(trial_of):  # a trial holding two gestures at once: their sums added
            sums = run_sums(sums, np.diff(first, append=len(trial_of)))
            trial_of = trial_of[first]
        self.gest[trial_of] += sums

    def drift(self, at: np.ndarray, count: np.ndarray, gesture: np.ndarray, first: np.ndarray) -> np.ndarray:
        """The realistic person's drift at each of this tick's frames (``gesture``: each frame's gesture,
        a gesture's frames in order, the first of gesture j at ``first[j]``), ``count[j]`` frames of the
        gesture at flat index ``at[j]``, continuing each gesture's drift so far."""
        r = self.ls.config.realistic.gesture
        g, most = len(count), int(count.max(initial=0))
        shocks = self.rng.normal(0.0, r.drift_sd / np.sqrt(2.0), (most, g, 2))
        last = self.g_drift.reshape(-1, 2).take(at, axis=0)
        drift = drift_frames(last, shocks, math.exp(-self.ls.frame_period / r.drift_s))
        flat = drift.reshape(-1, 2)  # frame k of gesture j at k * g + j
        self.g_drift[np.divmod(at, self.g_drift.shape[1])] = flat.take((count - 1) * g + np.arange(g), axis=0)
        frame = np.arange(len(gesture)) - first[gesture]  # each frame's index in its gesture
        return flat.take(frame * g + gesture, axis=0)

    def last_question(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per row, whether the robot has asked, and the ``cells`` of its last question in ``a_time``,
        ``a_kind`` and ``a_item`` (the first slot where it has not asked)."""
        asked = self.asked[rows]
        return asked > 0, cells(self.a_time, rows, np.maximum(asked - 1, 0))

    def clear(self, rows: np.ndarray) -> None:
        self.lang[rows] = self.resp[rows] = self.gest[rows] = 0.0
        self.speech_seen[rows] = self.named[rows] = self.answer_seen[rows] = self.gesture_seen[rows] = False
        self.near[rows] = False

    # the filter, the turn, the decision ------------------------------------------------
    def update(self, rows: np.ndarray, now: float) -> None:
        """``BeliefFilter.step`` and ``Floor.heard`` for the trials that took something in."""
        lang, resp, gest = (evidence.take(rows, axis=0) for evidence in (self.lang, self.resp, self.gest))
        speech_seen, named, answer_seen = self.speech_seen[rows], self.named[rows], self.answer_seen[rows]
        gesture_seen, near = self.gesture_seen[rows], self.near[rows]
        self.clear(rows)
        log, possible = normalised_rows(self.log.take(rows, axis=0) + lang + resp + gest)
        if possible.all():
            self.log[rows] = log
        else:  # every item impossible: the belief is kept
            self.log[rows[possible]] = log[possible]
        speech = speech_seen & (_moves(lang) | _moves(resp) | named)  # ``heard_in``
        evidence = speech | (gesture_seen & (_moves(gest) | near))
        heard = rows[evidence]
        newly = heard[~self.addressed[heard]]
        self.addressed[newly] = True
        self.decide_at[newly] = np.where(self.picked[newly] == EMPTY, self.busy_until[newly], np.inf)
        stops = heard[self.listening[heard] & answer_seen[evidence] & speech[evidence]]
        self.listening[stops] = False
        self.busy_until[stops] = np.maximum(now, self.action_end[stops])
        self.decide_at[stops] = self.busy_until[stops]

    def decide(self, rows: np.ndarray, now: float) -> None:
        """The policy's decisions for ``rows`` at once, carried out (``decide_and_act``)."""
        ls = self.ls
        probs = np.exp(self.log.take(rows, axis=0))
        n = ls.n
        if ls.sparse:
            has, last = self.last_question(rows)
            kind = np.where(has, self.a_kind.take(last), -1)
            item = np.where(has, self.a_item.take(last), 0)
            since = np.where(has, now - self.a_time.take(last), np.inf)
            q = ls.policy.q_values(probs, BatchContext(ls.kinds, kind, item, since), ls.policy.depth)
            top = row_max(q)
            action = likeliest_tied(q >= (top - TIE * np.maximum(1.0, np.abs(top)))[:, None], probs, n)
            wait = action == 0
            pick = (action >= 1) & (action <= n)
            ask = action > n
            a_kind = (action - 1 - n) // n
            a_item = np.where(pick, action - 1, (action - 1 - n) % n)
        else:
            best = self.log[rows].argmax(axis=1)
            pick = probs[np.arange(len(rows)), best] >= ls.policy.threshold
            ask_kind = ls.policy.ask_kind
            ask = ~pick & (ask_kind is not None)
            wait = ~pick & ~ask
            a_kind = np.full(len(rows), ls.kinds.index(ask_kind) if ask_kind is not None else 0)
            a_item = best
        rules = ls.rules
        self.listening[rows] = False
        w = rows[wait]
        self.action_end[w] = self.busy_until[w] = self.decide_at[w] = now + rules.wait_s
        p = rows[pick]
        self.picked[p] = a_item[pick]
        self.action_end[p] = self.end_at[p] = now + rules.pick_s
        self.busy_until[p] = self.decide_at[p] = np.inf
        self.person_leaves(p)
        q_rows, q_kind, q_item = rows[ask], a_kind[ask], a_item[ask]
        if len(q_rows):
            if int(self.asked[q_rows].max()) >= self.a_time.shape[1]:
                self._grow_questions()
            slot = self.asked[q_rows]
            self.a_time[q_rows, slot] = now
            self.a_kind[q_rows, slot] = q_kind
            self.a_item[q_rows, slot] = q_item
            self.asked[q_rows] += 1
            self.questions[q_rows] += 1
            self.action_end[q_rows] = now + ls.question_s[q_kind]
            self.listening[q_rows] = True
            self.busy_until[q_rows] = self.decide_at[q_rows] = self.action_end[q_rows] + ls.listen_s[q_kind]
            self.robot_acted(q_rows, q_kind, q_item, now)

    def _grow_questions(self) -> None:
        pad = self.a_time.shape[1]
        self.a_time = np.pad(self.a_time, ((0, 0), (0, pad)), constant_values=np.inf)
        self.a_kind = np.pad(self.a_kind, ((0, 0), (0, pad)))
        self.a_item = np.pad(self.a_item, ((0, 0), (0, pad)))

    def end(self, now: float, timeout: bool) -> None:
        """``Floor.ended``: a pick once it is carried out, a timeout past ``timeout_s``."""
        ls = self.ls
        rows = (self.end_at <= now + EPSILON).nonzero()[0]
        if len(rows):
            self.result_picked[rows] = self.picked[rows]
            self.result_time[rows] = np.minimum(self.action_end[rows], ls.timeout_s) - self.opened[rows]
            self.finish(rows)
        if timeout and now >= ls.timeout_s - EPSILON:
            rows = (self.live & (self.picked == EMPTY)).nonzero()[0]
            self.result_picked[rows] = EMPTY
            self.result_time[rows] = ls.timeout_s
            self.finish(rows)

    def finish(self, rows: np.ndarray) -> None:
        self.live[rows] = False
        self.end_at[rows] = self.decide_at[rows] = np.inf
        self.person_leaves(rows)


def _moves(rows: np.ndarray) -> np.ndarray:
    """Per row, whether it favours some item over another (``dialog.filter._flat``, negated)."""
    return (row_max(rows) - row_min(rows)) >= 1e-12


def likeliest_tied(tied: np.ndarray, probs: np.ndarray, n: int) -> np.ndarray:
    """``dialog.solver.best_index`` across rows, from each row's actions tied for the best: of the
    first tied action's kind (wait, or a block of n actions, one an item: the picks, then each
    kind of question), the tied one about the likeliest item, the first of equals."""
    first = tied.argmax(axis=1)
    rows = (first > 0).nonzero()[0]
    if not len(rows):
        return first
    chosen = first.take(rows)
    start = np.where(chosen <= n, 1, chosen - (chosen - 1 - n) % n)
    block = np.take_along_axis(tied.take(rows, axis=0), start[:, None] + np.arange(n), axis=1)
    first[rows] = start + np.where(block, probs.take(rows, axis=0), -1.0).argmax(axis=1)
    return first
