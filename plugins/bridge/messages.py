"""The messages clients publish, as rosbridge v2 carries them (JSON objects), and their checks.

Each model is strict (a number is a JSON number, never ``"1"`` or ``true``; every number
finite) and forbids fields it does not name, so a misspelled ``dirction`` is refused with
its path rather than read as a ray without a direction. Points and vectors are
geometry_msgs ``{"x", "y", "z"}`` objects (roslibjs and roslibpy send them so); a plain
``[x, y, z]`` array is taken too. A header is std_msgs/Header in its ROS 1 (``secs``,
``nsecs``, ``seq``) or ROS 2 (``sec``, ``nanosec``) form; its stamp is kept with the
observation as ``stamp`` (seconds), the session stamps it with its own clock on arrival.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

TURN_CHARS = 2000  # a chat turn (std_msgs/String) of more characters than this is refused
WORDS = 100  # words in one deixis_msgs/Words message
WORD_CHARS = 64

Finite = Annotated[float, Field(allow_inf_nan=False)]


def _from_list(value: Any) -> Any:
    """``[x, y, z]`` as ``{"x", "y", "z"}`` (anything else is left to the model to refuse)."""
    if isinstance(value, list) and len(value) == 3:
        return dict(zip("xyz", value, strict=True))
    return value


class Message(BaseModel):
    model_config = ConfigDict(strict=True, extra="forbid", frozen=True)


class Point(Message):
    """geometry_msgs/Point or Vector3."""

    x: Finite
    y: Finite
    z: Finite

    @property
    def xyz(self) -> tuple[float, float, float]:
        return (self.x, self.y, self.z)


Vector = Annotated[Point, BeforeValidator(_from_list)]


class Stamp(Message):
    """builtin_interfaces/Time (ROS 2: sec, nanosec) or ROS 1's time (secs, nsecs)."""

    sec: int | None = None
    nanosec: Annotated[int, Field(ge=0)] | None = None
    secs: int | None = None
    nsecs: Annotated[int, Field(ge=0)] | None = None

    @property
    def seconds(self) -> float:
        whole = self.sec if self.sec is not None else (self.secs or 0)
        part = self.nanosec if self.nanosec is not None else (self.nsecs or 0)
        return whole + part * 1e-9


class Header(Message):
    stamp: Stamp | None = None
    frame_id: Annotated[str, Field(max_length=256)] = ""
    seq: int | None = None  # ROS 1


class Stamped(Message):
    header: Header | None = None

    @property
    def stamp(self) -> float | None:
        return None if self.header is None or self.header.stamp is None else self.header.stamp.seconds


class String(Message):
    """std_msgs/String: ``/deixis/speech`` carries a chat turn in it."""

    data: Annotated[str, Field(max_length=TURN_CHARS)]


class Bool(Message):
    """std_msgs/Bool: ``/deixis/answer``, true for yes."""

    data: bool


class Empty(Message):
    """std_msgs/Empty: ``/deixis/new_trial``."""


class Words(Stamped):
    """deixis_msgs/Words: words as a recogniser hears them, each with its confidence (optional)."""

    words: Annotated[
        list[Annotated[str, Field(min_length=1, max_length=WORD_CHARS)]], Field(min_length=1, max_length=WORDS)
    ]
    confidence: list[Annotated[float, Field(ge=0.0, le=1.0)]] | None = None


class Quaternion(Message):
    x: Finite
    y: Finite
    z: Finite
    w: Finite


class Pose(Message):
    """geometry_msgs/Pose: the orientation is optional here (a tracked joint may have none)."""

    position: Vector
    orientation: Quaternion | None = None


class PoseStamped(Stamped):
    """geometry_msgs/PoseStamped: a tracked joint, or a ray along the pose's x axis (REP 103)."""

    pose: Pose


class Ray(Stamped):
    """deixis_msgs/Ray: a pointing or gaze ray; without ``origin`` it starts at the person's joint."""

    origin: Vector | None = None
    direction: Vector


def x_axis(q: Quaternion) -> tuple[float, float, float]:
    """The unit x axis turned by the quaternion ``q`` (normalised first); ValueError if q is zero."""
    norm = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
    if not norm > 0.0:
        raise ValueError("the orientation is a zero quaternion: it has no direction")
    x, y, z, w = q.x / norm, q.y / norm, q.z / norm, q.w / norm
    return (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z), 2.0 * (x * z - w * y))
