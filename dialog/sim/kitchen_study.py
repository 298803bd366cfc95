"""Chapter 3's kitchen study in simulation (thesis 3.4.1, Table 3.2): context, language and gesture.

A person asks for ingredients in a held-out recipe's order (recipes the counts never saw:
``deixis context fit --holdout``); each request starts from a prior, gets one measurement
update with the request's evidence, and is right when the belief's top item is the desired
one (as chapter 3 measured it, "after the person's natural language input"). Then the
desired item is handed over and the next request's prior is the context model's
prediction given the one or two items handed over before (the person asks until the right
item comes, 3.4.3, so the history is the recipe's). Every cell sees the same requests,
gestures and words: the cells differ only in what they vary.

- **Priors**: uniform (``static``), unigram, bigram and trigram (``prior(history)`` of the
  transition plugins, eq. 3.8-3.10), from the kitchen domain's committed counts.
- **Gesture** (3.4.1: "pointing gestures which identified a subset of ingredients, one of
  which was the one they were asking for", a cluster of size d): the cluster is an item and
  its d - 1 nearest neighbours on the shelves, drawn uniformly among the clusters that hold
  the desired item; the person's hand points at the cluster's centroid. The robot reads the
  ray with its gesture model (eq. 3.3) at a spread that covers such a cluster: σ_d is the
  median, over the shelves' clusters of d, of the angle from the centroid ray to the
  cluster's farthest item. d = None is no gesture (the thesis's d = ∞ column).
- **Language** (3.4.1, one ambiguous and one unambiguous request per ingredient): absent;
  ambiguous, one of the item's words that other items share ("sugar"), drawn uniformly; or
  unambiguous, the words of its name as its label reads ("brown sugar"), with as few more of
  its words as it takes for no other item to have them all ("table salt"). An item that
  shares no word with another (butter, honey) cannot be asked for ambiguously by a word:
  its requests are left out of the ambiguous rows (their ``trials`` say how many remain).
- Ties for the top item (a uniform prior with no evidence, three sugars and "sugar") are
  broken uniformly at random, so a tie counts as often as chance would have it right.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path

import numpy as np

from dialog.corpus import read_sequences
from dialog.domain import Domain, load_domain
from dialog.errors import UserError
from dialog.filter import BeliefFilter
from dialog.model import DialogModel, compile_model
from dialog.observation import Observation, ray, speech
from dialog.sim.report import wilson
from dialog.sim.study import merged
from dialog.transition import CompiledTransition, trial_prior
from dialog.words import speech_words
from dialog.world import World

DOMAIN = "kitchen"
MODELS = ("uniform", "unigram", "bigram", "trigram")
SIZES: tuple[int | None, ...] = (3, 5, 10, None)
LANGUAGES = ("absent", "ambiguous", "unambiguous")
TIE = 1e-9  # log-belief differences below this are ties

# Table 3.2 (a: gesture without language, b: with ambiguous, c: with unambiguous language;
# the thesis's 90 % intervals), rows uniform, unigram, bigram, trigram; columns d = 3, 5, 10, ∞.
_TABLE_3_2 = {
    "absent": ((23.41, 15.49, 8.84, 0.67), (34.82, 27.74, 19.21, 5.43), (42.74, 35.73, 28.23, 12.68),
               (41.04, 32.50, 27.38, 12.74)),
    "ambiguous": ((74.39, 70.91, 67.13, 47.99), (75.61, 72.56, 70.61, 52.74), (77.80, 76.22, 72.56, 53.11),
                  (77.38, 75.12, 72.68, 53.72)),
    "unambiguous": ((94.63, 93.96, 93.41, 87.50), (95.12, 94.27, 94.39, 89.09), (95.67, 95.00, 94.27, 88.66),
                    (95.55, 94.70, 94.39, 88.41)),
}  # fmt: skip
THESIS: dict[tuple[str, int | None, str], float] = {
    (model, d, language): rows[m][k] / 100
    for language, rows in _TABLE_3_2.items()
    for m, model in enumerate(MODELS)
    for k, d in enumerate(SIZES)
}


@dataclass(frozen=True)
class Request:
    desired: int
    history: tuple[int, ...]  # the recipe's items before it, oldest first (at most two)


@dataclass(frozen=True)
class Cell:
    model: str
    d: int | None
    language: str
    correct: int
    trials: int

    @property
    def accuracy(self) -> float:
        return self.correct / self.trials if self.trials else math.nan

    @property
    def ci95(self) -> tuple[float, float]:
        # Wilson's interval holds the estimate; at 0 or 1 correct shares its rounding says 0.9999999999999998
        low, high = wilson(self.correct, self.trials)
        return (min(low, self.accuracy), max(high, self.accuracy)) if self.trials else (low, high)

    @property
    def thesis(self) -> float:
        return THESIS[(self.model, self.d, self.language)]

    def to_json(self) -> dict:
        return {
            "model": self.model,
            "d": self.d,
            "language": self.language,
            "accuracy": self.accuracy,
            "accuracy_ci95": list(self.ci95),
            "trials": self.trials,
            "correct": self.correct,
            "thesis_accuracy": self.thesis,
        }


def held_out_sequences(domain: Domain) -> list[list[int]]:
    """The held-out recipes of the domain's counts, as item indices (the file the counts name)."""
    from plugins.context_models import ContextConfig, load_counts

    config = ContextConfig.model_validate(domain.transition.options)
    path, counts = load_counts(domain, config)
    name = counts.source.get("held_out_file")
    if not name:
        raise UserError(f"{path.name} was fitted with no recipes held out (--holdout 0): nothing to test on")
    return read_sequences(path.parent / Path(name).name, domain.item_ids)


def requests_of(sequences: Sequence[Sequence[int]], trials: int | None, rng: np.random.Generator) -> list[Request]:
    """The recipes in a random order, each's requests in recipe order, the first ``trials`` of them."""
    out: list[Request] = []
    for r in rng.permutation(len(sequences)):
        s = sequences[r]
        out.extend(Request(item, tuple(s[max(0, k - 2) : k])) for k, item in enumerate(s))
        if trials is not None and len(out) >= trials:
            return out[:trials]
    return out


def clusters(world: World, d: int) -> list[tuple[int, ...]]:
    """Each item with its d - 1 nearest neighbours (ties by index): the clusters a gesture singles out."""
    positions = world.positions
    distance = np.linalg.norm(positions[:, None, :] - positions[None, :, :], axis=-1)
    return [tuple(int(i) for i in np.argsort(row, kind="stable")[:d]) for row in distance]


def _angle(u: np.ndarray, v: np.ndarray) -> float:
    return math.atan2(float(np.linalg.norm(np.cross(u, v))), float(u @ v))


def cluster_spread(world: World, cluster: Sequence[int]) -> float:
    """The angle, seen from the hand, from the cluster's centroid to its farthest item."""
    hand, positions = world.hand, world.positions
    centre = positions[list(cluster)].mean(axis=0) - hand
    return max(_angle(centre, positions[i] - hand) for i in cluster)


def gesture_sigma(world: World, d: int) -> float:
    """σ_d: the median spread of the shelves' clusters of d, so that the gesture's cone covers one."""
    return float(np.median([cluster_spread(world, c) for c in clusters(world, d)]))


def ambiguous_words(world: World) -> list[tuple[str, ...]]:
    """Per item, its words that some other item has too."""
    holders: dict[str, int] = {}
    for item in world.items:
        for w in item.words:
            holders[w] = holders.get(w, 0) + 1
    return [tuple(w for w in item.words if holders[w] > 1) for item in world.items]


def unambiguous_words(world: World) -> list[tuple[str, ...] | None]:
    """Per item, the words of its name as the label reads ("brown sugar"), with as few more of its
    own words as make a set that no other item has all of ("salt" + "table": kosher salt is salt
    too); None if its words are all another item's."""
    vocab = [set(item.words) for item in world.items]
    out: list[tuple[str, ...] | None] = []
    for i, item in enumerate(world.items):
        name = tuple(w for w in speech_words(item.display_name) if w in vocab[i])
        extra = [w for w in item.words if w not in name]
        candidates = (name + more for size in range(len(extra) + 1) for more in combinations(extra, size))
        unique = (c for c in candidates if c and not any(set(c) <= vocab[j] for j in range(world.n) if j != i))
        out.append(next(unique, None))
    return out


@dataclass
class KitchenStudy:
    """The compiled pieces: a filter per gesture spread, a transition per prior, the request design."""

    domain: Domain
    filters: dict[int | None, BeliefFilter]
    priors: dict[str, CompiledTransition]
    sigma: dict[int, float]
    clusters: dict[int, list[tuple[int, ...]]]
    containing: dict[int, list[list[int]]]  # per d, per item: the clusters (by centre) that hold it
    ambiguous: list[tuple[str, ...]]
    unambiguous: list[tuple[str, ...] | None]

    @classmethod
    def build(cls, domain: Domain | None = None) -> KitchenStudy:
        domain = domain or load_domain(DOMAIN)
        base = compile_model(domain, modalities=["language", "gesture"], feedback=[])
        world = base.world
        sigma = {d: gesture_sigma(world, d) for d in SIZES if d is not None}
        filters: dict[int | None, BeliefFilter] = {None: BeliefFilter(base)}
        for d, s in sigma.items():
            filters[d] = BeliefFilter(_with_gesture_sigma(domain, s))
        priors = {name: _transition(domain, name) for name in MODELS}
        by_size = {d: clusters(world, d) for d in sigma}
        containing = {
            d: [[c for c, members in enumerate(cs) if i in members] for i in range(world.n)]
            for d, cs in by_size.items()
        }
        return cls(
            domain,
            filters,
            priors,
            sigma,
            by_size,
            containing,
            ambiguous_words(world),
            unambiguous_words(world),
        )

    @property
    def world(self) -> World:
        return self.filters[None].model.world

    def gesture(self, item: int, d: int, rng: np.random.Generator) -> Observation:
        centre = self.containing[d][item][rng.integers(len(self.containing[d][item]))]
        target = self.world.positions[list(self.clusters[d][centre])].mean(axis=0)
        return ray("gesture", self.world.hand.tolist(), (target - self.world.hand).tolist())

    def words(self, item: int, language: str, rng: np.random.Generator) -> list[str] | None:
        """The request's item words; None when the item cannot be asked for in this way."""
        if language == "absent":
            return []
        if language == "ambiguous":
            shared = self.ambiguous[item]
            return [shared[rng.integers(len(shared))]] if shared else None
        unique = self.unambiguous[item]
        return list(unique) if unique else None


def _with_gesture_sigma(domain: Domain, sigma: float) -> DialogModel:
    gesture = {**domain.modalities["gesture"], "sigma": sigma}
    changed = Domain.model_validate(merged(domain.model_dump(), {"modalities": {"gesture": gesture}}))
    return compile_model(changed, modalities=["language", "gesture"], feedback=[])


def _transition(domain: Domain, name: str) -> CompiledTransition:
    """The prior of ``name``: ``static`` for uniform, else the context model on the domain's counts."""
    options = domain.transition.options
    section = {"name": "static"} if name == "uniform" else {"name": name, "counts": options["counts"]}
    changed = Domain.model_validate({**domain.model_dump(), "transition": section})
    return compile_model(changed, modalities=["language"], feedback=[]).transition


def run_kitchen_study(
    trials: int | None = None,
    seed: int = 0,
    progress: Callable[[int], None] | None = None,
    study: KitchenStudy | None = None,
) -> list[Cell]:
    """Every cell of Table 3.2's design on the same requests; ``progress(k)`` as k more requests are done."""
    study = study or KitchenStudy.build()
    # the design (recipe order, gestures, words) and the tie-breaks draw from streams of their own,
    # so that a run with fewer cells or trials makes the same requests
    rng, ties = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
    requests = requests_of(held_out_sequences(study.domain), trials, rng)
    item_ids = study.world.item_ids
    correct = {(m, d, lang): 0 for m in MODELS for d in SIZES for lang in LANGUAGES}
    counted = dict.fromkeys(correct, 0)
    for k, request in enumerate(requests):
        priors = {m: trial_prior(t, item_ids, request.history) for m, t in study.priors.items()}
        gestures = {d: [study.gesture(request.desired, d, rng)] if d is not None else [] for d in SIZES}
        for language in LANGUAGES:
            words = study.words(request.desired, language, rng)
            if words is None:
                continue
            said = [speech(words)] if words else []
            for d in SIZES:
                filt = study.filters[d]
                for m in MODELS:
                    filt.belief = priors[m]
                    log = filt.step(gestures[d] + said).belief.log
                    top = np.flatnonzero(log >= log.max() - TIE)
                    picked = top[0] if len(top) == 1 else top[ties.integers(len(top))]
                    counted[(m, d, language)] += 1
                    correct[(m, d, language)] += int(picked == request.desired)
        if progress is not None and (k + 1) % 100 == 0:
            progress(100)
    if progress is not None and len(requests) % 100:
        progress(len(requests) % 100)
    return [Cell(m, d, lang, correct[(m, d, lang)], counted[(m, d, lang)]) for (m, d, lang) in correct]


def request_count(trials: int | None) -> int:
    """How many requests a run makes (for a progress bar) without compiling anything."""
    domain = load_domain(DOMAIN)
    total = sum(len(s) for s in held_out_sequences(domain))
    return total if trials is None else min(trials, total)
