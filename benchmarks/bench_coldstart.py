"""Cold start: the wall time of a fresh ``deixis`` process, against the bare interpreter's.

    python benchmarks/bench_coldstart.py [--quick] [--json]

Each command runs as its own process (``python cli.py ...`` from this checkout, as ``deixis ...``
does), after one run that writes the bytecode caches, as an installed package has them (the
children run without ``PYTHONDONTWRITEBYTECODE``). The commands take turns, one run of each per
round, so that on a shared machine every one of them (and the baseline) sees the same load. The
baseline is ``python -c pass``, the interpreter with its site packages: what no command can go
below. Target (issue 14): ``deixis script pvd "the glass"`` within 0.3 s.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

if __package__ in (None, ""):  # run as a script from a checkout, or by `deixis bench`
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    sys.path.insert(0, str(Path(__file__).resolve().parent))

from harness import FULL, Budget, cli, row

CHECKOUT = Path(__file__).resolve().parent.parent
CLI = str(CHECKOUT / "cli.py")
COMMANDS = (
    ('deixis script pvd "the glass"', [CLI, "script", "pvd", "the glass"], 0.3),
    ("deixis --help", [CLI, "--help"], None),
    ("deixis validate domains/pvd.yaml", [CLI, "validate", str(CHECKOUT / "domains" / "pvd.yaml")], None),
    # the floor a command that reads a domain cannot go below: the client's stack, imported
    ("the dependencies alone", ["-c", "import numpy, pydantic, yaml, rich.console, pluggy"], None),
)
BASELINE = ("python -c pass", ["-c", "pass"])


def wall_times(commands: list[list[str]], repeats: int) -> list[list[float]]:
    """``repeats`` wall times of each command (interpreter arguments), the commands taking turns."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    runs = [[sys.executable, *args] for args in commands]
    for command in runs:  # writes the caches
        subprocess.run(command, env=env, cwd=CHECKOUT, capture_output=True, check=True)
    times: list[list[float]] = [[] for _ in runs]
    for _ in range(repeats):
        for command, seconds in zip(runs, times, strict=True):
            began = time.perf_counter()
            subprocess.run(command, env=env, cwd=CHECKOUT, capture_output=True, check=True)
            seconds.append(time.perf_counter() - began)
    return times


def results(budget: Budget = FULL) -> list[dict]:
    repeats = 3 if budget.quick else 15
    base, *measured = wall_times([BASELINE[1], *(args for _, args, _ in COMMANDS)], repeats)
    return [
        row(f"cold start: {name}", None, "run", seconds, BASELINE[0], base, target_s=target)
        for (name, _, target), seconds in zip(COMMANDS, measured, strict=True)
    ]


def table(rows: list[dict]) -> str:
    lines = [
        "| command | wall s (median) | min / max | `python -c pass` | over it | target |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        target = f"{r['target_s']:g} s" if r["target_s"] else "-"
        lines.append(
            f"| `{r['name'].removeprefix('cold start: ')}` | {r['median_s']:.3f} | {r['min_s']:.3f} / {r['max_s']:.3f} | "
            f"{r['baseline_median_s']:.3f} | +{r['median_s'] - r['baseline_median_s']:.3f} | {target} |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    return cli(__doc__, results, table, argv)


if __name__ == "__main__":
    sys.exit(main())
