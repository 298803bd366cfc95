"""Listeners that show a session: JSON lines, or a readable headless transcript with rich.

Both print every value as data (``dialog.display``): JSON escapes what it holds, and the
transcript is built of rich ``Text``, never markup, so no chat turn, item id or plugin
message can raise in a printer (the loop drops a listener that raises) or reach the
terminal as markup or an escape sequence.
"""

from __future__ import annotations

import json
import sys
from typing import Any

from rich.console import Console

from dialog.display import styled
from dialog.session.events import TRIAL_ENDINGS


class JsonPrinter:
    """``--json``: every event on its own line, as the log has it."""

    __name__ = "json"

    def __call__(self, record: dict[str, Any]) -> None:
        sys.stdout.write(json.dumps(record) + "\n")
        sys.stdout.flush()


class HeadlessPrinter:
    """What a person watching needs: what was heard and seen, what the robot did, the top beliefs."""

    __name__ = "console"

    def __init__(self, console: Console | None = None, top: int = 3):
        self.console = console or Console(highlight=False)
        self.top = top
        self._show_belief = False
        self._waiting_for: str | None = None  # what the robot's last wait shown waits for

    def __call__(self, record: dict[str, Any]) -> None:
        kind, t = record["event"], record.get("t", 0.0)
        at = (f"{t:7.2f}s ", "dim")
        if kind == "session":
            feedback = ",".join(record["feedback"]) or "none"
            self.console.print(
                styled(
                    (record["domain"], "bold"),
                    f" layout={record['layout'] or 'none (no positions)'} policy={record['policy']} feedback={feedback}",
                    f" at {record['rate_hz']:g} Hz",
                )
            )
        elif kind == "observation":
            self.console.print(styled(at, *_describe(record["observation"])))
            self._show_belief = True
        elif kind == "belief" and self._show_belief:
            top = sorted(record["belief"].items(), key=lambda kv: -kv[1])[: self.top]
            self.console.print(styled("         " + "  ".join(f"{item} {p:.0%}" for item, p in top)))
            self._show_belief = False
        elif kind == "action":
            self._acted(at, record)
        elif kind == "no_evidence":
            observation = record["observation"]
            said = record.get("said")  # older logs: the observation, described
            what = (f"{_shortened(repr(said))} ({observation['source']})",) if said else _describe(observation)
            self.console.print(styled(at, ("moved nothing ", "yellow"), *what, f": {record['reason']}"))
        elif kind == "trial" and record["status"] == "started":
            self._waiting_for = None
        elif kind == "trial":
            status = record["status"]
            outcome = TRIAL_ENDINGS.get(status, status) + (f" {record['item']}" if status == "picked" else "")
            self.console.print(
                styled(at, (f"trial {record['trial']} {outcome}", "bold"), f" after {record['duration_s']:.1f} s")
            )
        elif kind == "error":
            self.console.print(styled(("error", "red"), f" {record['source']}: {_shortened(record['message'])}"))
        elif kind == "end":
            self.console.print(
                styled(
                    (
                        f"session ended ({record['reason']}): {record['steps']} steps, {record['idle_fraction']:.0%} idle",
                        "dim",
                    )
                )
            )

    def _acted(self, at: tuple[str, str], record: dict[str, Any]) -> None:
        """The robot's action; a wait only when what it waits for changes (not a line per step)."""
        if record["action"]["kind"] != "wait":
            self._waiting_for = None
            self.console.print(styled(at, (f"robot {record['text']}", "cyan")))
            return
        waiting_for = record.get("waiting_for")
        if waiting_for and waiting_for != self._waiting_for:
            self.console.print(styled(at, (f"robot waits for {waiting_for}", "dim cyan")))
        self._waiting_for = waiting_for


SHOWN_CHARACTERS = 240  # of one observation's data or one error on the terminal; the log keeps all of it


def _describe(observation: dict[str, Any]) -> tuple[tuple[str, str], str]:
    """What was heard or seen, as parts for ``styled``: the kind in green, then the data and its source."""
    data = observation["data"]
    if observation["kind"] == "speech":
        return ("heard", "green"), f" {_shortened(repr(' '.join(data.get('words', []))))} ({observation['source']})"
    return (observation["kind"], "green"), f" {_shortened(json.dumps(data))} ({observation['source']})"


def _shortened(text: str) -> str:
    """``text``, or its start and how long it is: a pasted page is one line here, not a screenful."""
    if len(text) <= SHOWN_CHARACTERS:
        return text
    return f"{text[:SHOWN_CHARACTERS]}… ({len(text):,} characters)"
