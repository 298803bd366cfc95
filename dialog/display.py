"""Printing what came from a person, a file or a plugin: always as data, never as markup or terminal control.

The rule, for every front end that writes to a terminal (the TUI included): a string we did
not write ourselves (a chat turn, an item id or domain name from a file, a plugin's name,
version, description or error message, a file name or option value from the command line,
a word a recogniser heard) is printed as the literal characters it holds.

- Rich markup is never interpreted. Such strings go into rich ``Text`` objects (``text``,
  ``styled``), never into a markup string: ``[/bold]`` prints as ``[/bold]`` (it used to
  raise rich's MarkupError), ``[link=...]click[/link]`` as itself, ``:smile:`` as itself.
  Where an API insists on a markup string (a progress bar's description, a Textual widget
  with markup on), ``markup`` escapes it.
- Control characters are made visible, spelled as in a Python string literal: every C0
  control (U+0000 to U+001F), DEL (U+007F) and C1 control (U+0080 to U+009F) becomes
  ``\\xNN``, so ESC prints as the four characters ``\\x1b``; newline, return and tab print
  as ``\\n``, ``\\r`` and ``\\t``. No escape sequence reaches the terminal: nothing moves
  the cursor, clears the screen, sets the window title or rings the bell, and one value
  stays on one line. The same goes, as ``\\uNNNN``, for the line and paragraph separators
  (U+2028, U+2029), the bidirectional embedding, override and isolate controls (U+202A to
  U+202E, U+2066 to U+2069: they reorder what is displayed), and lone surrogates (U+D800
  to U+DFFF: undecodable bytes of a command-line argument, which cannot be encoded for
  output and would raise). Backslashes are left alone, so a typed ``\\x1b`` looks like an
  escaped ESC: harmless, since it is four printable characters either way.

JSON output needs nothing more with ``json.dumps``'s default ``ensure_ascii=True``; output
written with ``ensure_ascii=False`` (to keep non-Latin words readable) goes through
``json_text``, which writes the characters above as JSON ``\\uNNNN`` escapes.
"""

from __future__ import annotations

import json
import re
from typing import Any

from rich.markup import escape
from rich.text import Text

_UNSAFE = (
    *range(0x00, 0x20),  # C0, newline and tab included
    0x7F,  # DEL
    *range(0x80, 0xA0),  # C1 (0x9B is a one-byte CSI on some terminals)
    0x2028,  # line separator
    0x2029,  # paragraph separator
    *range(0x202A, 0x202F),  # LRE, RLE, PDF, LRO, RLO
    *range(0x2066, 0x206A),  # LRI, RLI, FSI, PDI
    *range(0xD800, 0xE000),  # lone surrogates (surrogateescape'd bytes)
)
_VISIBLE = {code: f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}" for code in _UNSAFE}
_VISIBLE.update({ord("\n"): "\\n", ord("\r"): "\\r", ord("\t"): "\\t"})
# json.dumps escapes C0 itself, and C0 outside strings is only the whitespace of ``indent``
_EMOJI_CODE = re.compile(r":(?=\S*?:)")  # where rich's emoji pattern ``:(\S*?):`` could start
_JSON_ESCAPES = {code: f"\\u{code:04x}" for code in _UNSAFE if code >= 0x20}


def clipped(text: str, limit: int = 40) -> str:
    """``text``, or its first ``limit - 1`` characters and an ellipsis (a wrong value in a message)."""
    return text if len(text) <= limit else text[: limit - 1] + "…"


def count(n: int, noun: str) -> str:
    """``1 trial``, ``2 trials``, ``1,000 trials``."""
    return f"{n:,} {noun}{'' if n == 1 else 's'}"


def safe(value: object) -> str:
    """``str(value)`` with every control character made visible: safe to print as plain text."""
    return str(value).translate(_VISIBLE)


def text(value: object, style: str = "") -> Text:
    """``value`` as a rich ``Text`` of its literal characters (control characters made visible)."""
    return Text(safe(value), style=style)


def styled(*parts: object) -> Text:
    """One line of parts, each a value or a ``(value, style)`` pair; every value is printed literally.

    ``styled(("> ", "bold"), (turn, "bold"))`` is what ``f"[bold]> {turn}[/bold]"`` meant,
    whatever ``turn`` holds.
    """
    line = Text()
    for part in parts:
        if isinstance(part, tuple):
            value, style = part
            line.append(safe(value), style=style)
        else:
            line.append(safe(part))
    return line


def markup(value: object) -> str:
    """``value`` as a rich markup string that renders to its literal characters (for APIs that take markup).

    Tags are escaped with rich's ``escape``. Rich also replaces emoji codes (``:smile:``) in
    markup, and has no escape for them: a WORD JOINER (U+2060, invisible) after the colon
    that opens a possible code keeps it from matching.
    """
    return _EMOJI_CODE.sub(":\u2060", escape(safe(value)))


def json_text(obj: Any, **options: Any) -> str:
    """``json.dumps(obj, ensure_ascii=False, ...)`` with the characters ``safe`` shows escaped as ``\\uNNNN``.

    Still valid JSON that decodes to the same value: outside strings JSON text is ASCII, so
    every character replaced (all above U+001F) stood inside a string, where ``\\uNNNN`` means
    that character.
    """
    return json.dumps(obj, ensure_ascii=False, **options).translate(_JSON_ESCAPES)
