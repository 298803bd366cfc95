"""Run one chat turn per argument and print the belief (and the action chosen) after each.

Turns are in the text-input language: plain words are speech, ``/point ITEM`` or
``/point X Y Z`` a pointing gesture from the person's hand, ``/gaze ...`` eye gaze;
plugins may add commands of their own.
"""

from __future__ import annotations

import json
from typing import Any

from rich.console import Console

from dialog.commands.common import add_model_arguments, add_policy_arguments, spec_from
from dialog.display import styled
from dialog.errors import UserError
from dialog.script import run_script
from dialog.sensors import Sensors

NAME = "script"
HELP = "run scripted chat turns and print the belief after each"


def add_arguments(parser) -> None:
    add_model_arguments(parser)
    add_policy_arguments(parser)
    parser.add_argument("--json", action="store_true", help="one JSON object per turn")
    parser.add_argument("turns", nargs="*", metavar="TURN", help='chat turns, e.g. "the red one /point marker_2"')


def run(args) -> int:
    if not args.turns:
        raise UserError('give one or more turns, e.g.: deixis script pvd "the glass" "no"')
    spec = spec_from(args)
    model = spec.compile()
    sensors = Sensors.chat(model)  # a script is a chat: the robot plans for turns
    policy = spec.policy_for(model, sensors)
    console = Console(highlight=False)
    status = 0
    for result in run_script(model, args.turns, policy, sensors):
        if result.error:
            status = 1
        if args.json:
            obj: dict[str, Any] = {
                "turn": result.turn,
                "belief": result.belief.as_dict(),
                "action": None if result.action is None else result.action.to_json(model.item_ids),
            }
            if result.values is not None:
                obj["values"] = result.values
            if result.error:
                obj["error"] = result.error
            if result.plugin_errors:
                obj["plugin_errors"] = [str(e) for e in result.plugin_errors]
            if result.no_evidence:
                obj["no_evidence"] = [{"input": typed, "reason": why} for typed, why in result.no_evidence]
            print(json.dumps(obj), flush=True)
            continue
        console.print(styled(("> ", "bold"), (result.turn, "bold")))
        for err in result.plugin_errors:
            console.print(styled("  ", ("plugin error:", "red"), f" {err}"))
        if result.error:
            console.print(styled("  ", ("error:", "red"), f" {result.error}"))
            continue
        for typed, why in result.no_evidence:
            console.print(styled("  ", ("no evidence:", "yellow"), f" {typed!r}: {why}"))
        width = max(16, *(len(i) for i in model.item_ids))
        for item_id, p in result.belief.top(len(model.item_ids)):
            bar = "█" * round(p * 30)
            console.print(styled(f"  {item_id:<{width}} {p:6.1%} {bar}"))
        if result.action is not None:
            console.print(
                styled("  ", ("robot:", "cyan"), f" {result.action.label(model.item_ids)} — {result.carried_out}")
            )
    return status
