"""Many simulated trials: on this process, a local process pool, or a Ray cluster.

Trial ``k`` wants item ``k mod n`` (the studies gave every item equally often, 4.4.2 and
7.4.2) and draws all its randomness, the person's and the planner's, from
``SeedSequence(seed, spawn_key=(k, ...))``, never from the worker that runs it: the same
seed gives the same numbers whatever the number of workers or the executor. Trials come in
simulated participants (``participant_size`` consecutive trials, every item three times);
a participant's own parameters (the realistic person's offsets) come from
``SeedSequence(seed, spawn_key=(p, 2))`` for participant ``p``, also whatever the workers. Each worker
compiles the model and resolves the policy once per run and reuses them across trials.
A plugin that fails in a worker is disabled there for the rest of the run
(``dialog.guard``); the faults come back with the rows and ``Trials.faults`` names them.
Runs of at least ``LOCKSTEP_MIN_TRIALS`` that ``dialog.sim.lockstep`` can take (the simple or the
realistic person without an eye tracker, built-in FETCH-style modalities, sparse sampling or a
baseline) go as arrays in aligned blocks of
``BLOCK`` trials, each block with a generator of its own: the same distribution, other numbers.
"""

from __future__ import annotations

import itertools
import math
import multiprocessing
import os
import queue
import signal
from collections.abc import Callable, Generator, Iterator, Mapping
from contextlib import closing
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from dialog.bounds import MAX_TRIALS
from dialog.domain.schema import Domain
from dialog.errors import UserError
from dialog.guard import Fault, note_faults
from dialog.model import DialogModel
from dialog.pomdp import compile_pomdp
from dialog.sim.config import SimulationConfig
from dialog.sim.lockstep import BLOCK, LOCKSTEP_MIN_TRIALS, lockstep_for
from dialog.sim.participants import participant_rng, participant_size
from dialog.sim.people import DEFAULT_PERSON, make_person
from dialog.sim.trial import CLOCKS, TrialRunner
from dialog.spec import ModelSpec

EXECUTORS = ("local", "ray")
FIELDS = ("desired", "picked", "time_s", "questions")
BYTES_PER_TRIAL = 4 + 4 + 8 + 4  # a trial's row in ``TrialTable``: int32, int32, float64, int32
IN_FLIGHT = 2  # chunks handed to each worker at a time: one running, one waiting


@dataclass(frozen=True)
class RunSpec(ModelSpec):
    """Which model and policy (``dialog.spec.ModelSpec``: domain, layout, feedback, modalities,
    policy, seed), and the simulated person and the trial clock. Picklable, the same on every worker.

    A domain named by its file is read and validated when the spec is made (its mistakes show before
    any worker starts), so ``domain`` is always the loaded ``Domain``; the file's name and text stay
    the spec's ``source``, for the log's record."""

    domain: Domain
    person: str = DEFAULT_PERSON  # dialog.sim.people
    clock: str = "start"  # dialog.sim.trial.CLOCKS: what a trial's time counts from

    def __post_init__(self) -> None:
        super().__post_init__()
        if isinstance(self.domain, str):
            object.__setattr__(self, "domain", self.loaded)  # ``source`` keeps the file's name and text

    def record(self, model: DialogModel) -> dict[str, Any]:
        """``ModelSpec.record`` and the person and clock: what a log of simulated trials records."""
        return {**super().record(model), "person": self.person, "clock": self.clock}

    def key(self) -> str:
        """Equal for runs a worker may serve with one compiled model (the domain by its text)."""
        return repr(
            (self.source, self.layout, self.feedback, self.modalities, self.policy, self.seed, self.person, self.clock)
        )


@dataclass(frozen=True)
class Trials:
    """One row per trial, in trial order: the desired and picked item (-1: timeout), time, questions."""

    desired: np.ndarray
    picked: np.ndarray
    time_s: np.ndarray
    questions: np.ndarray
    faults: Mapping[str, Fault] = field(default_factory=dict)  # the plugin faults found, by key, each once
    engine: str = "per trial"  # or "lockstep" (dialog.sim.lockstep): how the trials were run

    def __len__(self) -> int:
        return len(self.desired)

    @cached_property  # the report slices it per participant: computed once, not per slice
    def correct(self) -> np.ndarray:
        return self.picked == self.desired

    @property
    def timed_out(self) -> np.ndarray:
        return self.picked < 0


def simulation_config(spec: ModelSpec) -> SimulationConfig:
    """The simulated person's parameters: the domain's ``simulation`` section."""
    return SimulationConfig.model_validate(spec.loaded.simulation)


def check_trials(trials: int) -> None:
    if not 1 <= trials <= MAX_TRIALS:
        raise UserError(f"--trials must be from 1 to {MAX_TRIALS:,} (got {trials:,})")


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def trial_rngs(seed: int, index: int) -> tuple[np.random.Generator, np.random.Generator]:
    """The person's and the planner's generators of trial ``index``."""
    person = np.random.SeedSequence(seed, spawn_key=(index, 0))
    planner = np.random.SeedSequence(seed, spawn_key=(index, 1))
    return np.random.default_rng(person), np.random.default_rng(planner)


class Worker:
    """A compiled model, policy and trial runner for one ``RunSpec``."""

    def __init__(self, spec: RunSpec):
        self.config = simulation_config(spec)
        self.model: DialogModel = spec.compile()
        self.policy = spec.policy_for(self.model)  # planning for every modality streamed, as the thesis's robots did
        self.runner = TrialRunner(self.model, compile_pomdp(self.model), self.policy, self.config.timeout_s)
        if spec.clock not in CLOCKS:
            raise UserError(f"unknown trial clock {spec.clock!r} (known: {', '.join(CLOCKS)})")
        self.clock = spec.clock
        self.person = make_person(spec.person, self.model, self.config, np.random.default_rng(spec.seed))
        self.seed = spec.seed
        self.participant = -1  # the participant the person is now
        self.lockstep = lockstep_for(self.model, self.policy, self.config, self.runner.rules, spec.person, spec.clock)

    def prepare(self, k: int) -> int:
        """Set trial ``k`` up: its generators and its participant. Returns the item it wants."""
        person_rng, planner_rng = trial_rngs(self.seed, k)
        self.policy.reseed(planner_rng)
        participant = k // participant_size(self.model.world.n)
        if participant != self.participant:
            self.person.meet(participant_rng(self.seed, participant))
            self.participant = participant
        self.person.rng = person_rng  # the person draws everything else from its ``rng``
        return k % self.model.world.n

    def run(self, indices: range) -> tuple[np.ndarray, dict[str, Fault]]:
        """The rows of trials ``indices``, and the faults found while running them (each once)."""
        if self.lockstep is not None and len(indices) >= LOCKSTEP_MIN_TRIALS:  # as arrays (dialog.sim.lockstep)
            return self.lockstep.rows(indices, self.seed), {}
        rows = np.empty((len(indices), len(FIELDS)))
        faults: dict[str, Fault] = {}
        for r, k in enumerate(indices):
            result = self.runner.run(self.person, self.prepare(int(k)), self.clock)
            rows[r] = (result.desired, result.picked, result.time_s, result.questions)
            note_faults(
                faults, self.model.faults, (*result.errors, *self.model.faults.drain()), k + 1
            )  # the person's too
        return rows, faults


_workers: dict[str, Worker] = {}


def worker_for(spec: RunSpec) -> Worker:
    key = spec.key()
    if key not in _workers:
        _workers.clear()  # one run at a time per process
        _workers[key] = Worker(spec)
    return _workers[key]


def run_chunk(spec: RunSpec, start: int, stop: int) -> tuple[int, np.ndarray, dict[str, Fault]]:
    """Trials ``start`` to ``stop`` of ``spec``: ``start``, rows of (desired, picked, time_s,
    questions), and the plugin faults found on the way."""
    try:
        rows, faults = worker_for(spec).run(range(start, stop))
    except SystemExit as exc:  # a plugin's sys.exit: in a pool's worker it would kill the worker and hang the run
        which = f"trial {start + 1}" if stop - start == 1 else f"trials {start + 1} to {stop}"
        raise UserError(f"a plugin called exit ({exc!r}) in {which}; the run stopped") from None
    return start, rows, faults


Chunk = tuple[int, int]  # trials start to stop


def chunks(trials: int, workers: int, size: int | None = None) -> Iterator[Chunk]:
    """Trials in chunks small enough for a live progress bar and an even spread, made as they are
    needed; ``size`` fixes their size (lockstep blocks, whose numbers depend on their bounds)."""
    size = size or max(1, min(250, math.ceil(trials / (workers * 8))))
    for start in range(0, trials, size):
        yield start, min(start + size, trials)


class TrialTable:
    """Every trial's row in compact arrays, filled as chunks come back in any order (``BYTES_PER_TRIAL``)."""

    def __init__(self, trials: int):
        self.desired = np.empty(trials, dtype=np.int32)
        self.picked = np.empty(trials, dtype=np.int32)
        self.time_s = np.empty(trials, dtype=np.float64)
        self.questions = np.empty(trials, dtype=np.int32)
        self.faults: dict[str, Fault] = {}

    def fill(self, start: int, rows: np.ndarray, faults: Mapping[str, Fault] = {}) -> None:
        for source, message in faults.items():
            self.faults.setdefault(source, message)
        stop = start + len(rows)
        self.desired[start:stop], self.picked[start:stop] = rows[:, 0], rows[:, 1]
        self.time_s[start:stop], self.questions[start:stop] = rows[:, 2], rows[:, 3]

    def trials(self, engine: str = "per trial") -> Trials:
        return Trials(self.desired, self.picked, self.time_s, self.questions, dict(self.faults), engine)


Progress = Callable[[int], None]


def run_trials(
    spec: RunSpec,
    trials: int,
    workers: int | None = None,
    executor: str = "local",
    address: str | None = None,
    progress: Progress | None = None,
) -> Trials:
    """Run ``trials`` trials of ``spec``; ``progress(k)`` is told as each ``k`` trials finish.

    Chunks are made as workers take them, at most ``IN_FLIGHT`` per worker at a time, and
    each chunk's rows go straight into the table: memory is the table's (``BYTES_PER_TRIAL``
    a trial) and a few chunks, whatever ``trials``. A local pool has at most one worker per
    core (``local_workers``); an interrupted run (ctrl-C) stops every worker before it returns.
    """
    check_trials(trials)
    workers = default_workers() if workers is None else workers
    if workers < 1:
        raise UserError(f"--workers must be at least 1 (got {workers})")
    lockstep = worker_for(spec).lockstep is not None and trials >= LOCKSTEP_MIN_TRIALS  # compiled here first
    parts = chunks(trials, workers, BLOCK) if lockstep else chunks(trials, workers)
    if executor == "ray":
        done = _ray(spec, parts, workers, address)
    elif executor == "local":
        workers = min(local_workers(workers), trials)
        done = _local(spec, parts, workers)
    else:
        raise UserError(f"unknown executor {executor!r} (known: {', '.join(EXECUTORS)})")
    table = TrialTable(trials)
    with closing(done):  # stops the workers at once if this loop ends early
        for start, rows, faults in done:
            table.fill(start, rows, faults)
            if progress is not None:
                progress(len(rows))
    return table.trials("lockstep" if lockstep else "per trial")


def local_workers(requested: int) -> int:
    """The worker processes a local pool starts: no more than the cores (more would only compete)."""
    return max(1, min(requested, default_workers()))


def _quiet_worker() -> None:
    """A pool worker leaves ctrl-C to the parent, which terminates the pool (no traceback per worker)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _local(spec: RunSpec, parts: Iterator[Chunk], workers: int) -> Generator[tuple[int, np.ndarray, dict[str, Fault]]]:
    if workers == 1:
        for start, stop in parts:
            yield run_chunk(spec, start, stop)
        return
    finished: queue.SimpleQueue = queue.SimpleQueue()  # results and errors, as the pool's thread hands them over
    with multiprocessing.Pool(workers, initializer=_quiet_worker) as pool:  # leaving it terminates every worker

        def submit(part: Chunk | None) -> int:
            if part is None:
                return 0
            pool.apply_async(run_chunk, (spec, *part), callback=finished.put, error_callback=finished.put)
            return 1

        in_flight = sum(submit(part) for part in itertools.islice(parts, IN_FLIGHT * workers))
        while in_flight:
            result = finished.get()
            if isinstance(result, BaseException):
                raise result
            yield result
            in_flight += submit(next(parts, None)) - 1


def _ray(
    spec: RunSpec, parts: Iterator[Chunk], workers: int, address: str | None
) -> Generator[tuple[int, np.ndarray, dict[str, Fault]]]:
    try:
        import ray
    except ImportError:
        raise UserError("--executor ray needs Ray: pip install 'deixis[ray]'") from None
    if not ray.is_initialized():
        options = {"address": address} if address else {"num_cpus": workers}
        ray.init(ignore_reinit_error=True, include_dashboard=False, log_to_driver=False, **options)
    remote = ray.remote(run_chunk)
    shared = ray.put(spec)
    pending = [remote.remote(shared, *part) for part in itertools.islice(parts, IN_FLIGHT * workers)]
    try:
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            yield ray.get(ready[0])
            part = next(parts, None)
            if part is not None:
                pending.append(remote.remote(shared, *part))
    finally:
        for ref in pending:  # interrupted, or a chunk failed: the rest is not wanted
            ray.cancel(ref, force=True)
