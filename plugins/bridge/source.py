"""The ``bridge`` input: what clients of ``deixis serve`` publish, as a source of the session.

``deixis serve`` makes the ``BridgeServer`` and hands it over in the source's options;
opening the input starts it (binds its port), and running it lets the hub hand its
observations to the session. What the source delivers follows what clients advertise
(docs/model.md §5c): chat turns (``/deixis/speech``, ``/deixis/answer``) come in turns,
and a client that advertises ``/deixis/gaze`` (or ``/deixis/gesture``, ``/deixis/words``)
streams that kind until it unadvertises it or disconnects. Each change sets ``delivers``
and calls ``context.redeclared()``: the session replans from its next step.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from types import MappingProxyType

from dialog.inputs import (
    ANY_KIND,
    IN_TURNS,
    STREAMED,
    Delivery,
    Emit,
    InputError,
    InputSource,
    RunningSource,
    SourceContext,
)

TURNS_ONLY: Mapping[str, Delivery] = MappingProxyType({ANY_KIND: IN_TURNS})


def deliveries(streamed: frozenset[str]) -> Mapping[str, Delivery]:
    """Everything in turns, and the kinds some client streams, streamed."""
    return MappingProxyType({ANY_KIND: IN_TURNS, **{kind: STREAMED for kind in sorted(streamed)}})


class BridgeSource(RunningSource):
    name = "bridge"

    def __init__(self, server, context: SourceContext):
        self.server, self.context = server, context
        self.delivers = TURNS_ONLY
        self.hub = server.start(context)
        self.hub.on_streams = self.streams_changed

    def streams_changed(self, kinds: frozenset[str]) -> None:
        """Called on the server's thread when the kinds clients stream change."""
        self.delivers = deliveries(kinds)
        self.context.redeclared()

    def run(self, emit: Emit, stop: threading.Event) -> None:
        self.server.begin(emit)
        stop.wait()  # the server closes after the session's last event (deixis serve closes it)


class Bridge(InputSource):
    name = "bridge"
    description = "A rosbridge v2 WebSocket and a 3D page (deixis serve): turns, and what clients stream."
    delivers = TURNS_ONLY

    def open(self, argument: str | None, context: SourceContext) -> RunningSource:
        from plugins.bridge.server import BridgeServer

        server = context.options.get("bridge")
        if not isinstance(server, BridgeServer):
            raise InputError("the bridge input is opened by `deixis serve DOMAIN` (it also serves the page)")
        if argument:
            raise InputError(
                f"the bridge input takes no argument (not {argument!r}): deixis serve has --host and --port"
            )
        return BridgeSource(server, context)
