"""The payoff study of docs/fitting.md: does fitting the robot's model to a person help it?

A simulated person unlike the robot's defaults (the realistic one, docs/simulation.md) does
``--trials`` trials against the robot with the domain's defaults; then the robot's model is fitted
to logs of its first 50 and first 500 trials with that person (``deixis simulate --log``, seed
``--seed``), and each fitted domain does the same evaluation trials again (seed ``--seed + 1``,
so no evaluated trial was fitted). Accuracy with its 95 % Wilson interval, mean time and
questions per trial for each; ``--plot`` draws accuracy against time per simulated participant
(figure 4.6's form) for the three.

    python -m dialog.fit.payoff fetch --layout ambiguous --plot docs/fitting.png
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from dialog.domain.load import parse_domain
from dialog.fit.fitting import fit_logs
from dialog.fit.output import fitted_text
from dialog.sim.log import run_logged
from dialog.sim.report import participant_size, participants, plot_participants, summarise
from dialog.sim.runner import RunSpec, run_trials
from dialog.spec import ModelSpec


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m dialog.fit.payoff", description=__doc__)
    parser.add_argument("domain")
    parser.add_argument("--layout")
    parser.add_argument("--person", default="realistic")
    parser.add_argument("--trials", type=int, default=1000, help="evaluation trials per condition")
    parser.add_argument("--fit", default="50,500", help="the numbers of logged trials to fit on")
    parser.add_argument("--params", help="the parameters to fit, a comma list (default: all)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--plot", metavar="FILE.png")
    args = parser.parse_args(argv)
    file, text = ModelSpec(args.domain).source
    domain = parse_domain(text, file)
    conditions = {"defaults": domain}
    fitted_values = {}
    with tempfile.TemporaryDirectory() as folder:
        for size in (int(n) for n in args.fit.split(",")):
            log = str(Path(folder) / f"fit{size}.jsonl")
            run_logged(RunSpec(domain, args.layout, seed=args.seed, person=args.person), size, log, (file, text))
            result = fit_logs([log], params=args.params.split(",") if args.params else None, holdout=0.0)
            slots = result.estimate.slots
            values = {s.key: result.estimate.values[s.plugin][s.parameter.name] for s in slots}
            conditions[f"fitted on {size}"] = parse_domain(fitted_text(text, values, [], file), file)
            fitted_values[f"fitted on {size}"] = {s.name: values[s.key] for s in slots}
    groups = {}
    print("| robot's model | accuracy [95 % CI] | time (s) | questions | fitted values |")
    print("|---|---|---|---|---|")
    for name, model_domain in conditions.items():
        spec = RunSpec(model_domain, args.layout, seed=args.seed + 1, person=args.person)
        trials = run_trials(spec, args.trials, workers=1)
        n = len(model_domain.items)
        s = summarise(trials, n)
        low, high = s.accuracy_ci95
        shown = ", ".join(f"{k} {v:.3g}" for k, v in fitted_values.get(name, {}).items()) or "the domain's"
        print(
            f"| {name} | {100 * s.accuracy:.1f} % [{100 * low:.1f}, {100 * high:.1f}] | "
            f"{s.mean_time_s:.2f} ± {s.sd_time_s:.2f} | {s.mean_questions:.2f} | {shown} |"
        )
        groups[name] = participants(trials, participant_size(n))
    if args.plot:
        where = f"{domain.name}{', ' + args.layout if args.layout else ''}, the {args.person} person"
        plot_participants(groups, args.plot, f"{where}: the robot's defaults and fitted models")
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
