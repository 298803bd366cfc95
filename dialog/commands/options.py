"""The kinds of numeric option the commands take, as argparse ``type=`` functions with their bounds.

Each checks its value at parse time: a mistake is argparse's usage error naming the
option (``argument --seed: ...``, exit status 2), before any file is read or worker
started, and never a traceback later.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from dialog.session.events import SEED_LIMIT
from dialog.sim.runner import MAX_TRIALS

RATE_HZ = (0.1, 1000.0)  # the range a domain's rate_hz may take
MAX_WORKERS = 4096  # beyond the cores only a Ray cluster uses them; a local pool is capped at the cores


def integer(low: int, high: int) -> Callable[[str], int]:
    """An integer from ``low`` to ``high``, both included."""

    def parse(text: str) -> int:
        try:
            value = int(text, 10)
        except ValueError:
            value = None
        if value is None or not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected an integer from {low:,} to {high:,}, got {text!r}")
        return value

    return parse


def number(low: float, high: float) -> Callable[[str], float]:
    """A finite number from ``low`` to ``high``, both included."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not low <= value <= high:  # NaN fails too
            raise argparse.ArgumentTypeError(f"expected a number from {low:g} to {high:g}, got {text!r}")
        return value

    return parse


seed = integer(0, SEED_LIMIT - 1)
trials = integer(1, MAX_TRIALS)
workers = integer(1, MAX_WORKERS)
rate_hz = number(*RATE_HZ)
