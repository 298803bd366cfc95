"""Solve a domain offline and write the policy to a file that ``--policy FILE`` reads.

The thesis solved its PVD conditions with Perseus (7.3.3): ``deixis solve pvd --feedback none``,
``--feedback point,look`` and ``--feedback highlight``. Solver options go as ``--option KEY=VALUE``
(Perseus: samples_per_item, beliefs, steps, iterations, tolerance; docs/perseus.md). Prints
the training time and the value at the uniform belief.
"""

from __future__ import annotations

import time

import yaml

from dialog.belief import Belief
from dialog.commands import options
from dialog.commands.common import add_model_arguments, spec_from
from dialog.context import StepContext
from dialog.display import safe
from dialog.errors import UserError
from dialog.model import DialogModel
from dialog.policy_file import DEFAULT_SOLVER, write_policy_file
from dialog.pomdp import compile_pomdp
from dialog.session.setup import declared_sensors
from dialog.solver import domain_solver_options, solver_policy

NAME = "solve"
HELP = "solve a domain offline (Perseus) and write the policy file --policy FILE uses"


def add_arguments(parser) -> None:
    add_model_arguments(parser)
    parser.add_argument(
        "--solver", default=DEFAULT_SOLVER, metavar="NAME", help=f"an offline solver (default {DEFAULT_SOLVER})"
    )
    parser.add_argument("-o", "--output", required=True, metavar="FILE", help="the policy file to write (.json)")
    parser.add_argument(
        "--seed", type=options.seed, default=0, help="random seed of the solver, 0 to 2**63-1 (default 0)"
    )
    parser.add_argument(
        "--input",
        action="append",
        metavar="SOURCE",
        dest="inputs",
        help="the inputs the policy will run with, as for deixis run: it plans for their sensors "
        "(default sim: every modality streamed, for simulate; text: a chat, for script, the TUI and run)",
    )
    parser.add_argument(
        "--option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a solver option, e.g. beliefs=2000 (repeatable)",
    )


def solver_options(model: DialogModel, solver: str, pairs: list[str]) -> dict:
    """The domain's options for this solver (if its policy section names it), then ``--option``s."""
    options = domain_solver_options(model.domain, solver)
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            raise UserError(f"--option {pair!r}: expected KEY=VALUE")
        options[key.strip()] = yaml.safe_load(value)
    return options


def run(args) -> int:
    model = spec_from(args, policy=False).compile()
    sensors = declared_sensors(model, args.inputs or ["sim"])
    pomdp = compile_pomdp(model, sensors)
    options = solver_options(model, args.solver, args.option)
    start = time.perf_counter()
    policy = solver_policy(pomdp, args.solver, options, args.seed)
    seconds = time.perf_counter() - start
    config = model.registry.get("solver", args.solver).Config.model_validate(options)
    write_policy_file(args.output, model, args.solver, config.model_dump(), policy, sensors, args.seed)
    decision = policy.decide(Belief.uniform(model.item_ids), StepContext())
    feedback = ", ".join(model.feedback_kinds) or "none"
    stats = ", ".join(
        f"{k.replace('_', ' ')} {v:.3g}" if isinstance(v, float) else f"{k.replace('_', ' ')} {v}"
        for k, v in policy.stats.items()
    )
    print(
        safe(
            f"solved {model.domain.name} (layout {model.world.layout_name}, feedback {feedback}) with {args.solver} in {seconds:.2f} s"
        )
    )
    if stats:
        print(f"  {safe(stats)}")
    if decision.values:
        label = decision.action.label(model.item_ids)
        print(f"  value at the uniform belief: {max(decision.values.values()):.3f} (first action: {safe(label)})")
    print(f"wrote {safe(args.output)}")
    return 0
