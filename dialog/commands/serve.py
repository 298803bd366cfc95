"""Serve a live session to robots, headsets and a browser: rosbridge v2 over a WebSocket, and a 3D page.

The same loop as ``deixis run --headless`` (its options, its printed transcript, ``--json``,
``--log``), with the ``bridge`` input added to the others (``--input``, default ``text``:
stdin): clients publish speech, rays, answers and tracked joints, and subscribe to the
belief, the robot's actions and the trials (docs/bridge.md). The page is served at
``http://HOST:PORT/``. The server binds to loopback unless ``--host`` says otherwise; any
other address needs a token (``--token``, or one is made and printed) that every
connection presents. Rays streamed from a client are summarised once a second in the
transcript instead of one line each.
"""

from __future__ import annotations

import contextlib
import secrets
import signal
import sys
from typing import Any

from dialog.commands import options
from dialog.commands import run as run_command
from dialog.display import safe
from dialog.errors import UserError

NAME = "serve"
HELP = "serve a live session over rosbridge v2 (robots, headsets) and a 3D page in the browser"

DEFAULT_PORT = 9090  # rosbridge_server's
STREAMED_KINDS = ("gesture", "gaze")  # from the bridge these come at a tracker's rate: summarised


def add_arguments(parser) -> None:
    run_command.add_arguments(parser, headless=False)
    parser.add_argument("--json", action="store_true", help="one JSON event per line instead of the transcript")
    parser.add_argument("--host", default="127.0.0.1", help="the address to listen on (default 127.0.0.1)")
    parser.add_argument(
        "--port",
        type=options.Integer(0, 65535),
        default=DEFAULT_PORT,
        help=f"the port for the socket and the page (default {DEFAULT_PORT}; 0: any free one)",
    )
    parser.add_argument(
        "--token", type=token_option, help="the token every connection presents (needed beyond loopback; default: made)"
    )
    parser.add_argument(
        "--allow-origin",
        action="append",
        dest="origins",
        default=[],
        metavar="ORIGIN",
        help="a web page origin allowed to connect besides the served page, e.g. http://localhost:8080 (repeatable)",
    )


def token_option(text: str) -> str:
    import argparse

    if not 8 <= len(text) <= 256 or not text.isascii() or not text.isprintable() or " " in text:
        raise argparse.ArgumentTypeError("a token is 8 to 256 printable ASCII characters without spaces")
    return text


class StreamSummary:
    """The headless transcript, with rays from the bridge counted into one line a second."""

    __name__ = "console"

    def __init__(self, printer: Any, every_s: float = 1.0):
        self.printer, self.every_s = printer, every_s
        self.counts: dict[str, int] = {}
        self.since: float | None = None

    def __call__(self, record: dict[str, Any]) -> None:
        if record["event"] == "observation" and self._streamed(record["observation"]):
            kind = record["observation"]["kind"]
            self.counts[kind] = self.counts.get(kind, 0) + 1
            self.since = record["t"] if self.since is None else self.since
            return
        if record["event"] == "belief" and self.since is not None and record["t"] - self.since >= self.every_s:
            self._summary(record)
        self.printer(record)

    @staticmethod
    def _streamed(observation: dict[str, Any]) -> bool:
        return observation["kind"] in STREAMED_KINDS and str(observation.get("source", "")).startswith("bridge:")

    def _summary(self, belief: dict[str, Any]) -> None:
        from dialog.display import styled

        rays = ", ".join(f"{n} {kind}" for kind, n in sorted(self.counts.items()))
        top = sorted(belief["belief"].items(), key=lambda kv: -kv[1])[:3]
        line = styled((f"{belief['t']:7.2f}s ", "dim"), ("rays ", "green"), f"{rays} from the bridge; ")
        line.append(safe("  ".join(f"{item} {p:.0%}" for item, p in top)))
        self.printer.console.print(line)
        self.counts, self.since = {}, None


def run(args) -> int:
    from dialog.session.console import HeadlessPrinter, JsonPrinter
    from plugins.bridge.embed import assemble_served
    from plugins.bridge.server import BridgeServer, is_loopback

    token = args.token
    made = token is None and not is_loopback(args.host)
    if made:
        token = secrets.token_urlsafe(18)
    server = BridgeServer(args.host, args.port, token, args.origins, note=note)
    printer = JsonPrinter() if args.json else StreamSummary(HeadlessPrinter())
    writer = None
    try:
        assembled = assemble_served(run_command.settings_from(args), server, [printer], args.log)
        session, writer = assembled.session, assembled.writer
        print(
            f"deixis: serving the page at {safe(server.page_url)} and rosbridge v2 at {safe(server.socket_url)}",
            file=sys.stderr,
        )
        if made:
            print(
                f"deixis: every connection must present the token {safe(token)} (made for this session)",
                file=sys.stderr,
            )
        with interrupted_by_sigterm():
            session.run()
    finally:
        server.close()
        if writer:
            writer.close()
    if writer and writer.failure:
        raise UserError(writer.failure)
    if session.stats.steps and not args.json:
        stats = session.stats
        print(
            f"deixis: {stats.periods_per_s:.1f} Hz, {stats.steps:,} steps, {stats.idle_fraction:.1%} idle",
            file=sys.stderr,
        )
    return 1 if session.lost_listeners else 0


@contextlib.contextmanager
def interrupted_by_sigterm():
    """SIGTERM (a service manager stopping the server) ends the session as ctrl+c does: its ``end``
    event is logged and the clients are told."""

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def note(message: str) -> None:
    """What the bridge tells the person at the terminal: connections, and refusals before the session runs."""
    print(f"deixis: bridge: {safe(message)}", file=sys.stderr)
