"""The bridge's state and rules, one thread's (the server's event loop): clients, what each
advertises and subscribes to, and what each message does.

Every frame a client sends is taken in the order it arrives, across all clients, so the
inputs of several clients reach the session merged in arrival order. A frame first takes
a token from its client's bucket (over the rate it is dropped), then must be a rosbridge
request (``protocol.parse``), on a known topic with a fitting type and a message that
passes its topic's checks (``inbound``); anything else is refused one by one, with a
``status`` reply on that client's socket and an ``error`` event in the session (at most
``reports_per_s`` a client, the rest counted into the next). A connection that must
present a token and sends anything else first is refused and closed (1008).

What the session publishes goes to every subscriber of its topic, serialised once; a
latched topic keeps its last frame for the next subscriber. Each client has a bounded
outbox that the server drains into its socket; a subscriber too slow to keep up loses
its oldest frames, counted and reported, so no client can hold the bridge's memory.
"""

from __future__ import annotations

import hmac
import json
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from dialog.observation import Observation
from plugins.bridge.inbound import Inbound
from plugins.bridge.limits import Limits, TokenBucket
from plugins.bridge.protocol import TOPIC_OPS, Refused, Request, parse, status
from plugins.bridge.topics import TOPICS, Topic, accepts_type

POLICY_VIOLATION = 1008  # WebSocket close code: a connection that did not present the token


@dataclass
class Subscription:
    throttle_s: float = 0.0
    last_sent: float = -1e18


class Client:
    """One connection: its rate bucket, subscriptions, advertisements and outbox."""

    def __init__(self, number: int, peer: str, authed: bool, limits: Limits, now: float):
        self.number, self.peer, self.authed = number, peer, authed
        self.source = f"bridge:{number}"  # the observations' source in the session
        self.bucket = TokenBucket(limits.messages_per_s, limits.burst, now)
        self.reports = TokenBucket(limits.reports_per_s, limits.report_burst, now)
        self.unreported = 0  # refusals not reported yet (over the report budget)
        self.over_rate = 0  # messages dropped over the rate limit since the last report of them
        self.advertised: set[str] = set()
        self.outbox: deque[str] = deque()
        self.queued_bytes = 0
        self.dropped = 0  # frames dropped from the outbox (a slow subscriber), not reported yet
        self.closing: tuple[int, str] | None = None  # close the socket with this once the outbox is sent
        self.wake: Callable[[], None] = lambda: None  # the server's writer for this client

    def __str__(self) -> str:
        return f"client {self.number} ({self.peer})"

    def send(self, frame: str, limit_bytes: int) -> None:
        self.outbox.append(frame)
        self.queued_bytes += len(frame)
        while self.queued_bytes > limit_bytes and len(self.outbox) > 1:
            self.queued_bytes -= len(self.outbox.popleft())
            self.dropped += 1
        self.wake()

    def take(self) -> str:
        frame = self.outbox.popleft()
        self.queued_bytes -= len(frame)
        return frame


def _frame(obj: dict[str, Any]) -> str:
    return json.dumps(obj, separators=(",", ":"), allow_nan=False)


class Hub:
    """Clients and topics. ``emit`` hands observations to the session (set by the running
    source; until then they wait), ``report`` logs a session error event, ``note`` tells the
    person at the terminal, ``on_streams`` is told the kinds clients now stream and
    ``new_trial`` asks the session for a new trial."""

    def __init__(self, inbound: Inbound, limits: Limits, token: str | None, clock: Callable[[], float]):
        self.inbound, self.limits, self.token, self.clock = inbound, limits, token, clock
        self.clients: dict[int, Client] = {}
        self.subscribers: dict[str, dict[int, Subscription]] = {name: {} for name in TOPICS}
        self.latched: dict[str, str] = {}
        self.streams: frozenset[str] = frozenset()
        self._numbers = 0
        self._pending: list[tuple[Observation, ...]] | None = []  # what came before the session runs
        self._emit: Callable[..., None] = lambda *observations: self._pending.append(observations)  # type: ignore[union-attr]
        self.report: Callable[[str], None] = lambda message: None
        self.note: Callable[[str], None] = lambda message: None
        self.on_streams: Callable[[frozenset[str]], None] = lambda kinds: None
        self.new_trial: Callable[[], None] = lambda: None
        self.refusals = TokenBucket(limits.reports_per_s, limits.report_burst, clock())  # refused connections

    # the session's side ---------------------------------------------------------------
    def start_emitting(self, emit: Callable[..., None]) -> None:
        """Hand observations to ``emit`` from now on, those that arrived before first; a message's
        observations (a chat turn's words and gesture) in one call, so that they reach one step."""
        for observations in self._pending or ():
            emit(*observations)
        self._pending, self._emit = None, emit

    def publish(self, topic: str, msg: dict[str, Any]) -> None:
        """Send ``msg`` to every subscriber of ``topic`` (and keep it if the topic is latched)."""
        subscribers, latched = self.subscribers[topic], TOPICS[topic].latched
        if not subscribers and not latched:
            return
        now = self.clock()
        frame = _frame({"op": "publish", "topic": topic, "msg": msg})
        if latched:
            self.latched[topic] = frame
        for number, subscription in subscribers.items():
            if subscription.throttle_s and now - subscription.last_sent < subscription.throttle_s:
                continue
            subscription.last_sent = now
            client = self.clients[number]
            client.send(frame, self.limits.outbox_bytes)
            if client.dropped:
                self._flush_dropped(client, now)

    def has_subscribers(self, topic: str) -> bool:
        return bool(self.subscribers[topic])

    # connections ------------------------------------------------------------------------
    def connect(self, peer: str, authed: bool) -> Client:
        self._numbers += 1
        client = Client(self._numbers, peer, authed, self.limits, self.clock())
        self.clients[client.number] = client
        self.note(f"{client} connected")
        return client

    def disconnect(self, client: Client) -> None:
        if self.clients.pop(client.number, None) is None:
            return
        for subscribers in self.subscribers.values():
            subscribers.pop(client.number, None)
        client.advertised.clear()
        self._streams_changed()
        self._flush_reports(client)
        self.note(f"{client} disconnected")

    def token_ok(self, given: str | None) -> bool:
        """Whether ``given`` is the token (compared in constant time, as bytes: it may hold anything)."""
        if self.token is None:
            return True
        return given is not None and hmac.compare_digest(given.encode("utf-8", "surrogatepass"), self.token.encode())

    def refuse_connection(self, peer: str, why: str) -> None:
        """A connection refused before it opened (wrong token, origin, too many clients)."""
        if self.refusals.take(self.clock()):
            self.report(f"refused a connection from {peer}: {why}")

    def auth_deadline(self, client: Client) -> None:
        """Called ``auth_timeout_s`` after a connection that must present a token opened."""
        if client.number in self.clients and not client.authed and client.closing is None:
            self._refuse(client, Refused(f"no token within {self.limits.auth_timeout_s:g} s"), close=True)

    def frame_too_big(self, client: Client) -> None:
        """The websockets library closed the connection (1009) on a frame over the size limit."""
        self._report(client, f"a frame over {self.limits.frame_bytes:,} bytes; the connection was closed (1009)")

    # one frame --------------------------------------------------------------------------
    def receive(self, client: Client, frame: str | bytes) -> None:
        if client.closing is not None:
            return
        now = self.clock()
        if not client.bucket.take(now):
            client.over_rate += 1
            if client.reports.take(now):
                message = self._over_rate_message(client)
                client.send(_frame(status(message)), self.limits.outbox_bytes)
                self.report(f"{client}: {message}")
            return
        try:
            request = parse(frame)
            if not client.authed:
                self._authenticate(client, request)
                return
            self._dispatch(client, request)
        except Refused as refused:
            self._refuse(client, refused, close=not client.authed)

    def _over_rate_message(self, client: Client) -> str:
        count, client.over_rate = client.over_rate, 0
        rate = f"{self.limits.messages_per_s:g} messages/s, bursts of {self.limits.burst:g}"
        return f"over the rate limit ({rate}): {count} message{'s' if count > 1 else ''} dropped"

    def _authenticate(self, client: Client, request: Request) -> None:
        if request.op != "auth":
            raise Refused(f"this bridge needs a token: send auth first, not {request.op}", request.id)
        if not self.token_ok(request.token):
            raise Refused("wrong token", request.id)
        client.authed = True
        self.note(f"{client} authenticated")

    def _refuse(self, client: Client, refused: Refused, close: bool = False) -> None:
        client.send(_frame(status(refused.message, refused.request_id)), self.limits.outbox_bytes)
        if close:
            client.closing = (POLICY_VIOLATION, "a token is needed")
            client.wake()
        self._report(client, refused.message + ("; connection closed" if close else ""))

    def _report(self, client: Client, message: str) -> None:
        """A session error event about ``client``, within its report budget (the rest counted)."""
        if not client.reports.take(self.clock()):
            client.unreported += 1
            return
        more = f" (and {client.unreported} more refused since)" if client.unreported else ""
        client.unreported = 0
        self.report(f"{client}: {message}{more}")

    def _flush_reports(self, client: Client) -> None:
        if client.unreported:
            self.report(f"{client}: {client.unreported} more messages refused")
        if client.over_rate:
            self.report(f"{client}: {self._over_rate_message(client)}")

    def _flush_dropped(self, client: Client, now: float) -> None:
        if client.dropped and client.reports.take(now):
            dropped, client.dropped = client.dropped, 0
            self.report(f"{client}: a slow subscriber: {dropped} queued frames dropped")

    # requests -------------------------------------------------------------------------
    def _topic(self, request: Request) -> Topic:
        topic = TOPICS.get(request.topic)
        if topic is None:
            raise Refused(f"unknown topic {request.topic!r} (topics: {', '.join(TOPICS)})", request.id)
        if not accepts_type(topic, request.type):
            raise Refused(f"{request.topic} carries {' or '.join(topic.types)}, not {request.type}", request.id)
        return topic

    def _dispatch(self, client: Client, request: Request) -> None:
        if request.op not in TOPIC_OPS:  # auth again: already authenticated
            return
        topic = self._topic(request)
        if request.op == "subscribe":
            subscription = self.subscribers[topic.name][client.number] = Subscription(request.throttle_ms / 1000.0)
            latched = self.latched.get(topic.name)
            if latched is not None:
                subscription.last_sent = self.clock()
                client.send(latched, self.limits.outbox_bytes)
            return
        if request.op == "unsubscribe":
            self.subscribers[topic.name].pop(client.number, None)
            return
        if not topic.inbound:
            raise Refused(f"{topic.name} is published by the robot: subscribe to it", request.id)
        if topic.refused:
            raise Refused(f"{topic.name}: {topic.refused}", request.id)
        if request.op == "unadvertise":
            client.advertised.discard(topic.name)
            self._streams_changed()
            return
        if request.op == "advertise":
            self._advertise(client, topic)
            return
        assert request.msg is not None  # parse() checks a publish has its msg
        try:
            effect = self.inbound.take(topic.name, request.msg, client.source)
        except Refused as refused:
            raise Refused(refused.message, request.id) from None
        self._advertise(client, topic)  # a publish advertises implicitly, as rosbridge does
        if effect.observations:
            self._emit(*effect.observations)
        if effect.new_trial:
            self.new_trial()
        self.publish(topic.name, request.msg)  # relayed to the topic's subscribers

    def _advertise(self, client: Client, topic: Topic) -> None:
        if topic.name not in client.advertised:
            client.advertised.add(topic.name)
            self._streams_changed()

    def _streams_changed(self) -> None:
        kinds = frozenset(
            TOPICS[name].streams or "" for client in self.clients.values() for name in client.advertised
        ) - {""}
        if kinds != self.streams:
            self.streams = kinds
            self.on_streams(kinds)
