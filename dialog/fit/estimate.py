"""Maximum likelihood with the known outcomes, and EM over the desired item where it is unknown.

With ``L_m[t, i]`` modality m's log-likelihood of trial t's observations given ``i_d = i`` (a
trial's i_d is fixed, 4.3.1, and the modalities' parts are independent given it, eq. 4.3, 7.1),
the complete-data log-likelihood is ``Σ_t Σ_m L_m[t, d_t]``. Where ``d_t`` is known it is used;
where it is not, EM (Dempster, Laird & Rubin 1977) alternates

- E: ``q_t(i) ∝ π(i) exp(Σ_m L_m[t, i])``, the posterior over the trial's item under the current
  values (π uniform: the belief every trial starts from with the static transition);
- M: for each group of parameters that enter the same terms (a modality's own; the feedback
  kinds' with the modalities that read answers), maximise ``Σ_t Σ_i q_t(i) Σ_{m ∈ group} L_m[t, i]``,

each step raising the observed-data log-likelihood ``Σ_t log Σ_i π(i) exp(L[t, i])``, until it
rises by less than ``TOLERANCE`` a trial. Each M step searches the parameters mapped to the real line (``_scale``: a
logistic map for a probability, a log axis for a scale such as σ), so a probability never
leaves [0, 1]: one-dimensional bounded searches first, then L-BFGS-B jointly. A probability whose
maximum is 0 or 1 is written as 0.001 or 0.999: a model that calls an observation impossible makes
the filter refuse it when it comes. A parameter whose terms do not move when it changes has
no evidence in the logs: it is left at the domain's value and reported so.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize, minimize_scalar
from scipy.special import expit, logit, logsumexp

from dialog.fit.problem import Problem, Slot, Values

TOLERANCE = 1e-7  # nats a trial
MAX_ROUNDS = 200
EDGE = 1e-9  # how close to a bound the unit interval goes
Z_LIMIT = 25.0
PROBABILITY_MARGIN = 1e-3  # a fitted probability stays this far (of its range) from 0 and 1


def _scale(slot: Slot) -> str:
    """How a parameter maps to the real line: ``logit`` for a probability-like [0, 1], ``log`` for a
    scale (a positive low; or shifted to start at ``low``, as w0's 0), ``none`` for an unbounded one.
    A scale is searched on a log axis, where the likelihood of a σ is far from flat on either side."""
    p = slot.parameter
    if math.isinf(p.low):
        return "none"
    if p.low <= 0 and not math.isinf(p.high) and p.high - p.low <= 1.0:
        return "logit"
    return "log"


def _shift(slot: Slot) -> float:
    """A log axis starts a hair before ``low`` when ``low`` may be reached (0 for w0)."""
    p = slot.parameter
    return 0.0 if p.low > 0 else 1e-6 * (1.0 if math.isinf(p.high) else max(p.high - p.low, 1.0))


def to_free(slot: Slot, value: float) -> float:
    p, scale = slot.parameter, _scale(slot)
    value = p.clip(value)
    if scale == "none":
        return value
    if scale == "log":
        return math.log(value - p.low + _shift(slot)) if p.low <= 0 else math.log(value)
    u = min(max((value - p.low) / (p.high - p.low), EDGE), 1 - EDGE)
    return float(logit(u))


def from_free(slot: Slot, z: float) -> float:
    p, scale = slot.parameter, _scale(slot)
    if scale == "none":
        return z
    if scale == "log":
        return p.clip(math.exp(z) + p.low - _shift(slot) if p.low <= 0 else math.exp(z))
    return float(p.low + (p.high - p.low) * expit(z))


def free_bounds(slot: Slot) -> tuple[float | None, float | None]:
    """The search interval on the real line."""
    scale = _scale(slot)
    if scale == "logit":
        return (-Z_LIMIT, Z_LIMIT)
    if scale == "none":
        return (None, None)
    p = slot.parameter
    high = None if math.isinf(p.high) else to_free(slot, p.high)
    return (to_free(slot, p.low), high)


def _near_bound(slot: Slot, value: float) -> bool:
    """Whether ``value`` is at an end of the parameter's range (within 1e-6 of its width, or of a
    scale's factor)."""
    p = slot.parameter
    if _scale(slot) == "logit":
        u = (value - p.low) / (p.high - p.low)
        return u < 1e-6 or u > 1 - 1e-6
    low, high = free_bounds(slot)
    z = to_free(slot, value)
    return (low is not None and z - low < 1e-6) or (high is not None and high - z < 1e-6)


def values_at(problem: Problem, base: Values, slots: list[Slot], z: np.ndarray) -> Values:
    values = copy.deepcopy(base)
    for slot, x in zip(slots, z, strict=True):
        values.setdefault(slot.plugin, {})[slot.parameter.name] = from_free(slot, float(x))
    return values


def observed(total: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """Each trial's observed-data log-likelihood: ``L[t, d_t]`` if known (d ≥ 0), else the log of
    the mean over the items (a uniform π)."""
    rows = np.arange(len(total))
    unknown = logsumexp(total, axis=1) - math.log(total.shape[1])
    return np.where(desired >= 0, total[rows, np.maximum(desired, 0)], unknown)


def responsibilities(total: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """q_t(i): one-hot where the outcome is known, the posterior under a uniform prior elsewhere."""
    q = np.exp(total - logsumexp(total, axis=1, keepdims=True))
    known = desired >= 0
    q[known] = 0.0
    q[np.flatnonzero(known), desired[known]] = 1.0
    return q


@dataclass
class Group:
    slots: list[Slot]
    modalities: list[str]


def groups_of(problem: Problem) -> list[Group]:
    """Parameters that enter the same terms, with those terms' modalities."""
    answering = [m for m in problem.terms if problem.uses_feedback(m)] if problem.feedback_plugins else []
    groups: list[Group] = []
    joint = Group([s for s in problem.slots if s.section == "feedback" or s.plugin in answering], answering)
    if joint.slots:
        groups.append(joint)
    for name in problem.terms:
        own = [s for s in problem.slots if s.plugin == name and s not in joint.slots]
        if own:
            groups.append(Group(own, [name]))
    return groups


@dataclass
class Estimate:
    values: Values
    slots: list[Slot]  # the parameters fitted (those with evidence)
    unmoved: list[Slot]  # chosen, but the logs hold no evidence about them
    rounds: int
    log_likelihood: float  # observed-data, over the trials fitted
    at_bound: set[str] = field(default_factory=set)  # parameters whose maximum is at an end of their range


def _weighted(problem: Problem, group: Group, base: Values, q: np.ndarray, rows: np.ndarray):
    def objective(z: np.ndarray) -> float:
        values = values_at(problem, base, group.slots, z)
        interpretations = problem.interpretations(values)
        total = 0.0
        for name in group.modalities:
            L = problem.modality(name, values, interpretations)[rows]
            total += float(np.sum(np.where(q > 0, q * L, 0.0)))
        return -total if math.isfinite(total) else 1e300

    return objective


def _evidenced(problem: Problem, group: Group, base: Values, q: np.ndarray, rows: np.ndarray) -> list[Slot]:
    """The group's parameters whose terms move when they change."""
    objective = _weighted(problem, group, base, q, rows)
    z0 = np.array([to_free(s, base[s.plugin][s.parameter.name]) for s in group.slots])
    here = objective(z0)
    moved = []
    for k, slot in enumerate(group.slots):
        step = np.zeros(len(z0))
        step[k] = 0.5
        if abs(objective(z0 + step) - here) > 1e-9 or abs(objective(z0 - step) - here) > 1e-9:
            moved.append(slot)
    return moved


def _maximise(problem: Problem, group: Group, values: Values, q: np.ndarray, rows: np.ndarray) -> Values:
    """One M step for ``group``: a sweep of bounded one-dimensional searches (Brent), which
    no starting point far from the optimum can throw, then L-BFGS-B over the group jointly."""
    objective = _weighted(problem, group, values, q, rows)
    z = np.array([to_free(s, values[s.plugin][s.parameter.name]) for s in group.slots])
    bounds = [free_bounds(s) for s in group.slots]
    for k, (low, high) in enumerate(bounds):
        if low is None or high is None:
            continue

        def along(x: float, k: int = k) -> float:
            trial = z.copy()
            trial[k] = x
            return objective(trial)

        best = minimize_scalar(along, bounds=(low, high), method="bounded", options={"xatol": 1e-7})
        if best.fun <= objective(z):
            z[k] = best.x
    found = minimize(objective, z, method="L-BFGS-B", bounds=bounds, options={"ftol": 1e-14, "gtol": 1e-10})
    if found.fun <= objective(z):
        z = found.x
    return values_at(problem, values, group.slots, z)


def fit(problem: Problem, desired: np.ndarray, rows: np.ndarray) -> Estimate:
    """Fit ``problem``'s free parameters on trials ``rows`` (their outcomes ``desired[rows]``, -1 unknown)."""
    values = copy.deepcopy(problem.start)
    d = desired[rows]
    total = problem.total(values)[rows]
    q = responsibilities(total, d)
    groups, unmoved = [], []
    for group in groups_of(problem):
        moved = _evidenced(problem, group, values, q, rows)
        unmoved += [s for s in group.slots if s not in moved]
        if moved:
            groups.append(Group(moved, group.modalities))
    last = float(np.sum(observed(total, d)))
    rounds = 0
    while rounds < MAX_ROUNDS:
        rounds += 1
        for group in groups:
            values = _maximise(problem, group, values, q, rows)
        total = problem.total(values)[rows]
        now = float(np.sum(observed(total, d)))
        if (d >= 0).all() or now - last < TOLERANCE * max(1, len(rows)):
            last = now
            break
        last = now
        q = responsibilities(total, d)
    slots = [s for g in groups for s in g.slots]
    at_bound = set()
    for slot in slots:
        p, value = slot.parameter, values[slot.plugin][slot.parameter.name]
        if _near_bound(slot, value):
            at_bound.add(slot.name)
        if _scale(slot) == "logit":  # never 0 or 1: the filter refuses what a model calls impossible
            margin = PROBABILITY_MARGIN * (p.high - p.low)
            values[slot.plugin][p.name] = min(max(value, p.low + margin), p.high - margin)
    return Estimate(values, slots, unmoved, rounds, last, at_bound)
