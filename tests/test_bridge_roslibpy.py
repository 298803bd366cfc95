"""A roslibpy client in another process drives a whole PVD trial over the bridge (docs/bridge.md):
it asks for "the glass", the robot highlights a glass and asks, the client says "no", and the
robot picks the other glass. The client receives every belief the session published from its
first one to the pick, each the same as the session's.

Run as a script (``python tests/test_bridge_roslibpy.py URL``), this file is that client: it
prints what it received as one JSON object.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading

import pytest

TIMEOUT_S = 60


def drive(url: str) -> dict:
    """The client: subscribe, ask, answer the robot's question with "no", and stop at the pick."""
    import roslibpy

    ros = roslibpy.Ros(url)  # a ws:// URL as the host, no port: roslibpy connects to it as given
    ros.run(timeout=10)
    received: dict[str, list] = {"beliefs": [], "actions": [], "trials": []}
    first_belief, picked = threading.Event(), threading.Event()
    speech = roslibpy.Topic(ros, "/deixis/speech", "std_msgs/String")
    answered = []

    def belief(message):
        received["beliefs"].append(message)
        first_belief.set()

    def action(message):
        received["actions"].append(message)
        if message["kind"] == "highlight" and not answered:
            answered.append(message["item"])
            speech.publish(roslibpy.Message({"data": "no"}))

    def trial(message):
        received["trials"].append(message)
        if message["status"] == "picked":
            picked.set()

    roslibpy.Topic(ros, "/deixis/belief", "deixis_msgs/Belief").subscribe(belief)
    roslibpy.Topic(ros, "/deixis/action", "deixis_msgs/Action").subscribe(action)
    roslibpy.Topic(ros, "/deixis/trial", "deixis_msgs/Trial").subscribe(trial)
    if first_belief.wait(10):  # the subscriptions are live: the belief is latched
        speech.publish(roslibpy.Message({"data": "the glass"}))
        picked.wait(30)
    ros.terminate()
    return received


@pytest.fixture(scope="module")
def roslibpy_available():
    pytest.importorskip("roslibpy", reason="roslibpy is not installed (the 'test' extra)")
    pytest.importorskip("websockets", reason="the bridge needs websockets (the 'test' extra)")


def test_a_roslibpy_client_in_another_process_drives_a_whole_pvd_trial(roslibpy_available):
    from test_bridge import served

    with served() as (session, events):
        done = subprocess.run(
            [sys.executable, __file__, session.server.socket_url],
            capture_output=True,
            text=True,
            timeout=TIMEOUT_S,
        )
        assert done.returncode == 0, done.stderr
        got = json.loads(done.stdout.strip().splitlines()[-1])
    asked = [a for a in got["actions"] if a["kind"] != "wait"]
    assert asked[0]["kind"] == "highlight" and asked[0]["item"] in ("glass_1", "glass_2")
    other = ({"glass_1", "glass_2"} - {asked[0]["item"]}).pop()
    centre = session.session.model.world.domain.layouts["table"].items[asked[0]["item"]]
    assert asked[0]["position"] == {"x": centre[0], "y": centre[1], "z": centre[2]}
    assert asked[1]["kind"] == "pick" and asked[1]["item"] == other  # "no" to one glass: the other
    assert [(t["trial"], t["item"]) for t in got["trials"] if t["status"] == "picked"] == [(1, other)]
    # every belief the session published from the client's first to the pick, in order, the same
    pick_step = asked[1]["step"]
    theirs = [b for b in got["beliefs"] if b["step"] <= pick_step]
    ours = [e for e in events.of("belief") if theirs[0]["step"] <= e["step"] <= pick_step]
    assert [b["step"] for b in theirs] == [e["step"] for e in ours] == list(range(theirs[0]["step"], pick_step + 1))
    assert [b["belief"] for b in theirs] == [e["belief"] for e in ours]
    # "the glass" leaves the glasses at 0.495 each and 0.01 for the rest; "no" to one (p_rc = 0.999,
    # eq. 7.7-7.8) multiplies it by 0.001 and the others by 0.999: 0.495·0.999 / (0.495·0.001 + 0.505·0.999)
    assert theirs[-1]["belief"][other] == pytest.approx(0.495 * 0.999 / (0.495 * 0.001 + 0.505 * 0.999), abs=0.005)


if __name__ == "__main__":
    print(json.dumps(drive(sys.argv[1])))
