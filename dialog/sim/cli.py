"""Options and the progress bar shared by ``deixis simulate`` and ``deixis study``."""

from __future__ import annotations

from collections.abc import Iterator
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

from dialog.sim.runner import EXECUTORS


def add_run_arguments(parser) -> None:
    parser.add_argument("--workers", type=int, metavar="K", help="worker processes (default: every core)")
    parser.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="local",
        help="where trials run: a local process pool (default) or a Ray cluster",
    )
    parser.add_argument("--address", metavar="ADDR", help="the Ray cluster to join (default: start a local one)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--plot", metavar="FILE.png", help="draw accuracy against time per simulated participant")


@contextmanager
def progress_bar(total: int, label: str) -> Iterator:
    """A rich progress bar on standard error; yields ``advance(k)``."""
    progress = Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("trials"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=True,
    )
    task = progress.add_task(label, total=total)
    with progress:
        yield lambda k: progress.advance(task, k)
