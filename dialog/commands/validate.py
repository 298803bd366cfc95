"""Check domain files: the schema, then cross-references and the plugins' own checks.

Prints one line per valid file; for an invalid one, one ``FILE:LINE: key.path: message``
line per problem (every problem of the file, in file order), and exits 1.
"""

from __future__ import annotations

import sys

from dialog.commands.common import shipped_domains
from dialog.display import safe
from dialog.domain import DomainError, load_domain
from dialog.domain.suggest import listing

NAME = "validate"
HELP = "check domain files and report every problem with its file and line"


def add_arguments(parser) -> None:
    parser.add_argument(
        "files", nargs="+", metavar="FILE", help=f"domain YAML files (or shipped names: {', '.join(shipped_domains())})"
    )


def run(args) -> int:
    status = 0
    for file in args.files:
        try:
            domain = load_domain(file)
        except DomainError as exc:
            status = 1
            for problem in exc.problems:
                print(safe(problem))
            continue
        layouts = listing(domain.layouts) if domain.layouts else "no layouts (voice-only)"
        print(safe(f"{file}: ok: domain {domain.name!r}, {len(domain.items)} items, layouts: {layouts}"))
    sys.stdout.flush()
    return status
