"""List every registered component: its kind, name, the plugin that provides it and its version.

Plugins that failed to load are listed after the components, by name, with the reason.
"""

from __future__ import annotations

import json
import sys

from rich.console import Console
from rich.table import Table

from dialog.registry import default_registry

NAME = "plugins"
HELP = "list the components the installed plugins provide"


def add_arguments(parser) -> None:
    parser.add_argument("--json", action="store_true", help="print a JSON array of components")


def run(args) -> int:
    registry = default_registry()
    rows = [
        {
            "kind": c.kind,
            "name": c.name,
            "plugin": c.plugin,
            "version": c.version,
            "description": getattr(c.obj, "description", ""),
        }
        for c in sorted(registry.components.values(), key=lambda c: (c.kind, c.name))
    ]
    for failure in registry.failures:
        print(f"deixis: plugin failed: {failure}", file=sys.stderr)
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    console = Console()
    table = Table("kind", "name", "plugin", "version", "description", box=None)
    for row in rows:
        table.add_row(row["kind"], row["name"], row["plugin"], row["version"], row["description"])
    console.print(table)
    return 0
