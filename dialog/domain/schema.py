"""The pydantic models of a domain file (phase one of validation: the schema).

Sections owned by plugins (``modalities``, ``feedback``, ``transition``) are
mappings here; each plugin validates its own section against its ``Config``
model in phase two (``dialog.domain.crossref``). Every model forbids unknown keys and
numbers that are not finite; the domain's own numbers have ranges that work
(``dialog.domain.limits``): what validates, runs.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, PrivateAttr, field_validator

from dialog.domain.limits import MAX_COORDINATE_M, MAX_DURATION_S, MAX_REWARD, RATE_HZ
from dialog.words import heard_word

ID_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_\-]*$"


def _three_numbers(value: Any) -> Any:
    # without this, a short position reads "missing required key 2"
    if isinstance(value, list | tuple) and len(value) != 3:
        raise ValueError(f"a position is three numbers [x, y, z] in metres; this one has {len(value)}")
    return value


Coordinate = Annotated[float, Field(ge=-MAX_COORDINATE_M, le=MAX_COORDINATE_M)]
Vec3 = Annotated[
    tuple[Coordinate, Coordinate, Coordinate],
    BeforeValidator(_three_numbers),
    Field(description="x, y, z in metres, table frame"),
]
Reward = Annotated[float, Field(ge=-MAX_REWARD, le=MAX_REWARD)]
Duration = Annotated[float, Field(ge=0.0, le=MAX_DURATION_S)]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def once_each(words: list[str]) -> list[str]:
    return list(dict.fromkeys(words))  # ordered, and linear in the words (a list's ``in`` is quadratic)


# vocabulary entries as the robot hears them (lower-cased), each once; one no turn can give is
# refused, at its own index
HeardWords = Annotated[list[Annotated[str, Field(min_length=1), AfterValidator(heard_word)]], AfterValidator(once_each)]


class Item(Strict):
    id: str = Field(pattern=ID_PATTERN, description="Identifier used in commands and logs.")
    name: str | None = Field(None, description="Display name; defaults to the id.")
    words: HeardWords = Field(min_length=1, description="Vocabulary: the words that may refer to this item.")
    attributes: dict[str, str] = Field(
        default_factory=dict,
        description="Optional attributes (colour, type, ...) used to describe the item aloud.",
    )

    @field_validator("words", mode="before")
    @classmethod
    def _some_words(cls, words: Any) -> Any:
        if isinstance(words, list) and not words:
            raise ValueError("empty vocabulary: an item needs at least one word that refers to it")
        return words

    @property
    def display_name(self) -> str:
        return self.name or self.id


class Person(Strict):
    head: Vec3 = Field(description="The person's head (gaze rays and FETCH's head-to-wrist ray start here).")
    hand: Vec3 = Field(description="The pointing hand's wrist (chat `/point` rays start here).")
    elbow: Vec3 | None = Field(None, description="The pointing arm's elbow (chapter 3's elbow-to-wrist ray).")


class Robot(Strict):
    face: Vec3 = Field(description="The robot's face or head, where `look` rays start.")


class Layout(Strict):
    items: dict[str, Vec3] = Field(description="Each item's centre, by item id.")
    person: Person
    robot: Robot
    description: str = ""


class WaitAction(Strict):
    reward: Reward = Field(-1.0, description="Reward of one wait step (FETCH: -1).")
    duration_s: Duration = Field(0.5, description="Seconds one wait step lasts.")


class PickAction(Strict):
    reward_correct: Reward = Field(10.0, description="Reward for picking the desired item (FETCH: +10).")
    reward_wrong: Reward = Field(-12.5, description="Reward for picking another item (FETCH: -12.5).")
    duration_s: Duration = Field(0.0, description="Seconds from deciding to pick to the pick.")


class Actions(Strict):
    wait: WaitAction = Field(default_factory=WaitAction)
    pick: PickAction = Field(default_factory=PickAction)


class ResponseWords(Strict):
    positive: HeardWords = Field(default_factory=lambda: ["yes", "yeah", "sure", "yup"], min_length=1)
    negative: HeardWords = Field(default_factory=lambda: ["no", "nope", "other", "not"], min_length=1)

    @property
    def all(self) -> frozenset[str]:
        return frozenset(self.positive) | frozenset(self.negative)


class PluginSection(BaseModel):
    """A section that names a plugin and carries its options, validated by that plugin."""

    model_config = ConfigDict(extra="allow", frozen=True, allow_inf_nan=False)
    name: str = Field(description="The plugin's registered name.")

    @property
    def options(self) -> dict[str, Any]:
        return dict(self.model_extra or {})


class PolicySection(PluginSection):
    name: str = Field("sparse-sampling", description="Default solver for commands that decide.")


class TransitionSection(PluginSection):
    name: str = Field("static", description="Transition model for the belief's time update.")


def _default_modalities() -> dict[str, dict[str, Any]]:
    # a named function, not a lambda: mypy cannot infer a lambda's return type against Field's union of factories
    return {"language": {}, "response": {}}


class Domain(Strict):
    name: str = Field(min_length=1, description="Short name of the domain.")
    _folder: str | None = PrivateAttr(None)  # the file's folder, set by the loader
    _path: str | None = PrivateAttr(None)  # the file, links followed

    @property
    def folder(self) -> str | None:
        """The folder of the file the domain was read from: where its relative paths start (a
        context model's counts). For a domain read from a log, the folder its session's file was
        in, as the log records it; None for a domain built in code or read from an older log."""
        return self._folder

    @property
    def path(self) -> str | None:
        """The file the domain was read from, links followed (a fit refuses to write over it); None
        for a domain read from a log or built in code."""
        return self._path

    def located(self, file: str, folder: str | None = None) -> Domain:
        """This domain, read from ``file`` (a real path: its folder is recorded), or from a log whose
        session read it in ``folder``."""
        from pathlib import Path

        path = Path(file)
        if folder is not None:
            self._folder = folder
        elif path.is_file():
            self._path = str(path.resolve())
            self._folder = str(Path(self._path).parent)
        return self

    description: str = ""
    items: list[Item] = Field(min_length=1)
    layouts: dict[str, Layout] = Field(
        default_factory=dict,
        description="Named table layouts; none at all makes a voice-only domain.",
    )
    default_layout: str | None = Field(None, description="Layout used when none is chosen; the first one otherwise.")
    rate_hz: float = Field(
        14.0, ge=RATE_HZ[0], le=RATE_HZ[1], description="Steps per second of the live loop (thesis: 14 Hz)."
    )
    discount: float = Field(0.99, gt=0.0, le=1.0, description="POMDP discount gamma.")
    modalities: dict[str, dict[str, Any]] = Field(
        default_factory=_default_modalities,
        description="Observation modalities by plugin name, each with its options.",
    )
    feedback: dict[str, dict[str, Any]] = Field(
        default_factory=dict,
        description="Feedback kinds (questions) by plugin name, each with reward, duration and options.",
    )
    response_words: ResponseWords = Field(
        default_factory=ResponseWords,
        description="Words that answer a question (the response utterance l_r, 4.3.2); all other words are l_b.",
    )
    actions: Actions = Field(default_factory=Actions)
    transition: TransitionSection = Field(default_factory=TransitionSection)
    policy: PolicySection = Field(default_factory=PolicySection)
    simulation: dict[str, Any] = Field(
        default_factory=dict, description="Parameters of the simulated person, validated by the simulator."
    )

    @property
    def item_ids(self) -> list[str]:
        return [item.id for item in self.items]

    @property
    def spatial(self) -> bool:
        return bool(self.layouts)

    def layout_name(self, requested: str | None = None) -> str | None:
        """The layout to use: the requested one, the default, or the first; None if voice-only."""
        if requested is not None:
            return requested
        if self.default_layout is not None:
            return self.default_layout
        return next(iter(self.layouts), None)
