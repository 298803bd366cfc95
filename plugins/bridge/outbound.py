"""What the session publishes: each session event (docs/session.md) as a message on its topic.

Times are the session's seconds (``time``); points are geometry_msgs ``{"x", "y", "z"}``
in the domain's frame. ``/deixis/scene`` is made from the ``session`` event and the
model: the items with their names, attributes and positions, the person and the robot,
so that a view can draw the table without reading the domain file.
"""

from __future__ import annotations

import math
from typing import Any

from dialog.model import DialogModel

GAZE_RATE_HZ = 30.0  # the rate a page streams mouse gaze at: HoloLens 2's eye tracker (30 Hz)


def point(xyz: Any) -> dict[str, float] | None:
    """A geometry_msgs/Point of three numbers (a sequence or an array), or None."""
    return None if xyz is None else {"x": float(xyz[0]), "y": float(xyz[1]), "z": float(xyz[2])}


def scene(record: dict[str, Any], model: DialogModel) -> dict[str, Any]:
    world = model.world
    spatial = world.spatial
    items = [
        {
            "id": item.id,
            "name": item.display_name,
            "attributes": dict(item.attributes),
            "position": point(world.positions[i]) if spatial else None,
        }
        for i, item in enumerate(world.items)
    ]
    return {
        "domain": record["domain"],
        "layout": record["layout"],
        "items": items,
        "person": {
            "head": point(world.head) if spatial else None,
            "hand": point(world.hand) if spatial else None,
            "elbow": point(world.elbow) if spatial else None,
        },
        "robot": {"face": point(world.face) if spatial else None},
        "feedback": record["feedback"],
        "modalities": record["modalities"],
        "policy": record["policy"],
        "rate_hz": record["rate_hz"],
        "gaze_rate_hz": GAZE_RATE_HZ,
        "response_words": {
            "positive": list(model.domain.response_words.positive),
            "negative": list(model.domain.response_words.negative),
        },
        "commands": sorted(model.commands),
    }


def _finite(values: dict[str, float] | None) -> dict[str, float | None] | None:
    """An action's values with no NaN or infinity (JSON has neither): those become null."""
    if values is None:
        return None
    return {k: (v if math.isfinite(v) else None) for k, v in values.items()}


def action(record: dict[str, Any], model: DialogModel) -> dict[str, Any]:
    taken = record["action"]
    item = taken.get("item")
    position = None
    if item is not None and model.world.spatial:
        position = point(model.world.positions[model.world.index(item)])
    return {
        "kind": taken["kind"],
        "item": item,
        "text": record["text"],
        "position": position,
        "time": record["t"],
        "step": record["step"],
        "trial": record["trial"],
        "waiting_for": record.get("waiting_for"),
        "values": _finite(record.get("values")),
        "decision_ms": record.get("decision_ms"),
    }


def messages(record: dict[str, Any], model: DialogModel) -> list[tuple[str, dict[str, Any]]]:
    """The (topic, message) pairs one session event is published as."""
    kind, t = record["event"], record.get("t", 0.0)
    if kind == "session":
        return [
            ("/deixis/scene", scene(record, model)),
            ("/deixis/sensors", {"sensors": record["sensors"], "time": t}),
        ]
    if kind == "belief":
        return [
            (
                "/deixis/belief",
                {
                    "belief": record["belief"],
                    "time": t,
                    "step": record["step"],
                    "trial": record["trial"],
                    "time_update": record.get("time_update", True),
                },
            )
        ]
    if kind == "action":
        return [("/deixis/action", action(record, model))]
    if kind == "trial":
        fields = {"trial": record["trial"], "status": record["status"], "item": record.get("item"), "time": t}
        return [("/deixis/trial", {**fields, "duration_s": record.get("duration_s")})]
    if kind == "observation":
        return [("/deixis/observation", {**record["observation"], "step": record["step"]})]
    if kind == "no_evidence":
        message = {"observation": record["observation"], "reason": record["reason"], "step": record["step"], "time": t}
        message["said"] = record.get("said")  # what the person typed or said, as the front ends quote it
        return [("/deixis/no_evidence", message)]
    if kind == "sensors":
        return [("/deixis/sensors", {"sensors": record["sensors"], "time": t})]
    if kind == "error":
        return [("/deixis/error", {"source": record["source"], "message": record["message"], "time": t})]
    if kind == "end":
        message = {"reason": record["reason"], "steps": record["steps"], "idle_fraction": record.get("idle_fraction")}
        return [("/deixis/end", {**message, "time": t})]
    return []


def topic_of(record: dict[str, Any]) -> str | None:
    """The topic an event goes out on (the first, for ``session``), without building the message."""
    return EVENT_TOPICS.get(record["event"])


EVENT_TOPICS = {
    "session": "/deixis/scene",
    "belief": "/deixis/belief",
    "action": "/deixis/action",
    "trial": "/deixis/trial",
    "observation": "/deixis/observation",
    "no_evidence": "/deixis/no_evidence",
    "sensors": "/deixis/sensors",
    "error": "/deixis/error",
    "end": "/deixis/end",
}
