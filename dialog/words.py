"""Words as the robot hears them: lower-cased runs of letters and digits, with ' or - inside.

Every text source splits a turn into speech words with ``speech_words``, and a domain's
vocabulary is checked against the same rule, so that a word the file lists is one the robot
can hear.
"""

from __future__ import annotations

import re

WORD = re.compile(r"[^\W_]+(?:['-][^\W_]+)*", re.UNICODE)


def speech_words(text: str) -> list[str]:
    """Lower-cased words without punctuation: "The RED one!" -> ['the', 'red', 'one']."""
    return [w.lower() for w in WORD.findall(text)]


def heard_word(entry: str) -> str:
    """A vocabulary entry as the robot hears it; a ``ValueError`` saying why when no turn can give it."""
    heard = speech_words(entry)
    if len(heard) == 1 and heard[0] == entry.strip().lower():
        return heard[0]
    if len(heard) > 1 or " " in entry.strip():
        raise ValueError(f"vocabulary entries are single words, not {entry!r} (the robot would hear {heard})")
    raise ValueError(
        f"{entry!r} is not a word the robot can hear (it would hear {heard or 'nothing'}): "
        "vocabulary entries are letters and digits, with ' or - inside"
    )
