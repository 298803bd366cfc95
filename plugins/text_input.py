"""The ``text`` input source: chat turns in the text-input language (``dialog.textlang``).

``text`` reads standard input (or, in the TUI, the chat box); ``text:FILE`` reads a
file. A line may start with ``@SECONDS`` to be delivered that many seconds after the
session started (a script of timed turns): ``@1.5 the red one /point marker_2``.
A line that cannot be understood is reported, and the source goes on.
"""

from __future__ import annotations

import re
import sys
import threading
from collections.abc import Iterable

from dialog import hookimpl
from dialog.inputs import Emit, InputError, InputSource, RunningSource, SourceContext
from dialog.textlang import TextInputError, parse_turn

TIMED = re.compile(r"^@(\d+(?:\.\d*)?)\s+(.*)$")


class TextSource(RunningSource):
    def __init__(self, lines: Iterable[str], context: SourceContext, name: str = "text"):
        self.lines, self.context, self.name = lines, context, name

    def run(self, emit: Emit, stop: threading.Event) -> None:
        model = self.context.model
        for raw in self.lines:
            if stop.is_set():
                return
            line = raw.strip()
            if not line or line.startswith("#"):
                continue
            timed = TIMED.match(line)
            if timed:
                due, line = float(timed.group(1)), timed.group(2)
                if stop.wait(max(0.0, due - self.context.clock())):
                    return
            try:
                observations = parse_turn(line, model.commands, model.world, self.context.clock(), self.name)
            except TextInputError as exc:
                self.context.report(f"{line!r}: {exc}")
                continue
            for observation in observations:
                emit(observation)


class Text(InputSource):
    name = "text"
    description = "Typed chat turns (words, /point, /gaze, ...) from stdin, a file (text:FILE) or the TUI."

    def open(self, argument: str | None, context: SourceContext) -> RunningSource:
        if argument:
            try:
                with open(argument, encoding="utf-8") as handle:
                    lines = handle.read().splitlines()
            except OSError as exc:
                raise InputError(f"text:{argument}: cannot read the file ({exc.strerror})") from None
            return TextSource(lines, context, f"text:{argument}")
        return TextSource(context.text_lines if context.text_lines is not None else sys.stdin, context, "text")


@hookimpl
def register_inputs(register):
    register(Text())
