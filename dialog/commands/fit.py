"""Estimate a domain's observation model from session logs and write the fitted domain file.

Every logged observation is read as the filter read it; each trial's desired item is its known
outcome (a simulated or instructed trial's ``desired``, or a pick the person did not correct),
and EM runs over the belief where it is unknown. Prints each parameter before and after with its
95 % interval (trial-clustered), and the held-out log-likelihood and pick accuracy before and
after; writes the input domain with the fitted values in place (docs/fitting.md).

Exit status: 0 when the fit was made from clean logs (a torn last line, which a killed session
leaves, is noted); 1 for a mistake that stops it, nothing written (a log of another domain,
layout or set of modalities, no session or no trial, an unknown or empty ``--params``, ``-o``
naming an input or a domain file, a plugin failing); 3 when it was made and written but damaged
lines (unreadable or out of place, as ``deixis replay`` finds them) ended their sessions' evidence
(each counted, the first named).
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import sys
from typing import TYPE_CHECKING

from dialog.commands import options
from dialog.commands.outputs import domain_file, not_a_domain, not_an_input, same_file
from dialog.display import count, safe
from dialog.domain import DomainError
from dialog.errors import UserError
from dialog.fit.output import MovedPaths, check_at
from dialog.fit.records import OUTCOMES

if TYPE_CHECKING:
    from dialog.fit.fitting import FitResult

NAME = "fit"
HELP = "learn the observation model's parameters from session logs; write the fitted domain"
SKIPPED = 3
fraction = options.Number(0.0, 0.9)


def add_arguments(parser) -> None:
    parser.add_argument("logs", nargs="+", metavar="LOG", help="session logs (deixis run --log, deixis simulate --log)")
    parser.add_argument("--domain", metavar="D", help="the domain to fit (default: the one the first log holds)")
    parser.add_argument("--layout", metavar="NAME", help="the layout (default: the first log's, or the domain's)")
    parser.add_argument(
        "--params", metavar="NAMES", help="a comma list of parameters to fit, e.g. gesture.sigma,look.w0 (default: all)"
    )
    parser.add_argument(
        "--holdout", type=fraction, default=0.2, metavar="FRACTION", help="trials held out, 0 to 0.9 (default 0.2)"
    )
    parser.add_argument(
        "--outcomes",
        choices=OUTCOMES,
        default="logged",
        help="logged: use the outcomes the logs know (default); em: treat every trial's item as unknown",
    )
    parser.add_argument(
        "--level", type=options.Number(0.5, 0.999), default=0.95, help="the intervals' confidence level (default 0.95)"
    )
    parser.add_argument("--seed", type=options.seed, default=0, help="the seed of the held-out split (default 0)")
    parser.add_argument("-o", "--output", required=True, metavar="FITTED.yaml", help="the fitted domain file to write")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")


def _modalities_note(logged: list[str], domain: list[str]) -> None:
    """Standard error says so when the logs ran with other modalities than the domain's own."""
    if set(logged) != set(domain):
        advice = (
            f"run the fitted file with --modalities {','.join(logged)} for the model that was fitted"
            if logged
            else "their robot perceived nothing, and no modality was fitted"
        )
        print(
            safe(
                f"deixis fit: the logs ran with --modalities {','.join(logged) or 'none'}, the domain has "
                f"{', '.join(domain) or 'none'}: {advice}"
            ),
            file=sys.stderr,
        )


def _distinct(logs: list[str]) -> list[str]:
    """The logs, each file once: one given twice would count its trials twice (a note says so)."""
    kept: list[str] = []
    for log in logs:
        twin = next((k for k in kept if k == log or same_file(k, log)), None)
        if twin is None:
            kept.append(log)
        else:
            print(safe(f"deixis fit: {log} is {twin}, given before; fitted once"), file=sys.stderr)
    return kept


def run(args) -> int:
    if importlib.util.find_spec("scipy") is None:  # the optimiser and the intervals' quantiles
        raise UserError(
            "deixis fit needs scipy, which is not installed: pip install 'deixis[fit]' (or pip install scipy)"
        )
    from dialog.fit.fitting import fit_logs
    from dialog.fit.output import fitted_text

    logs = _distinct(args.logs)
    for log in logs:
        not_an_input("-o", args.output, log, "one of the logs")
    if args.domain is not None:
        not_a_domain("-o", args.output, domain_file(args.domain), "the --domain file")
    params = options.parse_list_option(args.params)
    if params == []:
        raise UserError(f"--params {args.params!r} names no parameter (leave --params out to fit them all)")
    result = fit_logs(logs, args.domain, args.layout, params, args.holdout, args.outcomes, args.seed, args.level)
    not_a_domain("-o", args.output, result.evidence.file, "the domain file the logs were made with")
    header = [
        f"Fitted by deixis fit from {count(len(result.evidence.trials), 'trial')} of "
        f"{count(result.evidence.sessions, 'session')} in:",
        *(f"  {os.path.abspath(log)}" for log in logs),
        f"the logs' modalities (--modalities): {','.join(result.evidence.modalities) or 'none'}",
        f"domain {result.evidence.domain.name}, layout {result.evidence.layout}; fitted: "
        + (
            ", ".join(f"{s.name} = {_value(result, s.plugin, s.parameter.name):.6g}" for s in result.estimate.slots)
            or "nothing"
        ),
    ]
    try:
        text = fitted_text(result.evidence.text, _fitted(result), header, args.output, result.evidence.file)
    except DomainError as exc:
        raise UserError(_invalid(exc, result.evidence.file)) from None
    try:
        with open(args.output, "w", encoding="utf-8") as handle:
            handle.write(text)
    except OSError as exc:
        raise UserError(f"cannot write {args.output}: {exc.strerror}") from None
    _check_where_written(args.output, text, result.evidence.file)
    ev = result.evidence
    _modalities_note(ev.modalities, list(ev.domain.modalities))
    for note in [*result.problem.notes, *(f"{t}; skipped" for t in ev.torn)]:
        print(safe(f"deixis fit: {note}"), file=sys.stderr)
    if ev.skipped:
        their = "its session" if len(ev.skipped) == 1 else "their sessions"
        print(
            safe(
                f"deixis fit: {count(len(ev.skipped), 'damaged line')}: {their} skipped from the trial under way "
                f"(first: {ev.skipped[0]})"
            ),
            file=sys.stderr,
        )
    print(json.dumps(_json(result, args.output)) if args.json else _table(result, args.output))
    return SKIPPED if ev.skipped else 0


def _check_where_written(output: str, text: str, original: str) -> None:
    """The file as ``deixis validate`` reads it, from where it was written: a path relative to the
    domain's folder (a context model's counts) may not resolve there; then it is removed again."""
    try:
        check_at(text, output, original)
    except DomainError as exc:
        os.remove(output)
        raise UserError(_invalid(exc, original)) from None


def _invalid(exc: DomainError, original: str) -> str:
    """One line: the first problem, with the hint on where relative paths start when it is one."""
    if isinstance(exc, MovedPaths):
        return (
            f"{exc.problems[0]}: the fitted domain's relative paths start at its own folder; write it beside "
            f"{original} (or copy what it refers to); nothing written"
        )
    return f"{exc.problems[0]}: the fitted domain would not validate; nothing written"


def _value(result: FitResult, plugin: str, name: str) -> float:
    return result.estimate.values[plugin][name]


def _fitted(result: FitResult) -> dict[tuple[str, str, str], float]:
    return {s.key: _value(result, s.plugin, s.parameter.name) for s in result.estimate.slots}


def _json(result: FitResult, output: str) -> dict:
    ev = result.evidence
    return {
        "domain": ev.domain.name,
        "layout": ev.layout,
        "sessions": ev.sessions,
        "trials": len(ev.trials),
        "known_outcomes": ev.known,
        "fitted_trials": result.fitted_trials,
        "parameters": {
            s.name: {
                "before": result.problem.start[s.plugin][s.parameter.name],
                "after": _value(result, s.plugin, s.parameter.name),
                "interval": result.intervals.get(s.name),
            }
            for s in result.estimate.slots
        },
        "level": result.level,
        "no_evidence": [s.name for s in result.estimate.unmoved],
        "em_rounds": result.estimate.rounds,
        "heldout": {
            "trials": result.after.trials,
            "known": result.after.known,
            "log_likelihood": [_finite(result.before.log_likelihood), _finite(result.after.log_likelihood)],
            "accuracy": [result.before.accuracy, result.after.accuracy],
        },
        "skipped_lines": len(ev.skipped),
        "torn_lines": len(ev.torn),
        "output": output,
    }


def _finite(value: float) -> float | None:
    """JSON has no NaN: a score of no trials is null."""
    return value if math.isfinite(value) else None


def _percent(value: float | None) -> str:
    return "n/a" if value is None else f"{100 * value:.1f} %"


def _table(result: FitResult, output: str) -> str:
    ev = result.evidence
    held = result.after.trials
    lines = [
        f"fit of {ev.domain.name} (layout {ev.layout or '—'}): {count(len(ev.trials), 'trial')} in "
        f"{count(ev.sessions, 'session')}, "
        f"{ev.known:,} with a known outcome{' (not used: --outcomes em)' if result.outcomes == 'em' else ''}; "
        f"{result.fitted_trials:,} fitted, {held:,} held out; "
        f"EM rounds {result.estimate.rounds}",
        f"  {'parameter':<22} {'before':>10} {'after':>10}   {100 * result.level:g} % interval",
    ]
    for s in result.estimate.slots:
        ci = result.intervals.get(s.name)
        shown = "—" if ci is None else f"[{ci[0]:.4g}, {ci[1]:.4g}]"
        before, after = result.problem.start[s.plugin][s.parameter.name], _value(result, s.plugin, s.parameter.name)
        lines.append(f"  {s.name:<22} {before:>10.4g} {after:>10.4g}   {shown}")
    if result.estimate.unmoved:
        names = ", ".join(s.name for s in result.estimate.unmoved)
        lines.append(f"  no evidence in the logs (kept): {names}")
    edge = [s.name for s in result.estimate.slots if s.name in result.estimate.at_bound]
    if edge:  # e.g. arrival probabilities from a robot that picked before the person spoke
        lines.append(
            f"  at the edge of the allowed range: {', '.join(edge)}; a robot planning with such values may "
            "never wait or ask (docs/fitting.md, 'The payoff'): --params can leave them out"
        )
    if held:
        b, a = result.before, result.after
        lines.append(
            f"held out ({count(held, 'trial')}, {a.known:,} known): log-likelihood a trial {b.log_likelihood:.3f} → "
            f"{a.log_likelihood:.3f}; pick accuracy {_percent(b.accuracy)} → {_percent(a.accuracy)}"
        )
    lines.append(f"wrote {output}")
    return "\n".join(safe(line) for line in lines)
