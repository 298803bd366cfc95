"""The transcript: the person's turns, the robot's questions and picks, trials, errors.

Speech inputs give a word at a time; the words a source gives without a pause longer
than ``PAUSE_S`` (or anything else happening) are one ``heard`` line.
"""

from __future__ import annotations

from rich.text import Text
from textual.timer import Timer
from textual.widgets import RichLog

from dialog.display import safe

PAUSE_S = 0.6
SPEAKERS = {
    "you": "bold green",
    "heard": "green",
    "robot": "bold cyan",
    "trial": "bold",
    "error": "bold red",
    "note": "bold yellow",
    "·": "dim",
}


class Transcript(RichLog):
    def __init__(self, **kwargs) -> None:
        super().__init__(wrap=True, markup=False, highlight=False, min_width=20, **kwargs)
        self.heard: tuple[str, list[str]] | None = None  # (source, words) not written yet
        self.heard_timer: Timer | None = None

    def on_mount(self) -> None:
        self.border_title = "transcript"

    def say(self, speaker: str, text: str) -> None:
        """One line: ``speaker`` (a key of SPEAKERS) and what was said or happened."""
        self.flush_heard()
        style = SPEAKERS[speaker]
        body = "red" if speaker == "error" else ("dim" if speaker == "·" else "")
        self.write(Text.assemble((f"{speaker:>5} ", style), (safe(text), body)))  # data, never markup

    def hear(self, words: str, source: str) -> None:
        """Words a speech input heard, gathered into one line until a pause."""
        if self.heard is not None and self.heard[0] != source:
            self.flush_heard()
        self.heard = (source, [*(self.heard[1] if self.heard else []), words])
        if self.heard_timer is not None:
            self.heard_timer.stop()
        self.heard_timer = self.set_timer(PAUSE_S, self.flush_heard)

    def flush_heard(self) -> None:
        if self.heard is not None:
            (source, words), self.heard = self.heard, None
            self.say("heard", f"“{' '.join(words)}” ({source})")
