"""``deixis study kitchen``: the cells of Table 3.2 as tables, JSON, Markdown or a plot."""

from __future__ import annotations

import json
from dataclasses import dataclass

from rich.console import Console

from dialog.errors import UserError
from dialog.sim.cli import print_written, progress_bar
from dialog.sim.kitchen_study import LANGUAGES, MODELS, SIZES, Cell, request_count, run_kitchen_study
from dialog.sim.runner import check_trials
from dialog.sim.tables import markdown_table, rich_table

TITLES = {
    "absent": "(a) gesture without language",
    "ambiguous": "(b) gesture with ambiguous language",
    "unambiguous": "(c) gesture with unambiguous language",
}
HEADER = ("model", *(f"d = {d}" if d else "no gesture" for d in SIZES))


@dataclass(frozen=True)
class Comparison:
    """``left`` − ``right`` in one cell of the design, with whether their 95 % intervals are apart."""

    text: str
    left: Cell
    right: Cell

    @property
    def points(self) -> float:
        return 100 * (self.left.accuracy - self.right.accuracy)

    @property
    def apart(self) -> bool:
        (l_low, l_high), (r_low, r_high) = self.left.ci95, self.right.ci95
        return l_low > r_high or r_low > l_high

    @property
    def thesis_points(self) -> float:
        return 100 * (self.left.thesis - self.right.thesis)

    def line(self) -> str:
        (l_low, l_high), (r_low, r_high) = self.left.ci95, self.right.ci95
        verdict = "intervals apart" if self.apart else "intervals overlap"
        return (
            f"{self.text}: {self.points:+.1f} points ({self.left.model} [{100 * l_low:.1f}, {100 * l_high:.1f}], "
            f"{self.right.model} [{100 * r_low:.1f}, {100 * r_high:.1f}]: {verdict}); thesis {self.thesis_points:+.1f}"
        )


def comparisons(cells: list[Cell]) -> list[Comparison]:
    """What chapter 3 reports: context's gain with gesture alone, and the trigram's over the bigram."""
    by = {(c.model, c.d, c.language): c for c in cells}
    out = [
        Comparison("gesture only, d = 3: bigram − uniform", by[("bigram", 3, "absent")], by[("uniform", 3, "absent")])
    ]
    for language in LANGUAGES:
        for d in SIZES:
            where = f"d = {d}" if d else "no gesture"
            out.append(
                Comparison(
                    f"{language} language, {where}: trigram − bigram",
                    by[("trigram", d, language)],
                    by[("bigram", d, language)],
                )
            )
    return out


def _cell_text(c: Cell) -> str:
    low, high = c.ci95
    return f"{100 * c.accuracy:.1f} [{100 * low:.1f}, {100 * high:.1f}] ({100 * c.thesis:.1f})"


def table_rows(cells: list[Cell], language: str) -> list[tuple[str, ...]]:
    by = {(c.model, c.d): c for c in cells if c.language == language}
    return [(m, *(_cell_text(by[(m, d)]) for d in SIZES)) for m in MODELS]


def markdown(cells: list[Cell], trials: int | None, seed: int) -> str:
    parts = [
        f"Generated with `deixis study kitchen --seed {seed}"
        + (f" --trials {trials}`" if trials else "`")
        + f"; {max(c.trials for c in cells):,} requests a cell. Each cell: our accuracy %, its 95 % interval, "
        "and (in parentheses) the thesis's, Table 3.2 (whose intervals are 90 %)."
    ]
    for language in LANGUAGES:
        n = {c.trials for c in cells if c.language == language}
        parts += ["", f"**{TITLES[language]}** ({', '.join(f'{k:,}' for k in sorted(n))} requests)", ""]
        parts.append(markdown_table(HEADER, table_rows(cells, language)))
    parts += ["", *(f"- {c.line()}" for c in comparisons(cells)[:1])]
    gains = comparisons(cells)[1:]
    parts.append(
        "- trigram − bigram, points, in the twelve cells: "
        + ", ".join(f"{c.points:+.1f}{'' if not c.apart else ' (apart)'}" for c in gains)
    )
    return "\n".join(parts) + "\n"


def plot(cells: list[Cell], path: str) -> None:
    """Accuracy against the gesture's cluster size, one panel per language, one line per prior."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise UserError("--plot needs matplotlib: pip install 'deixis[plot]'") from None
    figure, axes = plt.subplots(1, 3, figsize=(12, 4), sharey=True)
    labels = [str(d) if d else "none" for d in SIZES]
    for ax, language in zip(axes, LANGUAGES, strict=True):
        for m in MODELS:
            row = [next(c for c in cells if (c.model, c.d, c.language) == (m, d, language)) for d in SIZES]
            acc = [100 * c.accuracy for c in row]
            err = [[100 * (c.accuracy - c.ci95[0]) for c in row], [100 * (c.ci95[1] - c.accuracy) for c in row]]
            ax.errorbar(labels, acc, yerr=err, marker="o", capsize=3, label=m)
            ax.plot(labels, [100 * c.thesis for c in row], linestyle=":", color=ax.lines[-1].get_color())
        ax.set_title(TITLES[language])
        ax.set_xlabel("gesture cluster size d")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("accuracy (%); dotted: thesis Table 3.2")
    axes[0].legend(fontsize="small")
    figure.tight_layout()
    try:
        figure.savefig(path, dpi=120)
    except OSError as exc:
        raise UserError(f"cannot write {path}: {exc.strerror or exc}") from None
    finally:
        plt.close(figure)


def run_command(args) -> int:
    """``deixis study kitchen``: the options of ``deixis study`` that apply to it."""
    if args.conditions:
        raise UserError("the kitchen study has no --conditions: it runs every cell of Table 3.2's design")
    if args.workers is not None or args.executor != "local" or args.address:
        raise UserError("the kitchen study runs in this process: --workers, --executor and --address do not apply")
    if args.trials is not None:
        check_trials(args.trials)
    with progress_bar(request_count(args.trials), "study kitchen") as advance:
        cells = run_kitchen_study(args.trials, args.seed, advance)
    if args.json:
        print(json.dumps([c.to_json() for c in cells], indent=2), flush=True)
    elif args.markdown:
        print(markdown(cells, args.trials, args.seed), end="", flush=True)
    else:
        console = Console(highlight=False)
        for language in LANGUAGES:
            title = f"Kitchen (thesis 3.4.1, Table 3.2) {TITLES[language]}: ours [95 % CI] (thesis)"
            console.print(rich_table(HEADER, table_rows(cells, language), title=title))
            console.print()
        for c in comparisons(cells):
            console.print(c.line(), markup=False)
    if args.plot:  # after the results: a plot that cannot be written (a full disk) does not take them with it
        plot(cells, args.plot)
        if not (args.json or args.markdown):
            print_written(args.plot)
    return 0
