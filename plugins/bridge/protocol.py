"""The rosbridge v2 envelope: what a client's frame must hold, and the status reply to a bad one.

A frame is one JSON object (text, UTF-8) with an ``op``; the bridge takes ``advertise``,
``unadvertise``, ``publish``, ``subscribe`` and ``unsubscribe`` (each with a ``topic``;
``publish`` with a ``msg`` object, ``advertise`` and ``subscribe`` with an optional
``type``, ``subscribe`` with an optional ``throttle_rate`` in milliseconds), and ``auth``
with a ``token`` (or, as rosauth clients send it, ``mac``). The other fields rosbridge
clients send (``latch``, ``queue_size``, ``queue_length``, ``fragment_size``) are accepted
and ignored; ``compression`` may only be ``"none"``. A frame that does not fit is a
``Refused`` with one line that says why, answered with rosbridge's ``status`` op at level
``error``, carrying the request's ``id`` when it had one.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

OPS = ("advertise", "unadvertise", "publish", "subscribe", "unsubscribe", "auth")
TOPIC_OPS = OPS[:5]


class Refused(Exception):
    """A client's message the bridge does not take; ``message`` is the one line sent back."""

    def __init__(self, message: str, request_id: str | int | None = None):
        super().__init__(message)
        self.message, self.request_id = message, request_id


@dataclass(frozen=True)
class Request:
    op: str
    id: str | int | None = None
    topic: str = ""
    type: str | None = None
    msg: dict[str, Any] | None = None
    throttle_ms: int = 0
    token: str | None = None


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON (RFC 8259 has no NaN or infinity)")


def parse(frame: str | bytes) -> Request:
    """The request a frame holds; ``Refused`` when it is not one the bridge takes."""
    if not isinstance(frame, str):
        raise Refused("binary frames are not taken: send rosbridge v2 JSON as text frames")
    try:
        obj = json.loads(frame, parse_constant=_no_constant)
    except RecursionError:
        raise Refused("not a message: JSON nested too deeply") from None
    except ValueError as exc:
        raise Refused(f"not JSON: {exc}") from None
    if not isinstance(obj, dict):
        raise Refused(f'a message is a JSON object with an "op", not a JSON {type(obj).__name__}')
    request_id = obj.get("id")
    if request_id is not None and (not isinstance(request_id, (str, int)) or isinstance(request_id, bool)):
        raise Refused('"id" must be a string or an integer')
    op = obj.get("op")
    if not isinstance(op, str):
        raise Refused('a message needs an "op" string', request_id)
    if op not in OPS:
        raise Refused(f"op {op!r} is not supported (this bridge takes {', '.join(OPS)})", request_id)
    if op == "auth":
        token = obj.get("token", obj.get("mac"))
        if not isinstance(token, str):
            raise Refused('auth needs a "token" string', request_id)
        return Request(op, request_id, token=token)
    topic = obj.get("topic")
    if not isinstance(topic, str) or not topic:
        raise Refused(f'{op} needs a "topic" string', request_id)
    kind = obj.get("type")
    if kind is not None and not isinstance(kind, str):
        raise Refused(f'{op} {topic}: "type" must be a string', request_id)
    compression = obj.get("compression")
    if compression not in (None, "none"):
        raise Refused(f"{op} {topic}: compression {compression!r} is not supported (only none)", request_id)
    msg = obj.get("msg")
    if op == "publish" and not isinstance(msg, dict):
        raise Refused(f'publish {topic}: "msg" must be a JSON object', request_id)
    throttle = obj.get("throttle_rate", 0)
    if op == "subscribe" and (not isinstance(throttle, int) or isinstance(throttle, bool) or throttle < 0):
        raise Refused(f'subscribe {topic}: "throttle_rate" must be a whole number of milliseconds', request_id)
    return Request(op, request_id, topic, kind, msg if op == "publish" else None, throttle if op == "subscribe" else 0)


def status(message: str, request_id: str | int | None = None) -> dict[str, Any]:
    """rosbridge's reply to a request it refused."""
    reply: dict[str, Any] = {"op": "status", "level": "error", "msg": message}
    if request_id is not None:
        reply["id"] = request_id
    return reply
