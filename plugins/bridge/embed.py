"""A session behind a bridge, assembled once for ``deixis serve`` and for programs that embed one.

``assemble_served`` is what ``deixis serve`` runs: the session settings with the ``bridge``
input first and the server in its options, the server as a listener after the others, and
refusals reported as the session's ``error`` events. ``ServedSession`` runs such a session
in a background thread, for a program whose main thread is busy (a robot's own loop), and
for the tests and the benchmark: ``with ServedSession(settings) as served: served.server.socket_url``.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable, Sequence
from typing import Any

from dialog.session.setup import Assembled, SessionSettings, assemble_session
from plugins.bridge.limits import Limits
from plugins.bridge.server import BridgeServer

STARTUP_S = 30.0  # entering waits this long at most for the session to run


def assemble_served(
    settings: SessionSettings,
    server: BridgeServer,
    listeners: Sequence[Callable[[dict[str, Any]], None]] = (),
    log: str | None = None,
) -> Assembled:
    """The session of ``settings`` with the bridge added; the server is started (its port bound)."""
    settings = dataclasses.replace(
        settings, inputs=["bridge", *settings.inputs], options={**settings.options, "bridge": server}
    )
    assembled = assemble_session(settings, [*listeners, server.listener], log)
    server.attach(assembled.session)
    return assembled


class ServedSession:
    """A served session in a thread of its own: entering returns once it runs (what clients publish
    reaches it, and refusals are its error events); leaving stops it and the server."""

    def __init__(
        self,
        settings: SessionSettings,
        listeners: Sequence[Callable[[dict[str, Any]], None]] = (),
        log: str | None = None,
        *,
        host: str = "127.0.0.1",
        port: int = 0,
        token: str | None = None,
        origins: Sequence[str] = (),
        limits: Limits | None = None,
        note: Callable[[str], None] = lambda message: None,
    ):
        self.server = BridgeServer(host, port, token, origins, limits, note)
        self.settings, self.listeners, self.log = settings, listeners, log
        self.thread: threading.Thread | None = None

    def __enter__(self) -> ServedSession:
        try:
            self.assembled = assemble_served(self.settings, self.server, self.listeners, self.log)
        except BaseException:
            self.server.close()
            raise
        self.session = self.assembled.session
        self.thread = threading.Thread(target=self.session.run, name="served-session", daemon=True)
        self.thread.start()
        if not self.server.running.wait(STARTUP_S):
            self.__exit__()
            raise RuntimeError(f"the served session did not start within {STARTUP_S:g} s")
        return self

    def __exit__(self, *exc_info: Any) -> None:
        self.session.stop()
        if self.thread is not None:
            self.thread.join(timeout=30)
        self.server.close()
        if self.assembled.writer is not None:
            self.assembled.writer.close()
