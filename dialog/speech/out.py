"""Saying a question aloud with espeak-ng, when it is installed; text otherwise.

The espeak-ng command is started without waiting, so a step of the loop never
blocks on speech. Without it, one notice is printed (once per process) and the
question stays a line of text in every front end.
"""

from __future__ import annotations

import shutil
import subprocess
import sys

_noticed = False


def say(text: str, voice: str = "en") -> bool:
    """Start saying ``text``; returns False (after one notice) when no engine is installed."""
    global _noticed
    command = shutil.which("espeak-ng") or shutil.which("espeak")
    if command is None:
        if not _noticed:
            print(
                "deixis: no text-to-speech engine: install espeak-ng (apt install espeak-ng) to hear questions",
                file=sys.stderr,
            )
            _noticed = True
        return False
    subprocess.Popen([command, "-v", voice, text], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return True
