"""The kinds of option the commands take, as argparse ``type=`` functions: numbers with their bounds, and
``--plot``'s file.

Each checks its value at parse time: a mistake is argparse's usage error naming the
option (``argument --seed: ...``, exit status 2), before any file is read or worker
started, and never a traceback later.
"""

from __future__ import annotations

import argparse
import math
import os
from dataclasses import dataclass

from dialog.bounds import MAX_TRIALS, RATE_HZ, SEED_LIMIT

MAX_WORKERS = 4096  # beyond the cores only a Ray cluster uses them; a local pool is capped at the cores


@dataclass(frozen=True)
class Integer:
    """An integer from ``low`` to ``high``, both included."""

    low: int
    high: int

    def __call__(self, text: str) -> int:
        try:
            value = int(text, 10)
        except ValueError:  # not an integer, or thousands of digits
            value = None
        if value is None or not self.low <= value <= self.high:
            raise argparse.ArgumentTypeError(f"expected an integer from {self.low:,} to {self.high:,}, got {text!r}")
        return value


@dataclass(frozen=True)
class Number:
    """A finite number from ``low`` to ``high``, both included."""

    low: float
    high: float

    def __call__(self, text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not self.low <= value <= self.high:  # NaN fails too
            raise argparse.ArgumentTypeError(f"expected a number from {self.low:g} to {self.high:g}, got {text!r}")
        return value


seed = Integer(0, SEED_LIMIT - 1)
trials = Integer(1, MAX_TRIALS)
workers = Integer(1, MAX_WORKERS)
rate_hz = Number(*RATE_HZ)


def parse_list_option(text: str | None) -> list[str] | None:
    """``point,look`` -> ['point', 'look']; ``none`` -> []; None keeps the domain's choice."""
    if text is None:
        return None
    if text.strip().lower() in {"none", ""}:
        return []
    return [k.strip() for k in text.split(",") if k.strip()]


def plot_file(text: str) -> str:
    """``--plot FILE``: refused before minutes of trials or measuring when it could not be drawn at the end,
    because matplotlib is not installed or FILE's directory does not exist or cannot be written."""
    from importlib.util import find_spec

    if find_spec("matplotlib") is None:
        raise argparse.ArgumentTypeError("needs matplotlib: pip install 'deixis[plot]'")
    folder = os.path.dirname(text) or "."
    if os.path.isdir(text):  # os.path's checks are False, never an error, for a name too long or with a NUL
        raise argparse.ArgumentTypeError(f"{text!r} is a directory, not a file to draw to")
    if not os.path.isdir(folder):
        raise argparse.ArgumentTypeError(f"{text!r}: no such directory {folder!r}")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{text!r}: cannot write in the directory {folder!r}")
    return text
