"""Input sources: where observations come from in a live session (plugins, kind ``input``).

A source is named on the command line as ``NAME`` or ``NAME:ARGUMENT`` (``text``,
``text:turns.txt``, ``wav:request.wav``, ``mic``, ``sim``). The session opens each one
with ``open(argument, context)`` and runs the result in a thread of its own, so a slow
source never stalls a step: ``run(emit, stop)`` blocks, calls ``emit(observation)``
as observations happen (stamped with ``context.clock()``), and returns at the end of
its input. The session tells running sources what happens through ``trial_started``,
``robot_acted`` (a simulated person answers the robot's questions) and ``person_turn``
(the robot has finished acting: a source that takes turns may give the next one).

A source that can say at once what it has made up to a time (a simulated person) also
implements ``poll(now)`` and sets ``polled``; the session then asks it in every step
instead of running it in a thread, so its observations land in the step they belong to.

Every source declares, per observation kind it makes, how it delivers it
(``delivers``): streamed at a rate (a microphone's incremental words, an eye tracker,
the simulated person) or only as events inside turns (a typed chat line and its
``/point``). The session plans with that (``dialog.sensors``, docs/model.md §5c).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, ClassVar

from dialog.actions import Action
from dialog.errors import UserError
from dialog.observation import Observation

if TYPE_CHECKING:
    from dialog.model import DialogModel

# ``emit(observation, ...)``: what a source hands the session; observations handed over in one call
# (a chat turn's words and gesture) reach the same step
Emit = Callable[..., None]
ANY_KIND = "*"  # a ``delivers`` key: every kind the source makes (a chat line's words and commands)


@dataclass(frozen=True)
class Delivery:
    """How a source delivers observations of one kind: ``streamed`` (at ``rate_hz``, when
    known) while the person acts, or only inside turns the person completes."""

    streamed: bool
    rate_hz: float | None = None

    def __str__(self) -> str:
        if not self.streamed:
            return "in turns"
        return f"streamed at {self.rate_hz:g} Hz" if self.rate_hz else "streamed"


IN_TURNS = Delivery(streamed=False)
STREAMED = Delivery(streamed=True)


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
    # call after changing the opened source's ``delivers`` (a client starts streaming gaze): the
    # session plans with the new sensors from its next step on (thread-safe)
    redeclared: Callable[[], None] = lambda: None


class RunningSource:
    """An opened source. ``delivers`` maps observation kinds (or ``ANY_KIND``) to their
    ``Delivery``; left empty, the session uses its ``InputSource``'s declaration."""

    name: str = ""
    delivers: Mapping[str, Delivery] = MappingProxyType({})
    polled: ClassVar[bool] = False

    def run(self, emit: Emit, stop: threading.Event) -> None:
        raise NotImplementedError

    def poll(self, now: float) -> list[Observation]:
        """A polled source: every observation made up to ``now`` and not returned yet."""
        raise NotImplementedError

    def trial_started(self, trial: int, time: float) -> None:
        """A new trial begins (the simulated person chooses its next item)."""

    def robot_acted(self, action: Action, text: str, time: float) -> None:
        """The robot began ``action`` at ``time`` (``text`` is what every front end shows)."""

    def person_turn(self, time: float) -> None:
        """The robot has finished acting on the person's last turn: the person has the floor."""


class InputSource:
    """The plugin object registered with ``register_inputs``; ``delivers`` is what
    ``deixis plugins`` lists and what an opened source delivers unless it says otherwise."""

    name: ClassVar[str]
    description: ClassVar[str] = ""
    delivers: ClassVar[Mapping[str, Delivery]] = MappingProxyType({})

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
