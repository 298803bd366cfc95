"""What an observation model may know about the moment besides the observation."""

from __future__ import annotations

from dataclasses import dataclass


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
