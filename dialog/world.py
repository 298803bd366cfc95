"""A domain with one layout chosen: item indices, vocabulary and geometry as arrays."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from dialog.domain.schema import Domain, Item
from dialog.domain.suggest import did_you_mean, listing
from dialog.errors import UserError


class UnknownItem(UserError, ValueError):
    def __init__(self, item_id: str, known: list[str]):
        self.item_id, self.known = item_id, known
        super().__init__(f"unknown item {item_id!r}{did_you_mean(item_id, known)}; the items are: {listing(known)}")


class NoLayout(UserError, ValueError):
    """A spatial operation on a voice-only domain."""


@dataclass(frozen=True, eq=False)
class World:
    domain: Domain
    layout_name: str | None

    @cached_property
    def items(self) -> tuple[Item, ...]:
        return tuple(self.domain.items)

    @cached_property
    def item_ids(self) -> tuple[str, ...]:
        return tuple(item.id for item in self.items)

    @property
    def n(self) -> int:
        return len(self.items)

    @cached_property
    def _index(self) -> dict[str, int]:
        return {item_id: i for i, item_id in enumerate(self.item_ids)}

    def index(self, item_id: str) -> int:
        try:
            return self._index[item_id]
        except KeyError:
            raise UnknownItem(item_id, list(self.item_ids)) from None

    @cached_property
    def vocabulary(self) -> tuple[str, ...]:
        """Every item word of the domain, sorted (``words`` of eq. 4.5)."""
        return tuple(sorted({w for item in self.items for w in item.words}))

    @cached_property
    def word_index(self) -> dict[str, int]:
        return {w: k for k, w in enumerate(self.vocabulary)}

    @cached_property
    def word_matrix(self) -> np.ndarray:
        """``M[w, i] = 1`` when word ``w`` is in item ``i``'s vocabulary."""
        matrix = np.zeros((len(self.vocabulary), self.n))
        for i, item in enumerate(self.items):
            for w in item.words:
                matrix[self.word_index[w], i] = 1.0
        return matrix

    @cached_property
    def positive_words(self) -> frozenset[str]:
        return frozenset(self.domain.response_words.positive)

    @cached_property
    def negative_words(self) -> frozenset[str]:
        return frozenset(self.domain.response_words.negative)

    @cached_property
    def response_words(self) -> frozenset[str]:
        """The words of l_r, positive and negative (4.3.2)."""
        return self.positive_words | self.negative_words

    # geometry -----------------------------------------------------------------
    @property
    def spatial(self) -> bool:
        return self.layout_name is not None

    def _layout(self):
        if self.layout_name is None:
            raise NoLayout(f"domain {self.domain.name!r} has no layouts: there are no positions")
        return self.domain.layouts[self.layout_name]

    @cached_property
    def positions(self) -> np.ndarray:
        layout = self._layout()
        return np.array([layout.items[item_id] for item_id in self.item_ids], dtype=float)

    @cached_property
    def head(self) -> np.ndarray:
        return np.array(self._layout().person.head, dtype=float)

    @cached_property
    def hand(self) -> np.ndarray:
        return np.array(self._layout().person.hand, dtype=float)

    @cached_property
    def elbow(self) -> np.ndarray | None:
        elbow = self._layout().person.elbow
        return None if elbow is None else np.array(elbow, dtype=float)

    @cached_property
    def face(self) -> np.ndarray:
        return np.array(self._layout().robot.face, dtype=float)
