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

    def __call__(self, record: dict[str, Any]) -> None:
        kind, t = record["event"], record.get("t", 0.0)
        at = (f"{t:7.2f}s ", "dim")
        if kind == "session":
            feedback = ",".join(record["feedback"]) or "none"
            self.console.print(
                styled(
                    (record["domain"], "bold"),
                    f" layout={record['layout']} policy={record['policy']} feedback={feedback}",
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
        elif kind == "action" and record["action"]["kind"] != "wait":
            self.console.print(styled(at, (f"robot {record['text']}", "cyan")))
        elif kind == "no_evidence":
            said, rest = _describe(record["observation"])
            self.console.print(styled(at, ("moved nothing ", "yellow"), said, rest, f": {record['reason']}"))
        elif kind == "trial" and record["status"] != "started":
            outcome = f"picked {record['item']}" if record["status"] == "picked" else "timed out"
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
