"""The ``bridge`` input: robots, headsets and a browser page reach a live session over
rosbridge v2 (``deixis serve``; docs/bridge.md).

``source`` is the input plugin, ``server`` the WebSocket and HTTP server (the websockets
library, in a thread and an event loop of its own), ``hub`` the rules every client's
messages go through, ``topics`` the topic table, ``inbound`` and ``outbound`` what the
messages mean in the session, ``static/`` the page (three.js vendored in
``static/vendor/three``). websockets is imported only when the bridge starts, so that
``deixis plugins`` works without it.
"""

from dialog import hookimpl
from plugins.bridge.source import Bridge


@hookimpl
def register_inputs(register):
    register(Bridge())
