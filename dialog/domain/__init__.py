"""Domains: the YAML files that describe a fetch task, their schema and their validation."""

from dialog.domain.errors import DomainError, Problem
from dialog.domain.load import load_domain, parse_domain
from dialog.domain.schema import Domain

__all__ = ["Domain", "DomainError", "Problem", "load_domain", "parse_domain"]
