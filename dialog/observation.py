"""Observations: small immutable events that input sources produce.

An observation has a ``kind`` (``speech``, ``gesture``, ``gaze``, or whatever a
third-party modality reads), a JSON-ready ``data`` mapping, its ``time`` (when its
source produced it, on the session's clock) and the source that made it. Built-in payloads:

- ``speech``: ``{"words": ["the", "red", "one"], "confidence": [..] (optional)}``
- ``gesture`` and ``gaze``: ``{"origin": [x, y, z], "direction": [x, y, z]}``

Any observation may carry ``made_at`` in its data: when the person made it, on the same
clock, if that is earlier than when it reached the robot (a recognised word: its onset, a
recogniser's delay and the word's own length before the word is heard). The filter reads
it in the context of that moment (docs/model.md §5d); without it, an observation was made
when the filter takes it in.

An observation from a typed turn also keeps ``typed``, the text it came from (``/point
wrench``, ``the red one``), so that a front end can quote the person when it tells them the
observation moved nothing; it is not part of the observation's value (equality, ``to_json``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from dialog.payloads import payload_problem


@dataclass(frozen=True)
class Observation:
    kind: str
    data: Mapping[str, Any] = field(default_factory=dict)
    time: float = 0.0
    source: str = ""
    typed: str = field(default="", compare=False)  # the text of the turn it came from, as typed

    def __post_init__(self) -> None:
        object.__setattr__(self, "data", MappingProxyType(dict(self.data)))

    def to_json(self) -> dict[str, Any]:
        return {"kind": self.kind, "data": _plain(self.data), "time": self.time, "source": self.source}

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> Observation:
        return cls(obj["kind"], obj.get("data", {}), float(obj.get("time", 0.0)), obj.get("source", ""))


def unusable(observation: Observation) -> str | None:
    """Why an observation cannot enter a session (and its log), or None: its kind must be a
    non-empty string, its time a finite number, and its data JSON with finite numbers only, of
    the shape its kind carries (``dialog.payloads``: what replay reads back)."""
    if not isinstance(observation.kind, str) or not observation.kind:
        return f"its kind {observation.kind!r} is not a non-empty string"
    if not isinstance(observation.time, (int, float)) or not math.isfinite(observation.time):
        return f"its time {observation.time!r} is not a finite number"
    data = _plain(observation.data)
    try:
        json.dumps(data, allow_nan=False)
    except (TypeError, ValueError) as exc:
        return f"its data is not JSON with finite numbers ({exc})"
    problem = payload_problem(observation.kind, data) if isinstance(data, dict) else "its data is not a mapping"
    return None if problem is None else f"its data is not what a {observation.kind} observation carries: {problem}"


MADE_AT = "made_at"


def made_at(observation: Observation) -> float | None:
    """When the person made ``observation`` (its ``made_at``), or None if it does not say (or not as
    a finite number of seconds: such a value is ignored, and the observation is made when taken in)."""
    value = observation.data.get(MADE_AT)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value)


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def speech(words: Sequence[str], time: float = 0.0, source: str = "", made: float | None = None) -> Observation:
    """Words heard at ``time``; ``made``: when the person began to say them, if earlier."""
    data: dict[str, Any] = {"words": [w.lower() for w in words]}
    if made is not None:
        data[MADE_AT] = made
    return Observation("speech", data, time, source)


def ray(
    kind: str,
    origin: Sequence[float] | np.ndarray,
    direction: Sequence[float] | np.ndarray,
    time: float = 0.0,
    source: str = "",
) -> Observation:
    return Observation(
        kind, {"origin": [float(v) for v in origin], "direction": [float(v) for v in direction]}, time, source
    )


def words_of(observations: Sequence[Observation]) -> list[str]:
    """All words of the speech observations, in order."""
    return [w for o in observations if o.kind == "speech" for w in o.data.get("words", ())]


def answered(observations: Sequence[Observation], world: Any) -> bool:
    """Whether a spoken yes or no (the domain's response words) is among the observations."""
    return any(w in world.response_words for w in words_of(observations))


def item_words(observations: Sequence[Observation], world: Any) -> list[str]:
    """The spoken words that belong to an item's vocabulary (not a yes or a no)."""
    return [
        w
        for w in words_of(observations)
        if isinstance(w, str) and w in world.word_index and w not in world.response_words
    ]
