"""Regenerate the simulated tables of docs/studies.md (everything between its GENERATED markers).

    PYTHONPATH=. python benchmarks/make_studies_md.py [--trials N] [--seed S]

Runs both studies with ``N`` trials per condition (default 720: 40 simulated participants
per condition, so that the differences' intervals are narrow) with the realistic person,
then the what-if runs that docs/studies.md discusses, then both studies with the simple
person for comparison, and rewrites the block between the markers; the prose around it is
kept as it is. Run it from the checkout's root with ``PYTHONPATH=.``, or it imports whichever
deixis is installed.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dialog.sim.study import check_claims, get_study, run_study
from dialog.sim.tables import ORDERING_HEADER, STUDY_HEADER, markdown_table, ordering_rows, study_markdown, study_rows

DOC = Path(__file__).resolve().parent.parent / "docs" / "studies.md"
BEGIN, END = (
    "<!-- BEGIN GENERATED: python benchmarks/make_studies_md.py -->",
    "<!-- END GENERATED -->",
)

EFFECTIVE = {"evidence": "effective"}

# What-ifs that change one thing, to show what drives a result (laid over the domain), and the person.
WHAT_IF = {
    "fetch": [
        (
            "a robot that counts correlated frames by their effective sample size (modalities.gesture.evidence = effective)",
            {"modalities": {"gesture": EFFECTIVE}},
            "realistic",
        ),
        (
            "no recognition errors (simulation.speech.word_error_rate = 0)",
            {"simulation": {"speech": {"word_error_rate": 0.0}}},
            "realistic",
        ),
        (
            "the robot does not listen for the answer (feedback.point.answer_wait_s = 0)",
            {"feedback": {"point": {"answer_wait_s": 0.0}}},
            "realistic",
        ),
        (
            "the robot listens 0.6 s, just past the person's 0.5 s reaction (feedback.point.answer_wait_s = 0.6)",
            {"feedback": {"point": {"answer_wait_s": 0.6}}},
            "realistic",
        ),
        (
            "the simple person, the point's former 2.5 s, and a robot that does not listen: the run that gave "
            "always-ask 60.6 % before answers were attributed to the question pending when they began",
            {"feedback": {"point": {"answer_wait_s": 0.0, "duration_s": 2.5}}},
            "simple",
        ),
    ],
    "pvd": [
        (
            "a robot that counts correlated frames by their effective sample size "
            "(modalities.gaze.evidence = modalities.gesture.evidence = effective)",
            {"modalities": {"gaze": EFFECTIVE, "gesture": EFFECTIVE}},
            "realistic",
        ),
        (
            "no eye tracker (simulation.gaze.enabled = false)",
            {"simulation": {"gaze": {"enabled": False}}},
            "realistic",
        ),
        (
            "no eye tracker, and a robot that does not expect gaze (modalities.gaze removed)",
            {"simulation": {"gaze": {"enabled": False}}, "modalities": {"gaze": None}},
            "realistic",
        ),
    ],
}


def generated(trials: int, seed: int) -> str:
    parts = [
        f"Generated with `PYTHONPATH=. python benchmarks/make_studies_md.py --trials {trials} --seed {seed}`.",
        "",
    ]
    for name in ("fetch", "pvd"):
        study = get_study(name)
        results = run_study(study, study.conditions, trials, seed, person="realistic")
        parts.append(
            study_markdown(study, results, check_claims(study, results), f"{study.description}: the realistic person")
        )
        for label, changes, person in WHAT_IF[name]:
            variant = run_study(study, study.conditions, trials, seed, changes=changes, person=person)
            parts += [f"#### What if: {label}", "", markdown_table(STUDY_HEADER, study_rows(variant)), ""]
            parts += [markdown_table(ORDERING_HEADER, ordering_rows(study, variant)), ""]
    for name in ("fetch", "pvd"):
        study = get_study(name)
        results = run_study(study, study.conditions, trials, seed, person="simple")
        parts.append(
            study_markdown(study, results, check_claims(study, results), f"{study.description}: the simple person")
        )
    return "\n".join(parts)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=720)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    text = DOC.read_text(encoding="utf-8")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    DOC.write_text(f"{head}{BEGIN}\n{generated(args.trials, args.seed)}\n{END}{tail}", encoding="utf-8")
    print(f"wrote {DOC}")


if __name__ == "__main__":
    main()
