"""The simulated people by name: ``simple`` (the first one, kept for comparison) and ``realistic``."""

from __future__ import annotations

import numpy as np

from dialog.errors import UserError
from dialog.model import DialogModel
from dialog.sim.config import SimulationConfig
from dialog.sim.person import SimulatedPerson
from dialog.sim.realistic import RealisticPerson

PEOPLE: dict[str, type[SimulatedPerson]] = {"simple": SimulatedPerson, "realistic": RealisticPerson}
DEFAULT_PERSON = "realistic"


def make_person(name: str, model: DialogModel, config: SimulationConfig, rng: np.random.Generator) -> SimulatedPerson:
    try:
        kind = PEOPLE[name]
    except KeyError:
        raise UserError(f"unknown simulated person {name!r} (known: {', '.join(PEOPLE)})") from None
    return kind(model, config, rng)
