"""The tables ``deixis simulate`` and ``deixis study`` print: rich for the terminal, Markdown for docs."""

from __future__ import annotations

from rich.table import Table

from dialog.sim.report import Summary, accuracy_text, percent, time_text
from dialog.sim.study import (
    ORDERING_RULE,
    VERDICT_RULE,
    ClaimCheck,
    ConditionResult,
    Figure,
    Study,
    check_ordering,
    run_description,
)

SUMMARY_HEADER = ("trials", "accuracy [95 % CI]", "time (mean ± SD)", "questions", "timeouts")
STUDY_HEADER = (
    "layout",
    "condition",
    "trials",
    "accuracy [95 % CI]",
    "time (mean ± SD)",
    "questions",
    "thesis accuracy",
    "thesis time",
    "time ÷ thesis",
)
CLAIM_HEADER = ("difference", "thesis", "ours [95 % CI]", "verdict", "source")
ORDERING_HEADER = ("ordering (thesis)", "ours [95 % CI]", "verdict", "source")


def summary_cells(s: Summary) -> tuple[str, ...]:
    return (
        str(s.trials),
        accuracy_text(s),
        time_text(s),
        f"{s.mean_questions:.2f}",
        str(s.timeouts),
    )


def thesis_cells(f: Figure) -> tuple[str, str]:
    mark = "≈ " if f.derived else ""
    accuracy = "—" if f.accuracy is None else mark + percent(f.accuracy)
    if f.accuracy_sd is not None:
        accuracy += f" (SD {100 * f.accuracy_sd:.0f})"
    time = "—" if f.time_s is None else f"{mark}{f.time_s:.2f} s"
    if f.time_sd_s is not None:
        time += f" (SD {f.time_sd_s:.2f})"
    return accuracy, time


def time_ratio(s: Summary, f: Figure) -> str:
    """Our mean time over the thesis's, flagged when it is not within a factor of two."""
    if not f.time_s:
        return "—"
    ratio = s.mean_time_s / f.time_s
    return f"{ratio:.2f}" + ("" if 0.5 <= ratio <= 2.0 else " (beyond ×2)")


def study_rows(results: list[ConditionResult]) -> list[tuple[str, ...]]:
    rows: list[tuple[str, ...]] = []
    for r in results:
        s, thesis = r.summary, r.condition.thesis
        cells = (str(s.trials), accuracy_text(s), time_text(s), f"{s.mean_questions:.2f}")
        layout = r.condition.layout or r.spec.loaded.layout_name() or "—"  # None: the domain's default, if it has one
        rows.append((layout, r.condition.name, *cells, *thesis_cells(thesis), time_ratio(s, thesis)))
    return rows


def ordering_rows(study: Study, results: list[ConditionResult]) -> list[tuple[str, ...]]:
    rows: list[tuple[str, ...]] = []
    for ordering in study.orderings:
        checked = check_ordering(ordering, results)
        if checked is not None:
            rows.append((ordering.text, *checked, ordering.source))
    return rows


def claim_rows(checks: list[ClaimCheck]) -> list[tuple[str, ...]]:
    rows: list[tuple[str, ...]] = []
    for c in checks:
        unit = " pts" if c.claim.measure == "accuracy" else " s"
        low, high = c.ci95
        ours = f"{c.ours:+.2f}{unit} [{low:+.2f}, {high:+.2f}]"
        rows.append((c.claim.text, f"{c.claim.thesis:+.2f}{unit}", ours, c.verdict, c.claim.source))
    return rows


def rich_table(header: tuple[str, ...], rows: list[tuple[str, ...]], title: str | None = None) -> Table:
    table = Table(*header, title=title, box=None, title_justify="left")
    for row in rows:
        table.add_row(*row)
    return table


def markdown_table(header: tuple[str, ...], rows: list[tuple[str, ...]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell.replace("|", "\\|") for cell in row) + " |" for row in rows]
    return "\n".join(lines)


def study_markdown(study: Study, results: list[ConditionResult], checks: list[ClaimCheck], title: str = "") -> str:
    """The study's tables as Markdown: what was run, the conditions, the differences, the orderings."""
    parts = [
        f"### {title or study.description}",
        "",
        run_description(study, results)
        + (
            " Thesis values marked ≈ are solved from the differences chapter 4 reports."
            if study.name == "fetch"
            else ""
        ),
        "",
        markdown_table(STUDY_HEADER, study_rows(results)),
        "",
        markdown_table(CLAIM_HEADER, claim_rows(checks)),
        "",
        VERDICT_RULE,
    ]
    orderings = ordering_rows(study, results)
    if orderings:
        parts += ["", markdown_table(ORDERING_HEADER, orderings), "", ORDERING_RULE]
    return "\n".join(parts) + "\n"
