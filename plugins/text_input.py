"""The ``text`` input source: chat turns in the text-input language (``dialog.textlang``).

``text`` reads standard input (or, in the TUI, the chat box); ``text:FILE`` reads a
file. A line may start with ``@SECONDS`` to be delivered that many seconds after the
session started (a script of timed turns): ``@1.5 the red one /point marker_2``; any other line
that starts with ``@`` is reported and skipped, and a time earlier than a line above's is
delivered at once, with a note.
Lines that are not typed live (a pipe, a file) and carry no time take turns with the
robot, as a script does: each waits until the robot has acted on the previous one and
its action is over (``person_turn``), or ``PACE_S`` seconds at most. A line that cannot
be understood is reported, and the source goes on (and takes no turn).

Every line is a turn the person completes: the source delivers everything in turns
(``IN_TURNS``), and the robot, with nothing streaming, waits for the next one.
"""

from __future__ import annotations

import re
import sys
import threading
from collections.abc import Iterable
from types import MappingProxyType

from dialog import hookimpl
from dialog.inputs import ANY_KIND, IN_TURNS, Emit, InputError, InputSource, RunningSource, SourceContext
from dialog.textlang import TextInputError, parse_turn

TIMED = re.compile(r"^@(\d+(?:\.\d*)?)\s+(\S.*)$")
TIMED_FORM = "a line that starts with @ is a timed turn: @SECONDS, a space and the turn (@1.5 the red one)"
PACE_S = 30.0  # a paced line waits this long at most for the robot to give the turn back


class TextSource(RunningSource):
    def __init__(self, lines: Iterable[str], context: SourceContext, name: str = "text", paced: bool = False):
        self.lines, self.context, self.name, self.paced = lines, context, name, paced
        self._your_turn = threading.Event()

    def person_turn(self, time: float) -> None:
        self._your_turn.set()

    def run(self, emit: Emit, stop: threading.Event) -> None:
        model = self.context.model
        # a paced line waits for the robot to give the turn: the first for the one it gives as the
        # trial starts (taken before it, the first line would find that turn waiting when the second came)
        waiting = self.paced
        latest = 0.0  # the latest time a line asked for
        for number, raw in enumerate(self.lines, 1):
            if stop.is_set():
                return
            line = raw.strip()
            if not line or line.startswith("#"):
                continue
            timed = TIMED.match(line)
            if line.startswith("@") and not timed:
                self.context.report(f"line {number}: {line!r}: {TIMED_FORM}; it was skipped")
                continue
            if timed:
                due, line = float(timed.group(1)), timed.group(2)
                if due < latest:
                    self.context.report(
                        f"line {number}: @{timed.group(1)} is before the @{latest:g} of a line above: it is delivered now"
                    )
                latest = max(latest, due)
                if stop.wait(max(0.0, due - self.context.clock())):
                    return
            elif self.paced and waiting:
                self._your_turn.wait(PACE_S)
                if stop.is_set():
                    return
            try:
                observations = parse_turn(line, model.commands, model.world, self.context.clock(), self.name)
            except TextInputError as exc:
                self.context.report(f"{line!r}: {exc}")
                continue
            self._your_turn.clear()
            waiting = bool(observations)
            if observations:
                emit(*observations)  # one turn, one step


class Text(InputSource):
    name = "text"
    description = "Typed chat turns (words, /point, /gaze, ...) from stdin, a file (text:FILE) or the TUI."
    delivers = MappingProxyType({ANY_KIND: IN_TURNS})

    def open(self, argument: str | None, context: SourceContext) -> RunningSource:
        if argument:
            try:
                with open(argument, encoding="utf-8") as handle:
                    lines = handle.read().splitlines()
            except OSError as exc:
                raise InputError(f"text:{argument}: cannot read the file ({exc.strerror})") from None
            return TextSource(lines, context, f"text:{argument}", paced=True)
        if context.text_lines is not None:
            return TextSource(context.text_lines, context, "text")
        return TextSource(sys.stdin, context, "text", paced=not sys.stdin.isatty())


@hookimpl
def register_inputs(register):
    register(Text())
