"""The decision panel: every candidate action's value at the last decision, best first.

So a user sees why the robot waits, asks or picks: the chosen action is marked, a bar
shows where each value lies between the worst and the best, and a first line says what
the robot waits for now (your answer, your next turn, more evidence). A new trial clears
it: the values shown are always the trial's own.
"""

from __future__ import annotations

from rich.text import Text
from textual.widget import Widget

from dialog.display import markup, safe
from plugins.tui.belief import bar
from plugins.tui.messages import Decided

MAX_ROWS = 12
TITLE = "decision"
IDLE = "no decision yet: the robot decides once you say or show something it understands"


class DecisionPanel(Widget):
    DEFAULT_CSS = "DecisionPanel { height: auto; }"

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.decided: Decided | None = None
        self.note = IDLE

    def on_mount(self) -> None:
        self.border_title = TITLE

    def show(self, decided: Decided) -> None:
        self.decided = decided
        self.border_title = f"{TITLE}: {markup(decided.label)}"  # a border title is markup
        self.refresh(layout=True)

    def clear(self, note: str = IDLE) -> None:
        self.decided, self.note = None, note
        self.border_title = TITLE
        self.refresh(layout=True)

    def new_trial(self, trial: int) -> None:
        """A trial began: the last trial's values no longer apply."""
        last = "" if self.decided is None else f" (trial {trial - 1} ended with {self.decided.label})"
        self.clear(f"trial {trial}: {IDLE}{last}")

    def render(self) -> Text:
        decided = self.decided
        if decided is None:
            return Text(safe(self.note), style="dim")
        text = Text(no_wrap=True, overflow="ellipsis")
        if decided.waiting_for:
            text.append("waiting for ", style="dim")
            text.append(safe(decided.waiting_for), style="bold")
            text.append("\n")
        if not decided.values:
            text.append(f"{safe(decided.label)} (this policy gives no action values)")
            return text
        ranked = [(safe(label), value) for label, value in sorted(decided.values.items(), key=lambda kv: -kv[1])]
        ranked = ranked[:MAX_ROWS]
        best, worst = ranked[0][1], min(decided.values.values())
        label_width = max(len(label) for label, _ in ranked)
        bar_width = max(1, self.size.width - label_width - 12)
        for row, (label, value) in enumerate(ranked):
            chosen = label == safe(decided.label)
            text.append("▶ " if chosen else "  ", style="bold yellow")
            text.append(f"{label:<{label_width}} {value:8.2f} ", style="bold" if chosen else "")
            text.append(
                bar((value - worst) / (best - worst) if best > worst else 1.0, bar_width),
                style="yellow" if chosen else "dim",
            )
            if row < len(ranked) - 1:
                text.append("\n")
        return text
