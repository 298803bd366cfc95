"""Recognition grammars built from a domain's words.

- vosk: a word list, the domain's vocabulary, the response words and ``[unk]``
  (vosk's word for anything else), so every word heard is one of them.
- pocketsphinx: a JSGF grammar in which the vocabulary and the response words sit
  inside the carrier phrases people say around them ("could you hand me the red
  marker please", "no, the other one"), so that a natural request is recognised
  as what it is instead of being forced into item words.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence

from dialog.domain.schema import Domain
from dialog.world import World

UNKNOWN = "[unk]"

#: what people say before naming the item
CARRIERS: tuple[str, ...] = (
    "could you hand me",
    "could you give me",
    "could you pass me",
    "could you get me",
    "could you bring me",
    "can you hand me",
    "can you give me",
    "can you pass me",
    "can you get me",
    "can i have",
    "could i have",
    "can i get",
    "may i have",
    "i want",
    "i would like",
    "i need",
    "give me",
    "hand me",
    "pass me",
    "get me",
    "bring me",
)
DETERMINERS: tuple[str, ...] = ("the", "that", "this")
POLITE = "please"
ONE = "one"

_PLAIN_TOKEN = re.compile(r"^[\w'\-.]+$")


def domain_words(domain: Domain) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The domain's vocabulary (every item word) and its response words, positive then negative."""
    responses = _unique([*domain.response_words.positive, *domain.response_words.negative])
    return World(domain, None).vocabulary, tuple(responses)


def carrier_words() -> frozenset[str]:
    """Every word the JSGF grammar adds around the domain's words."""
    return frozenset(w for phrase in CARRIERS for w in phrase.split()) | {*DETERMINERS, POLITE, ONE}


def vosk_grammar(vocabulary: Sequence[str], response_words: Sequence[str]) -> list[str]:
    """vosk's grammar: the domain's words and ``[unk]``."""
    return _unique([*vocabulary, *response_words, UNKNOWN])


def jsgf_grammar(vocabulary: Sequence[str], response_words: Sequence[str]) -> str:
    """A JSGF grammar: answers, requests in carrier phrases, or both ("no, I want the blue one").

    Response words answer at the start of an utterance ("yes", "no please") or
    stand for the item in "the other one"; item words follow a carrier phrase and
    a determiner ("can I have the red marker please", "that one").
    """
    responses = _unique(response_words)
    words = [w for w in _unique(vocabulary) if w not in responses]
    if not words:
        raise ValueError("a grammar needs at least one item word")
    top = "<answer> [<request>] | <request>" if responses else "<request>"
    lines = [
        "#JSGF V1.0;",
        "grammar deixis;",
        f"public <utterance> = {top};",
        f"<request> = [{POLITE}] [<carrier>] <reference> [{POLITE}];",
        f"<reference> = [<determiner>] <word>+ [{ONE}] | <determiner> {'[<response>] ' if responses else ''}{ONE};",
        f"<determiner> = {_alternatives(DETERMINERS)};",
        f"<carrier> = {_alternatives(CARRIERS)};",
        f"<word> = {_alternatives(words)};",
    ]
    if responses:
        lines += [
            f"<answer> = <response>+ [{POLITE}];",
            f"<response> = {_alternatives(responses)};",
        ]
    return "\n".join(lines) + "\n"


def _alternatives(phrases: Iterable[str]) -> str:
    return " | ".join(" ".join(_token(w) for w in phrase.split()) for phrase in phrases)


def _token(word: str) -> str:
    """A JSGF token; words with characters JSGF reserves are quoted."""
    if _PLAIN_TOKEN.match(word):
        return word
    return '"' + word.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _unique(words: Iterable[str]) -> list[str]:
    return list(dict.fromkeys(words))
