"""What a message published on an inbound topic becomes in the session.

- ``/deixis/speech`` (std_msgs/String): a chat turn in the text-input language
  (``dialog.textlang``): words are speech, ``/point ITEM`` a gesture, plugin commands too.
- ``/deixis/words`` (deixis_msgs/Words): one speech observation of recognised words, with
  their confidences, as the ``wav`` and ``mic`` sources make them.
- ``/deixis/gesture``, ``/deixis/gaze`` (deixis_msgs/Ray, or geometry_msgs/PoseStamped along
  its x axis): a ray observation. A ray without an origin starts at the person's hand
  (gesture) or head (gaze), as ``/point`` and ``/gaze`` do: where a tracker last put that
  joint, else where the layout has it.
- ``/deixis/answer`` (std_msgs/Bool): the domain's first positive or negative response word.
- ``/deixis/person/head``, ``/deixis/person/hand`` (geometry_msgs/PoseStamped): where the
  tracker sees the joint; no observation.
- ``/deixis/new_trial`` (std_msgs/Empty): the trial under way is abandoned, a new one starts.

Positions are in the domain's frame (docs/domains.md); a header's ``frame_id`` is not
transformed. Every observation is stamped with the session clock when it arrives; a
header's stamp is kept in its data as ``stamp``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from pydantic import BaseModel, ValidationError

from dialog.errors import first_validation_error
from dialog.model import DialogModel
from dialog.observation import Observation
from dialog.textlang import TextInputError, parse_turn
from dialog.words import speech_words
from plugins.bridge import messages
from plugins.bridge.protocol import Refused

JOINTS = {"/deixis/person/head": "head", "/deixis/person/hand": "hand"}
RAY_START = {"gesture": "hand", "gaze": "head"}  # where /point and /gaze start their rays


@dataclass
class Effect:
    """What one message does: observations for the session, a joint moved, a new trial asked for."""

    observations: list[Observation] = field(default_factory=list)
    joint: tuple[str, tuple[float, float, float]] | None = None
    new_trial: bool = False


def checked(model: type[BaseModel], msg: dict[str, Any], where: str) -> Any:
    try:
        return model.model_validate(msg)
    except ValidationError as exc:
        raise Refused(f"{where}: msg.{first_validation_error(exc)}") from None


class Inbound:
    """Turns inbound messages into effects; remembers the tracked joints (``person``)."""

    def __init__(self, model: DialogModel, clock: Callable[[], float]):
        self.model, self.world, self.clock = model, model.world, clock
        self.person: dict[str, tuple[float, float, float]] = {}
        self._handlers: dict[str, Callable[[dict[str, Any], str, str], Effect]] = {
            "/deixis/speech": self._turn,
            "/deixis/words": self._words,
            "/deixis/gesture": self._ray,
            "/deixis/gaze": self._ray,
            "/deixis/answer": self._answer,
            "/deixis/person/head": self._joint,
            "/deixis/person/hand": self._joint,
            "/deixis/new_trial": self._new_trial,
        }

    def take(self, topic: str, msg: dict[str, Any], source: str) -> Effect:
        """The effect of ``msg`` published on ``topic`` by ``source``; ``Refused`` if it is not one."""
        return self._handlers[topic](msg, topic, source)

    def joint(self, name: str) -> tuple[float, float, float]:
        """Where the person's ``name`` joint is: tracked, else the layout's."""
        tracked = self.person.get(name)
        if tracked is not None:
            return tracked
        point = {"head": self.world.head, "hand": self.world.hand}[name]
        return (float(point[0]), float(point[1]), float(point[2]))

    def _spatial(self, where: str) -> None:
        if not self.world.spatial:
            raise Refused(f"{where}: domain {self.model.domain.name!r} has no layout, so there are no positions")

    # the handlers ----------------------------------------------------------------------
    def _turn(self, msg: dict[str, Any], topic: str, source: str) -> Effect:
        turn = checked(messages.String, msg, f"publish {topic}")
        try:
            found = parse_turn(turn.data, self.model.commands, self.world, self.clock(), source)
        except TextInputError as exc:
            shown = turn.data if len(turn.data) <= 60 else turn.data[:60] + "…"
            raise Refused(f"publish {topic}: {shown!r}: {exc}") from None
        return Effect(found)

    def _words(self, msg: dict[str, Any], topic: str, source: str) -> Effect:
        heard = checked(messages.Words, msg, f"publish {topic}")
        words = []
        for k, word in enumerate(heard.words):
            split = speech_words(word)
            if len(split) != 1:
                raise Refused(f"publish {topic}: msg.words.{k}: {word!r} is not one word")
            words.append(split[0])
        data: dict[str, Any] = {"words": words}
        if heard.confidence is not None:
            if len(heard.confidence) != len(words):
                raise Refused(
                    f"publish {topic}: msg.confidence: one per word ({len(words)}), not {len(heard.confidence)}"
                )
            data["confidence"] = list(heard.confidence)
        if heard.stamp is not None:
            data["stamp"] = heard.stamp
        return Effect([Observation("speech", data, self.clock(), source)])

    def _ray(self, msg: dict[str, Any], topic: str, source: str) -> Effect:
        where = f"publish {topic}"
        self._spatial(where)
        kind = topic.rsplit("/", 1)[1]
        if "pose" in msg:
            pose = checked(messages.PoseStamped, msg, where)
            if pose.pose.orientation is None:
                raise Refused(f"{where}: msg.pose.orientation: a ray along a pose needs its orientation")
            try:
                direction = messages.x_axis(pose.pose.orientation)
            except ValueError as exc:
                raise Refused(f"{where}: msg.pose.orientation: {exc}") from None
            origin, stamp = pose.pose.position.xyz, pose.stamp
        else:
            ray = checked(messages.Ray, msg, where)
            origin = ray.origin.xyz if ray.origin is not None else self.joint(RAY_START[kind])
            direction, stamp = ray.direction.xyz, ray.stamp
        if not any(direction):
            raise Refused(f"{where}: msg.direction: a ray needs a direction of some length")
        data: dict[str, Any] = {"origin": list(origin), "direction": list(direction)}
        if stamp is not None:
            data["stamp"] = stamp
        return Effect([Observation(kind, data, self.clock(), source)])

    def _answer(self, msg: dict[str, Any], topic: str, source: str) -> Effect:
        answer = checked(messages.Bool, msg, f"publish {topic}")
        words = self.model.domain.response_words
        word = words.positive[0] if answer.data else words.negative[0]
        return Effect([Observation("speech", {"words": [word]}, self.clock(), source)])

    def _joint(self, msg: dict[str, Any], topic: str, source: str) -> Effect:
        where = f"publish {topic}"
        self._spatial(where)
        pose = checked(messages.PoseStamped, msg, where)
        name = JOINTS[topic]
        self.person[name] = pose.pose.position.xyz
        return Effect(joint=(name, self.person[name]))

    def _new_trial(self, msg: dict[str, Any], topic: str, source: str) -> Effect:
        checked(messages.Empty, msg, f"publish {topic}")
        return Effect(new_trial=True)
