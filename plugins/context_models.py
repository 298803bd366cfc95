"""Context models, kind ``transition``: ``unigram``, ``bigram``, ``trigram`` (thesis eq. 3.8-3.10).

They predict the next request from the items handed over before it, with counts fitted
from a corpus (``deixis context fit``, docs/context.md) and smoothed by interpolated absolute
discounting (``dialog.ngram`` says which and why). Between requests: ``prior(history)`` is
the model's prediction given the last one (bigram) or two (trigram) items handed over, the
unigram's when there is no history yet. Within a request they move the belief as ``static``
(default) or ``sticky`` (eq. 3.7) do, chosen with ``within``.

The counts file is named relative to the domain's own folder; a path that leaves it, a
missing file, or counts made for another domain's items are refused when the domain is
validated (``check_domain``) and when it is compiled (``ModelError``).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from functools import lru_cache
from pathlib import Path, PurePosixPath, PureWindowsPath
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from dialog import hookimpl
from dialog.model import ModelError
from dialog.ngram import ORDERS, CountsError, NgramCounts, NgramModel
from dialog.transition import CompiledTransition, Transition
from dialog.world import World
from plugins.transitions import StaticTransition, StickyTransition


class ContextConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    counts: str = Field(
        description="The n-gram counts file written by `deixis context fit`, relative to the domain file's folder."
    )
    within: Literal["static", "sticky"] = Field(
        "static", description="The time update within a request: static (i_d fixed) or sticky (eq. 3.7)."
    )
    stay: float = Field(0.9995, ge=0.0, le=1.0, description="c of eq. 3.7 when within is sticky.")

    @field_validator("counts")
    @classmethod
    def _inside_the_folder(cls, value: str) -> str:
        problem = outside_reason(value)
        if problem:
            raise ValueError(problem)
        return value


def outside_reason(value: str) -> str | None:
    """Why a counts path does not name a file inside the domain's folder, or None."""
    if not value.strip():
        return "an empty path: name the counts file, relative to the domain file's folder"
    if PurePosixPath(value).is_absolute() or PureWindowsPath(value).is_absolute() or PureWindowsPath(value).drive:
        return f"{value!r} is an absolute path: name the counts file relative to the domain file's folder"
    if ".." in PurePosixPath(value.replace("\\", "/")).parts:
        return f"{value!r} leaves the domain's folder ('..'): keep the counts file beside the domain or below it"
    return None


def domain_folder(domain: Any) -> Path:
    """The folder a domain's relative paths start from.

    The domain file's own folder (``Domain.folder``; a logged domain's: the folder the session's
    file was in, as its log records it); a domain read from no file (built in code, or from a log
    made before logs recorded the folder) uses the shipped domains' folder, where the shipped
    ``kitchen`` keeps its counts.
    """
    folder = domain.folder
    if folder is not None:
        return Path(folder)
    from domains import DIRECTORY

    return DIRECTORY


def resolve_counts(domain: Any, config: ContextConfig) -> Path:
    """The counts file's path; ``CountsError`` if it leaves the folder (a symlink too) or is not there."""
    problem = outside_reason(config.counts)
    if problem:
        raise CountsError(problem)
    folder = domain_folder(domain).resolve()
    path = (folder / config.counts).resolve()
    if not path.is_relative_to(folder):
        raise CountsError(f"{config.counts!r} resolves to {path}, outside the domain's folder {folder}")
    if not path.is_file():
        raise CountsError(f"no counts file {path} (make it with `deixis context fit CORPUS --domain D -o FILE`)")
    return path


@lru_cache(maxsize=16)
def _read(path: Path, mtime_ns: int) -> NgramCounts:
    return NgramCounts.read(path)


@lru_cache(maxsize=16)
def _estimate(path: Path, mtime_ns: int) -> NgramModel:
    return NgramModel.estimate(_read(path, mtime_ns))


def load_counts(domain: Any, config: ContextConfig) -> tuple[Path, NgramCounts]:
    """The domain's counts, read once per file version; ``CountsError`` if they do not fit it."""
    path = resolve_counts(domain, config)
    counts = _read(path, path.stat().st_mtime_ns)
    problem = counts.mismatch(domain.name, domain.item_ids)
    if problem:
        raise CountsError(f"{path.name}: {problem}")
    return path, counts


class ContextTransition(CompiledTransition):
    """``prior(history)``: the smoothed n-gram prediction; ``predict``: the ``within`` model's."""

    def __init__(self, model: NgramModel, order: int, name: str, within: CompiledTransition, item_ids: Sequence[str]):
        self.model, self.order, self.name, self.within = model, order, name, within
        self.item_ids = tuple(item_ids)
        self.identity = within.identity

    def predict(self, probs: np.ndarray) -> np.ndarray:
        return self.within.predict(probs)

    def prior(self, history: Sequence[int]) -> np.ndarray:
        return self.model.predict(self.order, history)

    def describe_prior(self, history: Sequence[int]) -> str:
        used = min(self.order - 1, len(history))
        if used == 0:
            return "unigram" if self.order == 1 else f"unigram ({self.name}, no item handed over yet)"
        after = ", ".join(self.item_ids[i] for i in history[-used:])
        return f"{('bigram', 'trigram')[used - 1]} after {after}"


class ContextModel(Transition):
    """One model of each order; subclasses name it."""

    Config = ContextConfig
    order: int

    def check_domain(self, domain: Any, config: ContextConfig) -> Iterator[tuple[tuple[str, ...], str]]:
        """Phase two of validation: the counts file exists, inside the folder, made for these items."""
        try:
            load_counts(domain, config)
        except CountsError as exc:
            yield ("counts",), str(exc)

    def compile(self, config: ContextConfig, world: World) -> CompiledTransition:
        try:
            path, _ = load_counts(world.domain, config)
        except CountsError as exc:
            raise ModelError(f"transition.counts: {exc}") from None
        within: CompiledTransition
        within = StaticTransition() if config.within == "static" else StickyTransition(config.stay, world.n)
        model = _estimate(path, path.stat().st_mtime_ns)
        return ContextTransition(model, self.order, self.name, within, world.item_ids)


class Unigram(ContextModel):
    name = "unigram"
    order = ORDERS["unigram"]
    description = "Context: every request starts from the items' frequencies in a corpus (eq. 3.8)."


class Bigram(ContextModel):
    name = "bigram"
    order = ORDERS["bigram"]
    description = "Context: a request starts from what follows the last item handed over (eq. 3.9)."


class Trigram(ContextModel):
    name = "trigram"
    order = ORDERS["trigram"]
    description = "Context: a request starts from what follows the last two items handed over (eq. 3.10)."


@hookimpl
def register_transitions(register):
    for model in (Unigram(), Bigram(), Trigram()):
        register(model)
