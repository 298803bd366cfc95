"""N-gram counts over ordered item sequences, their smoothed estimates, and the counts file.

Chapter 3 predicts the next item a person asks for from the items asked for before it,
by counting a corpus of ordered sequences (recipes): the unigram ``p(x_t)`` (eq. 3.8),
the bigram ``p(x_t | x_{t-1})`` (eq. 3.9) and the trigram ``p(x_t | x_{t-2}, x_{t-1})``
(eq. 3.10), each a count divided by a count.

**Smoothing: interpolated absolute discounting** (Ney, Essen & Kneser 1994), backing off
to the next lower order and, below the unigram, to uniform::

    p1(w)       = (max(c(w) - D1, 0)      + D1 · T1      / V)        / N
    p2(w | u)   = (max(c(u w) - D2, 0)    + D2 · T2(u)   · p1(w))    / c(u ·)
    p3(w | t u) = (max(c(t u w) - D3, 0)  + D3 · T3(t u) · p2(w | u)) / c(t u ·)

``c(u ·)`` counts ``u`` followed by anything, ``T2(u)`` the distinct items seen after it;
a history never seen backs off whole (``p2(w | u) = p1(w)``). ``D_k = n1 / (n1 + 2 n2)``
from order k's count-of-counts (``n1`` n-grams seen once, ``n2`` twice), the estimate of
Ney et al.; 0.5 when nothing was seen once (a formula that would give 0). Why this one:
the thesis's raw ratios make any pair the corpus lacks impossible, and a person who asks
for it next could then never be understood; add-one smoothing would hand most of a sparse
trigram row to unseen items (the kitchen: 70³ = 343,000 cells, 20,000 trigrams seen),
while a discount takes the same small amount from every seen count and gives it to unseen
items in proportion to the lower order, so seen pairs keep nearly their raw ratio and the
model's ranking of seen items is the thesis's. It needs no held-out tuning (Witten-Bell would also do; Chen &
Goodman 1998 found absolute discounting the better of the two on small counts). Every
probability is positive: D > 0 and the chain ends in the uniform ``1 / V``. When every
item has been seen, ``p1`` is exactly eq. 3.8.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dialog.errors import UserError

FORMAT = "deixis-ngram-counts"
VERSION = 1
ORDERS = {"unigram": 1, "bigram": 2, "trigram": 3}
NO_SINGLETONS_DISCOUNT = 0.5


class CountsError(UserError, ValueError):
    """A counts file that cannot be read or does not fit the domain; the message says why."""


@dataclass(eq=False)
class NgramCounts:
    """Counts of items, pairs and triples over sequences of item indices into ``items``."""

    domain: str
    items: tuple[str, ...]
    unigram: np.ndarray  # (n,)
    bigram: np.ndarray  # (n, n): [previous, next]
    trigram: dict[tuple[int, int, int], int]  # sparse: 70³ cells, most of them empty
    source: dict[str, Any] = field(default_factory=dict)  # provenance: corpus, hold-out, mapping

    @classmethod
    def from_sequences(
        cls, sequences: Iterable[Sequence[int]], domain: str, items: Sequence[str], source: dict | None = None
    ) -> NgramCounts:
        n = len(items)
        unigram = np.zeros(n, dtype=np.int64)
        bigram = np.zeros((n, n), dtype=np.int64)
        trigram: dict[tuple[int, int, int], int] = {}
        for sequence in sequences:
            s = list(sequence)
            for i in s:
                unigram[i] += 1
            for a, b in zip(s, s[1:], strict=False):
                bigram[a, b] += 1
            for triple in zip(s, s[1:], s[2:], strict=False):
                trigram[triple] = trigram.get(triple, 0) + 1
        return cls(domain, tuple(items), unigram, bigram, trigram, dict(source or {}))

    @property
    def n(self) -> int:
        return len(self.items)

    def to_json(self) -> dict[str, Any]:
        """Indices into ``items``; ``bigram`` and ``trigram`` one row per history: the history's
        one or two indices, then (next item, count) pairs — a third of the size of one row per n-gram."""
        bigram_rows = [[a, *_pairs(self.bigram[a])] for a in range(self.n) if self.bigram[a].any()]
        trigram_rows: dict[tuple[int, int], list[int]] = {}
        for (a, b, c), k in sorted(self.trigram.items()):
            trigram_rows.setdefault((a, b), []).extend((c, k))
        return {
            "format": FORMAT,
            "version": VERSION,
            "domain": self.domain,
            "items": list(self.items),
            "source": self.source,
            "unigram": self.unigram.tolist(),
            "bigram": bigram_rows,
            "trigram": [[a, b, *pairs] for (a, b), pairs in trigram_rows.items()],
        }

    def write(self, path: Path) -> None:
        path.write_text(json.dumps(self.to_json(), separators=(",", ":")) + "\n", encoding="utf-8")

    @classmethod
    def from_json(cls, data: Any) -> NgramCounts:
        """Counts from a parsed file; ``CountsError`` says what is wrong with it."""
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise CountsError(f'not a counts file (no "format": "{FORMAT}"; make one with `deixis context fit`)')
        if data.get("version") != VERSION:
            raise CountsError(f"counts file version {data.get('version')!r}; this Deixis reads version {VERSION}")
        try:
            items = tuple(str(i) for i in data["items"])
            n = len(items)
            unigram = np.asarray(data["unigram"], dtype=np.int64)
            pairs = {(int(a), c): k for a, *row in data["bigram"] for c, k in _unpaired(row)}
            trigram = {(int(a), int(b), c): k for a, b, *row in data["trigram"] for c, k in _unpaired(row)}
            indices = [i for key in (*pairs, *trigram) for i in key]
            if unigram.shape != (n,) or (indices and (min(indices) < 0 or max(indices) >= n)):
                raise ValueError("an index or a length does not match the items")
            if (unigram < 0).any() or any(k <= 0 for k in (*pairs.values(), *trigram.values())):
                raise ValueError("a count that is not positive")
            bigram = np.zeros((n, n), dtype=np.int64)
            for (a, c), k in pairs.items():
                bigram[a, c] = k
            return cls(str(data["domain"]), items, unigram, bigram, trigram, dict(data.get("source") or {}))
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise CountsError(f"malformed counts file ({exc})") from None

    @classmethod
    def read(cls, path: Path) -> NgramCounts:
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise CountsError(f"no counts file {path} (make it with `deixis context fit`)") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise CountsError(f"cannot read {path}: {exc}") from None
        try:
            return cls.from_json(json.loads(text))
        except json.JSONDecodeError as exc:
            raise CountsError(f"{path} is not JSON (line {exc.lineno}: {exc.msg})") from None

    def mismatch(self, domain: str, items: Sequence[str]) -> str | None:
        """Why these counts were not made for this domain's items, or None when they were."""
        if self.domain != domain:
            return f"the counts were made for domain {self.domain!r}, not {domain!r}: re-run `deixis context fit`"
        if tuple(items) != self.items:
            missing = [i for i in items if i not in self.items]
            extra = [i for i in self.items if i not in items]
            if not missing and not extra:
                return "the counts were made for the same items in another order: re-run `deixis context fit`"
            parts = [f"no counts for {', '.join(missing[:5])}" if missing else ""]
            parts.append(f"counts for items the domain lacks: {', '.join(extra[:5])}" if extra else "")
            return "the counts were made for other items (" + "; ".join(p for p in parts if p) + ")"
        return None


def _pairs(row: np.ndarray) -> list[int]:
    """A count row as flat (index, count) pairs of its nonzero entries."""
    return [int(v) for c in np.flatnonzero(row) for v in (c, row[c])]


def _unpaired(flat: list[Any]) -> list[tuple[int, int]]:
    if len(flat) % 2:
        raise ValueError("a row's (item, count) pairs are incomplete")
    return [(int(flat[k]), int(flat[k + 1])) for k in range(0, len(flat), 2)]


def discount(counts: Iterable[int]) -> float:
    """``n1 / (n1 + 2 n2)`` over the nonzero counts of one order (Ney et al. 1994)."""
    values = np.fromiter(counts, dtype=np.int64)
    n1, n2 = int(np.sum(values == 1)), int(np.sum(values == 2))
    return n1 / (n1 + 2 * n2) if n1 > 0 else NO_SINGLETONS_DISCOUNT


def _interpolated(counts: np.ndarray, d: float, lower: np.ndarray) -> np.ndarray:
    """Rows over the last axis: ``(max(c - D, 0) + D·T·lower) / Σc``, or ``lower`` where ``Σc = 0``."""
    total = counts.sum(axis=-1, keepdims=True)
    types = (counts > 0).sum(axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        mixed = (np.maximum(counts - d, 0.0) + d * types * lower) / total
    return np.where(total > 0, mixed, lower)


@dataclass(frozen=True, eq=False)
class NgramModel:
    """The smoothed estimates of one set of counts: ``unigram`` (n,), ``bigram`` (n, n), and trigram
    rows made when first asked for (``trigram_row``): a dense (n, n, n) table would be 8 GB at 1,000 items."""

    unigram: np.ndarray
    bigram: np.ndarray  # [previous, next]
    discounts: tuple[float, float, float]
    trigram_counts: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]]  # history -> (next items, counts)
    _rows: dict[tuple[int, int], np.ndarray] = field(default_factory=dict, repr=False)

    @classmethod
    def estimate(cls, counts: NgramCounts) -> NgramModel:
        n = counts.n
        d1 = discount(counts.unigram[counts.unigram > 0])
        d2 = discount(counts.bigram[counts.bigram > 0])
        d3 = discount(counts.trigram.values())
        if counts.unigram.sum() > 0:
            unigram = _interpolated(counts.unigram.astype(float), d1, np.full(n, 1.0 / n))
        else:
            unigram = np.full(n, 1.0 / n)
        bigram = _interpolated(counts.bigram.astype(float), d2, unigram[None, :])
        grouped: dict[tuple[int, int], list[tuple[int, int]]] = {}
        for (a, b, c), k in counts.trigram.items():
            grouped.setdefault((a, b), []).append((c, k))
        trigram_counts = {
            h: (np.array([c for c, _ in row]), np.array([k for _, k in row])) for h, row in grouped.items()
        }
        for table in (unigram, bigram):
            table.setflags(write=False)
        return cls(unigram, bigram, (d1, d2, d3), trigram_counts)

    def trigram_row(self, a: int, b: int) -> np.ndarray:
        """``p3(. | a b)``; the bigram after b when a b was never followed by anything."""
        row = self._rows.get((a, b))
        if row is None:
            seen = self.trigram_counts.get((a, b))
            if seen is None:
                return self.bigram[b]
            d = self.discounts[2]
            items, counts = seen
            row = d * len(items) * self.bigram[b]
            row[items] += np.maximum(counts - d, 0.0)
            row /= counts.sum()
            row.setflags(write=False)
            self._rows[(a, b)] = row
        return row

    def predict(self, order: int, history: Sequence[int]) -> np.ndarray:
        """``p(next | history)`` with at most ``order - 1`` items of history, the most recent last.

        A shorter history uses the highest order it allows: the first request the unigram,
        the second a trigram model's bigram.
        """
        used = min(order - 1, len(history))
        if used <= 0:
            return self.unigram
        if used == 1:
            return self.bigram[history[-1]]
        return self.trigram_row(history[-2], history[-1])


def perplexity(model: NgramModel, order: int, sequences: Iterable[Sequence[int]]) -> float:
    """``2^(-mean log2 p)`` of every item of ``sequences`` given the ones before it (lower is better)."""
    total, count = 0.0, 0
    for sequence in sequences:
        s = list(sequence)
        for k, item in enumerate(s):
            total += math.log2(model.predict(order, s[:k])[item])
            count += 1
    return 2.0 ** (-total / count) if count else math.nan
