"""A command's output never replaces what it reads: ``-o`` naming an input, a domain or a shipped domain is refused.

``deixis fit`` (the fitted domain) and ``deixis context fit`` (the counts and the held-out file)
check every file they are about to write against the files they read, the domain they were given
and the shipped domains, before reading anything else: a mistyped ``-o`` must not destroy the
corpus, the logs or the domain file (os.path.samefile: a symlink or another spelling of the same
file is the same file).
"""

from __future__ import annotations

import os

from dialog.domain import DomainError
from dialog.domain.load import read_domain_file
from dialog.errors import UserError


def same_file(a: str, b: str) -> bool:
    """Whether two paths name one existing file."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def domain_file(domain: str) -> str | None:
    """The file ``--domain`` names (a path, or a shipped domain's name); None when it names none."""
    try:
        return read_domain_file(domain)[1]
    except DomainError:
        return None  # the command says why in its own words when it loads the domain


def not_an_input(
    option: str, output: str, path: str | None, what: str, why: str = "the fit never changes its input"
) -> None:
    """``UserError`` when ``output`` (the file ``option`` names) is ``path`` (``what`` it is: "one of the logs")."""
    if path is not None and same_file(output, path):
        raise UserError(f"{option} {output} is {what}: {why}; name another file")


def not_a_domain(option: str, output: str, domain: str | None, what: str) -> None:
    """``UserError`` when ``output`` would overwrite ``domain`` (a domain file, ``what`` it is) or a shipped one."""
    from domains import DIRECTORY

    not_an_input(option, output, domain, what, "the fit never overwrites a domain")
    shipped = next((f for f in sorted(DIRECTORY.glob("*.yaml")) if same_file(output, str(f))), None)
    if shipped is not None:
        raise UserError(f"{option} {output} is the shipped domain file {shipped}: name another file")
