"""The one-character mark of each item, shared by the belief bars and the map (its legend)."""

from __future__ import annotations

MARKS = "123456789abcdefghijklmnopqrstuvwxyz"


def item_mark(index: int) -> str:
    return MARKS[index] if index < len(MARKS) else "•"
