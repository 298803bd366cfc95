"""Simulated participants: consecutive trials that share one person's own parameters.

A participant's parameters (the realistic person's offsets, ``dialog.sim.realistic.participant_offsets``)
come from a generator of their own, so that the trial-by-trial runner and the lockstep draw the same
participants whatever the workers and the blocks.
"""

from __future__ import annotations

import numpy as np


def participant_rng(seed: int, participant: int) -> np.random.Generator:
    """The generator of simulated participant ``participant``'s own parameters."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(participant, 2)))


def participant_size(items: int) -> int:
    """Trials per simulated participant: every item three times (18 for six items, 4.4.2 and 7.4.2)."""
    return 3 * items
