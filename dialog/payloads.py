"""What the built-in kinds of observation carry in their data, and one line for what is wrong.

An observation's data is checked by its kind where it enters a live session
(``dialog.observation.unusable``) and where a log is read back (``dialog.session.events``), with
these models, so that what a session takes in and logs is what replay and ``deixis fit`` accept.
A third-party kind's data is its modality's business.
"""

from __future__ import annotations

import json
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from dialog.display import clipped

Finite = Annotated[float, Field(allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Probability = Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]
Vector = Annotated[list[Finite], Field(min_length=3, max_length=3)]  # x, y, z in metres


class Payload(BaseModel):
    """What any observation's data may carry. Its ``made_at`` (when the person made it) is read as
    ``dialog.observation.made_at`` reads it: one that is not a finite number is ignored."""

    model_config = ConfigDict(strict=True, extra="ignore")


class SpeechPayload(Payload):
    words: list[str]
    confidence: list[Probability] | None = None  # one per word, when the recogniser gives them
    audio_s: NonNegative | None = None  # the word's end in the audio

    @model_validator(mode="after")
    def _one_confidence_per_word(self) -> SpeechPayload:
        if self.confidence is not None and len(self.confidence) != len(self.words):
            raise ValueError(f"one confidence per word ({len(self.words)}), not {len(self.confidence)}")
        return self


class RayPayload(Payload):
    origin: Vector
    direction: Vector


PAYLOADS: dict[str, type[Payload]] = {"speech": SpeechPayload, "gesture": RayPayload, "gaze": RayPayload}


def payload_problem(kind: str, data: dict[str, Any]) -> str | None:
    """Why ``data`` is not what an observation of ``kind`` carries, or None (always for a third-party kind)."""
    model = PAYLOADS.get(kind)
    if model is None:
        return None
    try:
        model.model_validate(data)
    except ValidationError as exc:
        return field_problem(exc)
    return None


# pydantic's errors about a value of the wrong type or out of range; the message says what the value was
_SAYS_THE_VALUE = ("literal_error", "greater_than", "greater_than_equal", "less_than", "less_than_equal")
_JSON_TYPES = {
    str: "a string",
    bool: "a boolean",
    int: "an integer",
    float: "a number",
    list: "a list",
    dict: "an object",
}
SHOWN_CHARS = 40  # of a wrong value, in a message


def field_problem(exc: ValidationError) -> str:
    """The first problem as one line, ``key.path: message, not VALUE``: what the field holds, where
    pydantic's message does not say (``words: Input should be a valid list, not a string "the glass"``)."""
    first = exc.errors()[0]
    says = first["msg"].replace(f" or instance of {first.get('ctx', {}).get('class_name')}", "")  # a model's name
    message = f"{'.'.join(map(str, first['loc']))}: {says}" if first["loc"] else says
    if first["type"].endswith("_type"):
        return f"{message}, not {_described(first['input'])}"
    if first["type"] in _SAYS_THE_VALUE:
        return f"{message}, not {_shown(first['input'])}"
    return message


def _described(value: Any) -> str:
    """A JSON value by its type, and itself: 'a string "the glass"', 'null'."""
    if value is None:
        return "null"
    return f"{_JSON_TYPES.get(type(value), type(value).__name__)} {_shown(value)}"


def _shown(value: Any) -> str:
    return clipped(json.dumps(value, ensure_ascii=False), SHOWN_CHARS)
