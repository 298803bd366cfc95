"""The shipped domains, as YAML files beside this module (a package so that they install)."""

from pathlib import Path

DIRECTORY = Path(__file__).resolve().parent
