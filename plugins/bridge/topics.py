"""The bridge's topics: their names, message types, direction, and what streams (docs/bridge.md).

Inbound topics are what clients publish (the person's speech, rays, answers and tracked
joints); outbound ones are what the session publishes (its events). A client may
subscribe to either: what one client publishes on an inbound topic is relayed to every
subscriber, as on a ROS topic. A client that advertises a topic with ``streams`` streams
that observation kind, and the robot plans with it (docs/model.md §5c); everything else
arrives in turns. Latched topics give a new subscriber their last message at once.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Topic:
    name: str
    types: tuple[str, ...]  # the message types it carries; the first is the one documented
    inbound: bool  # published by clients (else by the session)
    streams: str | None = None  # the observation kind a client that advertises it streams
    latched: bool = False
    refused: str | None = None  # known, but not taken yet: why


ITEM_POSES_REFUSED = (
    "item poses are not supported yet: the model compiles item positions into its likelihoods and its "
    "look interpretation, so a moving layout needs the session to recompile (docs/bridge.md)"
)

TOPICS: dict[str, Topic] = {
    topic.name: topic
    for topic in (
        Topic("/deixis/speech", ("std_msgs/String",), inbound=True),
        Topic("/deixis/words", ("deixis_msgs/Words",), inbound=True, streams="speech"),
        Topic("/deixis/gesture", ("deixis_msgs/Ray", "geometry_msgs/PoseStamped"), inbound=True, streams="gesture"),
        Topic("/deixis/gaze", ("deixis_msgs/Ray", "geometry_msgs/PoseStamped"), inbound=True, streams="gaze"),
        Topic("/deixis/answer", ("std_msgs/Bool",), inbound=True),
        Topic("/deixis/person/head", ("geometry_msgs/PoseStamped",), inbound=True, latched=True),
        Topic("/deixis/person/hand", ("geometry_msgs/PoseStamped",), inbound=True, latched=True),
        Topic("/deixis/new_trial", ("std_msgs/Empty",), inbound=True),
        Topic("/deixis/items", ("geometry_msgs/PoseArray",), inbound=True, refused=ITEM_POSES_REFUSED),
        Topic("/deixis/scene", ("deixis_msgs/Scene",), inbound=False, latched=True),
        Topic("/deixis/belief", ("deixis_msgs/Belief",), inbound=False, latched=True),
        Topic("/deixis/action", ("deixis_msgs/Action",), inbound=False, latched=True),
        Topic("/deixis/trial", ("deixis_msgs/Trial",), inbound=False, latched=True),
        Topic("/deixis/sensors", ("deixis_msgs/Sensors",), inbound=False, latched=True),
        Topic("/deixis/observation", ("deixis_msgs/Observation",), inbound=False),
        Topic("/deixis/no_evidence", ("deixis_msgs/NoEvidence",), inbound=False),
        Topic("/deixis/error", ("deixis_msgs/Error",), inbound=False),
        Topic("/deixis/end", ("deixis_msgs/End",), inbound=False, latched=True),
    )
}


def same_type(given: str, declared: str) -> bool:
    """ROS 1 ``pkg/Msg`` and ROS 2 ``pkg/msg/Msg`` name the same type."""
    return given.replace("/msg/", "/") == declared


def accepts_type(topic: Topic, given: str | None) -> bool:
    """Whether a client's declared ``type`` fits the topic (none or empty: any)."""
    return not given or any(same_type(given, declared) for declared in topic.types)
