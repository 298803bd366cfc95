"""The pragmatic speaker's utterance set U and the normaliser of eq. 7.3 (docs/model.md §3.2).

An utterance's vector ``u`` counts, for each item, the words that refer to it (``l_b(i)``).
Words with the same referents form a *word class*; an utterance of k words is a multiset of k
classes, its vector the sum of their indicator vectors. ``U`` is the SET of the vectors of one to
K = ``max_words`` words: two multisets that make one vector ("duck marker" and "plastic", when
plastic names exactly the duck and the marker) are one utterance vector and count once.

``Z_i = Σ_{u∈U} exp(θ Pr_lex(i | u))`` depends on u only through ``(u_i, |u|)``, so it is read off
generating functions, never by listing U (up to C³/6 vectors for C classes):

1. *Collisions*: the pairs of disjoint multisets of at most K classes with one vector, found by a
   search that, at an item where the two sides differ, adds a class containing it to the side
   that is short there, pruned when the room left cannot cover the difference.
2. *One multiset per vector*: order multisets by length, then lexicographically (a monomial
   order), and let a vector's least multiset stand for it. The others are exactly the multiples of
   the minimal larger sides of collisions, ``L``; by inclusion–exclusion over the least common
   multiples λ of L, ``Σ_{representatives μ} X^μ = Σ_λ c(λ) X^λ / Π_c (1 − X_c)`` (c(1) = 1).
3. *Per item*: with ``X_c = x·y^|c|·z^[i∈c]`` (x counts words, y referents, z the words that refer
   to i), ``1 / Π_c (1 − X_c)`` is one product ``G(x, y)`` over all classes, shared by every item,
   times a short factor for the item's own classes; the λ that touch item i add a local term. Each
   term is a sum of ``exp(θ Pr_lex)`` over G's coefficients, tabulated once per key.

With K ≤ 3 (the thesis's planning bound, 7.3.2) every λ is a minimal larger side or the
three-class lcm of two two-class ones that share a class, so the work grows with the number of
collisions, not with U. Domains past the work budgets are refused with ``UtteranceSetTooLarge``.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import combinations
from math import comb

import numpy as np

from plugins.vocabulary import gather

MAX_WORDS = 3
SEARCH_BUDGET = 4_000_000  # item and class visits of the collision search (about 2-4 s of Python)
TABLE_BUDGET = 500_000_000  # multiply-adds of the exp(θ Pr_lex) tables (about 5 s, in blocks of 1M entries)
TERM_BUDGET = 5_000_000  # per-item terms held at once (at most about 400 MB at the peak)
_BLOCK = 1 << 20  # entries of one block of the table computation


class UtteranceSetTooLarge(ValueError):
    """The exact normaliser would exceed a work budget; the message names the budget."""


@dataclass(frozen=True, eq=False)
class WordClasses:
    """Words grouped by their referents. ``members[c]``: the items class c refers to, ascending;
    ``of_item[i]``: the classes item i is in, ascending; ``word_class[w]``: the class of word row w;
    the same incidence as CSR arrays (``item_ptr``/``item_class``, ``member_ptr``/``member_item``)."""

    members: tuple[tuple[int, ...], ...]
    of_item: tuple[tuple[int, ...], ...]
    word_class: np.ndarray
    sizes: np.ndarray
    item_ptr: np.ndarray
    item_class: np.ndarray
    member_ptr: np.ndarray
    member_item: np.ndarray

    @property
    def n(self) -> int:
        return len(self.of_item)


def word_classes(item_rows: Sequence[Sequence[int]], n_rows: int) -> WordClasses:
    """The classes of the word rows ``0..n_rows-1``; ``item_rows[i]``: item i's rows, each once."""
    referents: list[list[int]] = [[] for _ in range(n_rows)]
    for i, rows in enumerate(item_rows):
        for w in rows:
            referents[w].append(i)
    found: dict[tuple[int, ...], int] = {}
    word_found = np.full(n_rows, -1, dtype=np.int64)
    for w, items in enumerate(referents):
        if items:
            word_found[w] = found.setdefault(tuple(items), len(found))
    # the largest classes first, so that a collision search from a pair's first class adds only
    # classes no larger than it (plugins/utterances.collisions)
    by_size = sorted(found, key=len, reverse=True)  # stable: ties keep their first appearance
    renumber = np.empty(len(found), dtype=np.int64)
    renumber[[found[m] for m in by_size]] = np.arange(len(found))
    word_class = np.where(word_found >= 0, renumber[np.maximum(word_found, 0)], -1)
    members: tuple[tuple[int, ...], ...] = tuple(by_size)
    of_item: list[list[int]] = [[] for _ in item_rows]
    for c, member_items in enumerate(members):
        for i in member_items:
            of_item[i].append(c)
    sizes = np.array([len(m) for m in members], dtype=np.int64)
    return WordClasses(
        members,
        tuple(tuple(cs) for cs in of_item),
        word_class,
        sizes,
        _pointers([len(cs) for cs in of_item]),
        np.array([c for cs in of_item for c in cs], dtype=np.int64),
        _pointers(sizes.tolist()),
        np.array([i for m in members for i in m], dtype=np.int64),
    )


def _pointers(lengths: Sequence[int]) -> np.ndarray:
    return np.concatenate([[0], np.cumsum(lengths, dtype=np.int64)]).astype(np.int64)


# --- 1. collisions ------------------------------------------------------------------------------


def collisions(classes: WordClasses, max_words: int, budget: int | None = None) -> set[tuple[tuple, tuple]]:
    """Every pair (P, Q) of disjoint multisets (sorted tuples) of 1..max_words classes with one
    vector, P holding the pair's least class; past ``budget`` steps (SEARCH_BUDGET) it gives up."""
    budget = SEARCH_BUDGET if budget is None else budget
    members, of_item = classes.members, classes.of_item
    found: set[tuple[tuple[int, ...], tuple[int, ...]]] = set()
    work = 0
    for first in range(len(members) if max_words > 1 else 0):
        start: tuple[tuple[int, ...], tuple[int, ...]] = ((first,), ())
        seen = {start}
        stack = [(start, dict.fromkeys(members[first], 1))]
        while stack:
            (P, Q), delta = stack.pop()
            if not delta:
                found.add((P, Q))
                continue
            closable, cost = _closable(delta, P, Q, first, max_words, of_item)
            work += cost
            if work > budget:
                raise UtteranceSetTooLarge(
                    f"the items' words overlap in too many ways to count the pragmatic speaker's utterances of "
                    f"up to {max_words} words exactly within {budget:,} steps (words that each name a few of many "
                    f"items do this); use model: unigram, or a lower max_words (1 needs no search)"
                )
            if not closable:
                continue
            item = min(delta, key=lambda i: len(of_item[i]))
            work += len(of_item[item])
            grow_q = delta[item] > 0  # the item is in more of P's classes: Q must gain one with it
            for c in of_item[item]:
                if c < first or c in (P if grow_q else Q):
                    continue
                child = (P, tuple(sorted((*Q, c)))) if grow_q else (tuple(sorted((*P, c))), Q)
                if child in seen:
                    continue
                seen.add(child)
                step = -1 if grow_q else 1
                work += len(delta) + len(members[c])
                moved = dict(delta)
                for j in members[c]:
                    v = moved.get(j, 0) + step
                    if v:
                        moved[j] = v
                    else:
                        del moved[j]
                stack.append((child, moved))
    return found


def _closable(delta: dict, P: tuple, Q: tuple, first: int, max_words: int, of_item) -> tuple[bool, int]:
    """Whether the classes P and Q may still gain can cancel ``delta`` (ΣP − ΣQ), and the items looked at.

    Where P exceeds Q, Q must gain classes covering the excess: with ``room`` classes left, each
    covering at most ``overlap`` of those items, the excess must be at most room × overlap.
    """
    cost = len(delta)
    for sign, side, other in ((1, Q, P), (-1, P, Q)):
        short = [j for j, v in delta.items() if v * sign > 0]
        if not short:
            continue
        room = max_words - len(side)
        if room == 0:
            return False, cost
        overlap: Counter = Counter(c for j in short for c in of_item[j] if c >= first and c not in other)
        cost += sum(len(of_item[j]) for j in short)
        if not overlap or sign * sum(delta[j] for j in short) > room * max(overlap.values()):
            return False, cost
    return True, cost


# --- 2. one multiset per vector ------------------------------------------------------------------


def _larger(P: tuple, Q: tuple) -> tuple:
    """The larger of two sorted multisets: the longer, or at equal length the one with more of the
    first class where they differ (for sorted tuples of equal length, the lexicographically smaller)."""
    return P if (len(P), Q) > (len(Q), P) else Q


def _sub_multisets(m: tuple) -> set[tuple]:
    return {s for r in range(1, len(m)) for s in combinations(m, r)}


def minimal_larger_sides(pairs: set[tuple[tuple, tuple]]) -> list[tuple]:
    """L: the multisets that stand for no vector (a smaller one makes theirs) all of whose parts do."""
    larger = {_larger(P, Q) for P, Q in pairs}
    return sorted(m for m in larger if not (_sub_multisets(m) & larger))


def numerator(minimal: Sequence[tuple], max_words: int) -> list[tuple[tuple, int]]:
    """The λ ≠ 1 with c(λ) ≠ 0, for max_words ≤ 3: each minimal multiset with c = −1, and each
    three-class lcm of two two-class minimal multisets with c = (its two-class minimal divisors) − 1
    (the alternating sum over the subsets of two or more of them)."""
    terms = {m: -1 for m in minimal}
    pairs = [m for m in minimal if len(m) == 2]
    pair_set = set(pairs)
    by_class = defaultdict(list)
    for m in pairs:
        for c in set(m):
            by_class[c].append(m)
    lcms = set()
    for group in by_class.values():
        for a, b in combinations(group, 2):
            lcm = tuple(sorted((Counter(a) | Counter(b)).elements()))
            if len(lcm) <= max_words:
                lcms.add(lcm)
    for lcm in lcms:
        terms[lcm] = len({s for s in combinations(lcm, 2)} & pair_set) - 1
    return [(m, c) for m, c in terms.items() if c]


# --- 3. the normaliser -----------------------------------------------------------------------------


def listener(a, s, n: int, alpha: float):
    """Eq. 7.2: ``Pr_lex(i | u) = ((1 − α) u_i + α) / ((1 − α) |u| + α n)``."""
    return ((1 - alpha) * a + alpha) / ((1 - alpha) * s + alpha * n)


@dataclass(frozen=True, eq=False)
class Normaliser:
    """``log Z_i = θ·peak_i + log_rest_i``: ``peak_i`` is the largest Pr_lex(i | u) over U, so
    ``log_rest_i`` ≥ 0 stays finite for any finite θ."""

    peak: np.ndarray
    log_rest: np.ndarray


def normaliser(classes: WordClasses, max_words: int, alpha: float, theta: float) -> Normaliser:
    """``Z_i = Σ_{u∈U} exp(θ Pr_lex(i | u))`` for every item (the module docstring's method)."""
    if not 1 <= max_words <= MAX_WORDS:
        raise ValueError(f"max_words must be 1 to {MAX_WORDS}, not {max_words}")
    n, K = classes.n, max_words
    terms = numerator(minimal_larger_sides(collisions(classes, K)), K)
    span = K * int(classes.sizes.max()) + 1  # |u| of K words is below this
    every = _all_classes(classes.sizes, K, span)  # G(x, y)
    representatives = every + _times_numerator(every, terms, classes.sizes, K, span)  # G · Σ_λ c(λ) X^λ
    nonempty = representatives.copy()
    nonempty[0, 0] = 0.0  # the empty utterance is not in U
    peak = _peaks(classes, K, alpha)
    item, k, a, shift, coef = _local_terms(classes, K, span)
    # the main term: each local term times the shared product, with K - k words left for it
    base = np.where(k == 0, 2, 0)
    keys = [(base, a, K - k, shift, item, coef)]
    keys.append(_touching_terms(classes, terms, K, (item, k, a, shift, coef)))
    total = _evaluate([representatives, every, nonempty], keys, peak, n, K, alpha, theta)
    # Σ_{u∈U} exp(θ (Pr_lex − peak)) ≥ 1, the peak's own vector being in U: held there against rounding
    return Normaliser(peak, np.log(np.maximum(total, 1.0)))


def _all_classes(sizes: np.ndarray, K: int, span: int) -> np.ndarray:
    """G[k, s]: the multisets of k classes whose sizes add up to s, k ≤ K (Π_c 1 / (1 − x y^|c|))."""
    G = np.zeros((K + 1, span))
    G[0, 0] = 1.0
    for size, count in zip(*np.unique(sizes, return_counts=True), strict=True):
        size, grown = int(size), G.copy()
        for k in range(1, K + 1):
            for t in range(1, k + 1):  # t copies from `count` classes of this size: C(count + t - 1, t)
                grown[k, t * size :] += comb(int(count) + t - 1, t) * G[k - t, : span - t * size]
        G = grown
    return G


def _times_numerator(G: np.ndarray, terms, sizes: np.ndarray, K: int, span: int) -> np.ndarray:
    """Σ_{λ≠1} c(λ) X^λ · G, truncated at K words (λ has two or three classes, so G's rows 0 and 1)."""
    out = np.zeros_like(G)
    if not terms:
        return out
    degree = np.array([len(m) for m, _ in terms])
    size = np.array([int(sizes[list(m)].sum()) for m, _ in terms])
    coef = np.array([c for _, c in terms], dtype=float)
    support = [np.flatnonzero(row) for row in G]
    _within_budget(sum(int((degree == d).sum()) * len(support[j]) for d in (2, 3) for j in range(K - d + 1)))
    for d in _distinct(degree):
        mine = np.flatnonzero(degree == d)
        for j in range(K - int(d) + 1):
            nz = support[j]
            step = max(1, _BLOCK // max(len(nz), 1))
            for lo in range(0, len(mine), step):
                part = mine[lo : lo + step]
                index = (size[part][:, None] + nz[None, :]).ravel()
                out[d + j] += np.bincount(index, (coef[part][:, None] * G[j, nz][None, :]).ravel(), minlength=span)
    return out


def _distinct(values: np.ndarray) -> list[int]:
    """The distinct values of an integer array, ascending: ``np.unique`` without its masked-array
    check, which imports ``numpy.ma`` (some 8 ms of a cold ``deixis script``)."""
    return sorted(set(values.tolist()))


def _within_budget(work: int, budget: int | None = None, what: str = "table terms") -> None:
    budget = TABLE_BUDGET if budget is None else budget
    if work > budget:
        raise UtteranceSetTooLarge(
            f"the pragmatic speaker's normaliser needs {work:,} {what}, more than its budget of {budget:,} "
            f"(many words naming sets of items of many different sizes); use model: unigram, or a lower max_words"
        )


def _peaks(classes: WordClasses, K: int, alpha: float) -> np.ndarray:
    """max_{u∈U} Pr_lex(i | u): j copies of the item's smallest class for the best j (more referring
    words raise Pr_lex, more referents lower it); an item in no class, the smallest class of all."""
    n = classes.n
    smallest = np.full(n, np.iinfo(np.int64).max)
    np.minimum.at(smallest, np.repeat(np.arange(n), np.diff(classes.item_ptr)), classes.sizes[classes.item_class])
    j = np.arange(1, K + 1)[:, None]
    best = listener(j, j * np.where(smallest < np.iinfo(np.int64).max, smallest, 1), n, alpha).max(axis=0)
    return np.where(np.diff(classes.item_ptr) > 0, best, listener(0, int(classes.sizes.min()), n, alpha))


def _local_terms(classes: WordClasses, K: int, span: int):
    """The terms of ``Π_{c∋i} (1 − x y^|c|) / (1 − x y^|c| z)`` up to x^K for every item i, as arrays
    (item, k words, a = z's power, shift = y's power, coef), sorted by item: the item's own classes
    taken out of G (as if they did not refer to it) and put back as referring. Per class,
    ``(1 − u) / (1 − u z) = 1 + Σ_{t≥1} u^t (z^t − z^{t−1})``.

    A term is kept as one integer key ((item·(K+1) + k)·(K+1) + a)·2·span + shift and its coefficient
    (16 bytes), so that t more words of size s add t·((K+1)·2·span + s) and z^t adds t·2·span.
    """
    word, power = (K + 1) * 2 * span, 2 * span  # what one more word, and one more z, add to a key
    degree = np.diff(classes.item_ptr)
    key = np.arange(classes.n, dtype=np.int64) * (K + 1) * word
    coef = np.ones(classes.n)
    finished = []
    for r in range(int(degree.max(initial=0))):
        item = key // ((K + 1) * word)
        busy = degree[item] > r
        finished.append((key[~busy], coef[~busy]))
        key, coef, item = key[busy], coef[busy], item[busy]
        k = key // word % (K + 1)
        size = classes.sizes[classes.item_class[classes.item_ptr[item] + r]]
        keys, coefs = [key], [coef]
        for t in range(1, K + 1):
            ok = k + t <= K
            grown = key[ok] + t * (word + size[ok]) + (t - 1) * power
            keys += [grown + power, grown]  # z^t and -z^(t-1)
            coefs += [coef[ok], -coef[ok]]
        key, coef = np.concatenate(keys), np.concatenate(coefs)
        if len(key) > _BLOCK:  # equal terms added up on the way only when there are many (sorting costs)
            key, coef = _merged(key, coef)
        _within_budget(len(key), TERM_BUDGET, "per-item terms")
    finished.append((key, coef))
    key, coef = _merged(*(np.concatenate(col) for col in zip(*finished, strict=True)))
    shift, rest = key % power, key // power
    a, rest = rest % (K + 1), rest // (K + 1)
    k, item = rest % (K + 1), rest // (K + 1)
    return item, k, a, shift, coef


def _merged(key: np.ndarray, coef: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Terms with the same key added up, zero sums dropped, in key order (so by item)."""
    order = np.argsort(key, kind="stable")
    key = key[order]
    first = np.flatnonzero(np.diff(key, prepend=key[:1] - 1))  # where each run of one key starts
    total = np.add.reduceat(coef[order], first)
    keep = total != 0
    return key[first][keep], total[keep]


def _touching_terms(classes: WordClasses, terms, K: int, local):
    """The λ that touch item i (u_i(λ) = a_λ > 0) count there with z^{a_λ} instead of the z^0 of the
    shared numerator: c(λ) X^λ (z^{a_λ} − 1) times the item's local terms of at most K − |λ| words."""
    empty = np.zeros(0, dtype=np.int64)
    if not terms:
        return (empty, empty, empty, empty, empty, np.zeros(0))
    lam_class = np.array([c for m, _ in terms for c in m], dtype=np.int64)
    lam_of = np.repeat(np.arange(len(terms)), [len(m) for m, _ in terms])
    owner, touched = gather(classes.member_ptr, classes.member_item, lam_class)
    pair = lam_of[owner] * classes.n + touched
    pair, a_lam = np.unique(pair, return_counts=True)
    lam, item = pair // classes.n, pair % classes.n
    degree = np.array([len(m) for m, _ in terms])[lam]
    size = np.array([int(classes.sizes[list(m)].sum()) for m, _ in terms])[lam]
    lam_coef = np.array([c for _, c in terms], dtype=float)[lam]
    # the local terms with few enough words (K − |λ| ≤ 1), grouped by item (they are sorted by item)
    l_item, l_k, l_a, l_shift, l_coef = local
    low = l_k <= K - 2
    l_item, l_k, l_a, l_shift, l_coef = l_item[low], l_k[low], l_a[low], l_shift[low], l_coef[low]
    start = np.searchsorted(l_item, np.arange(classes.n + 1))
    counts = start[item + 1] - start[item]
    p = np.repeat(np.arange(len(item)), counts)
    q = np.repeat(start[item], counts) + np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    fits = l_k[q] + degree[p] <= K
    p, q = p[fits], q[fits]
    left = K - l_k[q] - degree[p]
    shift = l_shift[q] + size[p]
    coef = lam_coef[p] * l_coef[q]
    base = np.ones(2 * len(p), dtype=np.int64)  # G: the λ is the numerator here
    return (
        base,
        np.concatenate([l_a[q] + a_lam[p], l_a[q]]),
        np.concatenate([left, left]),
        np.concatenate([shift, shift]),
        np.concatenate([item[p], item[p]]),
        np.concatenate([coef, -coef]),
    )


def _evaluate(bases, keys, peak, n: int, K: int, alpha: float, theta: float) -> np.ndarray:
    """Σ over the terms of coef · Σ_s B_base[≤ words left, s] exp(θ (Pr_lex(a, s + shift) − peak_item)).

    The inner sums are tabulated once per distinct (base, a, words left, shift), relative to
    exp(θ Pr_lex(a, shift)) so that every exponent is ≤ 0 and no θ overflows.
    """
    base, a, left, shift, item, coef = (np.concatenate(col) for col in zip(*keys, strict=True))
    cumulative = [np.cumsum(B, axis=0) for B in bases]
    support = [[np.flatnonzero(row) for row in C] for C in cumulative]
    span = bases[0].shape[1]
    key = ((base * (K + 1) + a) * (K + 1) + left) * (4 * span) + shift
    unique, inverse = np.unique(key, return_inverse=True)
    u_shift, rest = unique % (4 * span), unique // (4 * span)
    u_left, rest = rest % (K + 1), rest // (K + 1)
    u_a, u_base = rest % (K + 1), rest // (K + 1)
    group = (u_base * (K + 1) + u_a) * (K + 1) + u_left
    _within_budget(sum(len(support[b][w]) for b, w in zip(u_base.tolist(), u_left.tolist(), strict=True)))
    table, top = np.zeros(len(unique)), np.full(len(unique), -np.inf)
    for g in _distinct(group):
        rows = np.flatnonzero(group == g)
        b, aa, w = int(u_base[rows[0]]), int(u_a[rows[0]]), int(u_left[rows[0]])
        s = support[b][w]
        if not len(s):
            continue
        weights = cumulative[b][w, s]
        step = max(1, _BLOCK // len(s))
        for lo in range(0, len(rows), step):
            part = rows[lo : lo + step]
            at = u_shift[part]
            top[part] = listener(aa, s[0] + at, n, alpha)  # the fewest referents: the largest Pr_lex
            exponent = listener(aa, s[:, None] + at[None, :], n, alpha) - top[part][None, :]
            table[part] = weights @ np.exp(theta * exponent)
    # every term's Pr_lex is that of an utterance of at most K words (or, taken out, lower), so ≤ peak
    with np.errstate(invalid="ignore"):  # -inf - peak for empty tables, whose weight is 0
        scale = np.exp(theta * (top[inverse] - peak[item]))
    return np.bincount(item, np.where(table[inverse] != 0, coef * scale * table[inverse], 0.0), minlength=n)
