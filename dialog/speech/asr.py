"""Speech recognition engines: the interface the ``wav`` and ``mic`` inputs stream audio through.

An ``AsrEngine`` (a plugin of kind ``asr``) opens a ``Recognizer`` for one audio
stream, restricted to a domain's words. The input source feeds raw PCM chunks
(mono, 16-bit signed little-endian) to ``accept`` as they arrive and gets back the
words recognised so far, each given once: with ``partials`` on, a word is given as
soon as the engine's partial hypotheses have held it steadily (the thesis updated
the belief on every new word; see ``UtteranceWords``), and the utterance's final
result adds only the words after those already given. ``finish`` ends the stream
and gives the rest. Times are seconds from the start of the stream.

Engines import their library lazily, inside ``open``: a missing library, model or
option is a ``UserError`` with one sentence that says what to install or pass.
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import Any

from dialog.errors import UserError

SAMPLE_RATE = 16000
DEFAULT_ENGINE = "pocketsphinx"  # what ``--asr`` falls back to (the FETCH study's recogniser)
SAMPLE_WIDTH = 2  # bytes per sample: 16-bit signed little-endian PCM, mono
INSTALL_HINT = "pip install 'deixis[speech]'"


class EngineUnavailable(UserError):
    """An engine's library, model or device is missing; the message says what to install or pass."""


@dataclass(frozen=True)
class RecognizedWord:
    """One recognised word; times and confidence are None when the engine does not give them."""

    word: str
    start_s: float | None = None
    end_s: float | None = None
    confidence: float | None = None
    final: bool = True

    def to_json(self) -> dict[str, Any]:
        return {
            "word": self.word,
            "start_s": self.start_s,
            "end_s": self.end_s,
            "confidence": self.confidence,
            "final": self.final,
        }


class Recognizer(ABC):
    """One audio stream being recognised."""

    #: words asked for that the engine's model cannot recognise (no pronunciation, not in its vocabulary)
    missing: tuple[str, ...] = ()

    @abstractmethod
    def accept(self, pcm: bytes) -> list[RecognizedWord]:
        """Feed a chunk of PCM audio; return the words recognised since the last call."""

    @abstractmethod
    def finish(self) -> list[RecognizedWord]:
        """End the stream; return the words not given yet. The recognizer is done afterwards."""


class AsrEngine(ABC):
    """A speech recogniser plugin, registered with ``register_asr_engines``."""

    name: str
    description: str = ""

    @abstractmethod
    def open(
        self,
        vocabulary: Sequence[str] | None,
        response_words: Sequence[str] = (),
        sample_rate: int = SAMPLE_RATE,
        options: Mapping[str, str] | None = None,
        *,
        partials: bool = True,
    ) -> Recognizer:
        """Start recognising a stream, restricted to ``vocabulary`` and ``response_words``.

        ``vocabulary=None`` recognises with the model's whole vocabulary (no grammar).
        ``options`` are the engine's own settings (vosk: ``model``, a directory).
        With ``partials`` off, words come only from final results.
        """


class UtteranceWords:
    """Gives each word of an utterance once, from the engine's successive hypotheses of it.

    Partial hypotheses flicker: the word being spoken changes from one to the next,
    and earlier words sometimes with it. A partial word is given once it, and every
    word before it, has stayed the same for ``stable_s`` seconds of audio and the
    engine has moved on to a word after it; the final hypothesis gives the words past
    those already given. A given word is not taken back if a later hypothesis
    changes it; ``RecognizedWord.final`` tells which words came from final results.
    """

    def __init__(self, stable_s: float = 0.3):
        self.stable_s = stable_s
        self._reset()

    def _reset(self) -> None:
        self.given = 0
        self.previous: list[str] = []
        self.since: list[float] = []  # when each position's word (and its prefix) last changed

    def partial(self, words: Sequence[RecognizedWord], now_s: float) -> list[RecognizedWord]:
        current = [w.word for w in words]
        same = 0
        while same < min(len(current), len(self.previous)) and current[same] == self.previous[same]:
            same += 1
        self.since = self.since[:same] + [now_s] * (len(current) - same)
        self.previous = current
        ready = 0
        while ready < len(current) - 1 and now_s - self.since[ready] >= self.stable_s:
            ready += 1
        new = list(words[self.given : ready])
        self.given = max(self.given, ready)
        return new

    def final(self, words: Sequence[RecognizedWord]) -> list[RecognizedWord]:
        new = list(words[self.given :])
        self._reset()
        return new


def recognize(recognizer: Recognizer, chunks: Iterable[bytes]) -> list[RecognizedWord]:
    """Feed every chunk, then finish: all the words of the stream, in order."""
    words: list[RecognizedWord] = []
    for chunk in chunks:
        words.extend(recognizer.accept(chunk))
    words.extend(recognizer.finish())
    return words


def import_engine_library(module: str, engine: str) -> ModuleType:
    """Import an engine's library, or say in one sentence how to install it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise EngineUnavailable(f"{engine} is not installed: {INSTALL_HINT}") from None
    except OSError as exc:  # the library's native part failed to load
        raise EngineUnavailable(
            f"{engine} is installed but cannot load its native library ({exc}); reinstall it: {INSTALL_HINT}"
        ) from None


def get_engine(name: str, registry: Any = None) -> AsrEngine:
    """The registered ASR engine called ``name`` (an unknown name lists the known ones)."""
    from dialog.registry import default_registry

    return (registry or default_registry()).get("asr", name)
