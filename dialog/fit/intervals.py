"""Confidence intervals (95 % by default): trial-clustered sandwich (Huber–White) standard errors.

Why not the observed Fisher information alone: the model multiplies every ray as independent
(eq. 3.2), but a tracker's frames within a trial are not (a held gesture keeps its aim, a fixation
its offset; docs/simulation.md), so the information of 30 frames is far less than 30 frames' worth
and ``H⁻¹`` would give intervals far too narrow. Trials are independent of each other, so the
sandwich ``V = H⁻¹ B H⁻¹`` with ``H`` the Hessian of the observed-data log-likelihood and ``B =
Σ_t g_t g_tᵀ`` the outer products of each trial's score (White 1982; Liang & Zeger 1986) is right
whatever the dependence within a trial, and reduces to ``H⁻¹`` when the model is right. It is one
fit, where a bootstrap would be hundreds. Derivatives are central differences on the parameters'
real-line scale (``dialog.fit.estimate``), where the likelihood is closer to quadratic; the
interval ``z ± 1.96·se`` (at 95 %) is mapped back, so it stays within the parameter's bounds (asymmetric).
``B`` is scaled by ``T / (T − 1)`` for T trials. Correlation across a person's trials (the
realistic person's lasting offsets, docs/simulation.md) is not covered: those intervals are
too narrow.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import chi2, norm

from dialog.fit.estimate import Estimate, from_free, observed, to_free, values_at
from dialog.fit.problem import Problem, Slot

STEP = 1e-4
MIN_TRIALS = 5  # fewer trials informing a parameter give no interval (B would rest on too few clusters)


def intervals(
    problem: Problem, estimate: Estimate, desired: np.ndarray, rows: np.ndarray, level: float = 0.95
) -> dict[str, tuple[float, float] | None]:
    """Each fitted parameter's 95 % interval by name: the sandwich's, or for one at a bound of its
    range a one-sided likelihood-ratio interval (the others' are computed with it held there);
    None where the curvature says nothing."""
    out: dict[str, tuple[float, float] | None] = {s.name: None for s in estimate.slots}
    z_all = np.array([to_free(s, estimate.values[s.plugin][s.parameter.name]) for s in estimate.slots])
    inside = [j for j, s in enumerate(estimate.slots) if s.name not in estimate.at_bound]
    for j, slot in enumerate(estimate.slots):
        if j not in inside and _informed(problem, estimate, slot, desired, rows) >= MIN_TRIALS:
            out[slot.name] = _one_sided(problem, estimate, slot, desired, rows, level)
    if not inside:
        return out
    slots = [estimate.slots[j] for j in inside]
    z = z_all[inside]
    k = len(z)
    eye = np.eye(k) * STEP

    def trial_values(at: np.ndarray) -> np.ndarray:
        values = values_at(problem, estimate.values, slots, at)
        return observed(problem.total(values)[rows], desired[rows])

    def scores(at: np.ndarray) -> np.ndarray:  # (trials, k) per-trial gradients
        return np.stack([(trial_values(at + eye[j]) - trial_values(at - eye[j])) / (2 * STEP) for j in range(k)], 1)

    g = scores(z)
    hessian = np.stack([(scores(z + eye[j]).sum(0) - scores(z - eye[j]).sum(0)) / (2 * STEP) for j in range(k)])
    hessian = (hessian + hessian.T) / 2
    count = len(rows)
    meat = g.T @ g * (count / max(count - 1, 1))
    try:
        bread = np.linalg.inv(-hessian)
    except np.linalg.LinAlgError:
        return out
    covariance = bread @ meat @ bread
    informed = (np.abs(g) > 1e-12).sum(axis=0)  # trials whose score moves with each parameter
    for j, slot in enumerate(slots):
        if informed[j] < MIN_TRIALS or not (
            bread[j, j] > 0 and np.isfinite(covariance[j, j]) and covariance[j, j] >= 0
        ):
            continue
        se = float(np.sqrt(covariance[j, j]))
        quantile = float(norm.ppf(0.5 + level / 2))
        low, high = from_free(slot, z[j] - quantile * se), from_free(slot, z[j] + quantile * se)
        out[slot.name] = (min(low, high), max(low, high))
    return out


def _informed(problem: Problem, estimate: Estimate, slot: Slot, desired: np.ndarray, rows: np.ndarray) -> int:
    """How many trials' log-likelihood moves with ``slot``'s value (as ``informed`` counts them)."""
    z = to_free(slot, estimate.values[slot.plugin][slot.parameter.name])

    def trial_values(at: float) -> np.ndarray:
        values = values_at(problem, estimate.values, [slot], np.array([at]))
        return observed(problem.total(values)[rows], desired[rows])

    return int((np.abs(trial_values(z + STEP) - trial_values(z - STEP)) > 1e-12).sum())


def _one_sided(problem: Problem, estimate: Estimate, slot: Slot, desired: np.ndarray, rows: np.ndarray, level: float):
    """For an estimate at a bound of its range (every answer right: p_rc = 1), where no two-sided
    interval exists: the values from the bound inwards whose log-likelihood is within
    ``χ²₁(2·level − 1)/2`` of the best, the others held at their estimates (a one-sided bound at
    ``level`` by the likelihood ratio). None when it reaches the other bound."""
    best = float(np.sum(observed(problem.total(estimate.values)[rows], desired[rows])))
    threshold = float(chi2.ppf(2 * level - 1, 1)) / 2
    here = estimate.values[slot.plugin][slot.parameter.name]
    p = slot.parameter
    other = p.low if abs(here - p.high) < abs(here - p.low) else p.high

    def drop(value: float) -> float:
        values = values_at(problem, estimate.values, [slot], np.array([to_free(slot, value)]))
        return best - float(np.sum(observed(problem.total(values)[rows], desired[rows]))) - threshold

    if drop(other) <= 0:
        return None
    near, far = here, other
    for _ in range(60):  # bisection on the value between the estimate and the other bound
        middle = (near + far) / 2
        near, far = (middle, far) if drop(middle) <= 0 else (near, middle)
    return (min(here, near), max(here, near))
