"""95 % confidence intervals: trial-clustered sandwich (Huber–White) standard errors.

Why not the observed Fisher information alone: the model multiplies every ray as independent
(eq. 3.2), but a tracker's frames within a trial are not (a held gesture keeps its aim, a fixation
its offset; docs/simulation.md), so the information of 30 frames is far less than 30 frames' worth
and ``H⁻¹`` would give intervals far too narrow. Trials are independent of each other, so the
sandwich ``V = H⁻¹ B H⁻¹`` with ``H`` the Hessian of the observed-data log-likelihood and ``B =
Σ_t g_t g_tᵀ`` the outer products of each trial's score (White 1982; Liang & Zeger 1986) is right
whatever the dependence within a trial, and reduces to ``H⁻¹`` when the model is right. It is one
fit, where a bootstrap would be hundreds. Derivatives are central differences on the parameters'
real-line scale (``dialog.fit.estimate``), where the likelihood is closer to quadratic; the
interval ``z ± 1.96·se`` is mapped back, so it stays within the parameter's bounds (asymmetric).
``B`` is scaled by ``T / (T − 1)`` for T trials. Correlation across a person's trials (the
realistic person's lasting offsets, docs/simulation.md) is not covered: those intervals are
too narrow.
"""

from __future__ import annotations

import numpy as np

from dialog.fit.estimate import Estimate, free_bounds, from_free, observed, to_free, values_at
from dialog.fit.problem import Problem, Slot

Z95 = 1.959963984540054
STEP = 1e-4
MIN_TRIALS = 5  # fewer trials informing a parameter give no interval (B would rest on too few clusters)
AT_BOUND = 18.0  # on the real-line scale: within about 1e-8 of a bound's width from it


def intervals(
    problem: Problem, estimate: Estimate, desired: np.ndarray, rows: np.ndarray
) -> dict[str, tuple[float, float] | None]:
    """Each fitted parameter's 95 % interval by name; None for one at a bound of its range (no
    two-sided interval: the others' are computed with it held there) or where the curvature
    says nothing."""
    out: dict[str, tuple[float, float] | None] = {s.name: None for s in estimate.slots}
    z_all = np.array([to_free(s, estimate.values[s.plugin][s.parameter.name]) for s in estimate.slots])
    inside = [j for j, s in enumerate(estimate.slots) if not _at_bound(s, z_all[j])]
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
        low, high = from_free(slot, z[j] - Z95 * se), from_free(slot, z[j] + Z95 * se)
        out[slot.name] = (min(low, high), max(low, high))
    return out


def _at_bound(slot: Slot, z: float) -> bool:
    low, high = free_bounds(slot)
    margin = 10 * STEP
    return (low is not None and z - low < margin) or (high is not None and high - z < margin) or abs(z) > AT_BOUND
