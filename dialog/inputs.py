"""Input sources: where observations come from in a live session (plugins, kind ``input``).

A source is named on the command line as ``NAME`` or ``NAME:ARGUMENT`` (``text``,
``text:turns.txt``, ``wav:request.wav``, ``mic``, ``sim``). The session opens each one
with ``open(argument, context)`` and runs the result in a thread of its own, so a slow
source never stalls a step: ``run(emit, stop)`` blocks, calls ``emit(observation)``
as observations happen (stamped with ``context.clock()``), and returns at the end of
its input. The session tells running sources what happens through ``trial_started``
and ``robot_acted`` (a simulated person answers the robot's questions).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

from dialog.actions import Action
from dialog.errors import UserError
from dialog.observation import Observation

if TYPE_CHECKING:
    from dialog.model import DialogModel

Emit = Callable[[Observation], None]


class InputError(UserError):
    """A source that cannot start (a missing engine, file or device); the message says what to do."""


@dataclass
class SourceContext:
    """What a source may use: the model, the session clock (seconds) and the options."""

    model: DialogModel
    clock: Callable[[], float]
    options: Mapping[str, Any] = field(default_factory=dict)
    text_lines: Any = None  # an iterable of text turns the front end supplies (the TUI's chat box)
    report: Callable[[str], None] = print  # tell the person about bad input; the source goes on


class RunningSource:
    name: str = ""

    def run(self, emit: Emit, stop: threading.Event) -> None:
        raise NotImplementedError

    def trial_started(self, trial: int, time: float) -> None:
        """A new trial begins (the simulated person chooses its next item)."""

    def robot_acted(self, action: Action, text: str, time: float) -> None:
        """The robot carried out ``action`` at ``time`` (``text`` is what every front end shows)."""


class InputSource:
    name: ClassVar[str]
    description: ClassVar[str] = ""

    def open(self, argument: str | None, context: SourceContext) -> RunningSource:
        raise NotImplementedError


class TextChannel:
    """Text turns handed over by a front end (the TUI's chat box), read by the ``text`` source.

    Iterating blocks until a turn is put or the channel is closed.
    """

    _CLOSED = object()

    def __init__(self) -> None:
        import queue

        self._queue: queue.SimpleQueue = queue.SimpleQueue()

    def put(self, text: str) -> None:
        self._queue.put(text)

    def close(self) -> None:
        self._queue.put(self._CLOSED)

    def __iter__(self):
        while (item := self._queue.get()) is not self._CLOSED:
            yield item


def split_spec(spec: str) -> tuple[str, str | None]:
    """``wav:file.wav`` -> ('wav', 'file.wav'); ``mic`` -> ('mic', None)."""
    name, sep, argument = spec.partition(":")
    return name, (argument if sep else None)
