"""Actions of the MSF-POMDP: ``wait``, ``pick(i)`` and a question ``KIND(i)`` (docs/model.md §2)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

WAIT = "wait"
PICK = "pick"


@dataclass(frozen=True)
class Action:
    kind: str  # "wait", "pick" or a feedback kind
    item: int | None = None

    @property
    def is_question(self) -> bool:
        return self.kind not in (WAIT, PICK)

    def to_json(self, item_ids: tuple[str, ...]) -> dict[str, Any]:
        return {"kind": self.kind, "item": None if self.item is None else item_ids[self.item]}

    def label(self, item_ids: tuple[str, ...]) -> str:
        return self.kind if self.item is None else f"{self.kind}({item_ids[self.item]})"

    @classmethod
    def from_json(cls, obj: dict[str, Any], item_ids: tuple[str, ...]) -> Action:
        item = obj.get("item")
        return cls(obj["kind"], None if item is None else item_ids.index(item))
