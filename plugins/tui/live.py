"""One live session for the TUI, assembled from the framework's pieces as ``deixis run`` does.

The chat box is the ``text`` source (a ``TextChannel``), so ``text`` is always among the
inputs. Each other input is opened on its own: one that cannot start (no speech
engine, no microphone, a missing WAV file) is left out with the reason, and the
session runs without it. Nothing here imports Textual.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from dialog.inputs import TextChannel, split_spec
from dialog.model import DialogModel
from dialog.session.log import LogWriter
from dialog.session.loop import Listener, Session
from dialog.session.setup import SessionSettings, assemble_session

CHAT = "text"
SPEECH = ("wav", "mic")


def with_chat(inputs: list[str]) -> list[str]:
    return inputs if CHAT in inputs else [CHAT, *inputs]


def numbered_log(path: str, number: int) -> str:
    """The log of the TUI's ``number``-th session: ``run.jsonl``, then ``run-2.jsonl``, ..."""
    if number == 1:
        return path
    log = Path(path)
    return str(log.with_name(f"{log.stem}-{number}{log.suffix}"))


@dataclass
class LiveSession:
    settings: SessionSettings
    session: Session
    channel: TextChannel
    opened: tuple[str, ...]  # the input specs that started
    failed: dict[str, str]  # the input specs that could not start, and why
    writer: LogWriter | None = None

    @property
    def model(self) -> DialogModel:
        return self.session.model

    @property
    def speech(self) -> tuple[str, ...]:
        """The speech inputs that started."""
        return tuple(spec for spec in self.opened if split_spec(spec)[0] in SPEECH)

    @property
    def speech_unavailable(self) -> tuple[str, ...]:
        return tuple(spec for spec in self.failed if split_spec(spec)[0] in SPEECH)

    def say(self, line: str) -> None:
        """Hand a typed turn to the ``text`` source."""
        self.channel.put(line)

    def stop(self) -> None:
        """End the loop at its next step and let the ``text`` source return (thread-safe)."""
        self.session.stop()
        self.channel.close()

    def close(self) -> None:
        if self.writer:
            self.writer.close()


def open_live(
    settings: SessionSettings,
    listener: Listener,
    report: Callable[[str], None],
    log: str | None = None,
) -> LiveSession:
    """Build the model, the policy and the session, and open its inputs (not started yet).

    ``report`` is told about bad input a source meets while it runs.
    """
    settings = replace(settings, inputs=with_chat(list(settings.inputs)))
    channel = TextChannel()
    assembled = assemble_session(settings, [listener], log, text_lines=channel, report=report, keep_going=True)
    session = assembled.session
    opened = tuple(spec for spec in settings.inputs if spec not in assembled.failed)
    return LiveSession(settings, session, channel, opened, assembled.failed, assembled.writer)
