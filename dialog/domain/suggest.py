"""Wording of validation messages: the nearest allowed name for a misspelled one, and short lists.

A misspelled key or name gets "did you mean 'X'?" with the closest allowed one (difflib's ratio
at least 0.75: a letter wrong, missing or extra in a short word, 'persn' for 'person' 0.91,
but not 'seed' for 'speech' 0.6); the allowed keys of a model are found by
following the model's field types along the key path of the problem.
"""

from __future__ import annotations

import types
from collections.abc import Iterable, Mapping, Sequence
from typing import Annotated, Any, Union, get_args, get_origin

from pydantic import BaseModel

LISTED = 10
"""The most names a message lists before it says how many more there are."""


def listing(names: Iterable[str]) -> str:
    """``a, b, c`` — at most ``LISTED`` names, then how many more."""
    names = list(names)
    if not names:
        return "none"
    shown = ", ".join(names[:LISTED])
    return shown if len(names) <= LISTED else f"{shown}, … ({len(names) - LISTED} more)"


def did_you_mean(word: Any, choices: Iterable[str]) -> str:
    """``"; did you mean 'X'?"`` for the closest choice, or ``""`` when none is close."""
    import difflib  # loaded for a mistake, not at every start

    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.75)
    return f"; did you mean {close[0]!r}?" if close else ""


def unknown_key(key: Any, model: type[BaseModel] | None, where: tuple[Any, ...]) -> str:
    """The message for a key the model at ``where`` inside ``model`` does not allow."""
    allowed = allowed_keys(model, where) if model is not None else None
    if allowed is None:
        return f"unknown key {key!r}"
    hint = did_you_mean(key, allowed)
    return f"unknown key {key!r}{hint}" if hint else f"unknown key {key!r} (the keys are: {listing(allowed)})"


def allowed_keys(model: type[BaseModel], where: tuple[Any, ...]) -> list[str] | None:
    """The keys of the mapping at key path ``where`` inside ``model``, or None if it is not one model."""
    annotation: Any = model
    for part in where:
        annotation = _child(_unwrap(annotation), part)
        if annotation is None:
            return None
    target = _unwrap(annotation)
    if isinstance(target, type) and issubclass(target, BaseModel):
        return [field.alias or name for name, field in target.model_fields.items()]
    return None


def _unwrap(annotation: Any) -> Any:
    """``Annotated[X, ...]`` is X; ``X | None`` is X; a union of several types is None (ambiguous)."""
    while get_origin(annotation) is Annotated:
        annotation = get_args(annotation)[0]
    if get_origin(annotation) in (Union, types.UnionType):
        members = [arg for arg in get_args(annotation) if arg is not type(None)]
        return _unwrap(members[0]) if len(members) == 1 else None
    return annotation


def _child(annotation: Any, part: Any) -> Any:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        for name, field in annotation.model_fields.items():
            if part in (name, field.alias):
                return field.annotation
        return None
    origin, args = get_origin(annotation), get_args(annotation)
    if origin is None or not args:
        return None
    if isinstance(origin, type) and issubclass(origin, Mapping):
        return args[-1]
    if isinstance(origin, type) and issubclass(origin, Sequence | frozenset | set) and isinstance(part, int):
        if origin is tuple and args[-1] is not Ellipsis:
            return args[part] if part < len(args) else None
        return args[0]
    return None
