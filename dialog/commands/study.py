"""Run a thesis user study's conditions against simulated people, beside the thesis's figures.

``fetch`` (chapter 4.4): no feedback, always ask and the POMDP, in the ambiguous and
unambiguous layouts. ``pvd`` (chapter 7.4): control (no questions), physical (point
and look) and mixed reality (highlight). ``--trials`` sets the trials per condition
(default: the study's own, 144 per FETCH condition, 18 per PVD participant); trials
are grouped into simulated participants of 18, as the studies did. The differences the
thesis reports are checked against ours, each with its 95 % interval, and so are its
orderings. ``--person`` chooses the simulated person (realistic by default).
"""

from __future__ import annotations

import json

from rich.console import Console

from dialog.bounds import MAX_TRIALS
from dialog.commands import options
from dialog.commands.common import modalities_from
from dialog.display import text
from dialog.errors import UserError
from dialog.sim.cli import add_run_arguments, print_written, progress_bar, report_faults, workers_from
from dialog.sim.report import plot_participants
from dialog.sim.study import (
    ORDERING_RULE,
    VERDICT_RULE,
    check_claims,
    condition_trials,
    get_study,
    participant_groups,
    run_description,
    run_study,
    select,
)
from dialog.sim.tables import (
    CLAIM_HEADER,
    ORDERING_HEADER,
    STUDY_HEADER,
    claim_rows,
    ordering_rows,
    rich_table,
    study_markdown,
    study_rows,
)
from dialog.sim.traces import plot_one_trial, traces_path

NAME = "study"
HELP = "run a thesis study's conditions (fetch, pvd, kitchen) in simulation beside the thesis's figures"


def add_arguments(parser) -> None:
    parser.add_argument("study", metavar="STUDY", help="fetch, pvd or kitchen (chapter 3's context study)")
    parser.add_argument(
        "--trials",
        type=options.trials,
        metavar="N",
        help=f"trials per condition, at most {MAX_TRIALS:,} (default: the study's own)",
    )
    parser.add_argument("--seed", type=options.seed, default=0, help="random seed, 0 to 2**63-1 (default 0)")
    parser.add_argument("--conditions", metavar="NAMES", help="run only these conditions, a comma list")
    parser.add_argument(
        "--modalities",
        metavar="NAMES",
        help="the robot's modalities in every condition, a comma list; an installed one the domain lacks is "
        "added (default: the domain's)",
    )
    parser.add_argument("--markdown", action="store_true", help="print the tables as Markdown (docs/studies.md)")
    add_run_arguments(parser)


def run(args) -> int:
    if args.study == "kitchen":
        from dialog.sim.kitchen_report import run_command

        if args.modalities is not None:
            raise UserError("the kitchen study has no --modalities: its cells fix language and gesture")
        return run_command(args)
    study = get_study(args.study)
    conditions = select(study, options.parse_list_option(args.conditions))
    modalities = modalities_from(args.modalities, study.domain)
    total = sum(condition_trials(study, c, args.trials) for c in conditions)
    with progress_bar(total, f"study {study.name}") as advance:
        results = run_study(
            study,
            conditions,
            args.trials,
            args.seed,
            workers_from(args),
            args.executor,
            args.address,
            advance,
            person=args.person,
            modalities=modalities,
        )
    checks = check_claims(study, results)
    status = report_faults({k: v for r in results for k, v in r.trials.faults.items()})
    if args.json:
        print(json.dumps([condition_json(r) for r in results], indent=2), flush=True)
    elif args.markdown:
        print(study_markdown(study, results, checks), end="", flush=True)
    else:
        print_tables(study, results, checks)
    if args.plot:  # after the results: a plot that cannot be written (a full disk) does not take them with it
        plot(study, results, args.plot)
        if not (args.json or args.markdown):
            print_written(traces_path(args.plot), args.plot)
    return status


def print_tables(study, results, checks) -> None:
    console = Console(highlight=False)
    console.print(rich_table(STUDY_HEADER, study_rows(results), title=f"{study.description}: simulated and thesis"))
    console.print(text(run_description(study, results)))
    if checks:
        console.print()
        console.print(rich_table(CLAIM_HEADER, claim_rows(checks), title="differences the thesis reports"))
        console.print(text(VERDICT_RULE.replace("*", "")))
    orderings = ordering_rows(study, results)
    if orderings:
        console.print()
        console.print(rich_table(ORDERING_HEADER, orderings, title="orderings the thesis reports"))
        console.print(text(ORDERING_RULE))


def plot(study, results, path: str) -> None:
    """The participants of every condition, and one trial of the condition that asks most."""
    plot_participants(
        participant_groups(results), path, f"{study.name.upper()} study, simulated: accuracy and time per participant"
    )
    shown = max(results, key=lambda r: r.summary.mean_questions)
    label = (
        shown.condition.name if shown.condition.layout is None else f"{shown.condition.name}, {shown.condition.layout}"
    )
    plot_one_trial(shown.spec, path, f"{study.name.upper()} study, {label}")


def condition_json(result) -> dict:
    from dialog.model import enabled_feedback_configs
    from dialog.registry import default_registry

    c, spec = result.condition, result.spec
    domain, thesis = spec.loaded, c.thesis
    return {
        **result.summary.to_json(),
        "condition": c.name,
        "layout": c.layout or domain.layout_name(),
        "domain": domain.name,
        "policy": c.policy or domain.policy.name,
        "feedback": list(
            c.feedback if c.feedback is not None else enabled_feedback_configs(domain, default_registry())
        ),
        "modalities": list(spec.modalities if spec.modalities is not None else domain.modalities),
        "seed": spec.seed,
        "person": spec.person,
        "clock": spec.clock,
        "thesis_accuracy": thesis.accuracy,
        "thesis_time_s": thesis.time_s,
        "thesis_derived": thesis.derived,
    }
