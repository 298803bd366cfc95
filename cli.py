"""The ``deixis`` command line. ``python cli.py ...`` from a checkout does the same.

Each subcommand lives in its own module in ``dialog/commands``; this file only
dispatches and turns a user's mistake into one clear line instead of a traceback.
"""

from __future__ import annotations

import sys

from dialog.commands import main

if __name__ == "__main__":
    sys.exit(main())
