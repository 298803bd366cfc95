"""``deixis serve`` as a person runs it: the printed addresses and token, a trial over the socket, the
transcript, SIGTERM, the log and its replay, and mistakes as one line."""

from __future__ import annotations

import io
import json
import queue
import re
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

pytest.importorskip("websockets", reason="the bridge needs websockets (the 'test' extra)")

from rich.console import Console  # noqa: E402

from dialog.commands.serve import StreamSummary  # noqa: E402
from dialog.session.console import HeadlessPrinter  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


class Lines:
    """The lines a process writes to a pipe, read in a thread, waited for with a timeout."""

    def __init__(self, pipe):
        self.queue: queue.Queue[str] = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=lambda: [self.queue.put(line) for line in pipe], daemon=True).start()

    def until(self, pattern, timeout=20.0):
        while True:
            try:
                line = self.queue.get(timeout=timeout)
            except queue.Empty:
                raise AssertionError(f"no line matching {pattern!r} (saw {self.seen})") from None
            self.seen.append(line)
            found = re.search(pattern, line)
            if found:
                return found


def test_serve_beyond_loopback_makes_a_token_and_ends_cleanly_on_sigterm(tmp_path):
    from test_bridge import Socket, on, publish

    from dialog.session.replay import replay

    log = tmp_path / "served.jsonl"
    command = [sys.executable, "cli.py", "serve", "pvd", "--host", "0.0.0.0", "--port", "0", "--log", str(log)]
    process = subprocess.Popen(
        command, cwd=ROOT, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        errors, output = Lines(process.stderr), Lines(process.stdout)
        url = errors.until(
            r"serving the page at (http://0\.0\.0\.0:(\d+)/\?token=(\S+)) and rosbridge v2 at (ws://\S+)"
        )
        port, token = url.group(2), url.group(3)
        assert url.group(4) == f"ws://0.0.0.0:{port}/?token={token}"
        assert errors.until(r"every connection must present the token (\S+)").group(1) == token
        client = Socket(f"ws://127.0.0.1:{port}/?token={token}")
        client.send({"op": "subscribe", "topic": "/deixis/scene"})
        client.until(on("/deixis/scene"))  # the session runs (refusals before it are notes on stderr)
        stranger = Socket(f"ws://127.0.0.1:{port}/")
        stranger.send(publish("/deixis/speech", {"data": "the duck"}))
        assert "needs a token" in stranger.recv()["msg"]
        client.send({"op": "subscribe", "topic": "/deixis/trial"})
        client.send(publish("/deixis/speech", {"data": "the yellow duck"}))
        picked = client.until(lambda m: on("/deixis/trial")(m) and m["msg"]["status"] == "picked")
        assert picked["msg"]["item"] == "duck"
        output.until(r"heard 'the yellow duck' \(bridge:1\)")
        output.until(r"trial 1 picked duck")
        client.close()
        process.send_signal(signal.SIGTERM)
        assert process.wait(timeout=20) == 0
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    events = [json.loads(line) for line in log.read_text().splitlines()]
    assert events[-1]["event"] == "end" and events[-1]["reason"] == "interrupted"
    assert any(e["event"] == "error" and "needs a token" in e["message"] for e in events)
    assert replay(str(log)).ok


@pytest.mark.parametrize(
    "arguments, says",
    [
        (["--token", "short"], "argument --token: a token is 8 to 256 printable ASCII characters without spaces"),
        (["--port", "70000"], "argument --port: expected an integer from 0 to 65,535, got '70000'"),
    ],
)
def test_bad_options_are_one_usage_line(arguments, says):
    done = subprocess.run(
        [sys.executable, "cli.py", "serve", "pvd", *arguments], cwd=ROOT, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 2 and says in done.stderr and "Traceback" not in done.stderr


def test_a_port_in_use_is_one_line():
    from test_bridge import served

    with served() as (session, events):
        done = subprocess.run(
            [sys.executable, "cli.py", "serve", "pvd", "--port", str(session.server.port)],
            cwd=ROOT,
            stdin=subprocess.DEVNULL,
            capture_output=True,
            text=True,
            timeout=60,
        )
    assert done.returncode == 1 and "Traceback" not in done.stderr
    assert f"deixis: error: the bridge cannot listen on 127.0.0.1:{session.server.port}:" in done.stderr


def test_rays_streamed_from_the_bridge_are_one_line_a_second_in_the_transcript():
    out = io.StringIO()
    summary = StreamSummary(HeadlessPrinter(Console(file=out, width=200, highlight=False)))
    ray = {"origin": [0, 0, 0], "direction": [0, 1, 0]}
    belief = {"duck": 0.5, "glass_1": 0.3, "glass_2": 0.2}
    for step in range(1, 31):  # 20 steps a second, a gaze ray in each and a gesture in every other
        t = step / 20
        summary(
            {
                "event": "observation",
                "t": t,
                "step": step,
                "observation": {"kind": "gaze", "data": ray, "source": "bridge:1"},
            }
        )
        if step % 2:
            summary(
                {
                    "event": "observation",
                    "t": t,
                    "step": step,
                    "observation": {"kind": "gesture", "data": ray, "source": "bridge:2"},
                }
            )
        summary({"event": "belief", "t": t, "step": step, "trial": 1, "belief": belief})
    summary(
        {"event": "observation", "t": 1.6, "step": 32, "observation": {"kind": "gaze", "data": ray, "source": "text"}}
    )
    lines = out.getvalue().splitlines()
    # the first ray came at 0.05 s; the summary comes with the first belief a second later (step 21)
    assert lines[0] == "   1.05s rays 21 gaze, 11 gesture from the bridge; duck 50%  glass_1 30%  glass_2 20%"
    assert lines[1].startswith("   1.60s gaze") and "(text)" in lines[1]  # from elsewhere: as run prints it
    assert len(lines) == 2
