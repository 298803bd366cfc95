"""The feedback picker: which kinds of question (point, look, highlight, speak) the robot may use."""

from __future__ import annotations

from collections.abc import Iterable

from rich.table import Table
from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.screen import ModalScreen
from textual.widgets import Static

from dialog.display import text
from dialog.model import DialogModel


class FeedbackScreen(ModalScreen[list[str] | None]):
    """Digits toggle the kinds, enter applies (the session is rebuilt), escape keeps them."""

    BINDINGS = [
        *(Binding(str(n), f"toggle({n - 1})", show=False) for n in range(1, 10)),
        Binding("enter", "apply", "apply"),
        Binding("escape", "dismiss", "cancel"),
    ]
    DEFAULT_CSS = """
    FeedbackScreen { align: center middle; }
    FeedbackScreen > Static {
        width: auto; max-width: 90%; height: auto;
        border: round $primary; background: $surface; padding: 0 1;
    }
    """

    def __init__(self, model: DialogModel, enabled: Iterable[str]):
        super().__init__()
        self.kinds = list(model.domain.feedback)
        self.descriptions = {k: model.registry.get("feedback", k).description for k in self.kinds}
        self.enabled = set(enabled)

    def compose(self) -> ComposeResult:
        panel = Static(self.listing())
        panel.border_title = "the robot may ask by"
        panel.border_subtitle = "1-9 toggle · enter apply · esc cancel"
        yield panel

    def listing(self) -> Table:
        table = Table.grid(padding=(0, 1))
        table.add_column(style="bold cyan")
        table.add_column()
        table.add_column(no_wrap=True)
        table.add_column(max_width=48)
        for n, kind in enumerate(self.kinds, 1):
            on = kind in self.enabled
            table.add_row(
                str(n),
                Text("[x]" if on else "[ ]", style="bold green" if on else "dim"),
                text(kind, "bold" if on else ""),
                text(self.descriptions[kind], "" if on else "dim"),
            )
        return table

    # Textual's DOMNode has an async action_toggle(attribute_name: str); this screen's own toggle
    # (bound to the digits) takes a kind's index, so the override differs from Textual's signature
    def action_toggle(self, index: int) -> None:  # type: ignore[override]
        if index < len(self.kinds):
            self.enabled ^= {self.kinds[index]}
            self.query_one(Static).update(self.listing())

    def action_apply(self) -> None:
        self.dismiss([kind for kind in self.kinds if kind in self.enabled])
