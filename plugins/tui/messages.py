"""What the session loop tells the screen: one message per event (toolong's dataclass messages).

The loop runs at the domain's rate in another thread; when the screen falls behind, a
newer belief makes a queued one stale, and so does any decision a queued ``wait``
(``can_replace``), so the queue never grows with updates nobody will see. Questions,
picks, trials and errors are never dropped: the transcript needs every one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from textual.message import Message

from dialog.actions import WAIT


@dataclass
class BeliefUpdated(Message, bubble=False):
    """The belief after a step, ``{item_id: probability}`` in the model's item order."""

    step: int
    belief: dict[str, float]

    def can_replace(self, message: Message) -> bool:
        return isinstance(message, BeliefUpdated)


@dataclass
class Decided(Message):
    """The policy's decision: ``kind`` and ``item`` (an id or None), every action's value."""

    kind: str
    item: str | None
    text: str
    values: dict[str, float] | None
    decision_ms: float
    waiting_for: str | None = None  # what the robot waits for now (``Floor.waiting_for``)

    @property
    def label(self) -> str:
        return self.kind if self.item is None else f"{self.kind}({self.item})"

    def can_replace(self, message: Message) -> bool:
        return self.kind == WAIT and isinstance(message, Decided)


@dataclass
class TrialChanged(Message):
    """A trial ``started``, or ended ``picked`` / ``timeout`` / ``abandoned``."""

    trial: int
    status: str
    item: str | None = None
    duration_s: float | None = None
    prior: str | None = None  # a started trial: the belief it starts from ("uniform", "bigram after ...")


@dataclass
class Observed(Message):
    """An observation the loop consumed: ``kind``, JSON ``data`` and the ``source`` that made it."""

    kind: str
    data: dict[str, Any]
    source: str


@dataclass
class NoEvidence(Message):
    """An observation that favoured no item over another (an unknown word): ``said`` and ``reason``."""

    said: str
    reason: str


@dataclass
class Problem(Message):
    """A plugin or source that failed, or bad input a source met, by name; the session goes on."""

    source: str
    message: str


@dataclass
class SessionEnded(Message):
    """The loop ended by itself (its trials are done, or its input ended)."""

    reason: str
    steps: int
