"""The user's settings file: ``$XDG_CONFIG_HOME/deixis/config.toml`` (``~/.config/deixis/config.toml``).

TOML, one table per component, for settings that belong to a machine rather than
to a domain, such as where a vosk model is unpacked::

    [vosk]
    model = "/home/me/models/vosk-model-small-en-us-0.15"

A missing file means no settings; a malformed one is a ``UserError`` naming it.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Any

from dialog.errors import UserError


def config_path() -> Path:
    base = os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config"
    return Path(base) / "deixis" / "config.toml"


def read_config() -> dict[str, Any]:
    """The settings file's contents, or an empty mapping when there is none."""
    path = config_path()
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return {}
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: cannot read the settings file ({exc})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise UserError(f"{path}: not valid TOML ({exc})") from None


def setting(table: str, key: str) -> Any:
    """``[table] key`` from the settings file, or None."""
    section = read_config().get(table)
    if section is None:
        return None
    if not isinstance(section, dict):
        raise UserError(f"{config_path()}: {table!r} must be a table ([{table}]), not a {type(section).__name__}")
    return section.get(key)
