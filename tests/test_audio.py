"""WAV reading and checking, the microphone's errors, and the CLI's one-line refusals of bad WAV files.

The microphone needs sounddevice and the PortAudio system library, which pip cannot install:
tests that open a real device skip, saying which is missing, and the refusal without PortAudio
is checked everywhere by making sounddevice's import fail as it does on such a machine.
"""

from __future__ import annotations

import importlib.abc
import subprocess
import sys
import wave
from pathlib import Path

import pytest

from dialog.commands import main
from dialog.speech.asr import EngineUnavailable
from dialog.speech.audio import (
    CHANNELS,
    PORTAUDIO_HINT,
    SAMPLE_WIDTH,
    WavError,
    check_wav,
    convert_command,
    open_microphone,
    wav_chunks,
)

ROOT = Path(__file__).resolve().parent.parent
AUDIO = ROOT / "tests" / "fixtures" / "audio"
GOOD = AUDIO / "en_yes.wav"


def pcm_of(path: Path) -> tuple[bytes, int]:
    with wave.open(str(path), "rb") as wav:
        return wav.readframes(wav.getnframes()), wav.getframerate()


def write_wav(path: Path, frames: bytes, rate: int = 16000, channels: int = 1, width: int = 2) -> Path:
    with wave.open(str(path), "wb") as wav:
        wav.setnchannels(channels)
        wav.setsampwidth(width)
        wav.setframerate(rate)
        wav.writeframes(frames)
    return path


def test_a_fixture_is_mono_16_bit_16_khz():
    info = check_wav(GOOD)
    pcm, rate = pcm_of(GOOD)
    assert (info.sample_rate, info.channels, info.sample_width) == (16000, CHANNELS, SAMPLE_WIDTH)
    assert info.frames == len(pcm) // SAMPLE_WIDTH
    assert info.duration_s == pytest.approx(len(pcm) / SAMPLE_WIDTH / rate)


@pytest.mark.parametrize("chunk_s", [0.01, 0.1, 0.25, 100.0])
def test_chunks_cover_the_file_in_order(chunk_s):
    pcm, rate = pcm_of(GOOD)
    chunks = list(wav_chunks(GOOD, chunk_s))
    assert b"".join(chunks) == pcm
    size = min(round(chunk_s * rate), len(pcm) // SAMPLE_WIDTH) * SAMPLE_WIDTH
    assert all(len(c) == size for c in chunks[:-1])
    assert 0 < len(chunks[-1]) <= size


def test_chunks_check_the_file_before_reading(tmp_path):
    with pytest.raises(WavError, match="no such file"):
        wav_chunks(tmp_path / "missing.wav")


BAD = [
    ("bad_empty.wav", "is empty (0 bytes)"),
    ("bad_not_riff.wav", "is not a WAV file (no RIFF/WAVE header)"),
    ("bad_44k.wav", "is mono 16-bit PCM at 44100 Hz"),
    ("bad_stereo.wav", "is stereo 16-bit PCM at 16000 Hz"),
    ("bad_float.wav", "is not a PCM WAV file that can be read"),
]


@pytest.mark.parametrize(("name", "found"), BAD)
def test_a_bad_wav_says_what_it_found_and_what_is_needed(name, found):
    path = AUDIO / name
    with pytest.raises(WavError) as caught:
        check_wav(path)
    message = str(caught.value)
    assert message.startswith(f"{path} {found}")
    assert "mono 16-bit PCM at 16000 Hz" in message
    if path.stat().st_size:
        assert message.endswith(f"convert it with: {convert_command(path)}")


def test_the_convert_command_targets_16_khz_mono_16_bit():
    assert convert_command("take.wav") == "sox take.wav -r 16000 -c 1 -b 16 take-16k.wav"


def test_a_header_without_samples_or_with_a_torn_format_is_refused(tmp_path):
    with pytest.raises(WavError, match="holds no audio"):
        check_wav(write_wav(tmp_path / "nothing.wav", b""))
    torn = tmp_path / "torn.wav"
    torn.write_bytes(b"RIFF\x24\x00\x00\x00WAVEfmt ")
    with pytest.raises(WavError, match="is not a PCM WAV file that can be read"):
        check_wav(torn)


def test_8_bit_is_named(tmp_path):
    with pytest.raises(WavError, match="is mono 8-bit PCM at 16000 Hz"):
        check_wav(write_wav(tmp_path / "8bit.wav", b"\x80" * 1600, width=1))


@pytest.mark.parametrize(("name", "found"), [*BAD, ("missing.wav", "no such file")])
def test_transcribe_refuses_a_bad_wav_in_one_line(name, found, capsys):
    path = AUDIO / name
    assert main(["transcribe", str(path), "--asr", "pocketsphinx"]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("deixis: error: ")
    assert found in lines[0]


def test_the_real_command_line_prints_no_traceback():
    done = subprocess.run(
        [
            sys.executable,
            "cli.py",
            "transcribe",
            str(AUDIO / "bad_stereo.wav"),
            "--asr",
            "pocketsphinx",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 1
    assert "Traceback" not in done.stderr
    assert done.stderr.count("\n") == 1 and "is stereo 16-bit PCM at 16000 Hz" in done.stderr


def sounddevice_or_skip():
    """sounddevice, or a skip saying what is missing: the package, or the PortAudio library it loads.

    ``pytest.importorskip`` is not enough: without PortAudio the import raises OSError, not ImportError.
    """
    try:
        import sounddevice
    except ImportError:
        pytest.skip("sounddevice is not installed (pip install 'deixis[speech]')")
    except OSError as exc:
        pytest.skip(f"sounddevice cannot load PortAudio ({exc}): {PORTAUDIO_HINT}")
    return sounddevice


class NoPortAudio(importlib.abc.MetaPathFinder):
    """Importing sounddevice fails as it does where PortAudio is not installed (sounddevice.py raises this)."""

    def find_spec(self, name, path=None, target=None):
        if name == "sounddevice":
            raise OSError("PortAudio library not found")
        return None


@pytest.fixture
def no_portaudio(monkeypatch):
    monkeypatch.delitem(sys.modules, "sounddevice", raising=False)
    monkeypatch.setattr(sys, "meta_path", [NoPortAudio(), *sys.meta_path])


NO_PORTAUDIO = (
    "the microphone needs the PortAudio library (PortAudio library not found): "
    "install PortAudio (Debian/Ubuntu: apt install libportaudio2; macOS: brew install portaudio)"
)


def test_without_portaudio_the_microphone_is_one_sentence(no_portaudio):
    with pytest.raises(EngineUnavailable) as caught:
        open_microphone()
    assert str(caught.value) == NO_PORTAUDIO


def test_without_portaudio_run_input_mic_is_one_line(no_portaudio, capsys):
    pytest.importorskip("pocketsphinx")  # the recogniser is opened before the microphone
    assert main(["run", "fetch", "--headless", "--input", "mic", "--asr", "pocketsphinx"]) == 1
    captured = capsys.readouterr()
    assert captured.err == f"deixis: error: {NO_PORTAUDIO}\n"


def test_a_device_that_does_not_exist_is_one_sentence():
    sounddevice_or_skip()
    with pytest.raises(EngineUnavailable) as caught:
        open_microphone("no such microphone 7f3a")
    assert str(caught.value) == (
        "no microphone: input device 'no such microphone 7f3a' is not available (list the devices with: python -m sounddevice)"
    )


def test_the_default_microphone_opens_or_says_why_not():
    sounddevice = sounddevice_or_skip()
    try:
        sounddevice.query_devices(kind="input")
    except sounddevice.PortAudioError:
        with pytest.raises(EngineUnavailable, match="^no microphone: the default input device is not available"):
            open_microphone()
        return
    with open_microphone(chunk_s=0.05) as microphone:
        chunk = next(microphone.chunks())
    assert len(chunk) == round(0.05 * 16000) * SAMPLE_WIDTH
