"""The decision panel: every candidate action's value at the last decision, best first.

So a user sees why the robot waits, asks or picks: the chosen action is marked, and a
bar shows where each value lies between the worst and the best.
"""

from __future__ import annotations

from rich.text import Text
from textual.widget import Widget

from plugins.tui.belief import bar
from plugins.tui.messages import Decided

MAX_ROWS = 12
TITLE = "decision"


class DecisionPanel(Widget):
    DEFAULT_CSS = "DecisionPanel { height: auto; }"

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.decided: Decided | None = None

    def on_mount(self) -> None:
        self.border_title = TITLE

    def show(self, decided: Decided) -> None:
        self.decided = decided
        self.border_title = f"{TITLE}: {decided.label}"
        self.refresh(layout=True)

    def clear(self) -> None:
        self.decided = None
        self.border_title = TITLE
        self.refresh(layout=True)

    def render(self) -> Text:
        decided = self.decided
        if decided is None:
            return Text("no decision yet: the robot decides once it is spoken to", style="dim")
        if not decided.values:
            return Text(f"{decided.label} (this policy gives no action values)")
        ranked = sorted(decided.values.items(), key=lambda kv: -kv[1])[:MAX_ROWS]
        best, worst = ranked[0][1], min(decided.values.values())
        label_width = max(len(label) for label, _ in ranked)
        bar_width = max(1, self.size.width - label_width - 12)
        text = Text(no_wrap=True, overflow="ellipsis")
        for row, (label, value) in enumerate(ranked):
            chosen = label == decided.label
            text.append("▶ " if chosen else "  ", style="bold yellow")
            text.append(f"{label:<{label_width}} {value:8.2f} ", style="bold" if chosen else "")
            text.append(
                bar((value - worst) / (best - worst) if best > worst else 1.0, bar_width),
                style="yellow" if chosen else "dim",
            )
            if row < len(ranked) - 1:
                text.append("\n")
        return text
