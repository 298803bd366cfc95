"""The codebase stays clean: ruff's lint and format checks and mypy's type check pass.

Each tool runs in a subprocess with this interpreter (``python -m ruff``, ``python -m mypy``)
from the repository root, so it reads the settings in pyproject.toml. A tool that is not
installed skips its test.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def run_tool(module: str, *args: str) -> subprocess.CompletedProcess[str]:
    if importlib.util.find_spec(module) is None:
        pytest.skip(f"{module} is not installed (pip install {module}, or the 'test' extra)")
    return subprocess.run(
        [sys.executable, "-m", module, *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )


def assert_passes(result: subprocess.CompletedProcess[str]) -> None:
    assert result.returncode == 0, f"{' '.join(result.args)} failed:\n{result.stdout}{result.stderr}"


def test_ruff_check() -> None:
    assert_passes(run_tool("ruff", "check", "."))


def test_ruff_format() -> None:
    assert_passes(run_tool("ruff", "format", "--check", "."))


def test_mypy() -> None:
    """The framework, the built-in plugins and the example plugin package are type-checked."""
    assert_passes(run_tool("mypy", "dialog", "plugins", "examples/deixis-nod", "--ignore-missing-imports"))
