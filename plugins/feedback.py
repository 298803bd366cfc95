"""The built-in feedback kinds: ``point``, ``look``, ``highlight`` and ``speak`` (docs/model.md §3.3).

Each is a question about an item j; the person reads it as being about item k with
``Pr(k | j)``, row j of the kind's interpretation matrix:

- ``point``, ``highlight`` (the mixed-reality sphere): exact, ``Pr(k | j) = 1[k = j]`` (eq. 7.4);
- ``look``: ``Pr_l(k | j) ∝ M(k, j) / (d_k (1 + w0 |ang(k, j)|)^w1)`` (eq. 7.5, 7.6), ``ang``
  seen from the robot's face, ``d_k`` the face-to-item distance, ``M`` = 1 when both items
  are on the same side of the robot (the sign of x − face_x; an item on the centre line
  is on both sides);
- ``speak``: "the duck?" — the shortest description the items' attributes allow that
  singles out j as far as possible; the person reads it as uniform over the items it fits
  (docs/model.md decision). It is the only kind a voice-only domain can use.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from itertools import combinations

import numpy as np
from pydantic import Field

from dialog import hookimpl
from dialog.feedback import CompiledFeedback, FeedbackConfig, FeedbackKind
from dialog.fit.terms import FitParameter
from dialog.world import World


class PointConfig(FeedbackConfig):
    reward: float = Field(-6.0, description="FETCH: -6.")
    duration_s: float = Field(
        4.4, ge=0.0, description='Seconds to move the arm (3.6) and ask "this one?" (0.8): docs/domains.md.'
    )


class LookConfig(FeedbackConfig):
    reward: float = Field(-3.0, description="Between point and highlight (7.3.1 gives only the order).")
    duration_s: float = Field(1.8, ge=0.0, description="Seconds to turn the head (1.0) and ask (0.8): docs/domains.md.")
    w0: float = Field(6.0, ge=0.0, allow_inf_nan=False, description="Angular noise scale (eq. 7.6), finite.")
    w1: float = Field(6.0, ge=0.0, allow_inf_nan=False, description="Angular noise exponent (eq. 7.6), finite.")


class HighlightConfig(FeedbackConfig):
    reward: float = Field(-2.0, description="Cheaper than look (7.3.1).")
    duration_s: float = Field(
        0.8, ge=0.0, description="The sphere appears at once; asking takes 0.8 s: docs/domains.md."
    )


class SpeakConfig(FeedbackConfig):
    reward: float = Field(-3.0, description="docs/model.md decision: as look.")
    duration_s: float = Field(0.8, ge=0.0, description='Seconds to say "the duck?", two words: docs/domains.md.')
    voice: str = Field("en", description="espeak-ng voice used to say the question aloud.")


def exact_interpretation(n: int) -> np.ndarray:
    return np.eye(n)


def look_interpretation(world: World, w0: float, w1: float) -> np.ndarray:
    """Row j: ``Pr_l(k | j)`` over k (eq. 7.6), normalised in logs: ``(1 + w0·ang)^w1`` overflows for
    large w0 and w1, and the row's own item (angle 0, on its own side) keeps every row's maximum finite."""
    to_items = world.positions - world.face
    if not np.all(np.isfinite(to_items)):
        raise ValueError(f"layout {world.layout_name!r} has a position that is not a finite number")
    distance = np.linalg.norm(to_items, axis=1)
    at_face = np.flatnonzero(distance == 0)
    if len(at_face):
        raise ValueError(look_problem(str(world.layout_name), world.item_ids[at_face[0]]))
    unit = to_items / distance[:, None]
    cross = np.linalg.norm(np.cross(unit[:, None, :], unit[None, :, :]), axis=-1)
    angle = np.arctan2(cross, unit @ unit.T)  # ang(k, j), accurate for small angles too
    side = np.sign(np.round(to_items[:, 0], 9))
    same_side = (side[:, None] == side[None, :]) | (side[:, None] == 0) | (side[None, :] == 0)
    with np.errstate(over="ignore"):  # w0·ang beyond the floats is an infinite penalty: weight 0
        penalty = w1 * np.log1p(w0 * angle) if w1 > 0 else np.zeros_like(angle)
    log_weight = np.where(same_side, -np.log(distance)[None, :] - penalty, -np.inf)  # [j, k]
    weight = np.exp(log_weight - log_weight.max(axis=1, keepdims=True))
    return weight / weight.sum(axis=1, keepdims=True)


def look_problem(layout: str, item: str) -> str:
    return f"layouts.{layout}.robot.face is at item {item}'s position: the robot cannot look at it"


def shortest_description(world: World, j: int) -> tuple[tuple[str, ...], list[int]]:
    """The fewest attribute values of item j that fit the fewest items, and the items they fit.

    A description is a head noun, the item's ``type`` attribute, after as few other
    attribute values as single it out as far as the attributes allow ("the duck",
    "the red marker" when there are blue ones too); values keep the item's attribute
    order. An item without attributes is described by its display name.
    """
    items = world.items
    target = items[j]
    if not target.attributes:
        fits = [k for k, item in enumerate(items) if item.display_name == target.display_name]
        return (target.display_name,), fits
    noun = [("type", target.attributes["type"])] if "type" in target.attributes else []
    modifiers = [(a, v) for a, v in target.attributes.items() if a != "type"]
    best: tuple[tuple[str, ...], list[int]] | None = None
    for size in range(0 if noun else 1, len(modifiers) + 1):
        for subset in combinations(modifiers, size):
            pairs = list(subset) + noun
            fits = [k for k, item in enumerate(items) if all(item.attributes.get(a) == v for a, v in pairs)]
            if best is None or len(fits) < len(best[1]):
                best = (tuple(v for _, v in pairs), fits)
    assert best is not None
    return best


def speak_interpretation(world: World) -> tuple[np.ndarray, tuple[str, ...]]:
    matrix = np.zeros((world.n, world.n))
    phrases = []
    for j in range(world.n):
        words, fits = shortest_description(world, j)
        matrix[j, fits] = 1.0 / len(fits)
        phrases.append(f"the {' '.join(words)}?")
    return matrix, tuple(phrases)


def compiled(
    name: str, config: FeedbackConfig, interpretation: np.ndarray, phrases: tuple[str, ...], **extra
) -> CompiledFeedback:
    return CompiledFeedback(
        name, config.reward, config.duration_s, interpretation, phrases, answer_wait_s=config.answer_wait_s, **extra
    )


def _phrases(world: World, verb: str) -> tuple[str, ...]:
    return tuple(f"{verb} {item.display_name} — this one?" for item in world.items)


class ExactQuestion(FeedbackKind):
    """A question the person always reads right (eq. 7.4); ``verb`` names it in the text line."""

    verb: str

    def compile(self, config: FeedbackConfig, world: World) -> CompiledFeedback:
        return compiled(self.name, config, exact_interpretation(world.n), _phrases(world, self.verb))


class Point(ExactQuestion):
    name = "point"
    verb = "points at"
    Config = PointConfig
    description = "Point the arm at the item and ask 'this one?' (exact, eq. 7.4)."


class Highlight(ExactQuestion):
    name = "highlight"
    verb = "highlights"
    Config = HighlightConfig
    description = "Show a mixed-reality sphere over the item and ask (exact, eq. 7.4)."


class Look(FeedbackKind):
    name = "look"
    Config = LookConfig
    description = "Look at the item and ask; read with angular noise and the robot's sides (eq. 7.5-7.6)."

    def compile(self, config: LookConfig, world: World) -> CompiledFeedback:
        matrix = look_interpretation(world, config.w0, config.w1)
        return compiled(self.name, config, matrix, _phrases(world, "looks at"))

    def fit_parameters(self, config: LookConfig) -> Sequence[FitParameter]:
        """w0 and w1 of eq. 7.6, fitted from the answers to looks (bounds: ours, wide)."""
        return (FitParameter("w0", 0.0, 1000.0), FitParameter("w1", 0.0, 100.0))

    def fitted_interpretation(self, config: LookConfig, world: World, values: Mapping[str, float]) -> np.ndarray:
        return look_interpretation(world, values["w0"], values["w1"])

    def check_domain(self, domain, config: LookConfig):
        """A face exactly on an item: no direction to look in (the layout's problem, found at validation)."""
        if not config.enabled:
            return
        for name, layout in domain.layouts.items():
            face = tuple(map(float, layout.robot.face))
            for item, at in layout.items.items():
                if tuple(map(float, at)) == face:
                    yield (), look_problem(name, item)


class Speak(FeedbackKind):
    name = "speak"
    spatial = False
    Config = SpeakConfig
    description = "Ask aloud, naming the item by its shortest description ('the duck?')."

    def compile(self, config: SpeakConfig, world: World) -> CompiledFeedback:
        matrix, questions = speak_interpretation(world)
        phrases = tuple(f"says “{q}”" for q in questions)
        return compiled(self.name, config, matrix, phrases, spoken=questions, voice=config.voice)

    def perform(self, feedback: CompiledFeedback, item: int, world: World) -> str:
        from dialog.speech.out import say  # espeak-ng through subprocess: only when asking aloud

        say(feedback.spoken[item], feedback.voice)
        return feedback.describe(item)


@hookimpl
def register_feedback(register):
    for kind in (Point(), Look(), Highlight(), Speak()):
        register(kind)
