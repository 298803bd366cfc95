"""Run the benchmarks in ``benchmarks/`` (a checkout's), each printing its figures as ratios
against a baseline measured in the same process. Name some to run only those.

``--quick`` runs each with fewer and shorter repeats (the same rows; all of them in under a
minute), ``--json`` prints every row as one JSON list instead of the tables (``benchmarks/harness.py``
says what a row holds), and ``--plot FILE`` draws how each cost grows with the items, the depth,
the width and the trials (matplotlib, the ``plot`` extra).
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from types import ModuleType

from dialog.commands import options
from dialog.display import safe
from dialog.errors import UserError

NAME = "bench"
HELP = "run the benchmarks (belief updates, decisions, simulation, the live loop, the peer, cold start)"

DIRECTORY = Path(__file__).resolve().parents[2] / "benchmarks"


def available() -> dict[str, Path]:
    return {p.stem.removeprefix("bench_"): p for p in sorted(DIRECTORY.glob("bench_*.py"))}


def add_arguments(parser) -> None:
    parser.add_argument("names", nargs="*", metavar="NAME", help="benchmarks to run (default: all)")
    parser.add_argument("--list", action="store_true", help="list the benchmarks")
    parser.add_argument(
        "--quick", action="store_true", help="fewer, shorter repeats: every benchmark in under a minute"
    )
    parser.add_argument("--json", action="store_true", help="print every row as one JSON list instead of the tables")
    parser.add_argument(
        "--plot",
        type=options.plot_file,
        metavar="FILE",
        help="draw how each cost grows (items, depth, width, trials) to FILE",
    )


def load(name: str, path: Path) -> ModuleType:
    """A benchmark module by its path (benchmarks/ is a directory of scripts, not a package)."""
    spec = importlib.util.spec_from_file_location(f"deixis_bench_{name}", path)
    # a path ending in .py always gets a spec with a source loader
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def load_harness() -> ModuleType:
    """``benchmarks/harness.py``, imported as the benchmarks import it (``from harness import``)."""
    if str(DIRECTORY) not in sys.path:
        sys.path.insert(0, str(DIRECTORY))
    return importlib.import_module("harness")


def run(args) -> int:
    benches = available()
    if not benches:
        raise UserError(f"no benchmarks found in {DIRECTORY}: run deixis bench from a checkout of the repository")
    if args.list:
        for name, path in benches.items():
            print(safe(f"{name:<12} {path}"))
        return 0
    unknown = [n for n in args.names if n not in benches]
    if unknown:
        raise UserError(f"unknown benchmark {unknown[0]!r} (known: {', '.join(benches)})")
    harness = load_harness()
    rows: list[dict] = []
    for name in args.names or list(benches):
        module = load(name, benches[name])
        found = module.results(harness.Budget(args.quick))
        for found_row in found:
            found_row["benchmark"] = name
        rows += found
        if not args.json:
            print(f"\n## {safe(name)}\n", flush=True)
            for line in module.table(found).splitlines():
                print(safe(line))
            sys.stdout.flush()
    if args.json:
        print(json.dumps(rows, indent=2))
    if args.plot:
        harness.plot(rows, args.plot)
        print(safe(f"plot: {args.plot}"), file=sys.stderr)
    return 0
