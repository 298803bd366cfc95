"""Bounds the command line, domain files and logs share (in a module of its own, so that a
command can check its options without importing what runs them)."""

MAX_TRIALS = 10_000_000  # a simulation's trials: 200 MB of rows, some 3 hours on one core
SEED_LIMIT = 2**63  # seeds are non-negative integers below this (numpy's SeedSequence takes any; we keep 63 bits)
RATE_HZ = (0.1, 1000.0)  # the steps per second a session may run at (a domain's rate_hz, --rate)
