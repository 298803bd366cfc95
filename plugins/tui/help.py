"""The help screen: the keys, the chat language of this domain, and what each panel shows."""

from __future__ import annotations

from rich.table import Table
from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Static

from dialog.display import text
from dialog.model import DialogModel

PANELS = (
    ("transcript", "your turns, what the robot asks and picks, trials and errors"),
    ("belief", "the probability of each item being the one you want, at every step"),
    (
        "map",
        "the table from above: P you, R the robot, items by their marks; your "
        "pointing (green) and gaze (cyan); the robot's point (magenta line), "
        "look (dashed) or highlight (ring), the item asked about reversed",
    ),
    ("decision", "each action's value at the last decision, best first (▶ the chosen one)"),
    (
        "status",
        "domain, layout, policy, the kinds of question the robot may ask, "
        "steps per second, the last decision's time, speech input",
    ),
)


def help_text(keys: list[tuple[str, str]], model: DialogModel | None) -> Table:
    table = Table.grid(padding=(0, 2))
    table.add_column(style="bold cyan", no_wrap=True)
    table.add_column()
    table.add_row(Text("Keys", style="bold underline"), "")
    for key, description in keys:
        table.add_row(text(key), text(description))
    table.add_row("", "")
    table.add_row(Text("Chat", style="bold underline"), "type a turn and press enter")
    table.add_row("words", "speech: “the red marker”, “glass”")
    if model is not None:
        for command in sorted(model.commands.values(), key=lambda c: c.name):
            table.add_row(text(command.usage), text(command.help))  # from plugins: data, not markup
        words = model.domain.response_words
        table.add_row(
            text(f"{words.positive[0]} / {words.negative[0]}"),
            text(f"answer the robot's question ({', '.join(words.positive + words.negative)})"),
        )
        table.add_row("items", text(", ".join(model.item_ids)))
    table.add_row(
        "speech",
        "ctrl+r turns the microphone on and off; or start with --input mic "
        "or --input wav:FILE, and --asr vosk or pocketsphinx",
    )
    table.add_row("", "")
    table.add_row(Text("Panels", style="bold underline"), "")
    for name, description in PANELS:
        table.add_row(name, description)
    return table


class HelpScreen(ModalScreen[None]):
    BINDINGS = [Binding("escape,f1,ctrl+g", "dismiss", "close", show=False)]
    DEFAULT_CSS = """
    HelpScreen { align: center middle; }
    HelpScreen > VerticalScroll {
        width: 90%; max-width: 100; height: 90%;
        border: round $primary; background: $surface; padding: 0 1;
    }
    """

    def __init__(self, keys: list[tuple[str, str]], model: DialogModel | None):
        super().__init__()
        self.keys, self.model = keys, model

    def compose(self) -> ComposeResult:
        with VerticalScroll() as scroll:
            scroll.border_title = "help"
            scroll.border_subtitle = "esc closes"
            yield Static(help_text(self.keys, self.model))
