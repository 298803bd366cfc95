"""Which words refer to which items, kept sparse both ways, and draws of one word per item from it.

A domain of 10,000 items and 100,000 words would need an 8 GB words × items matrix; these
structures are as large as the items' word lists. Used by the language modalities
(plugins/language.py) and the pragmatic speaker's utterance set (plugins/utterances.py).
"""

from __future__ import annotations

from collections.abc import Sequence
from contextlib import nullcontext
from dataclasses import dataclass

import numpy as np

from dialog.world import World


def gather(ptr: np.ndarray, values: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """CSR rows ``rows``: (which of ``rows`` each entry belongs to, the entries), in order."""
    lengths = ptr[rows + 1] - ptr[rows]
    owner = np.repeat(np.arange(len(rows)), lengths)
    offset = np.arange(int(lengths.sum())) - np.repeat(np.cumsum(lengths) - lengths, lengths)
    return owner, values[np.repeat(ptr[rows], lengths) + offset]


@dataclass(frozen=True, eq=False)
class ItemWords:
    """Which vocabulary rows each item has (``item_ptr``/``item_word``, ascending) and which items
    each row refers to (``word_ptr``/``word_item``, ascending): the word matrix, kept sparse."""

    item_ptr: np.ndarray
    item_word: np.ndarray
    word_ptr: np.ndarray
    word_item: np.ndarray

    @classmethod
    def of(cls, world: World) -> ItemWords:
        index = world.word_index
        rows = [sorted(index[w] for w in item.words) for item in world.items]
        item_ptr = np.concatenate([[0], np.cumsum([len(r) for r in rows])]).astype(np.int64)
        item_word = np.array([w for r in rows for w in r], dtype=np.int64)
        owner = np.repeat(np.arange(world.n), np.diff(item_ptr))
        order = np.argsort(item_word, kind="stable")  # by word, items ascending within a word
        counts = np.bincount(item_word, minlength=len(world.vocabulary))
        word_ptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        return cls(item_ptr, item_word, word_ptr, owner[order])

    def referents(self, rows: Sequence[int]) -> np.ndarray:
        """The items the words ``rows`` refer to, an item once per word (so "red red" counts twice)."""
        return gather(self.word_ptr, self.word_item, np.asarray(rows, dtype=np.int64))[1]


class WordSampler:
    """One word for item i per uniform u: the inverse of item i's cumulative weights over the
    vocabulary (a draw is the number of cumulative weights below u × their total, as a dense
    items × words table would give it), without the table. A word of item i weighs ``own[e]``
    (e its entry in ``ItemWords``), any other word ``scale[i] · base[w]``."""

    def __init__(self, words: ItemWords, base: np.ndarray, scale: np.ndarray, own: np.ndarray):
        lengths = np.diff(words.item_ptr)
        owner = np.repeat(np.arange(len(lengths)), lengths)
        self.words, self._scale = words, scale
        self._cumulative = np.cumsum(base)
        gain = own - scale[owner] * base[words.item_word]  # what each own word adds to its base weight
        self._gained = _segment_cumsum(gain, lengths)  # the item's own words up to each, inclusive
        before = np.concatenate([[0.0], self._cumulative])[words.item_word]
        self._start = scale[owner] * before + self._gained - gain  # where each own word's weight begins
        self._end = self._start + own
        self._total = scale * self._cumulative[-1] + np.bincount(owner, gain, minlength=len(lengths))
        self._padded = _padded_rows(self._start, lengths, owner)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            # a draw's x is at most its item's total, so x / scale neither divides by zero nor
            # overflows: no error state to set a draw (4 µs, a fifth of a small draw)
            self._quiet = bool(np.all(scale > 0) and np.all(self._total / scale < 1e300))

    def probabilities(self) -> np.ndarray:
        """Every word's probability for every item, (words, items): the distribution ``draw`` samples
        (dense; for the planners' exact expectation on small domains)."""
        base = np.diff(self._cumulative, prepend=0.0)
        weights = self._scale[None, :] * base[:, None]
        lengths = np.diff(self.words.item_ptr)
        owner = np.repeat(np.arange(len(lengths)), lengths)
        weights[self.words.item_word, owner] = self._end - self._start  # an item's own words weigh ``own``
        return weights / self._total[None, :]

    def draw(self, items: np.ndarray, u: np.ndarray) -> np.ndarray:
        x = u * self._total[items]
        first = self.words.item_ptr[items]
        if self._padded is not None:  # own words before x: each row's starts ascend, so a count
            after = first + np.add.reduce(self._padded.take(items, axis=1) < x, axis=0)
        else:
            after = _first_at_least(self._start, first, self.words.item_ptr[items + 1], x)
        last = np.maximum(after - 1, 0)
        own = (after > first) & (x <= self._end[last])
        x = x - np.where(after > first, self._gained[last], 0.0)  # back on the base weights' scale
        quiet = nullcontext() if self._quiet else np.errstate(divide="ignore", invalid="ignore", over="ignore")
        with quiet:  # a zero scale: others weigh nothing
            other = np.searchsorted(self._cumulative, x / self._scale[items], side="left")
        return np.where(own, self.words.item_word[last], np.minimum(other, len(self._cumulative) - 1))


PADDED_CELLS = 1 << 16  # items × their longest word list up to which a draw counts instead of searching


def _padded_rows(values: np.ndarray, lengths: np.ndarray, owner: np.ndarray) -> np.ndarray | None:
    """Each item's segment of ``values`` as a column (longest, items), padded with +inf, or None when
    that table would be large: counting a column's values below x is then one gather and one
    comparison, where the binary search (``_first_at_least``) takes about 30 numpy calls. Columns, so
    that the gather, the comparison and the count each run along contiguous memory."""
    longest = int(lengths.max()) if len(lengths) else 0
    if longest == 0 or len(lengths) * longest > PADDED_CELLS:
        return None
    columns = np.full((longest, len(lengths)), np.inf)
    position = np.arange(len(values)) - np.repeat(np.cumsum(lengths) - lengths, lengths)
    columns[position, owner] = values
    return columns


def _first_at_least(values: np.ndarray, lo: np.ndarray, hi: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Row by row, the first index in [lo, hi) whose value is at least x (hi if none): a binary
    search within each row's ascending segment of ``values``."""
    lo, hi = lo.copy(), hi.copy()
    while True:
        open_ = lo < hi
        if not open_.any():
            return lo
        mid = (lo + hi) // 2
        below = open_ & (values[np.minimum(mid, len(values) - 1)] < x)
        lo = np.where(below, mid + 1, lo)
        hi = np.where(open_ & ~below, mid, hi)


def _segment_cumsum(values: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Running sums of ``values`` that start again at each segment of the given lengths."""
    total = np.concatenate([[0.0], np.cumsum(values)])
    return total[1:] - np.repeat(total[np.cumsum(lengths) - lengths], lengths)
