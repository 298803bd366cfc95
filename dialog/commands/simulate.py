"""Run trials against a simulated person and report accuracy (95 % Wilson interval), time and questions.

Trials cycle through the desired items evenly, as the user studies did; each trial's
randomness comes from the seed and its index alone, so the same seed gives the same
numbers whatever ``--workers``. The person (``--person``, realistic by default) and its
parameters are the domain's ``simulation`` section (docs/simulation.md).
"""

from __future__ import annotations

import json
import sys

from rich.console import Console

from dialog.bounds import MAX_TRIALS
from dialog.commands import options
from dialog.commands.common import add_model_arguments, add_policy_arguments, spec_from
from dialog.display import markup, safe, styled, text
from dialog.sim.cli import add_run_arguments, print_written, progress_bar, report_faults, workers_from
from dialog.sim.people import unmade_modalities
from dialog.sim.report import participant_size, participants, plot_participants, summarise
from dialog.sim.runner import RunSpec, run_trials, worker_for
from dialog.sim.tables import SUMMARY_HEADER, rich_table, summary_cells
from dialog.sim.traces import plot_one_trial, traces_path
from dialog.sim.trial import CLOCK_TEXT, CLOCKS

NAME = "simulate"
HELP = "run trials against a simulated person; print accuracy, time and questions"


def add_arguments(parser) -> None:
    add_model_arguments(parser)
    add_policy_arguments(parser)
    parser.add_argument(
        "--trials", type=options.trials, required=True, metavar="N", help=f"how many trials (at most {MAX_TRIALS:,})"
    )
    add_run_arguments(parser)
    parser.add_argument(
        "--clock",
        choices=CLOCKS,
        default="start",
        help="what a trial's time counts from: start (the end of the countdown, as FETCH's study timed it; the "
        "robot takes in everything) or heard (the first word the robot hears, before which it takes nothing in, "
        "as PVD's study ran: 7.4.3); default start",
    )
    parser.add_argument(
        "--log",
        metavar="FILE",
        help="append every trial to FILE as a session log (replay and fit read it; trials run in this process)",
    )


def run(args) -> int:
    spec = RunSpec.of(spec_from(args), person=args.person, clock=args.clock)
    worker = worker_for(spec)
    model, domain = worker.model, spec.domain
    for name in unmade_modalities(model, worker.config):
        kinds = "/".join(model.reads[name])
        print(
            safe(
                f"deixis: note: the simulated person makes no {kinds} (simulation.{kinds}.enabled is false), "
                f"but the robot plans for modality {name} at every step, as the thesis's robots did, and may "
                f"wait for it: track it (simulation.{kinds}.enabled: true) or leave {name} out (--modalities)"
            ),
            file=sys.stderr,
        )
    with progress_bar(args.trials, markup(f"simulate {domain.name}")) as advance:
        if args.log:
            from dialog.sim.log import run_logged

            if args.workers not in (None, 1) or args.executor != "local":
                print("deixis: warning: --log runs the trials in this process, one after another", file=sys.stderr)
            trials = run_logged(spec, args.trials, args.log, progress=advance)
        else:
            trials = run_trials(spec, args.trials, workers_from(args), args.executor, args.address, advance)
    summary = summarise(trials, model.world.n)
    policy = args.policy or domain.policy.name
    status = report_faults(trials.faults)
    if args.json:
        described = model.describe()
        faults = {"plugin_faults": {f.label: f.message for f in trials.faults.values()}} if trials.faults else {}
        settings = {"policy": policy, "seed": args.seed, "person": args.person, "clock": args.clock}
        settings["engine"] = trials.engine
        print(json.dumps({**summary.to_json(), **described, **settings, **faults}), flush=True)
    else:
        print_table(args, model, summary, policy, trials.engine)
    if args.plot:  # after the results: a plot that cannot be written (a full disk) does not take them with it
        label = f"{policy}, {model.world.layout_name}" if model.world.layout_name else policy
        groups = {label: participants(trials, participant_size(model.world.n))}
        plot_participants(groups, args.plot, safe(f"{domain.name}: accuracy and time per simulated participant"))
        plot_one_trial(spec, args.plot, safe(f"{domain.name}, {label}"))
        if not args.json:
            print_written(traces_path(args.plot), args.plot)
    return status


def print_table(args, model, summary, policy: str, engine: str) -> None:
    console = Console(highlight=False)
    kinds = ", ".join(model.feedback_kinds) or "none"
    console.print(
        styled(
            (model.domain.name, "bold"),
            f" · layout {model.world.layout_name or '—'} · policy {policy} · feedback {kinds} · seed {args.seed}",
        )
    )
    console.print(rich_table(SUMMARY_HEADER, [summary_cells(summary)]))
    lockstep = "; run in lockstep (the per-trial runner's results in distribution)" if engine == "lockstep" else ""
    console.print(text(f"the {args.person} person (docs/simulation.md); {CLOCK_TEXT[args.clock]}{lockstep}"))
