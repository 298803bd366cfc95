"""Corpora of ordered name sequences (recipes), their hold-out split, and names mapped to items.

**Formats.** One sequence a line: a JSON object with an ordered list of names under a key
(``ingredients`` by default: the shape of the recipe corpus's ``normalized.jsonl``, whose
names are already its canonical ingredient names) and optionally an ``id``; or plain text,
names separated by commas. Blank lines and lines starting with ``#`` are skipped.

**Hold-out.** A sequence is held out when the SHA-256 of its key (the ``id``, or the line's
text when it has none) falls in the last ``holdout`` share of the hash range: deterministic,
independent of the file's order, and the same sequences for any corpus that contains them.

**Mapping** (``NameMap``), the same normalisation for corpus names and for a domain's item
names, ids and words: lower case, accents and apostrophes removed, split at anything but a
letter or digit ("all-purpose" is two tokens), every token made singular by English rules
("tomatoes", "leaves", "eggs"); then words that describe a form or a preparation, not an
item ("ground", "dried", "fresh", "unsalted" ...: ``MODIFIERS``), are dropped. A name then maps

1. to the item whose name or id is the same tokens ("ground cinnamon" -> cinnamon);
2. else to the one item whose words hold all its tokens ("cider vinegar" -> apple cider
   vinegar, "coarse salt" -> kosher salt when that item has the word "coarse").

A name that two items fit equally ("sugar" with three sugars) is *ambiguous* and is left
out, as is a name no item fits ("water"); the report counts both. Unmapped names are dropped
from a sequence, so their neighbours become adjacent: the person asks the robot only for
what the robot has, in the recipe's order.
"""

from __future__ import annotations

import hashlib
import json
import re
import unicodedata
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from dialog.domain.schema import Item
from dialog.errors import UserError

MODIFIERS = frozenset(
    "ground dried dry fresh freshly chopped minced crushed grated shredded sliced diced large small medium "
    "extra virgin pure light dark unsalted salted toasted low reduced sodium fat free nonfat leaf".split()
)
IRREGULAR = {"leaves": "leaf", "halves": "half", "loaves": "loaf", "knives": "knife"}
TOKEN = re.compile(r"[a-z0-9]+")


def singular(token: str) -> str:
    """An English plural made singular by rule; both sides of a comparison go through it."""
    if token in IRREGULAR:
        return IRREGULAR[token]
    if len(token) > 4 and token.endswith("ies"):
        return token[:-3] + "y"
    if len(token) > 3 and token.endswith("oes"):
        return token[:-2]
    if len(token) > 4 and token.endswith(("ches", "shes", "sses", "xes", "zes")):
        return token[:-2]
    if len(token) > 2 and token.endswith("s") and not token.endswith(("ss", "us", "is")):
        return token[:-1]
    return token


def tokens(text: str) -> tuple[str, ...]:
    plain = unicodedata.normalize("NFKD", text.lower()).encode("ascii", "ignore").decode().replace("'", "")
    return tuple(singular(t) for t in TOKEN.findall(plain))


def core(toks: tuple[str, ...]) -> tuple[str, ...]:
    """The tokens that name the thing: modifiers dropped (all of them kept if nothing else is left)."""
    kept = tuple(t for t in toks if t not in MODIFIERS)
    return kept or toks


@dataclass(frozen=True)
class Lookup:
    item: int | None  # None: unmapped
    candidates: tuple[int, ...] = ()  # the items an ambiguous name fits


class NameMap:
    """Corpus names to item indices through the items' names, ids and words (module docstring)."""

    def __init__(self, items: Sequence[Item]):
        self.items = tuple(items)
        self._names: dict[tuple[str, ...], list[int]] = {}
        for index, item in enumerate(self.items):
            for text in {item.display_name, item.id.replace("_", " ")}:
                keys = self._names.setdefault(core(tokens(text)), [])
                if index not in keys:
                    keys.append(index)
        self._words = [
            frozenset(t for text in (item.display_name, *item.words) for t in tokens(text)) for item in self.items
        ]
        self._cache: dict[str, Lookup] = {}

    def lookup(self, name: str) -> Lookup:
        found = self._cache.get(name)
        if found is None:
            found = self._cache[name] = self._lookup(name)
        return found

    def _lookup(self, name: str) -> Lookup:
        key = core(tokens(name))
        if not key:
            return Lookup(None)
        by_name = self._names.get(key, [])
        if len(by_name) == 1:
            return Lookup(by_name[0])
        fits = tuple(by_name) or tuple(i for i, words in enumerate(self._words) if set(key) <= words)
        if len(fits) == 1:
            return Lookup(fits[0])
        return Lookup(None, fits)


@dataclass
class MappingReport:
    """How many name occurrences mapped, and what did not, with counts."""

    occurrences: int = 0
    mapped: int = 0
    per_item: Counter[int] = field(default_factory=Counter)
    unknown: Counter[str] = field(default_factory=Counter)
    ambiguous: Counter[str] = field(default_factory=Counter)
    candidates: dict[str, tuple[int, ...]] = field(default_factory=dict)

    @property
    def share(self) -> float:
        return self.mapped / self.occurrences if self.occurrences else 0.0

    def add(self, name: str, found: Lookup) -> None:
        self.occurrences += 1
        if found.item is not None:
            self.mapped += 1
            self.per_item[found.item] += 1
        elif found.candidates:
            self.ambiguous[name] += 1
            self.candidates[name] = found.candidates
        else:
            self.unknown[name] += 1


def map_sequences(
    sequences: Iterable[Sequence[str]], names: NameMap, report: MappingReport | None = None
) -> tuple[list[list[int]], MappingReport]:
    """Each sequence's names as item indices, the unmapped ones dropped; every occurrence is counted in the report."""
    report = report or MappingReport()
    mapped = []
    for sequence in sequences:
        out = []
        for name in sequence:
            found = names.lookup(name)
            report.add(name, found)
            if found.item is not None:
                out.append(found.item)
        mapped.append(out)
    return mapped, report


@dataclass(frozen=True)
class CorpusSequence:
    key: str  # what the hold-out hashes: the id, or the line's text
    names: tuple[str, ...]


def read_corpus(path: Path, field_name: str = "ingredients") -> list[CorpusSequence]:
    """Every sequence of the file; a malformed line is a ``UserError`` naming the file and line."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise UserError(f"{path}: no such corpus file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: cannot read the corpus: {exc}") from None
    sequences = []
    for number, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith("{"):
            sequences.append(_json_line(line, path, number, field_name))
        else:
            sequences.append(CorpusSequence(line, tuple(n.strip() for n in line.split(",") if n.strip())))
    return sequences


def _json_line(line: str, path: Path, number: int, field_name: str) -> CorpusSequence:
    try:
        data = json.loads(line)
    except json.JSONDecodeError as exc:
        raise UserError(f"{path}:{number}: not a JSON object ({exc.msg})") from None
    names = data.get(field_name) if isinstance(data, dict) else None
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise UserError(f"{path}:{number}: {field_name!r} should be a list of names")
    key = data.get("id")
    return CorpusSequence(str(key) if key is not None else line, tuple(names))


def hash_share(key: str) -> float:
    """Where ``key`` falls in [0, 1): the first 8 bytes of its SHA-256."""
    return int.from_bytes(hashlib.sha256(key.encode("utf-8")).digest()[:8], "big") / 2.0**64


def split(sequences: Sequence[CorpusSequence], holdout: float) -> tuple[list[CorpusSequence], list[CorpusSequence]]:
    """(fitted, held out): a sequence is held out when its key hashes into the last ``holdout`` share."""
    fitted: list[CorpusSequence] = []
    held: list[CorpusSequence] = []
    for sequence in sequences:
        (held if hash_share(sequence.key) >= 1.0 - holdout else fitted).append(sequence)
    return fitted, held


def write_sequences(path: Path, sequences: Iterable[Sequence[str]], header: str) -> None:
    """Item-id sequences as a plain-text corpus (ids separated by commas), ``header`` as ``#`` lines."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    lines += [",".join(s) for s in sequences if s]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def read_sequences(path: Path, item_ids: Sequence[str]) -> list[list[int]]:
    """A file of item-id sequences (``write_sequences``) as item indices; an unknown id is a ``UserError``."""
    index = {item_id: k for k, item_id in enumerate(item_ids)}
    out = []
    for sequence in read_corpus(path):
        unknown = [n for n in sequence.names if n not in index]
        if unknown:
            raise UserError(f"{path}: unknown item {unknown[0]!r} in a sequence (the counts' items: {len(index)})")
        out.append([index[n] for n in sequence.names])
    return out
