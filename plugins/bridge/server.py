"""The bridge's server: a rosbridge v2 WebSocket endpoint and the page, on one port, in a thread.

The ``websockets`` library (its asyncio implementation) runs in an event loop of its own,
in a thread of its own, so that neither the session loop nor a client can stall the
other. Each connection has a reader (frames go to the ``Hub`` in arrival order) and a
writer (its bounded outbox goes to the socket). The session reaches the loop only
through ``listener`` (a session listener: it hands each event over with
``call_soon_threadsafe``) and the observations the hub emits into the session's queue.

Safety (docs/bridge.md): the server binds to loopback unless told otherwise, and any
other address needs a token (``deixis serve`` makes one); a connection presents it as
``?token=`` in its URL (a wrong one is refused with HTTP 401) or in an ``auth`` message
first. A browser's connection must come from this server's own page or an origin
allowed with ``origins`` (HTTP 403 otherwise): a web page elsewhere cannot drive the
robot through the person's browser. Frames over ``Limits.frame_bytes`` close their
connection with 1009, as rosbridge does; at most ``Limits.clients`` connections (HTTP 503).
"""

from __future__ import annotations

import asyncio
import ipaddress
import logging
import threading
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any
from urllib.parse import parse_qs, urlsplit

from dialog.display import safe
from dialog.inputs import InputError
from plugins.bridge import outbound
from plugins.bridge.hub import Client, Hub
from plugins.bridge.inbound import Inbound
from plugins.bridge.limits import Limits
from plugins.bridge.topics import TOPICS

if TYPE_CHECKING:
    from dialog.inputs import SourceContext
    from dialog.model import DialogModel
    from dialog.observation import Observation
    from dialog.session.loop import Session

MESSAGE_TOO_BIG = 1009


def is_loopback(host: str) -> bool:
    """Whether ``host`` names this machine only (127.0.0.0/8, ::1, localhost)."""
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:  # a host name: it may resolve to any address
        return False


def query_token(path: str) -> str | None:
    values = parse_qs(urlsplit(path).query).get("token")
    return values[0] if values else None


class _NoteHandler(logging.Handler):
    """The websockets library's warnings and errors as one line each (no traceback) to ``note``."""

    def __init__(self, note: Callable[[str], None]):
        super().__init__(logging.WARNING)
        self.note = note

    def emit(self, record: logging.LogRecord) -> None:
        why = f": {record.exc_info[1]!r}" if record.exc_info and record.exc_info[1] else ""
        self.note(f"websockets: {record.getMessage()}{why}")


class BridgeServer:
    """Made by ``deixis serve``, started by the ``bridge`` input when the session opens it."""

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 9090,
        token: str | None = None,
        origins: Sequence[str] = (),
        limits: Limits | None = None,
        note: Callable[[str], None] = lambda message: None,
    ):
        if not is_loopback(host) and not token:
            raise ValueError(f"the bridge binds to {host!r}, beyond this machine: it needs a token")
        self.host, self.port, self.token = host, port, token or None
        self.origins = frozenset(o.rstrip("/") for o in origins)
        self.limits = limits or Limits()
        self.note = note
        self.hub: Hub | None = None
        self.model: DialogModel | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._server: Any = None
        self._closed = False
        self._session: Session | None = None
        self.running = threading.Event()  # set once the session runs and the hub hands it observations
        self.__name__ = "bridge"  # a session listener's name (``Session.emit`` reports a lost one by it)

    # addresses ----------------------------------------------------------------------------
    @property
    def page_url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        query = f"?token={self.token}" if self.token else ""
        return f"http://{host}:{self.port}/{query}"

    @property
    def socket_url(self) -> str:
        return "ws" + self.page_url.removeprefix("http")

    # start and stop -------------------------------------------------------------------------
    def start(self, context: SourceContext) -> Hub:
        """Bind and serve; ``InputError`` when that cannot be done (the port is taken, no websockets)."""
        try:
            import websockets.asyncio.server  # noqa: F401
        except ImportError:
            raise InputError("the bridge needs the websockets library: pip install 'deixis[bridge]'") from None
        if self.hub is not None:
            raise InputError("the bridge input can be opened only once in a session")
        self.model = context.model
        self.hub = Hub(Inbound(context.model, context.clock), self.limits, self.token, time.monotonic)
        self.hub.note = self.note
        self._early: list[str] = []  # refusals before the session runs: logged once it does
        self.hub.report = self._early.append
        loop = self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=loop.run_forever, name="bridge", daemon=True)
        self._thread.start()
        try:
            self._server = asyncio.run_coroutine_threadsafe(self._serve(), loop).result(timeout=30)
        except (OSError, TimeoutError) as exc:  # the port is taken, the host unknown
            self._stop_loop()
            why = getattr(exc, "strerror", None) or str(exc) or "timed out"
            raise InputError(f"the bridge cannot listen on {self.host}:{self.port}: {why}") from None
        self.port = self._server.sockets[0].getsockname()[1]  # the port chosen for port 0
        return self.hub

    async def _serve(self) -> Any:
        from websockets.asyncio.server import serve

        from plugins.bridge.webfiles import StaticFiles

        self._static = StaticFiles()
        logger = logging.getLogger(f"deixis.bridge.{id(self)}")
        logger.propagate = False
        logger.addHandler(_NoteHandler(self.note))
        return await serve(
            self._connection,
            self.host,
            self.port,
            process_request=self._process_request,
            max_size=self.limits.frame_bytes,
            max_queue=self.limits.receive_queue,
            compression=None,  # frames are small, and deflate would cost memory a connection
            close_timeout=2.0,  # closing the server waits at most this for each connection
            logger=logger,
            server_header="deixis-bridge",
        )

    def attach(self, session: Session) -> None:
        """Once the session runs, report refusals as its ``error`` events and let ``/deixis/new_trial``
        ask it for a new trial (refusals made before it runs are kept, and logged once it runs)."""
        self._session = session

    def begin(self, emit: Callable[[Observation], None]) -> None:
        """The session runs (its source's ``run``): observations go to ``emit`` from now on."""
        session = self._session

        def report(message: str) -> None:
            if session is not None:
                session.error("bridge", message)

        def wire() -> None:
            assert self.hub is not None
            if session is not None:
                self.hub.report, self.hub.new_trial = report, session.request_new_trial
            else:
                self.hub.report = self.note
            for message in self._early:  # what was refused while the session started
                self.hub.report(message)
            self._early.clear()
            self.hub.start_emitting(emit)
            self.running.set()

        self.call(wire)

    def call(self, function: Callable[..., Any], *args: Any) -> None:
        """Run ``function(*args)`` on the server's thread, where the hub lives (thread-safe)."""
        if self._loop is not None:
            self._loop.call_soon_threadsafe(function, *args)

    def close(self, grace_s: float = 1.0) -> None:
        """Send what is queued (for at most ``grace_s``), close every connection and the server."""
        self._closed = True
        if self._loop is None or self._server is None:
            self._stop_loop()
            return
        try:
            asyncio.run_coroutine_threadsafe(self._shutdown(grace_s), self._loop).result(timeout=grace_s + 10)
        finally:
            self._stop_loop()

    async def _shutdown(self, grace_s: float) -> None:
        assert self.hub is not None
        deadline = time.monotonic() + grace_s
        while any(c.outbox for c in self.hub.clients.values()) and time.monotonic() < deadline:
            await asyncio.sleep(0.01)
        self._server.close()
        await self._server.wait_closed()

    def _stop_loop(self) -> None:
        loop, thread = self._loop, self._thread
        self._loop = self._thread = None
        if loop is None or thread is None:
            return
        loop.call_soon_threadsafe(loop.stop)
        thread.join(timeout=10)
        if not thread.is_alive():
            loop.close()

    # the session's events --------------------------------------------------------------------
    def listener(self, record: dict[str, Any]) -> None:
        """A session listener: publish each event on its topic (called in the session's threads)."""
        topic = outbound.topic_of(record)
        hub, loop, model = self.hub, self._loop, self.model
        if topic is None or hub is None or loop is None or model is None or self._closed:
            return
        if not TOPICS[topic].latched and not hub.has_subscribers(topic):
            return  # nobody listens: not even a hand-over
        try:
            loop.call_soon_threadsafe(self._publish, outbound.messages(record, model))
        except RuntimeError:  # the server closed meanwhile: nobody to tell
            return

    def _publish(self, messages: list[tuple[str, dict[str, Any]]]) -> None:
        assert self.hub is not None
        for topic, msg in messages:
            self.hub.publish(topic, msg)

    # connections --------------------------------------------------------------------------------
    def _process_request(self, connection: Any, request: Any) -> Any:
        """HTTP: the page's files; a WebSocket upgrade: checked for its origin, token and room."""
        assert self.hub is not None
        if request.headers.get("Upgrade", "").lower() != "websocket":
            return self._static.response(request)
        peer = _peer(connection)
        origin = request.headers.get("Origin")
        if origin is not None and not self._origin_ok(origin, request.headers.get("Host", "")):
            self.hub.refuse_connection(peer, f"origin {origin!r} is not allowed")
            return connection.respond(403, "origin not allowed: start deixis serve with --allow-origin ORIGIN\n")
        given = query_token(request.path)
        if given is not None and not self.hub.token_ok(given):
            self.hub.refuse_connection(peer, "wrong token")
            return connection.respond(401, "wrong token\n")
        if len(self.hub.clients) >= self.limits.clients:
            self.hub.refuse_connection(peer, f"{self.limits.clients} clients are connected already")
            return connection.respond(503, "too many clients\n")
        return None

    def _origin_ok(self, origin: str, host: str) -> bool:
        return origin.rstrip("/") in self.origins or urlsplit(origin).netloc.lower() == host.lower()

    async def _connection(self, connection: Any) -> None:
        from websockets.exceptions import ConnectionClosed, ConnectionClosedError

        hub = self.hub
        assert hub is not None
        # a wrong ?token= was refused with 401 before the connection opened; none: auth must come first
        client = hub.connect(_peer(connection), authed=hub.token_ok(query_token(connection.request.path)))
        ready = asyncio.Event()
        client.wake = ready.set
        writer = asyncio.create_task(self._write(connection, client, ready))
        if not client.authed:
            asyncio.get_running_loop().call_later(self.limits.auth_timeout_s, hub.auth_deadline, client)
        try:
            async for frame in connection:
                try:
                    hub.receive(client, frame)
                except Exception as exc:  # the bridge's own bug: reported, and the connection goes on
                    hub.report(f"{client}: the bridge failed on a message: {exc!r}")
                if client.closing is not None:
                    break
        except ConnectionClosedError as exc:
            if exc.sent is not None and exc.sent.code == MESSAGE_TOO_BIG:
                hub.frame_too_big(client)
        except ConnectionClosed:
            pass
        finally:
            hub.disconnect(client)
            if client.closing is None:
                client.closing = (1000, "")
            ready.set()  # the writer sends what it can, closes, and ends
            try:
                await asyncio.wait_for(writer, timeout=5.0)
            except (TimeoutError, ConnectionClosed):
                writer.cancel()

    async def _write(self, connection: Any, client: Client, ready: asyncio.Event) -> None:
        from websockets.exceptions import ConnectionClosed

        try:
            while True:
                ready.clear()
                while client.outbox:
                    await connection.send(client.take())
                if client.closing is not None:
                    await connection.close(*client.closing)
                    return
                await ready.wait()
        except ConnectionClosed:
            return


def _peer(connection: Any) -> str:
    address = connection.remote_address
    if isinstance(address, tuple) and len(address) >= 2:
        return safe(f"{address[0]}:{address[1]}")
    return safe(address)
