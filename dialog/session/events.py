"""Session events: one JSON object each, with an ``event`` field, in the log and in ``--json``.

- ``session``: the settings (domain text, layout, policy, feedback, modalities, rate, seed)
- ``trial``: a trial ``started``, or ended ``picked`` / ``timeout`` / ``abandoned`` (a new
  trial asked for by the front end), with the picked ``item``
- ``observation``: an observation with its time, source and the step that consumed it
- ``belief``: the belief after a step: ``{"ITEM_ID": probability, ...}``
- ``action``: a decision, ``{"kind": ..., "item": ...}`` with every action's value and the
  decision time; the robot decides whenever it is not busy carrying out a question
- ``error``: a plugin or source that failed, by name; the session goes on
- ``end``: why the session ended
"""

from __future__ import annotations

from typing import Any

FORMAT = "deixis-session"
VERSION = 1


def event(kind: str, **fields: Any) -> dict[str, Any]:
    return {"event": kind, **fields}
