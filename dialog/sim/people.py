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


def unmade_modalities(model: DialogModel, config: SimulationConfig) -> list[str]:
    """The model's modalities the simulated person makes nothing for: pointing or gaze that no
    tracker reports (``simulation.gesture.enabled``, ``simulation.gaze.enabled``; FETCH had no eye
    tracker). The robot still expects them, as the thesis's robots planned with every modality."""
    silent = {kind for kind, rays in (("gesture", config.gesture), ("gaze", config.gaze)) if not rays.enabled}
    return [name for name in model.modalities if set(model.reads[name]) <= silent]


def make_person(name: str, model: DialogModel, config: SimulationConfig, rng: np.random.Generator) -> SimulatedPerson:
    try:
        kind = PEOPLE[name]
    except KeyError:
        raise UserError(f"unknown simulated person {name!r} (known: {', '.join(PEOPLE)})") from None
    return kind(model, config, rng)
