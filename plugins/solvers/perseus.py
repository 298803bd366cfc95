"""Perseus: randomized point-based value iteration (Spaan & Vlassis 2005, JAIR 24:195-220).

The thesis solved PVD with Perseus offline (7.3.3). Mixed observability: i_d is hidden, the
rest of the state is known, so there is one α-vector set ``V_c`` over i_d (length n) per
*context* ``c``: the last question q (docs/model.md §2) and, for a question, its age in wait
steps until the observation model stops depending on it (gaze is ignored for 1 s after a
question, 7.3.2); see ``settling_age``. ``V(b, c) = max_{α ∈ V_c} b·α``.

Observations are discretised per context (docs/perseus.md): ``K`` observations per item
drawn from the uniform mixture ``g(o) = (1/n) Σ_i O(o | i, c)``, weighted by the
importance weights ``w_k(s) = O(o_k | s, c) / (nK · g(o_k))`` and renormalised per s, so
that ``O'(k | s) = w_k(s)`` is a finite observation model with ``Σ_k O'(k | s) = 1``.

Backup at ``(b, c)`` (Spaan & Vlassis eq. 10-12), for non-terminal a with successor c'_a:
``α_a^b = R[a] + γ Σ_k argmax_{g ∈ {w_{c'_a, k} ∘ α : α ∈ V_{c'_a}}} b·g``; a pick is
terminal, ``α_{pick i}^b = R[pick i]``; ``backup(b) = argmax_a b·α_a^b``. A stage (their
Algorithm 1) backs up randomly chosen points not yet improved until every point's value
is at least what it was. ``V_c`` starts at ``{R[pick i]}``, a lower bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from dialog.actions import Action
from dialog.belief import Belief
from dialog.bounds import SEED_LIMIT
from dialog.context import BatchContext, Question, StepContext
from dialog.errors import first_validation_error
from dialog.pomdp import Pomdp
from dialog.solver import Decision, Policy, Solver, best_index, values_dict

SETTLED = -1  # the age of a context whose observation model no longer depends on the age
MAX_AGE = 16  # wait steps after a question tried by ``settling_age``
BATCH_FRACTION = 0.25  # share of the not-yet-improved points backed up in one array operation
CHUNK = 2_000_000  # array elements per projection chunk


# K: its limits bound both ``--option samples_per_item`` and a policy file's K, which loading re-draws
SamplesPerItem = Annotated[int, Field(ge=1, le=4096, description="Observations K drawn per item and context.")]


class PerseusConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    samples_per_item: SamplesPerItem = 64
    beliefs: int = Field(3000, ge=1, le=100_000, description="Belief points collected by random exploration.")
    steps: int = Field(10, ge=1, le=200, description="Steps of each exploration trajectory.")
    iterations: int = Field(300, ge=1, le=10_000, description="Most Perseus stages.")
    tolerance: float = Field(1e-3, gt=0.0, description="Stop when no point's value improves more than this.")


def settling_age(pomdp: Pomdp, samples: int = 8) -> int:
    """Wait steps after a question until observations are as if it had been asked long ago.

    For ages 0, 1, ... the modalities' sampled likelihood rows in every question context are
    compared, under the same random numbers, with those of an age of infinity; the first age
    at which they agree is returned (PVD: 2, gaze being ignored for 1 s and a wait lasting
    0.5 s). Without questions, or with waits of no duration, it is 0.
    """
    kinds, n, wait_s = pomdp.kinds, pomdp.n, pomdp.model.domain.actions.wait.duration_s
    if not kinds or wait_s <= 0:
        return 0
    kind = np.repeat(np.arange(len(kinds)), n * n * samples)
    item = np.tile(np.repeat(np.arange(n), n * samples), len(kinds))
    items = np.tile(np.arange(n), len(kinds) * n * samples)
    settled = BatchContext(kinds, kind, item, np.full(len(kind), np.inf))
    reference = pomdp.sample_likelihoods(items, settled, np.random.default_rng(0))
    for age in range(MAX_AGE):
        batch = BatchContext(kinds, kind, item, np.full(len(kind), age * wait_s))
        if np.array_equal(pomdp.sample_likelihoods(items, batch, np.random.default_rng(0)), reference):
            return age
    return MAX_AGE


@dataclass(frozen=True, eq=False)
class Contexts:
    """The known part of the state: context 0 is "no question"; then, per kind and item,
    the question's ages 0 .. ages-1 and finally its settled age.

    ``successor[c, j]`` is the context after the j-th non-terminal action of ``pomdp.nonterminal``.
    """

    pomdp: Pomdp
    ages: int

    @property
    def per_question(self) -> int:
        return self.ages + 1

    @property
    def count(self) -> int:
        return 1 + len(self.pomdp.kinds) * self.pomdp.n * self.per_question

    def index(self, kind: int, item: int, age: int) -> int:
        """Context of question (kind, item) at ``age`` (``SETTLED`` or ``>= ages``: settled)."""
        slot = self.ages if age == SETTLED or age >= self.ages else age
        return 1 + (kind * self.pomdp.n + item) * self.per_question + slot

    def key(self, c: int) -> tuple[int, int, int] | None:
        """(kind, item, age) of context c, age ``SETTLED`` when settled; None for "no question"."""
        if c == 0:
            return None
        question, slot = divmod(c - 1, self.per_question)
        kind, item = divmod(question, self.pomdp.n)
        return kind, item, SETTLED if slot == self.ages else slot

    def of(self, ctx: StepContext) -> int:
        """The context of a step: its question, and its age in whole wait steps."""
        q = ctx.question
        if q is None or q.kind not in self.pomdp.kinds:
            return 0
        wait_s = self.pomdp.model.domain.actions.wait.duration_s
        age = SETTLED if ctx.since_question >= self.ages * wait_s else int(ctx.since_question // wait_s)
        return self.index(self.pomdp.kinds.index(q.kind), q.item, age)

    def batch(self, c: int, m: int) -> BatchContext:
        """``m`` rows of context c, as the modalities' samplers take them."""
        key = self.key(c)
        wait_s = self.pomdp.model.domain.actions.wait.duration_s
        if key is None:
            return BatchContext.repeat(StepContext(), m, self.pomdp.kinds)
        kind, item, age = key
        since = np.inf if age == SETTLED else age * wait_s
        ctx = StepContext(Question(self.pomdp.kinds[kind], item), since)
        return BatchContext.repeat(ctx, m, self.pomdp.kinds)

    @cached_property
    def successor(self) -> np.ndarray:
        """Made once (the planners index it in their inner loops); read-only."""
        table = np.zeros((self.count, len(self.pomdp.nonterminal)), dtype=int)
        for c in range(self.count):
            key = self.key(c)
            for j, a in enumerate(self.pomdp.nonterminal):
                action = self.pomdp.actions[a]
                if action.is_question:
                    table[c, j] = self.index(self.pomdp.kinds.index(action.kind), action.item, 0)
                elif key is not None:  # wait: the question ages one step
                    kind, item, age = key
                    table[c, j] = self.index(kind, item, SETTLED if age == SETTLED else age + 1)
        table.setflags(write=False)
        return table


def observation_weights(contexts: Contexts, samples_per_item: int, seed: int) -> list[np.ndarray]:
    """Per context, the discretised observation model ``W[k, s] = O'(k | s)``, columns summing to 1.

    K observations per item from ``O(· | i, c)`` (a stratified draw from the uniform mixture
    ``g``), ``w_k(s) = ℓ_k(s) / (nK · mean_s' ℓ_k(s'))``, then renormalised per s. Rows
    that are equal (the same observation, or observations with the same evidence) are merged.
    """
    pomdp, rng = contexts.pomdp, np.random.default_rng(seed)
    n = pomdp.n
    items = np.repeat(np.arange(n), samples_per_item)
    weights = []
    for c in range(contexts.count):
        rows = pomdp.sample_likelihoods(items, contexts.batch(c, len(items)), rng)
        proposal = rows.mean(axis=1)
        rows = rows[proposal > 0] / (len(items) * proposal[proposal > 0, None])
        rows /= rows.sum(axis=0, keepdims=True)
        unique, inverse = np.unique(rows, axis=0, return_inverse=True)
        merged = np.zeros_like(unique)
        np.add.at(merged, inverse.reshape(-1), rows)
        weights.append(merged)
    return weights


@dataclass(eq=False)
class DiscreteModel:
    """The MSF-POMDP with its observations discretised: contexts, their weights, the backup."""

    contexts: Contexts
    weights: list[np.ndarray]

    @property
    def successor(self) -> np.ndarray:
        return self.contexts.successor

    @property
    def pomdp(self) -> Pomdp:
        return self.contexts.pomdp

    def values(self, vectors: list[np.ndarray], probs: np.ndarray, cs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``V(b, c) = max_{α ∈ V_c} b·α`` per row, and which α of V_c attains it."""
        value, best = np.empty(len(probs)), np.empty(len(probs), dtype=int)
        for c in np.unique(cs):
            rows = np.flatnonzero(cs == c)
            scores = probs[rows] @ vectors[c].T
            best[rows] = scores.argmax(axis=1)
            value[rows] = scores[np.arange(len(rows)), best[rows]]
        return value, best

    def lookahead(self, vectors: list[np.ndarray], probs: np.ndarray, cs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every action's backed-up α-vector ``α_a^b`` (m, A, n) and value ``b·α_a^b`` (m, A)."""
        p = self.pomdp
        alphas = np.repeat(p.reward_matrix[None], len(probs), axis=0)
        for j, a in enumerate(p.nonterminal):
            succ = self.successor[cs, j]
            for c in np.unique(succ):
                rows = np.flatnonzero(succ == c)
                alphas[rows, a] += p.discount * self._project(probs[rows], self.weights[c], vectors[c])
        return np.einsum("mn,man->ma", probs, alphas), alphas

    @staticmethod
    def _project(probs: np.ndarray, w: np.ndarray, vectors: np.ndarray) -> np.ndarray:
        """``Σ_k w_k ∘ argmax_{α ∈ V} b·(w_k ∘ α)`` for each belief row: (m, n)."""
        out = np.empty_like(probs)
        step = max(1, CHUNK // (len(w) * max(len(vectors), probs.shape[1])))
        for start in range(0, len(probs), step):
            b = probs[start : start + step]
            scores = (b[:, None, :] * w[None]) @ vectors.T  # (r, K, |V|)
            chosen = vectors[scores.argmax(axis=2)]  # (r, K, n)
            out[start : start + step] = np.einsum("kn,rkn->rn", w, chosen)
        return out

    def initial(self) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """``V_c = {R[pick i]}``: picking now is a lower bound on the value."""
        picks = np.arange(self.pomdp.picks.start, self.pomdp.picks.stop)
        count = self.contexts.count
        return [self.pomdp.reward_matrix[picks]] * count, [picks] * count

    def explore(self, count: int, steps: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Belief points from random trajectories of the discretised model (Spaan & Vlassis §4).

        Each trajectory starts at the uniform belief with no question, draws i_d uniformly and
        then, for ``steps`` steps, waits or (with probability 1/2, when the domain has questions)
        asks a random question, and draws the discretised observation ``k ~ O'(· | i_d, c')``.
        Every context also gets the uniform belief.
        """
        p, n = self.pomdp, self.pomdp.n
        uniform = np.full(n, 1.0 / n)
        probs, cs = [uniform] * self.contexts.count, list(range(self.contexts.count))
        questions = len(p.nonterminal) - 1
        while len(probs) < count:
            item, b, c = rng.integers(n), uniform, 0
            for _ in range(steps):
                j = 0 if questions == 0 or rng.random() < 0.5 else 1 + rng.integers(questions)
                c = self.successor[c, j]
                w = self.weights[c]
                u = rng.random() * w[:, item].sum()
                k = min(np.searchsorted(np.cumsum(w[:, item]), u, side="right"), len(w) - 1)
                b = b * w[k]
                b = b / b.sum()
                probs.append(b)
                cs.append(c)
        return np.array(probs[:count]), np.array(cs[:count])

    def stage(self, vectors, actions, probs, cs, rng) -> tuple[list[np.ndarray], list[np.ndarray], float]:
        """One Perseus stage (Spaan & Vlassis, Algorithm 1): ``V_{n+1}(b) >= V_n(b)`` for every point.

        Returns the new sets and the largest improvement over the points.
        """
        old, old_best = self.values(vectors, probs, cs)
        new = np.full(len(probs), -np.inf)
        done = np.zeros(len(probs), dtype=bool)
        members = {c: np.flatnonzero(cs == c) for c in np.unique(cs)}
        added_v: dict[int, list[np.ndarray]] = {c: [] for c in members}
        added_a: dict[int, list[np.ndarray]] = {c: [] for c in members}
        todo = np.arange(len(probs))
        while todo.size:
            chosen = rng.choice(todo, size=max(1, math.ceil(BATCH_FRACTION * todo.size)), replace=False)
            q, alphas = self.lookahead(vectors, probs[chosen], cs[chosen])
            act = q.argmax(axis=1)
            alpha = alphas[np.arange(len(chosen)), act]
            # a backup that does not improve a point keeps the point's old best vector
            worse = q[np.arange(len(chosen)), act] < old[chosen]
            for r in np.flatnonzero(worse):
                c = cs[chosen[r]]
                alpha[r], act[r] = vectors[c][old_best[chosen[r]]], actions[c][old_best[chosen[r]]]
            done[chosen] = True
            for c in np.unique(cs[chosen]):
                mine = cs[chosen] == c
                added_v[c].append(alpha[mine])
                added_a[c].append(act[mine])
                pts = members[c]
                new[pts] = np.maximum(new[pts], (probs[pts] @ alpha[mine].T).max(axis=1))
            todo = np.flatnonzero(~done & (new < old))
        next_v, next_a = list(vectors), list(actions)
        for c in members:
            stacked, acts = np.concatenate(added_v[c]), np.concatenate(added_a[c])
            _, keep = np.unique(stacked, axis=0, return_index=True)
            next_v[c], next_a[c] = stacked[np.sort(keep)], acts[np.sort(keep)]
        return next_v, next_a, float(np.max(np.maximum(new, old) - old))


class PerseusPolicy(Policy):
    """Acts greedily on the solved value function: ``argmax_a Q(b, a)`` by one backup at b."""

    def __init__(self, model: DiscreteModel, vectors, actions, samples_per_item: int, seed: int, stats=None):
        self.model, self.vectors, self.actions = model, vectors, actions
        self.samples_per_item, self.seed, self._stats = samples_per_item, seed, stats or {}

    def q_values(self, belief: Belief, ctx: StepContext) -> np.ndarray:
        c = self.model.contexts.of(ctx)
        return self.model.lookahead(self.vectors, belief.probs[None, :], np.array([c]))[0][0]

    def value(self, belief: Belief, ctx: StepContext) -> float:
        """``V(b, c) = max_{α ∈ V_c} b·α``."""
        c = self.model.contexts.of(ctx)
        return float(self.model.values(self.vectors, belief.probs[None, :], np.array([c]))[0][0])

    def decide(self, belief: Belief, ctx: StepContext) -> Decision:
        q = self.q_values(belief, ctx)
        pomdp = self.model.pomdp
        return Decision(pomdp.actions[best_index(q, belief.probs, pomdp.actions)], values_dict(pomdp, q))

    @property
    def stats(self) -> dict[str, Any]:
        return self._stats

    def to_payload(self) -> dict[str, Any]:
        """The policy as JSON-ready data: its α-vector sets, per context, with their actions."""
        contexts, pomdp = self.model.contexts, self.model.pomdp
        ids = pomdp.model.item_ids
        sets = []
        for c in range(contexts.count):
            key = contexts.key(c)
            question = None if key is None else {"kind": pomdp.kinds[key[0]], "item": ids[key[1]]}
            age = None if key is None or key[2] == SETTLED else key[2]
            sets.append(
                {
                    "question": question,
                    "age": age,
                    "actions": [pomdp.actions[a].to_json(ids) for a in self.actions[c]],
                    "vectors": self.vectors[c].tolist(),
                }
            )
        return {
            "samples_per_item": self.samples_per_item,
            "observation_seed": self.seed,
            "settling_age": contexts.ages,
            "sets": sets,
        }


class _ActionJson(BaseModel):
    model_config = ConfigDict(extra="forbid")
    kind: str
    item: str | None


class _SetJson(BaseModel):
    model_config = ConfigDict(extra="forbid")
    question: _ActionJson | None
    age: int | None = Field(ge=0)
    actions: list[_ActionJson] = Field(min_length=1)
    vectors: list[list[float]] = Field(min_length=1)


class _PayloadJson(BaseModel):
    model_config = ConfigDict(extra="forbid")
    samples_per_item: SamplesPerItem
    observation_seed: int = Field(ge=0, lt=SEED_LIMIT)
    settling_age: int = Field(ge=0, le=MAX_AGE)
    sets: list[_SetJson]


def _action_index(pomdp: Pomdp, obj: _ActionJson, allowed: Literal["any", "question"]) -> int:
    ids = pomdp.model.item_ids
    if obj.item is not None and obj.item not in ids:
        raise ValueError(f"unknown item {obj.item!r}")
    action = Action(obj.kind, None if obj.item is None else ids.index(obj.item))
    if action not in pomdp.actions or (allowed == "question" and not action.is_question):
        label = obj.kind if obj.item is None else f"{obj.kind}({obj.item})"
        raise ValueError(f"{label} is not {'a question' if allowed == 'question' else 'an action'} of this model")
    return pomdp.actions.index(action)


def _describe(entry: _SetJson) -> str:
    if entry.question is None:
        return "the α-vector set for no question"
    age = "settled" if entry.age is None else f"age {entry.age}"
    return f"the α-vector set for {entry.question.kind}({entry.question.item}), {age}"


def value_limit(pomdp: Pomdp) -> float:
    """The most ``|α(s)|`` of any policy can be: ``max |R| / (1 - γ)`` (a backup is a reward plus γ
    times a convex combination of α entries), with room for rounding; unbounded when γ = 1."""
    if pomdp.discount >= 1.0:
        return math.inf
    return float(np.abs(pomdp.reward_matrix).max()) / (1.0 - pomdp.discount) * (1 + 1e-9) + 1e-9


def load_payload(pomdp: Pomdp, payload: Any) -> PerseusPolicy:
    """Rebuild a policy from ``to_payload``'s data; ``ValueError`` says what is wrong with it."""
    try:
        data = _PayloadJson.model_validate(payload)
    except ValidationError as exc:
        raise ValueError(first_validation_error(exc)) from None
    settles = settling_age(pomdp)
    if data.settling_age != settles:
        raise ValueError(
            f"settling_age: {data.settling_age}, but this model's is {settles} (the wait steps after a question"
            " until its observations stop depending on the question's age)"
        )
    contexts = Contexts(pomdp, data.settling_age)
    limit = value_limit(pomdp)
    vectors: list[np.ndarray | None] = [None] * contexts.count
    actions: list[np.ndarray | None] = [None] * contexts.count
    for entry in data.sets:
        if entry.question is None:
            c = 0
        else:
            question = pomdp.actions[_action_index(pomdp, entry.question, "question")]
            assert question.item is not None  # a question names an item
            if entry.age is not None and entry.age >= data.settling_age:
                raise ValueError(
                    f"{_describe(entry)}: age {entry.age} is past the settling age, {data.settling_age}"
                    " (a settled question's set has age null)"
                )
            c = contexts.index(
                pomdp.kinds.index(question.kind),
                question.item,
                SETTLED if entry.age is None else entry.age,
            )
        if vectors[c] is not None:
            raise ValueError(f"{_describe(entry)}: given twice")
        ragged = any(len(row) != pomdp.n for row in entry.vectors) or len(entry.actions) != len(entry.vectors)
        if ragged or not np.all(np.isfinite(entry.vectors) & (np.abs(entry.vectors) <= limit)):
            raise ValueError(
                f"{_describe(entry)}: needs one action per vector and vectors of {pomdp.n} finite numbers"
                f" within ±{limit:.6g} (max |R| / (1 - γ), the most any value can be)"
            )
        vectors[c] = np.array(entry.vectors, dtype=float)
        actions[c] = np.array([_action_index(pomdp, a, "any") for a in entry.actions])
    if any(v is None for v in vectors):
        raise ValueError(f"needs exactly one α-vector set for each of the {contexts.count} contexts")
    model = DiscreteModel(contexts, observation_weights(contexts, data.samples_per_item, data.observation_seed))
    return PerseusPolicy(model, vectors, actions, data.samples_per_item, data.observation_seed)


class Perseus(Solver):
    name = "perseus"
    Config = PerseusConfig
    description = "Offline randomized point-based value iteration (Spaan & Vlassis), one α-set per q."

    def solve(self, pomdp: Pomdp, config: PerseusConfig, rng: np.random.Generator) -> PerseusPolicy:
        seed = int(rng.integers(2**31))
        contexts = Contexts(pomdp, settling_age(pomdp))
        model = DiscreteModel(contexts, observation_weights(contexts, config.samples_per_item, seed))
        probs, cs = model.explore(config.beliefs, config.steps, rng)
        vectors, actions = model.initial()
        improvement, stages = np.inf, 0
        while stages < config.iterations and improvement >= config.tolerance:
            vectors, actions, improvement = model.stage(vectors, actions, probs, cs, rng)
            stages += 1
        stats = {
            "stages": stages,
            "improvement": improvement,
            "belief_points": len(probs),
            "contexts": contexts.count,
            "vectors": int(sum(len(v) for v in vectors)),
            "observations": int(sum(len(w) for w in model.weights)),
        }
        return PerseusPolicy(model, vectors, actions, config.samples_per_item, seed, stats)

    def load_policy(self, pomdp: Pomdp, payload: Any) -> PerseusPolicy:
        return load_payload(pomdp, payload)
