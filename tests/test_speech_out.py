"""The speak question said aloud with espeak-ng, or text with one notice when it is missing."""

from __future__ import annotations

import shutil

import pytest

from dialog.speech import out as speech_out


def test_without_an_engine_the_question_stays_text_with_one_notice(monkeypatch, capsys):
    monkeypatch.setattr(speech_out.shutil, "which", lambda name: None)
    monkeypatch.setattr(speech_out, "_noticed", False)
    assert speech_out.say("the duck?") is False
    assert speech_out.say("the glass?") is False
    err = capsys.readouterr().err
    assert err.count("no text-to-speech engine") == 1


@pytest.mark.skipif(shutil.which("espeak-ng") is None, reason="espeak-ng is not installed (apt install espeak-ng)")
def test_with_espeak_ng_the_question_is_spoken(monkeypatch):
    started = []
    real = speech_out.subprocess.Popen

    def record(command, **kwargs):
        started.append(command)
        return real([*command[:-1], "-w", "/dev/null", command[-1]], **kwargs)  # speak to nowhere

    monkeypatch.setattr(speech_out.subprocess, "Popen", record)
    assert speech_out.say("the duck?", "en") is True
    assert started and started[0][-1] == "the duck?" and started[0][1:3] == ["-v", "en"]
