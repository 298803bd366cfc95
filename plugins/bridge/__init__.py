"""The ``bridge`` input: robots, headsets and a browser page reach a live session over
rosbridge v2 (``deixis serve``; docs/bridge.md).

- ``source``: the input plugin; what it delivers follows what clients advertise.
- ``server``: the WebSocket and HTTP server (the websockets library, in a thread and an event
  loop of its own); ``webfiles`` serves the page in ``static/`` (three.js vendored in
  ``static/vendor/three``).
- ``hub``: the rules every client's messages go through; ``limits`` what a client may cost.
- ``protocol``: the rosbridge envelope; ``topics`` the topic table; ``messages`` the inbound
  messages' checks; ``inbound`` and ``outbound`` what messages mean in the session.
- ``embed``: a served session assembled for ``deixis serve``, or run in a thread.

websockets is imported only when the bridge starts, so that ``deixis plugins`` works without it.
"""

from dialog import hookimpl
from plugins.bridge.source import Bridge


@hookimpl
def register_inputs(register):
    register(Bridge())
