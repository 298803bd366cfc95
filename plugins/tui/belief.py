"""The belief bars: one row per item with its mark, its name, a bar and its probability."""

from __future__ import annotations

from collections.abc import Sequence

from rich.cells import cell_len
from rich.text import Text
from textual.widget import Widget

from dialog.display import markup, safe
from dialog.domain.schema import Item
from plugins.tui.marks import item_mark
from plugins.tui.messages import BeliefUpdated

EIGHTHS = " ▏▎▍▌▋▊▉"
PERCENT = 6  # " 49.5%", "100.0%"


def bar(fraction: float, width: int) -> str:
    """``fraction`` of ``width`` cells in block characters, to an eighth of a cell."""
    eighths = round(max(0.0, min(1.0, fraction)) * width * 8)
    full, part = divmod(eighths, 8)
    return ("█" * full + (EIGHTHS[part] if part else "")).ljust(width)


class BeliefBars(Widget):
    DEFAULT_CSS = "BeliefBars { height: auto; }"

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.items: list[tuple[str, str]] = []  # (id, display name)
        self.belief: dict[str, float] = {}

    def on_mount(self) -> None:
        self.border_title = "belief"

    def show_prior(self, prior: str) -> None:
        """The trial started from ``prior`` (a context model's prediction, or uniform)."""
        self.border_title = "belief" if prior == "uniform" else f"belief · from {markup(prior)}"

    def show_items(self, items: Sequence[Item]) -> None:
        self.items = [(item.id, safe(item.display_name)) for item in items]
        self.belief = {}
        self.refresh(layout=True)

    def on_belief_updated(self, message: BeliefUpdated) -> None:
        self.belief = message.belief
        self.refresh()

    def render(self) -> Text:
        width = self.size.width
        name_width = min(max((cell_len(name) for _, name in self.items), default=0), max(8, width // 3))
        bar_width = max(1, width - name_width - PERCENT - 4)
        top = max(self.belief, key=self.belief.__getitem__) if self.belief else None
        text = Text(no_wrap=True, overflow="ellipsis")
        for index, (item_id, name) in enumerate(self.items):
            style = "bold" if item_id == top else ""
            text.append(f"{item_mark(index)} ", style="bold cyan")
            label = Text(name, style=style)
            label.truncate(name_width, overflow="ellipsis", pad=True)  # by cells: wide characters too
            text.append_text(label)
            if item_id in self.belief:
                p = self.belief[item_id]
                text.append(f" {bar(p, bar_width)} ", style="green")
                text.append(f"{p:{PERCENT}.1%}", style=style)
            else:
                text.append(" " * (bar_width + 2) + "–".rjust(PERCENT), style="dim")
            if index < len(self.items) - 1:
                text.append("\n")
        return text
