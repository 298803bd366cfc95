"""Listeners that show a session: JSON lines, or a readable headless transcript with rich."""

from __future__ import annotations

import json
import sys
from typing import Any

from rich.console import Console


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
        if kind == "session":
            self.console.print(
                f"[bold]{record['domain']}[/bold] layout={record['layout']} policy={record['policy']} "
                f"feedback={','.join(record['feedback']) or 'none'} at {record['rate_hz']:g} Hz"
            )
        elif kind == "observation":
            self.console.print(f"[dim]{t:7.2f}s[/dim] {_describe(record['observation'])}")
            self._show_belief = True
        elif kind == "belief" and self._show_belief:
            top = sorted(record["belief"].items(), key=lambda kv: -kv[1])[: self.top]
            self.console.print("         " + "  ".join(f"{item} {p:.0%}" for item, p in top))
            self._show_belief = False
        elif kind == "action" and record["action"]["kind"] != "wait":
            self.console.print(f"[dim]{t:7.2f}s[/dim] [cyan]robot {record['text']}[/cyan]")
        elif kind == "no_evidence":
            self.console.print(
                f"[dim]{t:7.2f}s[/dim] [yellow]moved nothing[/yellow] {_describe(record['observation'])}: {record['reason']}"
            )
        elif kind == "trial" and record["status"] != "started":
            outcome = f"picked {record['item']}" if record["status"] == "picked" else "timed out"
            self.console.print(
                f"[dim]{t:7.2f}s[/dim] [bold]trial {record['trial']} {outcome}[/bold] after {record['duration_s']:.1f} s"
            )
        elif kind == "error":
            self.console.print(f"[red]error[/red] {record['source']}: {record['message']}")
        elif kind == "end":
            self.console.print(
                f"[dim]session ended ({record['reason']}): {record['steps']} steps, {record['idle_fraction']:.0%} idle[/dim]"
            )


def _describe(observation: dict[str, Any]) -> str:
    data = observation["data"]
    if observation["kind"] == "speech":
        return f"[green]heard[/green] {' '.join(data.get('words', []))!r} ({observation['source']})"
    return f"[green]{observation['kind']}[/green] {json.dumps(data)} ({observation['source']})"
