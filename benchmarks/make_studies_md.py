"""Regenerate the simulated tables of docs/studies.md (everything between its GENERATED markers).

    python benchmarks/make_studies_md.py [--trials N] [--seed S]

Runs both studies with ``N`` trials per condition (default 720: 40 simulated participants
per condition, so that the differences' intervals are narrow), then the what-if runs
that docs/studies.md discusses, and rewrites the block between the markers; the prose
around it is kept as it is.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dialog.sim.study import check_claims, get_study, run_study
from dialog.sim.tables import STUDY_HEADER, markdown_table, study_markdown, study_rows

DOC = Path(__file__).resolve().parent.parent / "docs" / "studies.md"
BEGIN, END = (
    "<!-- BEGIN GENERATED: python benchmarks/make_studies_md.py -->",
    "<!-- END GENERATED -->",
)

# What-ifs that change one thing, to show what drives a disagreement (laid over the domain).
WHAT_IF = {
    "fetch": [
        (
            "no recognition errors (simulation.speech.word_error_rate = 0)",
            {"simulation": {"speech": {"word_error_rate": 0.0}}},
        ),
        (
            "the robot does not listen for the answer (feedback.point.answer_wait_s = 0)",
            {"feedback": {"point": {"answer_wait_s": 0.0}}},
        ),
    ],
    "pvd": [
        (
            "no eye tracker (simulation.gaze.enabled = false)",
            {"simulation": {"gaze": {"enabled": False}}},
        ),
        (
            "no eye tracker, and a robot that does not expect gaze (modalities.gaze removed)",
            {"simulation": {"gaze": {"enabled": False}}, "modalities": {"gaze": None}},
        ),
    ],
}


def generated(trials: int, seed: int) -> str:
    parts = [
        f"Generated with `python benchmarks/make_studies_md.py --trials {trials} --seed {seed}`.",
        "",
    ]
    for name in ("fetch", "pvd"):
        study = get_study(name)
        results = run_study(study, study.conditions, trials, seed)
        parts.append(study_markdown(study, results, check_claims(study, results)))
        for label, changes in WHAT_IF[name]:
            variant = run_study(study, study.conditions, trials, seed, changes=changes)
            parts += [
                f"#### What if: {label}",
                "",
                markdown_table(STUDY_HEADER, study_rows(variant)),
                "",
            ]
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
