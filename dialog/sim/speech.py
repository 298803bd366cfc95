"""What the simulated person says, when each word ends, and what the recogniser hears.

A request is a carrier phrase and one to three of the desired item's words (thesis
3.4.2's "hand me the silver spoon"), or a deictic phrase with no item word ("hand me
that"), sometimes with a spatial phrase naming a landmark ("the spoon next to the
bowl", 4.5). Item words are drawn without replacement with Zipf weights over the
item's vocabulary in the order the domain lists it. Every word takes
``1 / words_per_s`` seconds and reaches the robot ``asr_delay_s`` after it ends, unless
the recogniser drops or replaces it (``word_error_rate``; 4.5: "yes" heard as "hand").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dialog.errors import UserError
from dialog.sim.config import SimulationConfig
from dialog.world import World


@dataclass(frozen=True)
class Spoken:
    """One word the person said: when, why, and what the recogniser made of it (None: dropped)."""

    start: float
    end: float
    word: str
    heard: str | None
    role: str  # "carrier", "item", "landmark" or "answer"


@dataclass(frozen=True)
class Request:
    """The words of one request with their roles, how many name the item, and which one refers first.

    ``referring`` indexes the first item word, or the last word of a deictic phrase
    ("that"): the word a pointing stroke goes with.
    """

    words: tuple[tuple[str, str], ...]  # (word, role)
    item_words: int
    referring: int


class Speaker:
    def __init__(self, world: World, config: SimulationConfig):
        self.world, self.request_config, self.speech = world, config.request, config.speech
        self.vocabularies = [tuple(item.words) for item in world.items]
        s = config.request.zipf_exponent
        self.weights = [np.arange(1, len(v) + 1, dtype=float) ** -s for v in self.vocabularies]
        response = world.domain.response_words
        self.positive, self.negative = response.positive[0], response.negative[0]
        self.domain_words = tuple(sorted(set(world.vocabulary) | set(response.positive) | set(response.negative)))
        self.out_of_vocabulary = tuple(w for w in config.speech.out_of_vocabulary if w not in self.domain_words)
        if not self.out_of_vocabulary:
            raise UserError(
                "simulation.speech.out_of_vocabulary: every word listed is a domain word; list at least one that is not"
            )
        self.landmarks = self._landmarks() if world.spatial else [None] * world.n

    def _landmarks(self) -> list[int | None]:
        """For each item, the nearest item with another vocabulary (the landmark of 'next to the ...')."""
        positions = self.world.positions
        found: list[int | None] = []
        for i in range(self.world.n):
            others = [k for k in range(self.world.n) if set(self.vocabularies[k]) != set(self.vocabularies[i])]
            if not others:
                found.append(None)
                continue
            distances = np.linalg.norm(positions[others] - positions[i], axis=1)
            found.append(others[int(np.argmin(distances))])
        return found

    def item_words(self, item: int, count: int, rng: np.random.Generator) -> list[str]:
        """``count`` distinct words of the item, each drawn ∝ its Zipf weight among those left."""
        vocabulary, weights = self.vocabularies[item], self.weights[item].copy()
        chosen = []
        for _ in range(min(count, len(vocabulary))):
            cumulative = np.cumsum(weights)
            k = min(
                int(np.searchsorted(cumulative, rng.random() * cumulative[-1], side="right")),
                len(weights) - 1,
            )
            chosen.append(vocabulary[k])
            weights[k] = 0.0
        return chosen

    def request(self, item: int, first: bool, previous_item_words: int, rng: np.random.Generator) -> Request:
        """A first request, or a repeat that refines the last one (one item word more, never deictic)."""
        c = self.request_config
        if first and rng.random() < c.p_deictic_only:
            deictic = c.deictic.split()
            return Request(tuple((w, "carrier") for w in deictic), 0, len(deictic) - 1)
        if first:
            count = 1 + int(np.searchsorted(np.cumsum(c.word_counts), rng.random(), side="right"))
        else:
            count = previous_item_words + 1
        count = min(count, 3, len(self.vocabularies[item]))
        carrier = [(w, "carrier") for w in c.carrier.split()]
        words = carrier + [(w, "item") for w in self.item_words(item, count, rng)]
        landmark = self.landmarks[item]
        if landmark is not None and rng.random() < c.p_relational:
            words += [(w, "carrier") for w in c.relational.split()] + [(self.vocabularies[landmark][0], "landmark")]
        return Request(tuple(words), count, len(carrier))

    def answer(self, yes: bool) -> tuple[tuple[str, str], ...]:
        return (((self.positive if yes else self.negative), "answer"),)

    def recognise(self, word: str, rng: np.random.Generator) -> str | None:
        """The word as the recogniser reports it: itself, dropped (None), or another word."""
        s = self.speech
        if rng.random() >= s.word_error_rate:
            return word
        if rng.random() < s.deletion_share:
            return None
        if rng.random() < s.in_vocabulary_share:
            others = [w for w in self.domain_words if w != word]
            if others:
                return others[int(rng.integers(len(others)))]
        return self.out_of_vocabulary[int(rng.integers(len(self.out_of_vocabulary)))]

    def say(self, words: tuple[tuple[str, str], ...], start: float, rng: np.random.Generator) -> list[Spoken]:
        """The words spoken one after another from ``start``, each through the recogniser."""
        length = 1.0 / self.speech.words_per_s
        return [
            Spoken(start + k * length, start + (k + 1) * length, word, self.recognise(word, rng), role)
            for k, (word, role) in enumerate(words)
        ]
