"""A WAV file cut short (its data shorter than its header declares) is refused, naming the bytes, in every
path that reads WAV files: ``check_wav``, ``deixis transcribe`` and ``deixis run --input wav:FILE``."""

from __future__ import annotations

from pathlib import Path

import pytest

from dialog.commands import main
from dialog.speech.audio import WavError, check_wav
from tests.test_audio import write_wav

DATA_BYTES = 32_000  # one second of mono 16-bit audio at 16 kHz


FRAMES = b"\x01\x00" * (DATA_BYTES // 2)


def whole_wav(path: Path) -> Path:
    return write_wav(path, FRAMES)


def cut_wav(tmp_path: Path, keep: int = 1000) -> Path:
    """The first ``keep`` bytes of a whole file whose header declares ``DATA_BYTES`` of audio."""
    cut = tmp_path / "cut.wav"
    cut.write_bytes(whole_wav(tmp_path / "whole.wav").read_bytes()[:keep])
    return cut


def with_chunk(path: Path, chunk: bytes, before_data: bool) -> Path:
    """``path`` with an extra chunk (odd-sized, so padded) before or after its data chunk."""
    data = path.read_bytes()
    at = data.index(b"data") if before_data else len(data)
    body = data[12:at] + chunk + data[at:]
    path.write_bytes(b"RIFF" + (4 + len(body)).to_bytes(4, "little") + b"WAVE" + body)
    return path


LIST = b"LIST" + (3).to_bytes(4, "little") + b"abc\x00"


def test_a_cut_wav_names_the_bytes_declared_and_found(tmp_path):
    path = cut_wav(tmp_path)
    with pytest.raises(WavError) as caught:
        check_wav(path)
    assert str(caught.value) == (
        f"{path} is cut short: its header declares 32,000 bytes of audio data, but only 956 follow it"
    )


def test_a_chunk_before_the_data_is_walked_past(tmp_path):
    path = with_chunk(whole_wav(tmp_path / "listed.wav"), LIST, before_data=True)
    assert check_wav(path).frames == DATA_BYTES // 2
    path.write_bytes(path.read_bytes()[:-1])
    with pytest.raises(WavError, match="declares 32,000 bytes of audio data, but only 31,999 follow it"):
        check_wav(path)


def test_a_whole_wav_and_one_with_a_chunk_after_its_data_pass(tmp_path):
    assert check_wav(whole_wav(tmp_path / "whole.wav")).frames == DATA_BYTES // 2
    assert check_wav(with_chunk(whole_wav(tmp_path / "tail.wav"), LIST, before_data=False)).frames == DATA_BYTES // 2


@pytest.mark.parametrize(
    "argv",
    [
        ["transcribe", "{path}", "--asr", "pocketsphinx"],
        ["run", "tabletop", "--headless", "--input", "wav:{path}", "--asr", "pocketsphinx"],
    ],
)
def test_the_commands_refuse_a_cut_wav_in_one_line(argv, tmp_path, capsys):
    path = cut_wav(tmp_path)
    assert main([a.format(path=path) for a in argv]) == 1
    captured = capsys.readouterr()
    assert captured.err == (
        f"deixis: error: {path} is cut short: its header declares 32,000 bytes of audio data, but only 956 follow it\n"
    )


@pytest.mark.parametrize("declared", [0xFFFFFFFF, 0x7FFFFFFF])
def test_a_wav_written_to_a_pipe_is_read_to_its_end(tmp_path, declared):
    """A recorder writing to a pipe (ffmpeg, arecord) cannot know the length and declares the most:
    not a cut file; the audio is what the file holds."""
    path = whole_wav(tmp_path / "piped.wav")
    data = bytearray(path.read_bytes())
    at = data.index(b"data") + 4
    data[at : at + 4] = declared.to_bytes(4, "little")
    path.write_bytes(bytes(data))
    check_wav(path)
    from dialog.speech.audio import wav_chunks

    assert sum(len(chunk) for chunk in wav_chunks(path)) == DATA_BYTES
