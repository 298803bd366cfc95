"""Print the JSON schema of a domain file, with the built-in plugins' options filled in.

Editors use it to complete and check domain files (the shipped domains name it in
their first line). Regenerate the shipped copy after changing a model or a built-in
plugin's ``Config``:

    deixis schema -o domains/domain.schema.json
"""

from __future__ import annotations

import sys
from pathlib import Path

from dialog.display import json_text, safe
from dialog.domain.jsonschema import domain_schema
from dialog.errors import UserError
from dialog.registry import build_registry

NAME = "schema"
HELP = "print the JSON schema of domain files (or write it with -o)"


def add_arguments(parser) -> None:
    parser.add_argument("-o", "--output", metavar="FILE", help="write the schema to FILE instead of printing it")


def render() -> str:
    """The schema as the shipped file holds it: indented JSON and a final newline."""
    registry = build_registry(entry_points=False)
    for failure in registry.failures:
        print(f"deixis: warning: {safe(failure)}", file=sys.stderr)
    return json_text(domain_schema(registry), indent=2) + "\n"  # plugins' descriptions are data


def run(args) -> int:
    text = render()
    if args.output is None:
        sys.stdout.write(text)
        return 0
    try:
        Path(args.output).write_text(text, encoding="utf-8")
    except OSError as exc:
        raise UserError(f"cannot write {args.output}: {exc.strerror or exc}") from None
    print(f"wrote {safe(args.output)}")
    return 0
