"""Run the benchmarks in ``benchmarks/`` (a checkout's), each printing its figures as ratios
against a baseline measured in the same process. Name some to run only those.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from dialog.display import safe
from dialog.errors import UserError

NAME = "bench"
HELP = "run the benchmarks (belief updates, decisions, simulation, the live loop)"

DIRECTORY = Path(__file__).resolve().parents[2] / "benchmarks"


def available() -> dict[str, Path]:
    return {p.stem.removeprefix("bench_"): p for p in sorted(DIRECTORY.glob("bench_*.py"))}


def add_arguments(parser) -> None:
    parser.add_argument("names", nargs="*", metavar="NAME", help="benchmarks to run (default: all)")
    parser.add_argument("--list", action="store_true", help="list the benchmarks")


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
    for name in args.names or list(benches):
        print(f"\n## {safe(name)}\n", flush=True)
        spec = importlib.util.spec_from_file_location(f"deixis_bench_{name}", benches[name])
        # a path ending in .py always gets a spec with a source loader
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        module.main([])
    return 0
