"""The ``pocketsphinx`` ASR engine: CMU PocketSphinx 5 with its bundled US English model.

What the FETCH study used. With a domain, recognition follows the JSGF grammar of
``dialog.speech.grammar`` (the domain's words inside carrier phrases); without one, the
bundled English language model. An endpointer (voice activity detection) cuts the
stream into utterances; each is decoded as it is spoken. PocketSphinx's grammar
search gives no word posteriors, so confidences are None.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence

from dialog import hookimpl
from dialog.errors import UserError
from dialog.speech.asr import (
    SAMPLE_RATE,
    AsrEngine,
    EngineUnavailable,
    RecognizedWord,
    Recognizer,
    UtteranceWords,
    import_engine_library,
)
from dialog.speech.grammar import jsgf_grammar

FRAME_RATE = 100  # the model's feature frames per second (frate)
SEARCH = "deixis"
_ALTERNATE = re.compile(r"\(\d+\)$")  # cmudict's alternate pronunciations: "the(2)"


def _is_word(token: str) -> bool:
    """Segments that are words, not silence, sentence marks, fillers or null arcs (<sil>, [NOISE], (NULL))."""
    return not token.startswith(("<", "[", "+", "("))


class PocketsphinxRecognizer(Recognizer):
    def __init__(self, decoder, endpointer, partials: bool, missing: tuple[str, ...]):
        self.decoder, self.endpointer = decoder, endpointer
        self.partials, self.missing = partials, missing
        self.buffer = b""
        self.utterance = UtteranceWords()
        self.offset_s = 0.0  # where the current utterance starts in the stream
        self.speaking = False

    def accept(self, pcm: bytes) -> list[RecognizedWord]:
        self.buffer += pcm
        size = self.endpointer.frame_bytes
        words: list[RecognizedWord] = []
        while len(self.buffer) > size:  # keep a remainder: end_stream needs at least one sample
            frame, self.buffer = self.buffer[:size], self.buffer[size:]
            words.extend(self._speech(self.endpointer.process(frame)))
        return words

    def finish(self) -> list[RecognizedWord]:
        words = self._speech(self.endpointer.end_stream(self.buffer)) if self.buffer else []
        self.buffer = b""
        if self.speaking:
            words.extend(self._end_utterance())
        return words

    def _speech(self, speech: bytes | None) -> list[RecognizedWord]:
        if speech is None:
            return []
        if not self.speaking:
            self.decoder.start_utt()
            self.offset_s, self.speaking = self.endpointer.speech_start, True
        self.decoder.process_raw(speech)
        if not self.endpointer.in_speech:
            return self._end_utterance()
        if self.partials:
            return self.utterance.partial(self._segments(final=False), self._decoded_s())
        return []

    def _decoded_s(self) -> float:
        """How far into the stream the decoder has got (the endpointer hands speech on late)."""
        return self.offset_s + self.decoder.n_frames() / FRAME_RATE

    def _end_utterance(self) -> list[RecognizedWord]:
        self.decoder.end_utt()
        self.speaking = False
        return self.utterance.final(self._segments(final=True))

    def _segments(self, final: bool) -> list[RecognizedWord]:
        if self.decoder.hyp() is None:
            return []
        return [
            RecognizedWord(
                _ALTERNATE.sub("", seg.word),
                round(self.offset_s + seg.start_frame / FRAME_RATE, 3),
                round(self.offset_s + (seg.end_frame + 1) / FRAME_RATE, 3),
                None,
                final,
            )
            for seg in self.decoder.seg()
            if _is_word(seg.word)
        ]


class Pocketsphinx(AsrEngine):
    name = "pocketsphinx"
    description = "CMU PocketSphinx, bundled US English model, JSGF grammar with carrier phrases (FETCH)."

    def open(
        self,
        vocabulary: Sequence[str] | None,
        response_words: Sequence[str] = (),
        sample_rate: int = SAMPLE_RATE,
        options: Mapping[str, str] | None = None,
        *,
        partials: bool = True,
    ) -> Recognizer:
        if options:
            raise UserError(f"pocketsphinx takes no options (got: {', '.join(sorted(options))})")
        ps = import_engine_library("pocketsphinx", "pocketsphinx")
        decoder = ps.Decoder(samprate=sample_rate, loglevel="FATAL")
        missing: tuple[str, ...] = ()
        if vocabulary is not None:
            known = [w for w in vocabulary if decoder.lookup_word(w) is not None]
            responses = [w for w in response_words if decoder.lookup_word(w) is not None]
            missing = tuple(w for w in (*vocabulary, *response_words) if w not in known and w not in responses)
            if not known and not responses:
                raise EngineUnavailable(
                    "none of the domain's words is in pocketsphinx's English dictionary, so none can be recognised"
                )
            decoder.add_jsgf_string(SEARCH, jsgf_grammar(known, responses))
            decoder.activate_search(SEARCH)
        return PocketsphinxRecognizer(decoder, ps.Endpointer(sample_rate=sample_rate), partials, missing)


@hookimpl
def register_asr_engines(register):
    register(Pocketsphinx())
