"""List every registered component: its kind, name, the plugin that provides it and its version.

Kinds are modality, feedback, solver, input, transition and asr; a plugin that only
implements lifecycle hooks (session_started, step_completed) is listed as an
``observer`` named after the plugin. Plugins that failed to load are reported on
standard error, by name, with the reason (see docs/plugins.md).
"""

from __future__ import annotations

import json
import shutil

from dialog.display import safe
from dialog.registry import Registry, default_registry

NAME = "plugins"
HELP = "list the components the installed plugins provide"


def add_arguments(parser) -> None:
    parser.add_argument("--json", action="store_true", help="print a JSON array of components")


def rows(registry: Registry) -> list[dict[str, str]]:
    found = [
        {
            "kind": c.kind,
            "name": c.name,
            "plugin": c.plugin,
            "version": c.version,
            "description": str(getattr(c.obj, "description", "") or ""),
        }
        for c in sorted(registry.components.values(), key=lambda c: (c.kind, c.name))
    ]
    for plugin, hooks in sorted(registry.observers().items()):
        if plugin in registry.disabled:
            continue
        version = registry.versions.get(plugin, "")
        found.append(
            {
                "kind": "observer",
                "name": plugin,
                "plugin": plugin,
                "version": version,
                "description": ", ".join(hooks),
            }
        )
    return found


COLUMNS = ("kind", "name", "plugin", "version", "description")


def print_table(listed: list[dict[str, str]], width: int) -> None:
    """One line per component; the description is cut to the terminal (``--json`` has it whole).

    Every cell comes from a plugin, so it is printed as data (``dialog.display.safe``).
    """
    listed = [{column: safe(value) for column, value in row.items()} for row in listed]
    widths = [max(len(column), *(len(r[column]) for r in listed)) for column in COLUMNS[:-1]]
    room = max(width - sum(widths) - 2 * len(widths) - 1, 12)
    for row in [dict(zip(COLUMNS, COLUMNS, strict=True)), *listed]:
        cells = [row[c].ljust(w) for c, w in zip(COLUMNS, widths, strict=False)]
        description = row["description"]
        if len(description) > room:
            description = description[: room - 1] + "…"
        print("  ".join([*cells, description]).rstrip())


def run(args) -> int:
    registry = default_registry()  # prints plugin failures to stderr, once
    listed = rows(registry)
    if args.json:
        print(json.dumps(listed, indent=2))
        return 0
    print_table(listed, shutil.get_terminal_size((1000, 24)).columns)  # piped: nothing cut
    return 0
