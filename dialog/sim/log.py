"""Simulated trials written as a session log (``deixis simulate ... --log FILE``).

Each trial is a session of its own in the log (a ``session`` header, the trial, ``end``), on
the simulated clock from 0, so that ``deixis replay`` rebuilds and checks it as it does a live
session, and ``deixis fit`` learns from it. What the robot's filter took in is recorded as the
live loop records it: each step's observations, then the belief, then the action decided in
that step. The trial runner (``dialog.sim.trial``) is watched through the person it talks to
(``Recording``): every observation the person hands over and every action it is told of passes
through, and a filter of the log's own, stepped exactly as the runner steps its filter, gives
the beliefs. A decision at a tick that took nothing in is logged as a step with no observation
(the live loop steps every tick; such a step leaves the belief as it is, which is when the
runner skips it).

**Seeds.** Replay makes a session's policy from its header's seed, so trial k plans with a
policy drawing from ``planner_seed(seed, k)`` (``SeedSequence(seed, spawn_key=(k, 1))``'s first
63 bits), recorded in its header, instead of the generator a run without ``--log`` gives it: the
person's draws are the same, the planner's samples differ, and the figures differ by that
sampling noise only. Trials run one after another in this process (``--workers`` is not used):
1,000 PVD trials in about 3 s, 1,000 of FETCH's ambiguous layout (110,000 lines) in about 10 s. A policy solved from the seed
(``--policy perseus`` by name) is solved again by replay with each trial's seed: give a solved
policy file instead if such a log is to replay.

Trial events carry ``desired``, the item the person wanted: a simulation knows it, as a study
that told its participants what to ask for does; ``deixis fit`` takes it as the trial's outcome.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from dialog.acting import carry_out
from dialog.actions import PICK, Action
from dialog.errors import UserError
from dialog.filter import BeliefFilter
from dialog.guard import Fault, note_faults
from dialog.model import DialogModel
from dialog.observation import Observation
from dialog.sensors import Sensors
from dialog.session.events import FORMAT, VERSION, event
from dialog.session.log import LogWriter
from dialog.sim.runner import FIELDS, Trials, check_trials, worker_for
from dialog.sim.trial import Person, TrialResult
from dialog.turns import Handovers

Listener = Callable[[dict[str, Any]], None]


def planner_seed(seed: int, index: int) -> int:
    """Trial ``index``'s planner seed, an integer a session header can hold (below 2^63)."""
    state = np.random.SeedSequence(seed, spawn_key=(index, 1)).generate_state(1, np.uint64)
    return int(state[0]) >> 1


class TrialLog:
    """One trial's events, as a session of its own."""

    def __init__(self, model: DialogModel, header: dict[str, Any], emit: Listener, every_tick: bool, clock: str):
        self.model, self.emit, self.every_tick = model, emit, every_tick
        self.filter = BeliefFilter(model, sensors=Sensors.streaming(model))
        self.step, self.step_t, self.t = 0, -1.0, 0.0
        self.listening = clock == "start"  # the ``heard`` clock takes nothing in before the first word
        self.desired: int | None = None
        emit(event("session", t=0.0, **header))

    def started(self, desired: int) -> None:
        self.desired = desired
        self.emit(event("trial", trial=1, status="started", t=0.0, desired=self.model.item_ids[desired]))

    def observed(self, observations: list[Observation], now: float) -> None:
        if not self.listening:
            if not any(o.kind == "speech" for o in observations):
                return
            self.listening = True
        if observations or self.every_tick:
            self._step(observations, now)

    def _step(self, observations: list[Observation], now: float) -> None:
        self.step += 1
        for o in observations:
            self.emit(event("observation", step=self.step, t=now, observation=o.to_json()))
        self.filter.step(observations, now)
        self.emit(event("belief", step=self.step, trial=1, t=now, belief=self.filter.belief.as_dict()))
        self.step_t = self.t = now

    def acted(self, action: Action, now: float) -> None:
        if self.step_t != now:  # the runner decided at a tick it did not step: the live loop steps it
            self._step([], now)
        ids = self.model.item_ids
        text = carry_out(self.model, self.filter, action, now)
        self.emit(event("action", step=self.step, trial=1, t=now, action=action.to_json(ids), text=text))
        self.picked = action.item if action.kind == PICK else None

    picked: int | None = None

    def finish(self, result: TrialResult, timeout_s: float) -> None:
        assert self.desired is not None
        desired = self.model.item_ids[self.desired]
        if result.timed_out:
            end = max(self.t, timeout_s)
            self.emit(event("trial", trial=1, status="timeout", t=end, duration_s=result.time_s, desired=desired))
        else:
            item = self.model.item_ids[result.picked]
            end = self.t
            self.emit(
                event("trial", trial=1, status="picked", item=item, t=end, duration_s=result.time_s, desired=desired)
            )
        self.emit(event("end", reason="trials", t=end, steps=self.step, idle_fraction=0.0))


class Recording:
    """A simulated person whose exchanges with the robot go into a ``TrialLog`` as they happen."""

    def __init__(self, person: Person, log: TrialLog):
        self.person, self.log = person, log

    def start_trial(self, desired: int, time: float) -> None:
        self.person.start_trial(desired, time)
        self.log.started(desired)

    def observations(self, until: float) -> list[Observation]:
        made = self.person.observations(until)
        self.log.observed(made, until)
        return made

    def robot_acted(self, action: Action, time: float) -> None:
        self.log.acted(action, time)
        self.person.robot_acted(action, time)

    def next_time(self) -> float:
        return self.person.next_time()


def run_logged(
    spec: Any, trials: int, path: str, source: tuple[str, str] | None = None, progress=None, person: Any = None
) -> Trials:
    """Run ``trials`` trials of ``spec`` in this process, appending each to the log at ``path`` as a
    session; ``source`` is the domain's (file, text), recorded so that the log stands alone (by
    default the spec's own ``source``).
    ``person`` replaces the spec's simulated person (one with ``meet`` and an ``rng``, as
    ``dialog.sim.person``'s: a test's person of known parameters)."""
    check_trials(trials)
    worker = worker_for(spec)
    if person is not None:
        worker.person = person
    if Handovers(worker.model).prior()[1] != "uniform":
        raise UserError(
            f"--log: domain {worker.model.domain.name!r} starts a trial from its transition's prior (a context "
            "model), the simulator from a uniform belief: a replay of the log would not match; not logged"
        )
    model = worker.model
    file, text = source or spec.source
    base = {
        "format": FORMAT,
        "version": VERSION,
        **spec.record(model),  # the one record of which model and policy (dialog/spec.py), and the person
        "domain_file": file,
        "domain_text": text,
        "rate_hz": model.domain.rate_hz,
        "timeout_s": worker.config.timeout_s,
        "inputs": ["sim"],
        "sensors": Sensors.streaming(model).to_json(),
    }
    rows = np.empty((trials, len(FIELDS)))
    faults: dict[str, Fault] = {}
    writer = LogWriter(path)
    try:
        for k in range(trials):
            desired = worker.prepare(k)
            seed = planner_seed(spec.seed, k)
            worker.policy.reseed(np.random.default_rng(seed))
            log = TrialLog(model, {**base, "seed": seed}, writer, worker.runner.every_tick, worker.clock)
            result = worker.runner.run(Recording(worker.person, log), desired, worker.clock)
            log.finish(result, worker.config.timeout_s)
            rows[k] = (result.desired, result.picked, result.time_s, result.questions)
            note_faults(faults, model.faults, result.errors, k + 1)
            if progress is not None:
                progress(1)
    finally:
        writer.close()
    return Trials(
        rows[:, 0].astype(np.int32), rows[:, 1].astype(np.int32), rows[:, 2], rows[:, 3].astype(np.int32), faults
    )
