"""What is fitted: each plugin's parameters, their terms over the logged trials, and the total
log-likelihood ``L[t, i] = log Pr(trial t's observations | i_d = i)`` at any values (eq. 4.3, 7.1:
the parts of an observation are independent given the state, so the modalities' terms add).

Every call into a plugin (``fit_parameters``, ``fit_terms``, ``fitted_interpretation``, a terms'
``log_likelihood``) is guarded as the filter guards its calls (``dialog.guard``). A plugin whose
``fit_parameters`` or ``fit_terms`` raises is named once (``Problem.notes``) and left out, and the
fit goes on without it; one that raises or returns something unusable (the wrong shape, NaN)
while the fit evaluates it stops the fit with one line naming it (``FitFault``): a fit that
quietly dropped a modality halfway would be of another model.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dialog.errors import UserError
from dialog.fit.records import Evidence
from dialog.fit.terms import FitParameter, Records, Terms
from dialog.guard import PluginFault, PluginFaults
from dialog.modality import CompileContext
from dialog.model import DialogModel, default_config, plugin_config

Values = dict[str, dict[str, float]]  # plugin -> parameter -> value


@dataclass(frozen=True)
class Slot:
    """One fitted parameter: its plugin (a modality or a feedback kind) and its bounds."""

    plugin: str
    section: str  # "modalities" or "feedback": where it lives in the domain file
    parameter: FitParameter

    @property
    def name(self) -> str:
        return f"{self.plugin}.{self.parameter.name}"

    @property
    def key(self) -> tuple[str, str, str]:
        return (self.section, self.plugin, self.parameter.name)


class FitFault(Exception):
    """A plugin failed while being fitted; ``plugin`` names it."""

    def __init__(self, plugin: str, message: str):
        super().__init__(message)
        self.plugin = plugin


@dataclass
class Problem:
    """The plugins being fitted over one evidence, and everything needed to evaluate them."""

    model: DialogModel
    slots: list[Slot]
    start: Values  # the domain's values of every fitted plugin's parameters
    terms: dict[str, Terms]  # modality -> its terms
    feedback_plugins: dict[str, tuple[Any, Any]]  # kind -> (plugin, config), kinds with fitted parameters
    count: int  # trials
    faults: PluginFaults = field(default_factory=PluginFaults)
    notes: list[str] = field(default_factory=list)  # plugins left out, and why
    _fixed: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def _call(self, plugin: str, fn, *args: Any) -> Any:
        try:
            return self.faults.call(plugin, fn, *args)
        except PluginFault as fault:
            raise FitFault(plugin, str(fault)) from None

    def interpretations(self, values: Values) -> dict[str, np.ndarray]:
        out = {}
        for kind, compiled in self.model.feedback.items():
            if kind in self.feedback_plugins and values.get(kind):
                plugin, config = self.feedback_plugins[kind]
                matrix = np.asarray(
                    self._call(kind, plugin.fitted_interpretation, config, self.model.world, values[kind]), dtype=float
                )
                n = self.model.world.n
                if matrix.shape != (n, n) or not np.all(np.isfinite(matrix)):
                    raise FitFault(kind, f"fitted_interpretation returned an unusable {matrix.shape} matrix")
                out[kind] = matrix
            else:
                out[kind] = compiled.interpretation
        return out

    def free(self, name: str) -> bool:
        """Whether modality ``name``'s log-likelihood changes with the fitted parameters."""
        if any(s.plugin == name for s in self.slots):
            return True
        return bool(self.feedback_plugins) and self.uses_feedback(name)

    def modality(self, name: str, values: Values, interpretations: Mapping[str, np.ndarray]) -> np.ndarray:
        """One modality's (trials, n) log-likelihood at ``values`` (computed once if it is not free)."""
        if not self.free(name) and name in self._fixed:
            return self._fixed[name]
        result = self._call(name, self.terms[name].log_likelihood, values.get(name, {}), interpretations)
        result = np.asarray(result, dtype=float)
        if result.shape != (self.count, self.model.world.n) or np.isnan(result).any() or np.isposinf(result).any():
            raise FitFault(name, f"fit terms returned an unusable log-likelihood (shape {result.shape}, or NaN)")
        if not self.free(name):
            self._fixed[name] = result
        return result

    def total(self, values: Values, names: Sequence[str] | None = None) -> np.ndarray:
        """The sum of the modalities' log-likelihoods (those in ``names``, else all)."""
        interpretations = self.interpretations(values)
        total = np.zeros((self.count, self.model.world.n))
        for name in self.terms if names is None else names:
            total += self.modality(name, values, interpretations)
        return total

    def uses_feedback(self, name: str) -> bool:
        return bool(getattr(self.terms[name], "uses_feedback", True))


def _config(model: DialogModel, kind: str, name: str) -> tuple[Any, Any]:
    plugin = model.registry.get(kind, name)
    section = model.domain.modalities if kind == "modality" else model.domain.feedback
    if name in section:
        return plugin, plugin_config(
            plugin, section[name], f"{'modalities' if kind == 'modality' else 'feedback'}.{name}"
        )
    return plugin, default_config(plugin, name)


def records_of(evidence: Evidence, name: str, n: int) -> Records:
    trials = evidence.trials
    return Records(
        [t.groups.get(name, []) for t in trials],
        n,
        [t.epochs.get(name, []) for t in trials],
        [t.openers for t in trials],
    )


def fittable(model: DialogModel, faults: PluginFaults, notes: list[str]) -> list[Slot]:
    """Every parameter the model's modalities and feedback kinds say they can fit."""
    slots = []
    for kind, section, names in (
        ("modality", "modalities", model.modalities),
        ("feedback", "feedback", model.feedback),
    ):
        for name in names:
            plugin, config = _config(model, kind, name)
            try:
                declared = faults.call(name, plugin.fit_parameters, config)
                parameters = [p for p in declared if isinstance(p, FitParameter)]
            except PluginFault as fault:
                notes.append(f"plugin {name}: fit_parameters {fault}; not fitted")
                continue
            slots += [Slot(name, section, p) for p in parameters]
    return slots


def choose(slots: list[Slot], wanted: Sequence[str] | None) -> list[Slot]:
    """The slots ``--params`` names (``gesture.sigma`` or ``modalities.gesture.sigma``), or all."""
    if wanted is None:
        return slots
    by_name = {s.name: s for s in slots} | {f"{s.section}.{s.name}": s for s in slots}
    unknown = [w for w in wanted if w not in by_name]
    if unknown:
        known = ", ".join(s.name for s in slots) or "none"
        raise UserError(f"--params: unknown parameter {unknown[0]!r} (this model can fit: {known})")
    chosen = {by_name[w].name: by_name[w] for w in wanted}
    return list(chosen.values())


def build(model: DialogModel, evidence: Evidence, wanted: Sequence[str] | None) -> Problem:
    """The problem of fitting ``wanted`` (None: every fittable parameter) to ``evidence``: every
    modality's terms (those not fitted stay at the domain's values: they still tell EM which
    item a trial was about), the chosen parameters free."""
    faults, notes = PluginFaults(), list[str]()
    declared = fittable(model, faults, notes)
    slots = choose(declared, wanted)
    start: Values = {}
    for slot in declared:
        kind = "modality" if slot.section == "modalities" else "feedback"
        config = _config(model, kind, slot.plugin)[1]
        start.setdefault(slot.plugin, {})[slot.parameter.name] = float(getattr(config, slot.parameter.name))
    context = CompileContext(model.world, model.feedback)
    terms: dict[str, Terms] = {}
    for name in model.modalities:
        plugin, config = _config(model, "modality", name)
        try:
            terms[name] = faults.call(
                name, plugin.fit_terms, config, context, records_of(evidence, name, model.world.n)
            )
        except PluginFault as fault:
            notes.append(f"plugin {name}: fit_terms {fault}; left out of the fit")
    lost = {s.plugin for s in slots if s.section == "modalities" and s.plugin not in terms}
    slots = [s for s in slots if s.plugin not in lost]
    fitted_kinds = {s.plugin for s in slots if s.section == "feedback"}
    feedback_plugins = {kind: _config(model, "feedback", kind) for kind in fitted_kinds}
    return Problem(model, slots, start, terms, feedback_plugins, len(evidence.trials), faults, notes)
