"""The status line: domain, layout, policy, feedback kinds, step rate, decision time, speech."""

from __future__ import annotations

from dataclasses import dataclass, replace

from rich.text import Text
from textual.widget import Widget

from dialog.display import safe


@dataclass(frozen=True)
class Status:
    domain: str = "…"
    layout: str | None = None
    policy: str = "…"
    feedback: tuple[str, ...] = ()
    # the loop's periods (time updates) a second; None: not measured (or hidden, for steady screenshots)
    periods_per_s: float | None = None
    decision_ms: float | None = None
    speech: tuple[str, ...] = ()  # the speech inputs running (wav:FILE, mic)
    unavailable: tuple[str, ...] = ()  # those asked for that could not start
    asr: str | None = None
    state: str = "starting"

    def speech_field(self) -> tuple[str, str]:
        if self.speech:
            engine = f" ({self.asr})" if self.asr else ""
            return f"speech: {', '.join(self.speech)}{engine}", "bold green"
        if self.unavailable:
            return f"speech: {', '.join(self.unavailable)} unavailable", "yellow"
        return "speech off", "dim"

    def fields(self) -> list[tuple[str, str]]:
        rate = "–" if self.periods_per_s is None else f"{self.periods_per_s:.1f}"
        ms = "–" if self.decision_ms is None else f"{self.decision_ms:.1f}"
        fields = [
            (self.domain, "bold"),
            (self.layout or "no layout", ""),
            (self.policy, "bold"),
            (f"ask: {','.join(self.feedback) or 'none'}", ""),
            self.speech_field(),
            (f"{rate} Hz", ""),
            (f"{ms} ms", ""),
        ]
        if self.state != "running":
            fields.append((self.state, "bold yellow"))
        return fields


class StatusLine(Widget):
    DEFAULT_CSS = "StatusLine { height: 1; }"

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.status = Status()

    def set(self, **changes) -> None:
        self.status = replace(self.status, **changes)
        self.refresh()

    def render(self) -> Text:
        text = Text(no_wrap=True, overflow="ellipsis")
        for index, (value, style) in enumerate(self.status.fields()):
            if index:
                text.append(" │ ", style="dim")
            text.append(safe(value), style=style)  # names from files and plugins: data
        return text
