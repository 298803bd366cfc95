"""Recompute a session log's beliefs and decisions from its observations; exit 0 when all match.

Each session in the log (``--log`` appends) is replayed on its own and gets one line:
its steps and decisions when every step matches, else the first step that differs.
A damaged line (unreadable, malformed or out of place) fails its session with one line
on standard error naming the log and the line; only a torn last line (a session
killed mid-write) is skipped, with a note. A session with no ``end`` event (killed, or
the log cut) is replayed up to its last event, and its line and a note say so. The exit
status is 0 only when every session matched and nothing but a torn last line was damaged.
"""

from __future__ import annotations

import json
import sys

from dialog.display import safe
from dialog.session.replay import LogReplay, ReplayResult, replay

NAME = "replay"
HELP = "recompute a session log and check every step matches"


def add_arguments(parser) -> None:
    parser.add_argument("log", metavar="LOG", help="a session log written by deixis run --log")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")


def run(args) -> int:
    result = replay(args.log)
    for note in result.notes:
        print(safe(note), file=sys.stderr)
    if args.json:
        print(json.dumps(_json(result)))
    else:
        _print(result)
    return 0 if result.ok else 1


def _print(result: LogReplay) -> None:
    if result.error:
        print(safe(result.error), file=sys.stderr)
    several = len(result.sessions) > 1
    for number, session in enumerate(result.sessions, start=1):
        if session.error:
            print(safe(session.error), file=sys.stderr)
            continue
        where = f"{result.path}:{session.line}: session {number}" if several else result.path
        if session.mismatch:
            print(safe(f"{where}: {session.mismatch}"))
        else:
            cut = "" if session.ended else ", but the session has no 'end' event (killed, or the log was cut)"
            print(
                safe(
                    f"{where}: {session.steps} steps and {session.decisions} decisions replayed; "
                    f"every step matches{cut}"
                )
            )


def _json(result: LogReplay) -> dict:
    return {
        "ok": result.ok,
        "steps": result.steps,
        "decisions": result.decisions,
        "mismatch": result.mismatch,
        "error": result.first_error,
        "sessions": [_session_json(s) for s in result.sessions],
        "notes": result.notes,
    }


def _session_json(session: ReplayResult) -> dict:
    return {
        "line": session.line,
        "ok": session.ok,
        "steps": session.steps,
        "decisions": session.decisions,
        "mismatch": session.mismatch,
        "error": session.error,
        "ended": session.ended,
    }
