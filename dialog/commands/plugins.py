"""List every registered component: its kind, name, the plugin that provides it and its version.

Kinds are modality, feedback, solver, input, transition and asr; an input lists the
observation kinds it makes and how it delivers them (streamed, or in turns: the robot
plans with that, docs/model.md §5c). A plugin that only
implements lifecycle hooks (session_started, step_completed) is listed as an
``observer`` named after the plugin. Plugins that failed to load are reported on
standard error, by name, with the reason (see docs/plugins.md).
"""

from __future__ import annotations

import json
import shutil

from dialog.display import safe
from dialog.inputs import ANY_KIND
from dialog.registry import Registry, default_registry

NAME = "plugins"
HELP = "list the components the installed plugins provide"


def add_arguments(parser) -> None:
    parser.add_argument("--json", action="store_true", help="print a JSON array of components")


def delivers(component) -> dict[str, str]:
    """An input's declared kinds and how it delivers each ("*": every kind it makes)."""
    return {kind: str(how) for kind, how in getattr(component.obj, "delivers", {}).items()}


def describe(component) -> str:
    text = str(getattr(component.obj, "description", "") or "")
    if component.kind != "input":
        return text
    ways = delivers(component)
    listed = ", ".join(f"{'every kind' if k == ANY_KIND else k} {how}" for k, how in ways.items()) or "nothing declared"
    return f"{text} [{listed}]"


def rows(registry: Registry) -> list[dict]:
    found: list[dict] = []
    for c in sorted(registry.components.values(), key=lambda c: (c.kind, c.name)):
        row: dict = {
            "kind": c.kind,
            "name": c.name,
            "plugin": c.plugin,
            "version": c.version,
            "description": describe(c),
        }
        if c.kind == "input":
            row["delivers"] = delivers(c)
        found.append(row)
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


def print_table(listed: list[dict], width: int) -> None:
    """One line per component; the description is cut to the terminal (``--json`` has it whole).

    Every cell comes from a plugin, so it is printed as data (``dialog.display.safe``).
    """
    listed = [{column: safe(row[column]) for column in COLUMNS} for row in listed]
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
