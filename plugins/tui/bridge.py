"""The session listener that turns the loop's events into messages for the screen.

It is called on the loop's thread; ``post_message`` is thread-safe and never waits, so
a busy screen cannot slow the loop down. Beliefs go straight to the belief bars, whose
queue then holds nothing else, so ``BeliefUpdated.can_replace`` drops every stale one;
everything else goes to the app. Once detached (the session is being replaced) it
posts nothing more.
"""

from __future__ import annotations

from typing import Any

from textual.message import Message
from textual.message_pump import MessagePump

from dialog.evidence import said
from dialog.observation import Observation
from plugins.tui.messages import (
    BeliefUpdated,
    Decided,
    NoEvidence,
    Observed,
    Problem,
    SessionEnded,
    TrialChanged,
)


def event_message(record: dict[str, Any]) -> Message | None:
    """The message for one session event, or None for events the screen does not show."""
    kind = record["event"]
    if kind == "belief":
        return BeliefUpdated(record["step"], record["belief"])
    if kind == "action":
        action = record["action"]
        return Decided(
            action["kind"],
            action["item"],
            record["text"],
            record["values"],
            record["decision_ms"],
            record.get("waiting_for"),
        )
    if kind == "trial":
        return TrialChanged(
            record["trial"], record["status"], record.get("item"), record.get("duration_s"), record.get("prior")
        )
    if kind == "observation":
        observation = record["observation"]
        return Observed(observation["kind"], observation["data"], observation["source"])
    if kind == "no_evidence":
        return NoEvidence(record.get("said") or said(Observation.from_json(record["observation"])), record["reason"])
    if kind == "error":
        return Problem(record["source"], record["message"])
    if kind == "end" and record["reason"] != "stopped":  # "stopped" is the screen's own doing
        return SessionEnded(record["reason"], record["steps"])
    return None


class SessionBridge:
    """A session listener posting each event to ``app``, and each belief to ``beliefs``."""

    __name__ = "tui"

    def __init__(self, app: MessagePump, beliefs: MessagePump):
        self.app, self.beliefs = app, beliefs
        self.attached = True

    def __call__(self, record: dict[str, Any]) -> None:
        message = event_message(record)
        if message is not None:
            self.post(message)

    def report(self, text: str) -> None:
        """What a source says about bad input (``SourceContext.report``)."""
        self.post(Problem("text", text))

    def post(self, message: Message) -> None:
        if self.attached:
            (self.beliefs if isinstance(message, BeliefUpdated) else self.app).post_message(message)

    def detach(self) -> None:
        self.attached = False
