"""Recognise the speech in a WAV file and print what the engine heard.

With ``--domain``, recognition is restricted to the domain's words as a live session
restricts it (vosk: the words and ``[unk]``; pocketsphinx: the words inside carrier
phrases); without it, the engine's whole vocabulary. The WAV must be mono 16-bit PCM
at 16 kHz. ``--json`` prints ``{"words": [...], "text": "...", "timings": [...]}``,
each timing with the word's start and end in seconds and the engine's confidence.
"""

from __future__ import annotations

import sys

from dialog.display import json_text, safe
from dialog.domain import load_domain
from dialog.errors import UserError
from dialog.speech.asr import get_engine, recognize
from dialog.speech.audio import wav_chunks
from dialog.speech.grammar import domain_words

NAME = "transcribe"
HELP = "recognise the speech in a WAV file with an ASR engine and print the words"


def add_arguments(parser) -> None:
    parser.add_argument("file", metavar="FILE.wav", help="mono 16-bit PCM WAV at 16 kHz")
    parser.add_argument(
        "--asr",
        required=True,
        metavar="ENGINE",
        help="the ASR engine: vosk or pocketsphinx (see `deixis plugins`)",
    )
    parser.add_argument(
        "--domain",
        metavar="DOMAIN",
        help="restrict recognition to a domain's words (a YAML file or a shipped name)",
    )
    parser.add_argument(
        "--vosk-model",
        metavar="DIR",
        help="the vosk model directory (default: $DEIXIS_VOSK_MODEL, then the settings file)",
    )
    parser.add_argument(
        "--json",
        action="store_true",
        help="print a JSON object with the words, the text and per-word timings",
    )


def run(args) -> int:
    if args.vosk_model and args.asr != "vosk":
        raise UserError(f"--vosk-model is for --asr vosk, not --asr {args.asr}")
    engine = get_engine(args.asr)
    chunks = wav_chunks(args.file)  # checks the file before a model is loaded
    vocabulary, responses = domain_words(load_domain(args.domain)) if args.domain else (None, ())
    options = {"model": args.vosk_model} if args.vosk_model else {}
    recognizer = engine.open(vocabulary, responses, options=options, partials=False)
    if recognizer.missing:
        missing = ", ".join(recognizer.missing)
        print(safe(f"deixis: warning: {args.asr}'s model cannot recognise: {missing}"), file=sys.stderr)
    words = recognize(recognizer, chunks)
    text = " ".join(w.word for w in words)
    if args.json:
        timings = [{k: v for k, v in w.to_json().items() if k != "final"} for w in words]
        result = {"words": [w.word for w in words], "text": text, "timings": timings}
        print(json_text(result))
    elif words:
        print(safe(text))
    else:
        print(safe(f"deixis: no words recognised in {args.file}"), file=sys.stderr)
    return 0
