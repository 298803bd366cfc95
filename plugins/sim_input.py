"""The ``sim`` input source: a simulated person in a live session, in real time.

``--input sim`` (or ``sim:SEED``) runs the same ``SimulatedPerson`` as ``deixis simulate``
against the session's clock: each trial the person wants the next item of a shuffled
cycle (every item once per cycle, as the studies gave every item equally often), asks
for it, points and looks as the domain's ``simulation`` section says, and answers the
robot's questions by its own reading of them (docs/simulation.md).
"""

from __future__ import annotations

import threading

import numpy as np

from dialog import hookimpl
from dialog.actions import Action
from dialog.inputs import Emit, InputError, InputSource, RunningSource, SourceContext
from dialog.sim.config import SimulationConfig
from dialog.sim.person import SimulatedPerson

POLL_S = 0.05  # the longest the source sleeps, so that it notices a new trial or a stop soon


class RunningPerson(RunningSource):
    name = "sim"

    def __init__(self, context: SourceContext, seed: int):
        self.context = context
        config = SimulationConfig.model_validate(context.model.domain.simulation)
        self.rng = np.random.default_rng(seed)
        self.person = SimulatedPerson(context.model, config, self.rng)
        self.order: list[int] = []
        self.lock = threading.Lock()
        self.wake = threading.Event()

    def next_item(self) -> int:
        if not self.order:
            self.order = list(self.rng.permutation(self.context.model.world.n))
        return int(self.order.pop(0))

    def trial_started(self, trial: int, time: float) -> None:
        with self.lock:
            self.person.start_trial(self.next_item(), time)
        self.wake.set()

    def robot_acted(self, action: Action, text: str, time: float) -> None:
        with self.lock:
            self.person.robot_acted(action, time)
        self.wake.set()

    def run(self, emit: Emit, stop: threading.Event) -> None:
        clock = self.context.clock
        while not stop.is_set():
            with self.lock:
                observations = self.person.observations(clock())
                due = self.person.next_time()
            for observation in observations:
                emit(observation)
            self.wake.wait(max(0.0, min(due - clock(), POLL_S)))
            self.wake.clear()


class SimInput(InputSource):
    name = "sim"
    description = "A simulated person (the domain's simulation section) asking, pointing and answering in real time."

    def open(self, argument: str | None, context: SourceContext) -> RunningSource:
        try:
            seed = int(argument) if argument else int(context.options.get("seed", 0))
        except ValueError:
            raise InputError(f"sim:{argument}: the argument is a random seed, a whole number") from None
        return RunningPerson(context, seed)


@hookimpl
def register_inputs(register):
    register(SimInput())
