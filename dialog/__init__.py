"""Deixis: multimodal dialog managers built on MSF-POMDPs (Whitney, 2019).

The framework package. It never imports Textual: the TUI in ``plugins.tui`` is
one consumer of it, like the simulator and the command line.
"""

__version__ = "0.1.0"

from dialog.hookspecs import hookimpl  # noqa: E402

__all__ = ["hookimpl", "__version__"]
