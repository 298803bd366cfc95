"""What a session can observe, and how: the planning model's arrival of evidence (docs/model.md §5c).

Every arrival probability of the observation model (p_l, p_r, p_g, p_e) enters the belief
only as a factor common to every item, so the filter does not depend on it; it matters
only in planning, as the chance that waiting brings that evidence. The robot should plan
with the sensors its session has, not the thesis's lab. Each modality gets a mode:

- ``streamed``: some source streams a kind it reads (the simulated person, a microphone,
  an eye tracker). The planner expects it at every step with the domain's probability:
  the thesis's POMDP.
- ``turns``: it arrives only inside turns the person completes (a typed chat line). After
  a turn the person says nothing more until the robot acts, so the planner expects
  nothing from it, except in the reply to a question: a modality that answers questions
  (``CompiledModality.answers_questions``: the response, a head nod) comes in the step
  right after the robot asks, with the domain's probability.
- ``absent``: nothing delivers it; the planner never expects it.

A modality that is not streamed is still evidence when it comes, and its absence in a
step is not evidence: the filter does not call it on a step without its observations.
With every modality streamed this is exactly the thesis's model. With none streamed,
waiting earns nothing (it brings no observation), so the planners do not consider it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING

from dialog.inputs import ANY_KIND, Delivery

if TYPE_CHECKING:
    from dialog.model import DialogModel

STREAMED, TURNS, ABSENT = "streamed", "turns", "absent"
MODES = (STREAMED, TURNS, ABSENT)


@dataclass(frozen=True)
class Sensors:
    """Per modality name, its mode; ``answers``: the modalities that answer questions."""

    modes: Mapping[str, str]
    answers: frozenset[str] = frozenset()

    @classmethod
    def of(cls, model: DialogModel, deliveries: Iterable[Mapping[str, Delivery]]) -> Sensors:
        """The sensors of a session whose sources deliver ``deliveries`` (one mapping per source)."""
        deliveries = list(deliveries)
        modes = {}
        for name, kinds in model.reads.items():
            found = [d[k] for d in deliveries for k in (*kinds, ANY_KIND) if k in d]
            modes[name] = STREAMED if any(d.streamed for d in found) else (TURNS if found else ABSENT)
        return cls.with_modes(model, modes)

    @classmethod
    def streaming(cls, model: DialogModel) -> Sensors:
        """Every modality streamed: the thesis's lab, and the simulated person's sessions."""
        return cls.with_modes(model, dict.fromkeys(model.modalities, STREAMED))

    @classmethod
    def chat(cls, model: DialogModel) -> Sensors:
        """Every modality typed in turns: a chat (``deixis script``, the TUI's chat box)."""
        return cls.with_modes(model, dict.fromkeys(model.modalities, TURNS))

    @classmethod
    def with_modes(cls, model: DialogModel, modes: Mapping[str, str]) -> Sensors:
        """Sensors with the given modes (from a log, or built by hand); unknown names or modes raise."""
        unknown = set(modes) ^ set(model.modalities)
        if unknown:
            raise ValueError(f"sensor modes must name every modality of the model once (not {sorted(unknown)})")
        bad = {m for m in modes.values() if m not in MODES}
        if bad:
            raise ValueError(f"unknown sensor mode {sorted(bad)[0]!r} (modes: {', '.join(MODES)})")
        answers = frozenset(n for n, m in model.modalities.items() if m.answers_questions)
        return cls(MappingProxyType(dict(modes)), answers)

    @property
    def waiting_informs(self) -> bool:
        """Whether waiting can bring evidence: some modality streams."""
        return STREAMED in self.modes.values()

    @property
    def turn_based(self) -> bool:
        """Whether the person takes turns with the robot: nothing streams."""
        return not self.waiting_informs

    @property
    def all_streamed(self) -> bool:
        return all(mode == STREAMED for mode in self.modes.values())

    def planned_always(self, name: str) -> bool:
        """Whether the planner expects modality ``name`` at every step."""
        return self.modes[name] == STREAMED

    def planned_in_reply(self, name: str) -> bool:
        """Whether the planner expects modality ``name`` in the step right after a question."""
        mode = self.modes[name]
        return mode == STREAMED or (mode == TURNS and name in self.answers)

    def to_json(self) -> dict[str, str]:
        return dict(self.modes)

    def describe(self) -> str:
        """One line: which modalities stream and which come in turns."""
        parts = []
        for mode in MODES:
            names = [n for n, m in self.modes.items() if m == mode]
            if names:
                parts.append(f"{mode}: {', '.join(names)}")
        return "; ".join(parts) or "no modalities"
