"""What an observation model may know about the moment besides the observation."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Question:
    """The robot's last question ``q = (kind, item)`` of the mixed-observable state."""

    kind: str
    item: int


@dataclass(frozen=True)
class StepContext:
    """``question`` is q (None before any question); ``since_question`` its age in seconds."""

    question: Question | None = None
    since_question: float = float("inf")


class BatchContext:
    """Step contexts for a batch of rows, as arrays (the planners sample many at once).

    ``kind[r]`` indexes ``kinds`` (-1: no question asked), ``item[r]`` is the item
    asked about and ``since[r]`` the seconds since the question. The arrays are never changed
    after the batch is made.

    A batch made by ``runs`` has ``groups``: its rows are ``repeats`` consecutive copies of each of
    the groups' rows (a planner's level: each parent and action's context once for every sample),
    and its own arrays are made from them when first read. A modality may work out what a context
    says once per group and broadcast it over the group's rows, instead of once per row.
    """

    def __init__(self, kinds: tuple[str, ...], kind: np.ndarray, item: np.ndarray, since: np.ndarray):
        self.kinds = kinds
        self.groups: BatchContext | None = None
        self._rows = len(kind)
        self._arrays = {"kind": kind, "item": item, "since": since}

    @classmethod
    def runs(cls, groups: BatchContext, repeats: int) -> BatchContext:
        """``repeats`` consecutive rows of each of ``groups``' contexts."""
        batch = cls.__new__(cls)
        batch.kinds, batch.groups, batch._rows, batch._arrays = groups.kinds, groups, len(groups) * repeats, {}
        return batch

    @property
    def kind(self) -> np.ndarray:
        return self._array("kind")

    @property
    def item(self) -> np.ndarray:
        return self._array("item")

    @property
    def since(self) -> np.ndarray:
        return self._array("since")

    def _array(self, name: str) -> np.ndarray:
        """One of the arrays, made from the groups' on first use where the batch has groups."""
        array = self._arrays.get(name)
        if array is None:
            assert self.groups is not None
            array = self._arrays[name] = self.groups._array(name).repeat(self.repeats)
        return array

    def __len__(self) -> int:
        return self._rows

    @cached_property
    def derived(self) -> dict[Any, Any]:
        """What is worked out from these contexts alone, kept with them by whoever works it out
        (keyed by that object): a planner's root and its next level recur at every decision
        (``Pomdp.root_batch``), so their index arrays are made once. The arrays above are never
        changed after the batch is made."""
        return {}

    @property
    def repeats(self) -> int:
        """How many consecutive rows share each of ``groups``' contexts (1 without groups)."""
        return 1 if self.groups is None else len(self) // max(len(self.groups), 1)

    def row(self, r: int) -> StepContext:
        if self.kind[r] < 0:
            return StepContext()
        return StepContext(Question(self.kinds[self.kind[r]], int(self.item[r])), float(self.since[r]))

    def take(self, rows: np.ndarray) -> BatchContext:
        """The contexts of the selected rows (a boolean mask or indices), without groups."""
        return BatchContext(self.kinds, self.kind[rows], self.item[rows], self.since[rows])

    @classmethod
    def repeat(cls, ctx: StepContext, m: int, kinds: tuple[str, ...]) -> BatchContext:
        """The same context for ``m`` rows."""
        q = ctx.question
        kind = -1 if q is None else kinds.index(q.kind)
        item = 0 if q is None else q.item
        return cls(kinds, np.full(m, kind), np.full(m, item), np.full(m, ctx.since_question))
