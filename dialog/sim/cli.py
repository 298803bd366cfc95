"""Options and the progress bar shared by ``deixis simulate`` and ``deixis study``."""

from __future__ import annotations

import sys
from collections.abc import Iterator, Mapping
from contextlib import contextmanager

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from dialog.commands import options
from dialog.display import safe, text
from dialog.guard import Fault
from dialog.sim.people import DEFAULT_PERSON, PEOPLE
from dialog.sim.runner import EXECUTORS, default_workers, local_workers


def add_run_arguments(parser) -> None:
    parser.add_argument(
        "--workers",
        type=options.workers,
        metavar="K",
        help=f"worker processes, at most the cores for a local pool, {options.MAX_WORKERS:,} for Ray (default: every core)",
    )
    parser.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="local",
        help="where trials run: a local process pool (default) or a Ray cluster",
    )
    parser.add_argument("--address", metavar="ADDR", help="the Ray cluster to join (default: start a local one)")
    parser.add_argument(
        "--person",
        choices=tuple(PEOPLE),
        default=DEFAULT_PERSON,
        help=f"the simulated person (default {DEFAULT_PERSON}; simple: the first one, for comparison)",
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument(
        "--plot",
        type=options.plot_file,
        metavar="FILE.png",
        help="draw accuracy against time per simulated participant, and one trial's gaze and pointing "
        "(FILE-traces.png)",
    )


def workers_from(args) -> int | None:
    """``--workers``; above the cores a local pool starts one per core, and says so in one line."""
    if args.workers is None or args.executor != "local":
        return args.workers
    workers = local_workers(args.workers)
    if workers < args.workers:
        cores = default_workers()
        print(f"deixis: warning: --workers {args.workers} capped at the {cores} cores of this machine", file=sys.stderr)
    return workers


@contextmanager
def progress_bar(total: int, label: str) -> Iterator:
    """A rich progress bar on standard error; yields ``advance(k)``. Not drawn when standard error is not a
    terminal: there it would leave only a blank line, before the results or an error."""
    console = Console(stderr=True)
    progress = Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("trials"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=console,
        transient=True,
        disable=not console.is_terminal,
    )
    task = progress.add_task(label, total=total)
    with progress:
        yield lambda k: progress.advance(task, k)


def report_faults(faults: Mapping[str, Fault]) -> int:
    """Say on standard error which plugins a run had to disable (or whose policy failed), one line
    each (``Fault.line``); the exit status: 1 when there were any (the results are not of the model
    asked for), else 0."""
    for fault in sorted(faults.values(), key=lambda fault: fault.label):
        print(safe(f"deixis: {fault.line}"), file=sys.stderr)
    return 1 if faults else 0


def print_written(*paths: str) -> None:
    """One ``wrote FILE`` line for each file a command wrote (a path is data: printed as it is)."""
    console = Console(highlight=False)
    for path in paths:
        console.print(text(f"wrote {path}"))
