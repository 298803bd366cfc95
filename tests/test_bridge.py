"""The bridge (plugins/bridge, docs/bridge.md): the rosbridge envelope, the messages, what they become
in the session, the hub's rules, and a served session over a real socket on loopback.

The socket tests run a session behind the bridge in a thread (``ServedSession``) and talk to it
with the websockets library's own client; every wait is bounded.
"""

from __future__ import annotations

import contextlib
import json
import math
import threading
import time
import tomllib
from fnmatch import fnmatch
from pathlib import Path

import numpy as np
import pytest

websockets = pytest.importorskip("websockets", reason="the bridge needs websockets (the 'test' extra)")

from websockets.exceptions import ConnectionClosed, InvalidStatus  # noqa: E402
from websockets.sync.client import connect  # noqa: E402

from dialog.domain import load_domain  # noqa: E402
from dialog.model import compile_model  # noqa: E402
from dialog.session.setup import SessionSettings  # noqa: E402
from plugins.bridge import messages  # noqa: E402
from plugins.bridge.embed import ServedSession  # noqa: E402
from plugins.bridge.hub import POLICY_VIOLATION, Hub  # noqa: E402
from plugins.bridge.inbound import Inbound  # noqa: E402
from plugins.bridge.limits import Limits, TokenBucket  # noqa: E402
from plugins.bridge.protocol import Refused, parse  # noqa: E402
from plugins.bridge.server import BridgeServer, is_loopback  # noqa: E402
from plugins.bridge.webfiles import ROOT as STATIC  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
VOICE_ONLY = "tests/fixtures/voice_only.yaml"


# helpers ---------------------------------------------------------------------------------
class Events:
    """A session listener that keeps every event and lets a test wait for one."""

    __name__ = "test-events"

    def __init__(self):
        self.events: list[dict] = []
        self.changed = threading.Condition()

    def __call__(self, record):
        with self.changed:
            self.events.append(record)
            self.changed.notify_all()

    def of(self, kind):
        with self.changed:
            return [e for e in self.events if e["event"] == kind]

    def wait(self, predicate, timeout=10.0, what="an event"):
        deadline = time.monotonic() + timeout
        with self.changed:
            while True:
                for record in self.events:
                    if predicate(record):
                        return record
                left = deadline - time.monotonic()
                if left <= 0:
                    kinds = [e["event"] for e in self.events[-20:]]
                    raise AssertionError(f"no {what} within {timeout} s (last events: {kinds})")
                self.changed.wait(left)


@contextlib.contextmanager
def served(domain="pvd", log=None, feedback=None, **options):
    events = Events()
    settings = SessionSettings(domain, inputs=[], rate_hz=20, feedback=feedback)
    with ServedSession(settings, [events], log, **options) as session:
        yield session, events


class Socket:
    """A rosbridge client on the websockets library's sync client."""

    def __init__(self, url, **options):
        self.stack = contextlib.ExitStack()  # websockets 17 wants its connection used as a context manager
        self.ws = self.stack.enter_context(connect(url, proxy=None, open_timeout=5, **options))

    def send(self, message):
        self.ws.send(message if isinstance(message, (str, bytes)) else json.dumps(message))

    def recv(self, timeout=5.0):
        return json.loads(self.ws.recv(timeout=timeout))

    def until(self, predicate, timeout=10.0):
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            try:
                message = self.recv(left)
            except TimeoutError:
                break
            if predicate(message):
                return message
        raise AssertionError(f"no such message within {timeout} s")

    def close(self):
        self.stack.close()


def publish(topic, msg, **extra):
    return {"op": "publish", "topic": topic, "msg": msg, **extra}


def is_status(message):
    return message.get("op") == "status"


def on(topic):
    return lambda message: message.get("op") == "publish" and message["topic"] == topic


@pytest.fixture(scope="module")
def pvd():
    return compile_model(load_domain("pvd"))


# the envelope -----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "frame, says",
    [
        ("not json", "not JSON"),
        ('{"op": "publish", "topic": "/deixis/gaze", "msg": {"x": NaN}}', "NaN is not JSON"),
        ("[1, 2]", "not a JSON list"),
        ('{"topic": "/deixis/speech"}', 'needs an "op" string'),
        ('{"op": "call_service", "service": "/x"}', "op 'call_service' is not supported"),
        ('{"op": "publish", "id": [1], "topic": "/x"}', '"id" must be a string or an integer'),
        ('{"op": "publish", "msg": {}}', 'publish needs a "topic" string'),
        ('{"op": "publish", "topic": "/deixis/speech", "msg": "the glass"}', '"msg" must be a JSON object'),
        ('{"op": "subscribe", "topic": "/deixis/belief", "throttle_rate": -5}', "whole number of milliseconds"),
        ('{"op": "subscribe", "topic": "/deixis/belief", "compression": "png"}', "compression 'png'"),
        ('{"op": "advertise", "topic": "/deixis/gaze", "type": 7}', '"type" must be a string'),
        ('{"op": "auth"}', 'auth needs a "token" string'),
        ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
        (b'{"op": "publish"}', "binary frames are not taken"),
    ],
)
def test_a_frame_that_is_not_a_request_is_refused_with_the_reason(frame, says):
    with pytest.raises(Refused) as refused:
        parse(frame)
    assert says in refused.value.message


def test_a_request_keeps_its_id_and_what_rosbridge_clients_send_besides():
    request = parse(
        '{"op": "subscribe", "id": "subscribe:/deixis/belief:3", "topic": "/deixis/belief", "type": "deixis_msgs/Belief",'
        ' "compression": "none", "throttle_rate": 100, "queue_length": 0, "fragment_size": null}'
    )
    assert (request.op, request.id, request.topic, request.throttle_ms) == (
        "subscribe",
        "subscribe:/deixis/belief:3",
        "/deixis/belief",
        100,
    )
    with pytest.raises(Refused) as refused:
        parse('{"op": "fly", "id": 42}')
    assert refused.value.request_id == 42
    assert parse('{"op": "auth", "mac": "s3cret-token"}').token == "s3cret-token"  # rosauth's field


# the messages ------------------------------------------------------------------------------
def test_points_are_geometry_msgs_objects_or_arrays_of_three_finite_numbers():
    assert messages.Ray.model_validate({"direction": {"x": 1, "y": 0, "z": 0.5}}).direction.xyz == (1.0, 0.0, 0.5)
    assert messages.Ray.model_validate({"direction": [1, 2, 3]}).direction.xyz == (1.0, 2.0, 3.0)
    for bad in ({"x": 1, "y": 0}, {"x": 1, "y": True, "z": 0}, {"x": "1", "y": 0, "z": 0}, [1, 2], [1, 2, math.inf]):
        with pytest.raises(ValueError):
            messages.Ray.model_validate({"direction": bad})
    with pytest.raises(ValueError):
        messages.Ray.model_validate({"direction": [1, 0, 0], "dirction": [1, 0, 0]})  # a misspelled field


def test_a_pose_points_along_its_x_axis():
    # the identity keeps x; a quarter turn about z (w = cos 45°, z = sin 45°) takes x to y;
    # a half turn about y (w = 0, y = 1) takes x to -x; a quaternion's length does not matter
    half = math.sqrt(0.5)
    cases = [
        ((0, 0, 0, 1), (1, 0, 0)),
        ((0, 0, half, half), (0, 1, 0)),
        ((0, 1, 0, 0), (-1, 0, 0)),
        ((0, 0, 2, 2), (0, 1, 0)),
    ]
    for (x, y, z, w), expected in cases:
        assert np.allclose(messages.x_axis(messages.Quaternion(x=x, y=y, z=z, w=w)), expected)
    with pytest.raises(ValueError, match="zero quaternion"):
        messages.x_axis(messages.Quaternion(x=0, y=0, z=0, w=0))


def test_a_stamp_is_read_in_its_ros_1_or_ros_2_form():
    assert messages.Header.model_validate({"stamp": {"sec": 3, "nanosec": 500_000_000}}).stamp.seconds == 3.5
    assert messages.Header.model_validate({"stamp": {"secs": 2, "nsecs": 250_000_000}, "seq": 4}).stamp.seconds == 2.25


# what messages become ----------------------------------------------------------------------
def test_a_chat_turn_is_words_and_commands(pvd):
    inbound = Inbound(pvd, lambda: 1.25)
    speech, gesture = inbound.take("/deixis/speech", {"data": "The glass! /point glass_1"}, "bridge:1").observations
    assert (speech.kind, list(speech.data["words"]), speech.time, speech.source) == (
        "speech",
        ["the", "glass"],
        1.25,
        "bridge:1",
    )
    hand, glass = pvd.world.hand, pvd.world.positions[pvd.world.index("glass_1")]
    assert gesture.kind == "gesture" and np.allclose(gesture.data["origin"], hand)
    assert np.allclose(gesture.data["direction"], glass - hand)
    with pytest.raises(Refused, match="unknown command /wave"):
        inbound.take("/deixis/speech", {"data": "/wave"}, "bridge:1")


def test_a_ray_without_an_origin_starts_at_the_hand_or_head_where_the_tracker_last_saw_it(pvd):
    inbound = Inbound(pvd, lambda: 0.0)
    [gesture] = inbound.take("/deixis/gesture", {"direction": [0, -1, 0]}, "c").observations
    [gaze] = inbound.take("/deixis/gaze", {"direction": [0, -1, 0]}, "c").observations
    assert np.allclose(gesture.data["origin"], pvd.world.hand) and np.allclose(gaze.data["origin"], pvd.world.head)
    effect = inbound.take("/deixis/person/hand", {"pose": {"position": {"x": 0.3, "y": 2.0, "z": 0.4}}}, "c")
    assert effect.joint == ("hand", (0.3, 2.0, 0.4)) and not effect.observations
    [moved] = inbound.take(
        "/deixis/gesture", {"direction": [0, -1, 0], "header": {"stamp": {"sec": 9}}}, "c"
    ).observations
    assert moved.data["origin"] == [0.3, 2.0, 0.4] and moved.data["stamp"] == 9.0
    [given] = inbound.take("/deixis/gaze", {"origin": [1, 1, 1], "direction": [0, -1, 0]}, "c").observations
    assert given.data["origin"] == [1.0, 1.0, 1.0]
    pose = {"pose": {"position": [0, 2, 1], "orientation": {"x": 0, "y": 0, "z": -math.sqrt(0.5), "w": math.sqrt(0.5)}}}
    [along] = inbound.take("/deixis/gaze", pose, "c").observations  # a quarter turn about -z: x to -y
    assert np.allclose(along.data["direction"], [0, -1, 0]) and along.data["origin"] == [0.0, 2.0, 1.0]
    for bad, says in [
        ({"direction": [0, 0, 0]}, "a direction of some length"),
        ({"pose": {"position": [0, 2, 1]}}, "needs its orientation"),
        ({"origin": [0, 0, 0]}, "msg.direction: Field required"),
    ]:
        with pytest.raises(Refused, match=says):
            inbound.take("/deixis/gaze", bad, "c")


def test_answers_and_recognised_words_are_speech(pvd):
    inbound = Inbound(pvd, lambda: 0.0)
    assert inbound.take("/deixis/answer", {"data": True}, "c").observations[0].data["words"] == ["yes"]
    assert inbound.take("/deixis/answer", {"data": False}, "c").observations[0].data["words"] == ["no"]
    with pytest.raises(Refused, match="msg.data: Input should be a valid boolean"):
        inbound.take("/deixis/answer", {"data": "no"}, "c")
    [heard] = inbound.take("/deixis/words", {"words": ["The", "glass"], "confidence": [0.9, 0.5]}, "c").observations
    assert list(heard.data["words"]) == ["the", "glass"] and list(heard.data["confidence"]) == [0.9, 0.5]
    with pytest.raises(Refused, match="'the glass' is not one word"):
        inbound.take("/deixis/words", {"words": ["the glass"]}, "c")
    with pytest.raises(Refused, match=r"one per word \(2\), not 1"):
        inbound.take("/deixis/words", {"words": ["the", "glass"], "confidence": [0.9]}, "c")
    with pytest.raises(Refused, match="at most 2000 characters"):
        inbound.take("/deixis/speech", {"data": "glass " * 400}, "c")


def test_a_voice_only_domain_takes_words_but_no_rays():
    inbound = Inbound(compile_model(load_domain(VOICE_ONLY)), lambda: 0.0)
    assert inbound.take("/deixis/speech", {"data": "the rye"}, "c").observations[0].data["words"] == ["the", "rye"]
    for topic in ("/deixis/gaze", "/deixis/person/head"):
        with pytest.raises(Refused, match="has no layout"):
            inbound.take(
                topic, {"direction": [1, 0, 0]} if topic.endswith("gaze") else {"pose": {"position": [0, 0, 0]}}, "c"
            )


# the hub's rules, on a clock of the test's --------------------------------------------------
class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def make_hub(pvd, token=None, **limits):
    clock = Clock()
    hub = Hub(Inbound(pvd, clock), Limits(**limits), token, clock)
    observed, reports, streams = [], [], []
    hub.start_emitting(lambda *observations: observed.extend(observations))
    hub.report, hub.on_streams = reports.append, streams.append
    return hub, clock, observed, reports, streams


def replies(client):
    return [json.loads(client.take()) for _ in range(len(client.outbox))]


def test_the_hub_turns_published_messages_into_observations_and_relays_them(pvd):
    hub, clock, observed, reports, streams = make_hub(pvd)
    speaker, watcher = hub.connect("a", True), hub.connect("b", True)
    hub.receive(watcher, json.dumps({"op": "subscribe", "topic": "/deixis/speech", "type": "std_msgs/msg/String"}))
    hub.receive(speaker, json.dumps(publish("/deixis/speech", {"data": "the duck"})))
    assert [list(o.data["words"]) for o in observed] == [["the", "duck"]] and observed[0].source == "bridge:1"
    assert replies(watcher) == [{"op": "publish", "topic": "/deixis/speech", "msg": {"data": "the duck"}}]
    assert not replies(speaker) and not reports and not streams  # a chat turn streams nothing


def test_a_belief_says_whether_its_step_made_the_period_s_time_update(pvd):
    from plugins.bridge.outbound import messages as outbound

    belief = {"event": "belief", "step": 3, "trial": 1, "t": 0.25, "belief": {"duck": 1.0}}
    ((topic, period),) = outbound(belief, pvd)
    ((_, measured),) = outbound({**belief, "time_update": False}, pvd)
    assert topic == "/deixis/belief" and period["time_update"] is True and measured["time_update"] is False
    assert {k: v for k, v in measured.items() if k != "time_update"} == {
        "belief": {"duck": 1.0},
        "time": 0.25,
        "step": 3,
        "trial": 1,
    }


def test_a_no_evidence_message_quotes_what_the_person_typed(pvd):
    from plugins.bridge.outbound import messages as outbound

    observation = {"kind": "gesture", "time": 0.1, "data": {}}
    record = {"event": "no_evidence", "step": 2, "t": 0.2, "observation": observation, "reason": "r"}
    ((topic, message),) = outbound({**record, "said": "/point duck"}, pvd)
    assert topic == "/deixis/no_evidence" and message["said"] == "/point duck"
    assert outbound(record, pvd)[0][1]["said"] is None  # a log from before the field


def test_advertising_a_streamed_topic_streams_its_kind_until_it_is_unadvertised_or_the_client_leaves(pvd):
    hub, clock, observed, reports, streams = make_hub(pvd)
    eye, other = hub.connect("a", True), hub.connect("b", True)
    hub.receive(eye, json.dumps({"op": "advertise", "topic": "/deixis/gaze", "type": "deixis_msgs/Ray"}))
    hub.receive(other, json.dumps(publish("/deixis/gesture", {"direction": [0, -1, 0]})))  # implicitly advertised
    hub.receive(other, json.dumps(publish("/deixis/gaze", {"direction": "up"})))  # refused: advertises nothing
    assert streams == [frozenset({"gaze"}), frozenset({"gaze", "gesture"})]
    hub.receive(other, json.dumps({"op": "unadvertise", "topic": "/deixis/gesture"}))
    hub.disconnect(eye)
    assert streams[2:] == [frozenset({"gaze"}), frozenset()]
    assert len(observed) == 1 and len(reports) == 1


@pytest.mark.parametrize(
    "request_, says",
    [
        (publish("/deixis/belief", {"belief": {}}), "/deixis/belief is published by the robot: subscribe to it"),
        (publish("/deixis/nope", {}), "unknown topic '/deixis/nope'"),
        ({"op": "subscribe", "topic": "/tf"}, "unknown topic '/tf'"),
        (
            {"op": "advertise", "topic": "/deixis/speech", "type": "std_msgs/Int32"},
            "carries std_msgs/String, not std_msgs/Int32",
        ),
        (publish("/deixis/items", {"poses": []}), "item poses are not supported yet"),
        (
            publish("/deixis/gaze", {"direction": [1, "0", 0]}),
            "publish /deixis/gaze: msg.direction.y: Input should be a valid number",
        ),
        (publish("/deixis/new_trial", {"now": True}), "msg.now: Extra inputs are not permitted"),
    ],
)
def test_a_request_the_hub_cannot_take_gets_a_status_reply_and_an_error_event(pvd, request_, says):
    hub, clock, observed, reports, streams = make_hub(pvd)
    client = hub.connect("a", True)
    hub.receive(client, json.dumps({**request_, "id": "r1"}))
    [reply] = replies(client)
    assert reply["op"] == "status" and reply["level"] == "error" and reply["id"] == "r1" and says in reply["msg"]
    assert reports == [f"client 1 (a): {reply['msg']}"] and not observed


def test_the_rate_limit_is_a_token_bucket_per_client(pvd):
    # burst 5 at 10 messages/s: five at once pass, the sixth is dropped; 0.25 s later 2.5 tokens
    # have come back, so two more pass and the third is dropped
    hub, clock, observed, reports, streams = make_hub(pvd, messages_per_s=10, burst=5)
    client, other = hub.connect("a", True), hub.connect("b", True)
    turn = json.dumps(publish("/deixis/speech", {"data": "duck"}))
    for _ in range(6):
        hub.receive(client, turn)
    hub.receive(other, turn)  # another client has its own bucket
    clock.now = 0.25
    for _ in range(3):
        hub.receive(client, turn)
    assert len(observed) == 5 + 1 + 2
    assert [r["msg"] for r in replies(client)] == [
        "over the rate limit (10 messages/s, bursts of 5): 1 message dropped",
        "over the rate limit (10 messages/s, bursts of 5): 1 message dropped",
    ]
    bucket = TokenBucket(rate=2.0, burst=1.0, now=0.0)
    assert [bucket.take(t) for t in (0.0, 0.1, 0.5, 0.6)] == [True, False, True, False]


def test_reports_of_one_client_are_limited_and_the_rest_counted(pvd):
    hub, clock, observed, reports, streams = make_hub(pvd, reports_per_s=1, report_burst=2)
    client = hub.connect("a", True)
    for _ in range(5):
        hub.receive(client, "not json")
    assert len(replies(client)) == 5  # every bad message is answered on its socket
    assert len(reports) == 2  # the log gets the first two; the next report counts the three others
    clock.now = 1.0
    hub.receive(client, "still not json")
    assert reports[-1].endswith("(and 3 more refused since)")


def test_a_slow_subscriber_loses_its_oldest_frames_and_is_reported(pvd):
    hub, clock, observed, reports, streams = make_hub(pvd, outbox_bytes=1000)
    client = hub.connect("a", True)
    hub.receive(client, json.dumps({"op": "subscribe", "topic": "/deixis/belief"}))
    for step in range(1, 51):
        hub.publish("/deixis/belief", {"belief": {"duck": 1.0}, "time": step, "step": step, "trial": 1})
    frames = replies(client)
    assert sum(map(len, map(json.dumps, frames))) <= 1000 + 100  # about the outbox's bound
    assert frames[-1]["msg"]["step"] == 50 and frames[0]["msg"]["step"] > 1  # the newest kept, the oldest gone
    assert reports and "a slow subscriber" in reports[0]


def test_latched_topics_give_a_new_subscriber_the_last_message_and_throttling_skips(pvd):
    hub, clock, observed, reports, streams = make_hub(pvd)
    for step in (1, 2):
        hub.publish("/deixis/belief", {"belief": {}, "time": 0, "step": step, "trial": 1})
    hub.publish("/deixis/observation", {"kind": "speech"})  # not latched: gone
    late = hub.connect("a", True)
    hub.receive(late, json.dumps({"op": "subscribe", "topic": "/deixis/belief", "throttle_rate": 500}))
    hub.receive(late, json.dumps({"op": "subscribe", "topic": "/deixis/observation"}))
    for step, t in ((3, 0.1), (4, 0.6)):  # 3 comes within 500 ms of the latched 2 was sent; 4 after
        clock.now = t
        hub.publish("/deixis/belief", {"belief": {}, "time": t, "step": step, "trial": 1})
    assert [r["msg"]["step"] for r in replies(late)] == [2, 4]


def test_with_a_token_the_first_message_must_authenticate(pvd):
    hub, clock, observed, reports, streams = make_hub(pvd, token="the-right-token")
    stranger = hub.connect("a", False)
    hub.receive(stranger, json.dumps(publish("/deixis/speech", {"data": "duck"})))
    assert stranger.closing == (POLICY_VIOLATION, "a token is needed") and not observed
    assert "needs a token: send auth first" in replies(stranger)[0]["msg"]
    for guess in ("guess", "clé", "\ud800"):  # not ASCII, a lone surrogate: still just wrong
        liar = hub.connect("b", False)
        hub.receive(liar, json.dumps({"op": "auth", "token": guess}))
        assert liar.closing is not None and replies(liar)[0]["msg"] == "wrong token"
    friend = hub.connect("c", False)
    hub.receive(friend, json.dumps({"op": "auth", "token": "the-right-token"}))
    hub.receive(friend, json.dumps(publish("/deixis/speech", {"data": "duck"})))
    assert friend.authed and friend.closing is None and len(observed) == 1
    late = hub.connect("d", False)
    hub.auth_deadline(late)
    assert late.closing is not None and "no token within 10 s" in replies(late)[0]["msg"]


def test_beyond_loopback_the_server_needs_a_token():
    assert all(map(is_loopback, ["127.0.0.1", "127.8.9.10", "::1", "localhost", "LOCALHOST"]))
    assert not any(map(is_loopback, ["0.0.0.0", "192.168.1.4", "::", "robot.local"]))
    with pytest.raises(ValueError, match="needs a token"):
        BridgeServer("0.0.0.0")
    assert BridgeServer("0.0.0.0", token="a-long-token").page_url == "http://0.0.0.0:9090/?token=a-long-token"


# a served session over a real socket ----------------------------------------------------------
def test_bad_messages_are_refused_one_by_one_and_the_session_goes_on(tmp_path):
    log = tmp_path / "bad.jsonl"
    with served(log=str(log)) as (session, events):
        client = Socket(session.server.socket_url)
        bad = [
            "not json",
            json.dumps({"op": "teleport", "id": 1}),
            json.dumps(publish("/deixis/teleport", {})),
            json.dumps(publish("/deixis/gaze", {"direction": [True, 0, 0]})),
            json.dumps(publish("/deixis/speech", {"data": 42})),
            b"\x00\x01binary",
        ]
        for frame in bad:
            client.send(frame)
        statuses = [client.until(is_status) for _ in bad]
        assert [s["msg"].split(":")[0] for s in statuses] == [
            "not JSON",
            "op 'teleport' is not supported (this bridge takes advertise, unadvertise, publish, subscribe, unsubscribe, auth)",
            "unknown topic '/deixis/teleport' (topics",
            "publish /deixis/gaze",
            "publish /deixis/speech",
            "binary frames are not taken",
        ]
        assert statuses[1]["id"] == 1
        errors = events.wait(lambda e: len(events.of("error")) >= len(bad), what="six error events")
        assert errors and all(e["source"] == "bridge" for e in events.of("error"))
        client.send({"op": "subscribe", "topic": "/deixis/action"})
        client.send(publish("/deixis/speech", {"data": "the glass"}))
        asked = client.until(lambda m: on("/deixis/action")(m) and m["msg"]["kind"] != "wait")
        assert asked["msg"]["kind"] == "highlight" and asked["msg"]["item"] in ("glass_1", "glass_2")
        client.close()
    from dialog.session.replay import replay

    assert replay(str(log)).ok  # refusals are logged as errors; the steps replay


def test_a_frame_over_the_size_limit_closes_only_its_connection():
    with served() as (session, events):
        big, other = Socket(session.server.socket_url, max_size=None), Socket(session.server.socket_url)
        big.send(json.dumps(publish("/deixis/speech", {"data": "x" * (10 * 1024 * 1024)})))
        with pytest.raises(ConnectionClosed) as closed:
            big.recv(timeout=10)
        assert closed.value.rcvd is not None and closed.value.rcvd.code == 1009
        events.wait(lambda e: e["event"] == "error" and "a frame over 1,048,576 bytes" in e["message"])
        other.send({"op": "subscribe", "topic": "/deixis/trial"})
        other.send(publish("/deixis/speech", {"data": "the duck"}))
        other.until(lambda m: on("/deixis/trial")(m) and m["msg"]["status"] == "picked")
        other.close()


def test_a_token_is_presented_in_the_url_or_in_the_first_message():
    token = "a-token-for-this-test"
    with served(token=token) as (session, events):
        base = f"ws://127.0.0.1:{session.server.port}/"
        with pytest.raises(InvalidStatus) as refused:
            Socket(base + "?token=wrong-token")
        assert refused.value.response.status_code == 401
        anonymous = Socket(base)
        anonymous.send(publish("/deixis/speech", {"data": "the duck"}))
        assert "needs a token" in anonymous.recv()["msg"]
        with pytest.raises(ConnectionClosed) as closed:
            anonymous.recv()
        assert closed.value.rcvd.code == POLICY_VIOLATION
        by_url, by_auth = Socket(base + f"?token={token}"), Socket(base)
        by_auth.send({"op": "auth", "token": token})
        for client in (by_url, by_auth):
            client.send({"op": "subscribe", "topic": "/deixis/scene"})
            assert client.until(on("/deixis/scene"))["msg"]["domain"] == "pvd"
            client.close()
        reasons = [e["message"] for e in events.of("error")]
        assert any("wrong token" in r for r in reasons) and any("needs a token" in r for r in reasons)
        assert not events.of("observation")  # nothing from the refused connections reached the session


def test_a_browser_page_must_come_from_this_server_or_an_allowed_origin():
    with served(origins=["http://localhost:8080"]) as (session, events):
        url = session.server.socket_url
        with pytest.raises(InvalidStatus) as refused:
            Socket(url, origin="http://evil.example")
        assert refused.value.response.status_code == 403
        for origin in (f"http://127.0.0.1:{session.server.port}", "http://localhost:8080"):
            Socket(url, origin=origin).close()
        assert any("origin 'http://evil.example' is not allowed" in e["message"] for e in events.of("error"))


def test_the_page_and_its_files_are_served_with_a_content_security_policy():
    import urllib.request

    with served() as (session, events):
        base = f"http://127.0.0.1:{session.server.port}"
        with urllib.request.urlopen(base + "/", timeout=5) as page:
            assert page.headers["Content-Type"] == "text/html; charset=utf-8"
            assert "default-src 'self'" in page.headers["Content-Security-Policy"]
            assert b'<script type="module" src="deixis.js">' in page.read()
        with urllib.request.urlopen(base + "/vendor/three/three.module.js", timeout=5) as three:
            assert three.headers["Content-Type"] == "text/javascript; charset=utf-8"
            assert three.read() == (STATIC / "vendor/three/three.module.js").read_bytes()
        for path in ("/../../pyproject.toml", "/static/index.html", "/nothing.js"):
            with pytest.raises(urllib.error.HTTPError) as missing:
                urllib.request.urlopen(base + path, timeout=5)
            assert missing.value.code == 404
            missing.value.close()


def test_the_package_data_ships_every_file_of_the_page():
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["plugins.bridge"]
    files = [p.relative_to(STATIC.parent).as_posix() for p in STATIC.rglob("*") if p.is_file()]
    assert files and all(any(fnmatch(f, pattern) for pattern in data) for f in files), files


def test_a_client_that_starts_streaming_gaze_is_planned_for_and_the_log_replays(tmp_path):
    from dialog.session.replay import replay

    log = tmp_path / "gaze.jsonl"
    with served(log=str(log)) as (session, events):
        eye = Socket(session.server.socket_url)
        eye.send({"op": "advertise", "topic": "/deixis/gaze", "type": "deixis_msgs/Ray"})
        changed = events.wait(lambda e: e["event"] == "sensors", what="a sensors event")
        assert changed["sensors"] == {"language": "turns", "response": "turns", "gesture": "turns", "gaze": "streamed"}
        world = session.session.model.world
        duck = world.positions[world.index("duck")]
        for _ in range(10):
            eye.send(publish("/deixis/gaze", {"direction": list(duck - world.head)}))
        events.wait(lambda e: e["event"] == "trial" and e["status"] == "picked", what="the pick")
        eye.close()  # leaving unadvertises: back to turns
        events.wait(lambda e: e["event"] == "sensors" and set(e["sensors"].values()) == {"turns"})
    assert [e["item"] for e in events.of("trial") if e["status"] == "picked"][0] == "duck"
    assert replay(str(log)).ok


def test_inputs_of_several_clients_all_arrive_each_in_its_order():
    with served() as (session, events):
        clients = [Socket(session.server.socket_url) for _ in range(3)]
        for k in range(20):
            for c, client in enumerate(clients):
                client.send(
                    publish("/deixis/gaze", {"direction": [0, -1, 0], "header": {"stamp": {"sec": k}, "seq": c}})
                )
        events.wait(lambda e: len(events.of("observation")) >= 60, what="60 observations")
        by_source: dict[str, list[float]] = {}
        for e in events.of("observation"):
            by_source.setdefault(e["observation"]["source"], []).append(e["observation"]["data"]["stamp"])
        assert sorted(by_source) == ["bridge:1", "bridge:2", "bridge:3"]
        assert all(stamps == [float(k) for k in range(20)] for stamps in by_source.values())
        for client in clients:
            client.close()


def test_the_bridge_input_is_opened_by_deixis_serve_only(capsys):
    from dialog.commands import main

    assert main(["run", "pvd", "--headless", "--input", "bridge"]) == 1
    assert "the bridge input is opened by `deixis serve DOMAIN`" in capsys.readouterr().err


def test_a_client_may_ask_for_a_new_trial():
    with served() as (session, events):
        client = Socket(session.server.socket_url)
        client.send(publish("/deixis/speech", {"data": "the glass"}))
        events.wait(lambda e: e["event"] == "action" and e["action"]["kind"] == "highlight", what="the question")
        client.send(publish("/deixis/new_trial", {}))
        events.wait(lambda e: e["event"] == "trial" and e["trial"] == 2 and e["status"] == "started", what="trial 2")
        client.close()
    assert [(e["trial"], e["status"]) for e in events.of("trial")][:3] == [
        (1, "started"),
        (1, "abandoned"),
        (2, "started"),
    ]
