"""Recompute a session log's beliefs and decisions from its observations; exit 0 when all match.

Otherwise name the first step that differs and exit 1. A torn last line (a session
killed mid-write) is reported and skipped.
"""

from __future__ import annotations

import json
import sys

from dialog.display import safe
from dialog.session.replay import replay

NAME = "replay"
HELP = "recompute a session log and check every step matches"


def add_arguments(parser) -> None:
    parser.add_argument("log", metavar="LOG", help="a session log written by deixis run --log")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")


def run(args) -> int:
    result = replay(args.log)
    for problem in result.problems:
        print(safe(f"{args.log}:{problem.line}: {problem.message}"), file=sys.stderr)
    if args.json:
        print(
            json.dumps(
                {
                    "ok": result.ok,
                    "steps": result.steps,
                    "decisions": result.decisions,
                    "mismatch": result.mismatch,
                    "skipped_lines": [p.line for p in result.problems],
                }
            )
        )
    elif result.ok:
        print(safe(f"{args.log}: {result.steps} steps and {result.decisions} decisions replayed; every step matches"))
    else:
        print(safe(f"{args.log}: {result.mismatch}"))
    return 0 if result.ok else 1
