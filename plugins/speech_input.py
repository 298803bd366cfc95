"""The ``wav:FILE`` and ``mic`` input sources: speech through an ASR engine (``--asr``).

Audio goes to the recogniser chunk by chunk, in real time for a WAV file (it plays
as if spoken now), and every word the engine gives is one speech observation at once,
so the belief moves word by word as the thesis's did. Word confidences are kept in the
observation (``confidence``), the word's end in the audio (``audio_s``) and, when the
engine gives the word's start, when it was said on the session's clock (``made_at``: the
audio's start plus the word's start in it), so that an answer is read as an answer to the
question pending when the person began it (docs/model.md §5d). The end of a WAV file is
the end of this source's input.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from dialog import hookimpl
from dialog.inputs import STREAMED, Emit, InputError, InputSource, RunningSource, SourceContext
from dialog.observation import MADE_AT, Observation

if TYPE_CHECKING:  # the speech modules are loaded when a speech source is opened, not at every start
    from dialog.speech.asr import RecognizedWord, Recognizer


def open_recognizer(context: SourceContext) -> Recognizer:
    from dialog.speech.asr import DEFAULT_ENGINE, get_engine
    from dialog.speech.grammar import domain_words

    options = context.options
    engine = get_engine(options.get("asr") or DEFAULT_ENGINE, context.model.registry)
    vocabulary, responses = domain_words(context.model.domain)
    engine_options = {"model": options["vosk_model"]} if options.get("vosk_model") else {}
    return engine.open(vocabulary, responses, options=engine_options)


def word_observation(word: RecognizedWord, now: float, source: str, audio_start: float | None = None) -> Observation:
    """The word heard at ``now``; ``audio_start``: the session's time at the audio's start, if known."""
    data: dict[str, Any] = {"words": [word.word.lower()]}
    if word.confidence is not None:
        data["confidence"] = [word.confidence]
    if word.end_s is not None:
        data["audio_s"] = word.end_s
    if audio_start is not None and word.start_s is not None:
        data[MADE_AT] = min(now, audio_start + word.start_s)
    return Observation("speech", data, now, source)


class SpeechSource(RunningSource):
    def __init__(
        self, chunks: Iterator[bytes], recognizer: Recognizer, context: SourceContext, name: str, realtime: bool
    ):
        self.chunks, self.recognizer, self.context = chunks, recognizer, context
        self.name, self.realtime = name, realtime

    def run(self, emit: Emit, stop: threading.Event) -> None:
        from dialog.speech.asr import SAMPLE_RATE
        from dialog.speech.audio import SAMPLE_WIDTH

        clock = self.context.clock
        start = clock()
        played = 0.0
        for chunk in self.chunks:
            if stop.is_set():
                return
            if self.realtime:  # a file plays at the speed it was spoken
                played += len(chunk) / SAMPLE_WIDTH / SAMPLE_RATE
                if stop.wait(max(0.0, start + played - clock())):
                    return
            for word in self.recognizer.accept(chunk):
                emit(word_observation(word, clock(), self.name, start))
        for word in self.recognizer.finish():
            emit(word_observation(word, clock(), self.name, start))


class Wav(InputSource):
    name = "wav"
    description = "Speech from a WAV file (wav:FILE), played in real time through --asr ENGINE."
    delivers = MappingProxyType({"speech": STREAMED})  # word by word, as it is recognised

    def open(self, argument: str | None, context: SourceContext) -> RunningSource:
        from dialog.speech.audio import CHUNK_S, check_wav, wav_chunks

        if not argument:
            raise InputError("the wav input needs a file: --input wav:FILE.wav")
        check_wav(argument)
        return SpeechSource(
            wav_chunks(argument, CHUNK_S), open_recognizer(context), context, f"wav:{argument}", realtime=True
        )


class MicrophoneSource(SpeechSource):
    def __init__(self, microphone, recognizer: Recognizer, context: SourceContext):
        super().__init__(iter(()), recognizer, context, "mic", realtime=False)
        self.microphone = microphone

    def run(self, emit: Emit, stop: threading.Event) -> None:
        with self.microphone as mic:
            self.chunks = mic.chunks()
            super().run(emit, stop)


class Mic(InputSource):
    name = "mic"
    description = "Speech from the microphone (mic or mic:DEVICE) through --asr ENGINE."
    delivers = MappingProxyType({"speech": STREAMED})  # word by word, as it is recognised

    def open(self, argument: str | None, context: SourceContext) -> RunningSource:
        from dialog.speech.audio import open_microphone

        device = int(argument) if argument and argument.isdigit() else argument
        recognizer = open_recognizer(context)
        return MicrophoneSource(open_microphone(device), recognizer, context)


@hookimpl
def register_inputs(register):
    register(Wav())
    register(Mic())
