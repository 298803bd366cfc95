"""The bounds on a domain file, all in one place (docs/domains.md, "Limits").

Each is checked before the work it bounds, so a hostile or broken file costs at most
a bounded amount of time and memory and ends in one line naming the limit. They are
far above what a real domain needs: the shipped ones are under 10 KB, nest 6 levels
deep and hold a few hundred values; a 100,000-word vocabulary is about 1 MB and
100,000 values.
"""

from __future__ import annotations

from dialog.bounds import RATE_HZ  # noqa: F401  (re-exported: the schema reads it here)

MAX_FILE_BYTES = 4 * 1024 * 1024
"""The largest domain file (or logged domain text) read: 4 MiB."""

MAX_DEPTH = 32
"""The deepest nesting of mappings and lists, counted through aliases (the shipped domains: 6)."""

MAX_VALUES = 1_000_000
"""The most YAML values (mappings, lists, scalars) a document may hold once aliases are expanded."""

MAX_EXPANDED_CHARS = MAX_FILE_BYTES
"""The most scalar text a document may hold once aliases are expanded: what a file could hold anyway."""

MAX_NUMBER_CHARS = 50
"""The longest number written in a file (a double needs 24 characters, a 64-bit integer 20)."""

# the ranges of the domain's own numbers (dialog.domain.schema); a plugin bounds its own options.
# RATE_HZ, the steps per second of the live loop (one step in 10 s to 1 kHz; the thesis: 14 Hz),
# is dialog.bounds' (--rate shares it)

MAX_DURATION_S = 3600.0
"""The longest duration of one action: an hour."""

MAX_REWARD = 1e6
"""The largest reward magnitude: a planner sums rewards over its horizon, so they stay far from overflow."""

MAX_COORDINATE_M = 1000.0
"""The largest coordinate of a position, in metres, either side of the table frame's origin."""
