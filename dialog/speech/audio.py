"""Audio for speech input: WAV files read in chunks, and the microphone.

Speech input is mono 16-bit signed PCM at 16 kHz, what both engines' models expect.
A WAV file that is anything else is refused with one sentence that says what was
found and the sox command that converts it; the microphone is opened at that format
directly. A file cut short (its data shorter than its header declares) is refused too,
naming the bytes declared and found: read as it is, it would be silence after the cut.
"""

from __future__ import annotations

import wave
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from dialog.errors import UserError
from dialog.speech.asr import INSTALL_HINT, SAMPLE_RATE, SAMPLE_WIDTH, EngineUnavailable

CHANNELS = 1
CHUNK_S = 0.1
PORTAUDIO_HINT = "install PortAudio (Debian/Ubuntu: apt install libportaudio2; macOS: brew install portaudio)"


class WavError(UserError):
    """A WAV file that speech input cannot read."""


def convert_command(path: str | Path) -> str:
    """The sox command that turns ``path`` into the WAV format speech input reads."""
    source = Path(path)
    target = source.with_name(f"{source.stem}-16k.wav")
    return f"sox {source} -r {SAMPLE_RATE} -c {CHANNELS} -b {SAMPLE_WIDTH * 8} {target}"


@dataclass(frozen=True)
class WavInfo:
    path: Path
    sample_rate: int
    channels: int
    sample_width: int
    frames: int

    @property
    def duration_s(self) -> float:
        return self.frames / self.sample_rate

    @property
    def is_speech_format(self) -> bool:
        return (self.sample_rate, self.channels, self.sample_width) == (
            SAMPLE_RATE,
            CHANNELS,
            SAMPLE_WIDTH,
        )

    def describe(self) -> str:
        layout = {1: "mono", 2: "stereo"}.get(self.channels, f"{self.channels}-channel")
        return f"{layout} {self.sample_width * 8}-bit PCM at {self.sample_rate} Hz"


def check_wav(path: str | Path) -> WavInfo:
    """Open ``path`` as a WAV file and check it is speech input's format; raise ``WavError`` if not."""
    path = Path(path)
    expected = f"mono {SAMPLE_WIDTH * 8}-bit PCM at {SAMPLE_RATE} Hz"
    fix = f"convert it with: {convert_command(path)}"
    try:
        with path.open("rb") as file:
            header = file.read(12)
    except FileNotFoundError:
        raise WavError(f"{path}: no such file") from None
    except OSError as exc:
        raise WavError(f"{path}: cannot read it ({exc.strerror})") from None
    if not header:
        raise WavError(f"{path} is empty (0 bytes); speech input needs a WAV file of {expected}")
    if header[:4] != b"RIFF" or header[8:12] != b"WAVE":
        raise WavError(f"{path} is not a WAV file (no RIFF/WAVE header); speech input needs {expected}: {fix}")
    try:
        with wave.open(str(path), "rb") as wav:
            info = WavInfo(path, wav.getframerate(), wav.getnchannels(), wav.getsampwidth(), wav.getnframes())
    except (wave.Error, EOFError) as exc:
        reason = str(exc) or "the file is cut short"
        raise WavError(
            f"{path} is not a PCM WAV file that can be read ({reason}); speech input needs {expected}: {fix}"
        ) from None
    if not info.is_speech_format:
        raise WavError(f"{path} is {info.describe()}; speech input needs {expected}: {fix}")
    if info.frames == 0:
        raise WavError(f"{path} holds no audio (a WAV header with 0 samples)")
    declared, found = _data_sizes(path)
    if found < declared and declared not in STREAMED_SIZES:
        raise WavError(
            f"{path} is cut short: its header declares {declared:,} bytes of audio data, but only {found:,} follow it"
        )
    return info


# what a recorder writing to a pipe puts in the header, not knowing the length (ffmpeg, arecord): the rest of the file
STREAMED_SIZES = (0xFFFFFFFF, 0x7FFFFFFF)


def _data_sizes(path: Path) -> tuple[int, int]:
    """The size of the ``data`` chunk its header declares, and the bytes the file holds after that header.

    ``wave`` trusts the declared size and reads what is there, so a truncated file would pass
    as a shorter recording. Called on a file ``wave`` opened, which has a ``data`` chunk.
    """
    with path.open("rb") as file:
        size = file.seek(0, 2)
        file.seek(12)  # past RIFF, its size and WAVE
        while len(header := file.read(8)) == 8:
            chunk, length = header[:4], int.from_bytes(header[4:], "little")
            if chunk == b"data":
                return length, size - file.tell()
            file.seek(length + (length & 1), 1)  # chunks are padded to an even size
    raise WavError(f"{path} has no data chunk (it changed while it was read)")


def wav_chunks(path: str | Path, chunk_s: float = CHUNK_S) -> Iterator[bytes]:
    """The PCM audio of a checked WAV file, ``chunk_s`` seconds at a time (the last chunk may be shorter)."""
    info = check_wav(path)
    frames = max(1, round(chunk_s * info.sample_rate))
    return _read_frames(info.path, frames)


def _read_frames(path: Path, frames: int) -> Iterator[bytes]:
    with wave.open(str(path), "rb") as wav:
        while chunk := wav.readframes(frames):
            yield chunk


class Microphone:
    """The default (or a chosen) input device, read as mono 16-bit PCM chunks; use it as a context manager."""

    def __init__(self, stream, frames: int):
        self._stream, self._frames = stream, frames

    def __enter__(self) -> Microphone:
        self._stream.start()
        return self

    def __exit__(self, *exc_info) -> None:
        self._stream.stop()
        self._stream.close()

    def chunks(self) -> Iterator[bytes]:
        """Chunks as they are recorded, until the stream is closed (blocking reads: run it in a thread)."""
        while self._stream.active:
            data, _overflowed = self._stream.read(self._frames)
            yield bytes(data)


def open_microphone(
    device: int | str | None = None, sample_rate: int = SAMPLE_RATE, chunk_s: float = CHUNK_S
) -> Microphone:
    """Open a microphone with sounddevice, or say in one sentence what is missing."""
    try:
        import sounddevice
    except ImportError:
        raise EngineUnavailable(f"sounddevice is not installed (the microphone needs it): {INSTALL_HINT}") from None
    except OSError as exc:  # sounddevice is installed, but PortAudio (a system library) is not
        raise EngineUnavailable(f"the microphone needs the PortAudio library ({exc}): {PORTAUDIO_HINT}") from None
    try:
        found = sounddevice.query_devices(device, kind="input")
    except (sounddevice.PortAudioError, ValueError):
        which = "the default input device" if device is None else f"input device {device!r}"
        raise EngineUnavailable(
            f"no microphone: {which} is not available (list the devices with: python -m sounddevice)"
        ) from None
    frames = max(1, round(chunk_s * sample_rate))
    try:
        stream = sounddevice.RawInputStream(
            samplerate=sample_rate,
            channels=CHANNELS,
            dtype="int16",
            blocksize=frames,
            device=device,
        )
    except sounddevice.PortAudioError as exc:
        raise EngineUnavailable(
            f"cannot open the microphone {found['name']!r} at {sample_rate} Hz mono: {exc}"
        ) from None
    return Microphone(stream, frames)
