"""The thesis's two user studies as simulated conditions, and the figures they reported.

- FETCH (chapter 4.4): 16 people, half in each layout, 54 trials each: 18 per policy,
  every item three times. Policies: no feedback, always ask, the POMDP.
- PVD (chapter 7.4): 80 people between subjects (27 control, 26 physical, 27 mixed
  reality), 18 trials each. The control robot asks nothing; the physical one points and
  looks; the mixed-reality one highlights. All three are the POMDP (7.4).

The POMDP conditions use the domain's own policy (sparse sampling in the shipped
domains). Chapter 4 reports differences between conditions, not every condition's
mean; ``FETCH_FIGURES`` solves those differences for the means (see ``derived_fetch``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from dialog.domain import Domain, load_domain
from dialog.errors import UserError
from dialog.sim.people import DEFAULT_PERSON
from dialog.sim.report import Summary, participant_size, summarise
from dialog.sim.runner import RunSpec, Trials, run_trials
from dialog.sim.trial import CLOCK_TEXT


@dataclass(frozen=True)
class Figure:
    """What the thesis reports for one condition (None where it reports nothing)."""

    accuracy: float | None
    time_s: float | None
    accuracy_sd: float | None = None  # across participants
    time_sd_s: float | None = None
    derived: bool = False  # solved from reported differences, not read off


@dataclass(frozen=True)
class Condition:
    name: str  # the JSON ``condition``
    layout: str | None
    policy: str | None  # None: the domain's own (the POMDP)
    feedback: tuple[str, ...] | None  # None: the domain's own
    participants: int
    thesis: Figure

    @property
    def key(self) -> tuple[str | None, str]:
        return (self.layout, self.name)


@dataclass(frozen=True)
class Claim:
    """A difference the thesis reports: mean(left) - mean(right) of a measure, in percentage points or seconds."""

    measure: str  # "accuracy" or "time"
    left: tuple[tuple[str | None, str], ...]
    right: tuple[tuple[str | None, str], ...]
    thesis: float
    significant: bool
    source: str

    @property
    def text(self) -> str:
        return f"{self.measure}: {_describe(self.left)} − {_describe(self.right)}"


def _describe(keys: tuple[tuple[str | None, str], ...]) -> str:
    """``pomdp (ambiguous)``, ``all (unambiguous)``, ``pomdp (both layouts)``, ``physical+mr``."""
    names = list(dict.fromkeys(name for _, name in keys))
    layouts = list(dict.fromkeys(layout for layout, _ in keys))
    what = "all" if len(layouts) == 1 and len(names) == 3 else "+".join(names)
    if layouts == [None]:
        return what
    return f"{what} ({layouts[0] if len(layouts) == 1 else 'both layouts'})"


@dataclass(frozen=True)
class Study:
    name: str
    domain: str
    conditions: tuple[Condition, ...]
    trials_per_participant: int
    claims: tuple[Claim, ...]
    description: str
    clock: str  # what a trial's time counts from (dialog.sim.trial): the thesis's own measure
    orderings: tuple[Ordering, ...] = ()


def derived_fetch() -> dict[tuple[str, str], Figure]:
    """Per-condition FETCH means solved from 4.4.4's overall means and differences.

    Times: ambiguous mean 9.31 s, POMDP − no feedback +0.59 s, always ask − POMDP
    1.05 s; unambiguous mean 5.86 s, always ask − POMDP 3.28 s, and over both layouts
    POMDP − no feedback −0.03 s (so −0.65 s unambiguous). Accuracy: ambiguous mean
    88.4 %, POMDP − no feedback +11.1; unambiguous mean 97.9 %, and over both layouts
    POMDP − no feedback +5.21 (so −0.68 unambiguous) and POMDP − always ask +2.1. That
    leaves one unknown: we take always ask = POMDP in the unambiguous layout (4.5:
    there "transcription error did not noticeably affect accuracy").
    """
    t_none_a = (3 * 9.31 - 0.59 - (0.59 + 1.05)) / 3
    t_none_u = (3 * 5.86 + 0.65 - (3.28 - 0.65)) / 3
    times = {
        ("ambiguous", "no-feedback"): t_none_a,
        ("ambiguous", "pomdp"): t_none_a + 0.59,
        ("ambiguous", "always-ask"): t_none_a + 0.59 + 1.05,
        ("unambiguous", "no-feedback"): t_none_u,
        ("unambiguous", "pomdp"): t_none_u - 0.65,
        ("unambiguous", "always-ask"): t_none_u - 0.65 + 3.28,
    }
    a_pomdp_u = (3 * 97.9 - 0.68) / 3
    a_pomdp_a = (3 * 88.4 + 11.1 + 4.2) / 3
    accuracy = {
        ("ambiguous", "pomdp"): a_pomdp_a,
        ("ambiguous", "no-feedback"): a_pomdp_a - 11.1,
        ("ambiguous", "always-ask"): a_pomdp_a - 4.2,
        ("unambiguous", "pomdp"): a_pomdp_u,
        ("unambiguous", "no-feedback"): a_pomdp_u + 0.68,
        ("unambiguous", "always-ask"): a_pomdp_u,
    }
    return {key: Figure(accuracy[key] / 100, times[key], derived=True) for key in times}


def _fetch() -> Study:
    figures = derived_fetch()
    conditions = tuple(
        Condition(name, layout, policy, None, 8, figures[(layout, name)])
        for layout in ("ambiguous", "unambiguous")
        for name, policy in (
            ("no-feedback", "no-feedback"),
            ("always-ask", "always-ask"),
            ("pomdp", None),
        )
    )
    amb = tuple(("ambiguous", n) for n in ("no-feedback", "always-ask", "pomdp"))
    una = tuple(("unambiguous", n) for n in ("no-feedback", "always-ask", "pomdp"))

    def both(name):
        return (("ambiguous", name), ("unambiguous", name))

    claims = (
        Claim("accuracy", amb, una, -9.5, True, "4.4.4: 88.4 % ambiguous, 97.9 % unambiguous"),
        Claim("time", amb, una, 3.45, True, "4.4.4: 9.31 s ambiguous, 5.86 s unambiguous"),
        Claim(
            "accuracy",
            (("ambiguous", "pomdp"),),
            (("ambiguous", "no-feedback"),),
            11.1,
            True,
            "4.4.4 (p = 0.003)",
        ),
        Claim(
            "accuracy",
            (("ambiguous", "pomdp"),),
            (("ambiguous", "always-ask"),),
            4.2,
            False,
            "4.4.4 (n.s., p = 0.14); derived",
        ),
        Claim(
            "time",
            (("ambiguous", "pomdp"),),
            (("ambiguous", "always-ask"),),
            -1.05,
            True,
            "4.4.4 (p = 0.03)",
        ),
        Claim(
            "time",
            (("ambiguous", "pomdp"),),
            (("ambiguous", "no-feedback"),),
            0.59,
            False,
            "4.4.4 (n.s., p = 0.06)",
        ),
        Claim(
            "time",
            (("unambiguous", "pomdp"),),
            (("unambiguous", "always-ask"),),
            -3.28,
            True,
            "4.4.4 (p = 3.6e-22)",
        ),
        Claim(
            "time",
            (("unambiguous", "pomdp"),),
            (("unambiguous", "no-feedback"),),
            -0.65,
            False,
            "4.4.4 (n.s., p = 0.89); derived",
        ),
        Claim("accuracy", both("pomdp"), both("no-feedback"), 5.21, True, "4.4.4 (p = .014)"),
        Claim("time", both("pomdp"), both("no-feedback"), -0.03, False, "4.4.4 ('just as fast')"),
        Claim("accuracy", both("pomdp"), both("always-ask"), 2.1, False, "4.4.4 (no test reported)"),
        Claim("time", both("pomdp"), both("always-ask"), -2.17, True, "4.4.4 (p = 1.7e-17)"),
    )
    return Study(
        "fetch",
        "fetch",
        conditions,
        18,
        claims,
        "FETCH (thesis 4.4): 16 people, 8 per layout, 18 trials per policy each",
        "start",
        (
            Ordering(
                "ambiguous: the POMDP is more accurate than no feedback",
                (Part("accuracy", (("ambiguous", "pomdp"),), (("ambiguous", "no-feedback"),), +1, True),),
                "4.4 H2; 4.4.4 (p = 0.003)",
            ),
            Ordering(
                "ambiguous: the POMDP is as accurate as always-ask",
                (Part("accuracy", (("ambiguous", "pomdp"),), (("ambiguous", "always-ask"),), +1, False),),
                "4.4 H2; 4.4.4 (n.s., p = 0.14)",
            ),
            Ordering(
                "ambiguous: the POMDP is faster than always-ask",
                (Part("time", (("ambiguous", "pomdp"),), (("ambiguous", "always-ask"),), -1, True),),
                "4.4 H2; 4.4.4 (p = 0.03)",
            ),
            Ordering(
                "unambiguous: the POMDP is faster than always-ask",
                (Part("time", (("unambiguous", "pomdp"),), (("unambiguous", "always-ask"),), -1, True),),
                "4.4 H1; 4.4.4 (p = 3.6e-22)",
            ),
            Ordering(
                "unambiguous: the POMDP is as fast as no feedback",
                (Part("time", (("unambiguous", "pomdp"),), (("unambiguous", "no-feedback"),), -1, False),),
                "4.4 H1; 4.4.4 (n.s., p = 0.89)",
            ),
        ),
    )


def _pvd() -> Study:
    conditions = (
        Condition("control", None, None, (), 27, Figure(0.72, 7.59, 0.20, 4.05)),
        Condition("physical", None, None, ("point", "look"), 26, Figure(0.82, 8.10, 0.17, 2.86)),
        Condition("mr", None, None, ("highlight",), 27, Figure(0.93, 5.07, 0.07, 1.25)),
    )
    c, p, m = ((None, "control"),), ((None, "physical"),), ((None, "mr"),)
    claims = (
        Claim(
            "accuracy",
            p + m,
            c,
            100 * ((0.82 + 0.93) / 2 - 0.72),
            True,
            "7.5.1 (F = 17.69, p < .001)",
        ),
        Claim("time", p + m, c, (8.10 + 5.07) / 2 - 7.59, False, "7.5.1 (n.s., p = .14)"),
        Claim("accuracy", m, p, 11.0, True, "7.5.1 (F = 5.80, p = .02)"),
        Claim("time", m, p, 5.07 - 8.10, True, "7.5.1 (F = 13.91, p < .001)"),
        Claim("accuracy", p, c, 10.0, False, "Table 7.1 (no test reported)"),
    )
    return Study(
        "pvd",
        "pvd",
        conditions,
        18,
        claims,
        "PVD (thesis 7.4): 80 people between subjects (27 control, 26 physical, 27 MR), 18 trials each",
        "heard",
        (
            Ordering(
                "accuracy: control < physical < mixed reality",
                (Part("accuracy", p, c, +1, True), Part("accuracy", m, p, +1, True)),
                "Table 7.1; 7.5.1",
            ),
            Ordering(
                "time: mixed reality is the fastest",
                (Part("time", m, p, -1, True), Part("time", m, c, -1, True)),
                "Table 7.1; 7.5.1 (MR − physical: F = 13.91, p < .001)",
            ),
        ),
    )


STUDIES: dict[str, Callable[[], Study]] = {"fetch": _fetch, "pvd": _pvd}


def get_study(name: str) -> Study:
    try:
        return STUDIES[name]()
    except KeyError:
        raise UserError(f"unknown study {name!r} (known: {', '.join([*STUDIES, 'kitchen'])})") from None


def select(study: Study, names: list[str] | None) -> tuple[Condition, ...]:
    if names is None:
        return study.conditions
    known = list(dict.fromkeys(c.name for c in study.conditions))
    unknown = [n for n in names if n not in known]
    if unknown:
        raise UserError(f"unknown condition {unknown[0]!r} for study {study.name} (known: {', '.join(known)})")
    return tuple(c for c in study.conditions if c.name in names)


@dataclass(frozen=True)
class ConditionResult:
    condition: Condition
    spec: RunSpec
    trials: Trials
    summary: Summary


def condition_trials(study: Study, condition: Condition, trials: int | None) -> int:
    """The study's own trial count for a condition, unless ``trials`` scales it."""
    return condition.participants * study.trials_per_participant if trials is None else trials


def run_study(
    study: Study,
    conditions: tuple[Condition, ...],
    trials: int | None,
    seed: int,
    workers: int | None = None,
    executor: str = "local",
    address: str | None = None,
    progress: Callable[[int], None] | None = None,
    changes: dict | None = None,
    person: str = DEFAULT_PERSON,
    modalities: Sequence[str] | None = None,
) -> list[ConditionResult]:
    """Run the conditions; ``changes`` are laid over the domain first (a what-if run, see ``merged``);
    ``modalities`` (None: the domain's) are the robot's in every condition (``--modalities``)."""
    domain = load_domain(study.domain)
    if changes:
        domain = Domain.model_validate(merged(domain.model_dump(), changes))
    results = []
    for condition in conditions:
        spec = RunSpec(
            domain,
            condition.layout,
            condition.feedback,
            modalities,
            policy=condition.policy,
            seed=seed,
            person=person,
            clock=study.clock,
        )
        n = condition_trials(study, condition, trials)
        table = run_trials(spec, n, workers, executor, address, progress)
        results.append(ConditionResult(condition, spec, table, summarise(table, len(domain.items))))
    return results


def merged(base: dict, changes: dict) -> dict:
    """``base`` with ``changes`` laid over it, section by section; a ``None`` removes a key."""
    out = dict(base)
    for key, value in changes.items():
        if value is None:
            out.pop(key, None)
        else:
            out[key] = merged(out.get(key) or {}, value) if isinstance(value, dict) else value
    return out


@dataclass(frozen=True)
class ClaimCheck:
    claim: Claim
    ours: float
    ci95: tuple[float, float]

    @property
    def verdict(self) -> str:
        low, high = self.ci95
        excludes_zero = low > 0 or high < 0
        same_sign = math.copysign(1, self.ours) == math.copysign(1, self.claim.thesis)
        if self.claim.significant:
            if same_sign and excludes_zero:
                return "agrees"
            return "same sign, not significant" if same_sign else "disagrees"
        if not excludes_zero:
            return "agrees (no clear difference)"
        return "same direction, clearer" if same_sign else "disagrees"


VERDICT_RULE = (
    "Verdicts: *agrees*: the same sign as the thesis's difference and a 95 % interval that excludes zero "
    "where the thesis found a significant difference, or an interval that includes zero where it found none; "
    "*same sign, not significant*: a significant difference in the thesis, ours of the same sign but with an "
    "interval that includes zero; *same direction, clearer*: no significant difference in the thesis, ours of "
    "its sign and clear; *disagrees*: otherwise. Intervals treat the conditions as independent samples."
)

Keys = tuple[tuple[str | None, str], ...]


def difference(
    measure: str, left: Keys, right: Keys, by_key: dict[tuple[str | None, str], ConditionResult]
) -> tuple[float, tuple[float, float]] | None:
    """mean(left) − mean(right) with its 95 % interval, or None if a condition was not run."""
    if not all(k in by_key for k in left + right):
        return None
    mean_l, var_l = _side(measure, [by_key[k].trials for k in left])
    mean_r, var_r = _side(measure, [by_key[k].trials for k in right])
    diff, half = mean_l - mean_r, 1.959963984540054 * math.sqrt(var_l + var_r)
    return diff, (diff - half, diff + half)


def check_claims(study: Study, results: list[ConditionResult]) -> list[ClaimCheck]:
    """Each claim the simulated conditions can speak to, with our difference and its 95 % interval."""
    by_key = {r.condition.key: r for r in results}
    checks = []
    for claim in study.claims:
        found = difference(claim.measure, claim.left, claim.right, by_key)
        if found is not None:
            checks.append(ClaimCheck(claim, *found))
    return checks


@dataclass(frozen=True)
class Part:
    """One difference of an ordering: mean(left) − mean(right) of ``measure`` must be of ``sign``
    (+1 or −1), clearly (``strict``: its 95 % interval excludes zero) or at least not clearly the other."""

    measure: str
    left: Keys
    right: Keys
    sign: int
    strict: bool


@dataclass(frozen=True)
class Ordering:
    """An ordering of conditions the thesis reports (chapter 4's hypotheses, chapter 7's table 7.1)."""

    text: str
    parts: tuple[Part, ...]
    source: str


ORDERING_RULE = (
    "Rule: an ordering is reproduced when each of its differences has the sign it states with a 95 % interval "
    "that excludes zero ('more', 'faster', 'fastest'), or, for 'as accurate' and 'as fast', an interval that "
    "reaches zero or the better side (not clearly worse)."
)


def check_ordering(ordering: Ordering, results: list[ConditionResult]) -> tuple[str, str] | None:
    """The ordering's differences as text, and 'reproduced' or 'not reproduced' (None: not run)."""
    by_key = {r.condition.key: r for r in results}
    shown, held = [], True
    for part in ordering.parts:
        found = difference(part.measure, part.left, part.right, by_key)
        if found is None:
            return None
        diff, (low, high) = found
        unit = " pts" if part.measure == "accuracy" else " s"
        shown.append(f"{_describe(part.left)} − {_describe(part.right)}: {diff:+.2f}{unit} [{low:+.2f}, {high:+.2f}]")
        if part.strict:
            held &= low > 0 if part.sign > 0 else high < 0
        else:
            held &= high >= 0 if part.sign > 0 else low <= 0
    return "; ".join(shown), "reproduced" if held else "not reproduced"


def run_description(study: Study, results: list[ConditionResult]) -> str:
    """What was run: the trials of each condition as simulated participants, the person, the seed, the clock."""
    size = study.trials_per_participant
    counts = dict.fromkeys(r.summary.trials for r in results)
    per = "policy and layout" if study.name == "fetch" else "condition"

    def people(trials: int) -> str:
        full, rest = divmod(trials, size)
        text = f"{full} simulated {'person' if full == 1 else 'people'} of {size} trials" if full else ""
        if rest:
            text += f"{' and one' if full else 'one simulated person'} of {rest}"
        return text

    if len(counts) == 1:
        (trials,) = counts
        what = f"{trials} trials per {per} ({people(trials)})"
    else:
        what = ", ".join(f"{r.condition.name} {r.summary.trials} ({people(r.summary.trials)})" for r in results)
        what = f"trials per {per}: {what}"
    first = results[0].spec if results else None
    clock = CLOCK_TEXT[study.clock]
    person = f"the {first.person} person, seed {first.seed}" if first else ""
    if first is not None and first.modalities is not None:
        person += f"; modalities {', '.join(first.modalities) or 'none'}"
    return f"Simulated: {what}; {person}; {clock}."


def _side(measure: str, tables: list[Trials]) -> tuple[float, float]:
    """The mean of the conditions' means and the variance of that mean (percentage points or s)."""
    means, variances = [], []
    for t in tables:
        values = 100.0 * t.correct if measure == "accuracy" else t.time_s
        means.append(float(np.mean(values)))
        variances.append(float(np.var(values, ddof=1)) / len(values) if len(values) > 1 else 0.0)
    k = len(tables)
    return sum(means) / k, sum(variances) / (k * k)


def participant_groups(results: list[ConditionResult]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per-participant accuracy and time of every condition, labelled for the plot."""
    from dialog.sim.report import participants

    groups = {}
    for r in results:
        label = r.condition.name if r.condition.layout is None else f"{r.condition.name}, {r.condition.layout}"
        items = len(r.spec.loaded.items)
        groups[label] = participants(r.trials, participant_size(items))
    return groups
