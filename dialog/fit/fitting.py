"""``deixis fit`` end to end: the logs' evidence, the estimate, its intervals, the held-out scores."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from dialog.errors import UserError
from dialog.fit import heldout
from dialog.fit.estimate import Estimate, fit
from dialog.fit.intervals import intervals
from dialog.fit.problem import FitFault, Problem, build
from dialog.fit.records import OUTCOMES, Evidence, ForeignLog, header_domain, read_evidence
from dialog.model import DialogModel, compile_model, enabled_feedback_configs
from dialog.registry import default_registry
from dialog.session.log import read_lines
from dialog.spec import ModelSpec


@dataclass
class FitResult:
    evidence: Evidence
    problem: Problem
    estimate: Estimate
    intervals: dict[str, tuple[float, float] | None]
    before: heldout.Score
    after: heldout.Score
    fitted_trials: int
    level: float
    outcomes: str


def _first_header(path: str) -> tuple[dict, str]:
    damaged = None  # the first line that could not be read, which may have been the header
    for line in read_lines(path):
        if line.kind == "session":
            assert line.record is not None
            return line.record, f"{path}:{line.number}"
        if line.problem is not None and damaged is None:
            damaged = f"{path}:{line.number}: {line.problem}"
    if damaged is not None:
        raise ForeignLog(f"no session in the log that can be read (first: {damaged})")
    raise ForeignLog(f"{path}: no session in the log (not a session log, or empty)")


def evidence_of(
    paths: Sequence[str], domain: str | None, layout: str | None, registry: Any = None
) -> tuple[Evidence, DialogModel]:
    """The evidence of every log, for ``domain`` (a file or shipped name; None: the first log's own)."""
    record, where = _first_header(paths[0])
    header, logged = header_domain(record, where, registry)
    if domain is not None:
        spec = ModelSpec(domain, layout)
        base, (file, text) = spec.loaded, spec.source
        layout = base.layout_name(layout)
    else:
        base, file, text = logged, header.domain_location or where, header.domain_text
        layout = header.layout if layout is None else layout
    registry = registry or default_registry()
    # the kinds the log used and those the domain enables (one it switches off may need what it lacks: positions)
    kinds = [*header.feedback, *enabled_feedback_configs(base, registry)]
    evidence = Evidence(base, text, file, layout, list(dict.fromkeys(kinds)), list(header.modalities))
    installed = [k for k in evidence.feedback if registry.has("feedback", k)]
    model = compile_model(base, layout, installed, registry, evidence.modalities)
    read_evidence(list(paths), model, evidence)
    return evidence, model


def fit_logs(
    paths: Sequence[str],
    domain: str | None = None,
    layout: str | None = None,
    params: Sequence[str] | None = None,
    holdout: float = 0.2,
    outcomes: str = "logged",
    seed: int = 0,
    level: float = 0.95,
    registry: Any = None,
) -> FitResult:
    """Fit ``params`` (None: every parameter the model's plugins declare) to the logs at ``paths``."""
    if outcomes not in OUTCOMES:
        raise UserError(f"unknown outcomes {outcomes!r} (known: {', '.join(OUTCOMES)})")
    evidence, model = evidence_of(paths, domain, layout, registry)
    if not evidence.trials:
        damaged = f"; the first damaged line, {evidence.skipped[0]}" if evidence.skipped else ""
        raise UserError(f"{paths[0]}: no trial with observations in the logs: nothing to fit{damaged}")
    problem = build(model, evidence, params)
    desired = np.array([-1 if t.desired is None or outcomes == "em" else t.desired for t in evidence.trials])
    rows, held = heldout.split(len(evidence.trials), holdout, seed)
    try:
        estimate = fit(problem, desired, rows)
        found = intervals(problem, estimate, desired, rows, level)
        before = heldout.score(problem.total(problem.start)[held], desired[held])
        after = heldout.score(problem.total(estimate.values)[held], desired[held])
    except FitFault as fault:
        raise UserError(f"plugin {fault.plugin}: {fault} while fitting; nothing written") from None
    return FitResult(evidence, problem, estimate, found, before, after, len(rows), level, outcomes)
