"""The ``sim`` input source: a simulated person in a live session, in real time.

``--input sim`` (or ``sim:SEED``, ``sim:PERSON`` or ``sim:PERSON:SEED``, PERSON ``simple``, the
default here, or ``realistic``: ``dialog.sim.people``) runs the same person as ``deixis simulate``
against the session's clock, one simulated participant for the session: each trial the person wants the next item of a shuffled
cycle (every item once per cycle, as the studies gave every item equally often), asks
for it, points and looks as the domain's ``simulation`` section says, and answers the
robot's questions by its own reading of them (docs/simulation.md). It streams every kind it
makes, so the robot plans with the thesis's model; and it is polled in every step (its
observations are made as the session's clock passes), so a session with it is
deterministic for a seed, on a real or a fake clock.
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from dialog import hookimpl
from dialog.actions import Action
from dialog.bounds import SEED_LIMIT
from dialog.errors import UserError
from dialog.inputs import ANY_KIND, Delivery, InputError, InputSource, RunningSource, SourceContext
from dialog.observation import Observation

STREAMS_ALL = MappingProxyType({ANY_KIND: Delivery(streamed=True)})


class RunningPerson(RunningSource):
    name = "sim"
    polled = True
    delivers = STREAMS_ALL

    def __init__(self, context: SourceContext, seed: int, person: str = "simple"):
        from dialog.sim.config import SimulationConfig  # the simulator, loaded once a session opens it
        from dialog.sim.people import make_person

        self.context = context
        config = SimulationConfig.model_validate(context.model.domain.simulation)
        self.rng = np.random.default_rng(seed)
        self.person = make_person(person, context.model, config, self.rng)
        self.order: list[int] = []

    def next_item(self) -> int:
        if not self.order:
            self.order = list(self.rng.permutation(self.context.model.world.n))
        return int(self.order.pop(0))

    def trial_started(self, trial: int, time: float) -> None:
        self.person.start_trial(self.next_item(), time)

    def robot_acted(self, action: Action, text: str, time: float) -> None:
        self.person.robot_acted(action, time)

    def poll(self, now: float) -> list[Observation]:
        return self.person.observations(now)


class SimInput(InputSource):
    name = "sim"
    description = "A simulated person (the domain's simulation section) asking, pointing and answering in real time."
    delivers = STREAMS_ALL

    def open(self, argument: str | None, context: SourceContext) -> RunningSource:
        from dialog.sim.people import PEOPLE

        parts = argument.split(":") if argument else []
        person = parts.pop(0) if parts and parts[0] in PEOPLE else "simple"
        try:
            if len(parts) > 1:
                raise ValueError
            seed = int(parts[0]) if parts else int(context.options.get("seed", 0))
            if not 0 <= seed < SEED_LIMIT:
                raise ValueError
        except ValueError:
            raise InputError(
                f"sim:{argument}: the argument is a random seed (a whole number from 0 to {SEED_LIMIT - 1:,}), "
                f"a person ({', '.join(PEOPLE)}), or PERSON:SEED"
            ) from None
        try:
            return RunningPerson(context, seed, person)
        except UserError as exc:
            raise InputError(f"sim:{argument}: {exc}") from None


@hookimpl
def register_inputs(register):
    register(SimInput())
