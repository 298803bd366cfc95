"""Many simulated trials: on this process, a local process pool, or a Ray cluster.

Trial ``k`` wants item ``k mod n`` (the studies gave every item equally often, 4.4.2 and
7.4.2) and draws all its randomness, the person's and the planner's, from
``SeedSequence(seed, spawn_key=(k, ...))``, never from the worker that runs it: the same
seed gives the same numbers whatever the number of workers or the executor. Each worker
compiles the model and resolves the policy once per run and reuses them across trials.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass

import numpy as np

from dialog.domain.schema import Domain
from dialog.errors import UserError
from dialog.model import DialogModel, compile_model
from dialog.pomdp import compile_pomdp
from dialog.sim.config import SimulationConfig
from dialog.sim.person import SimulatedPerson
from dialog.sim.trial import TrialRunner

EXECUTORS = ("local", "ray")
FIELDS = ("desired", "picked", "time_s", "questions")


@dataclass(frozen=True)
class RunSpec:
    """Everything a worker needs to run trials: picklable, and the same on every worker."""

    domain: Domain
    layout: str | None = None
    feedback: tuple[str, ...] | None = None
    modalities: tuple[str, ...] | None = None
    policy: str | None = None
    seed: int = 0

    def key(self) -> str:
        return repr(
            (
                self.domain.model_dump_json(),
                self.layout,
                self.feedback,
                self.modalities,
                self.policy,
                self.seed,
            )
        )


@dataclass(frozen=True)
class Trials:
    """One row per trial, in trial order: the desired and picked item (-1: timeout), time, questions."""

    desired: np.ndarray
    picked: np.ndarray
    time_s: np.ndarray
    questions: np.ndarray

    def __len__(self) -> int:
        return len(self.desired)

    @property
    def correct(self) -> np.ndarray:
        return self.picked == self.desired

    @property
    def timed_out(self) -> np.ndarray:
        return self.picked < 0


def simulation_config(domain: Domain) -> SimulationConfig:
    return SimulationConfig.model_validate(domain.simulation)


def check_trials(trials: int) -> None:
    if trials < 1:
        raise UserError(f"--trials must be at least 1 (got {trials})")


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
        from dialog.policy import resolve_policy

        self.config = simulation_config(spec.domain)
        self.model: DialogModel = compile_model(spec.domain, spec.layout, spec.feedback, modalities=spec.modalities)
        self.policy = resolve_policy(self.model, spec.policy, seed=spec.seed)
        self.runner = TrialRunner(self.model, compile_pomdp(self.model), self.policy, self.config.timeout_s)
        self.person = SimulatedPerson(self.model, self.config, np.random.default_rng(spec.seed))
        self.seed = spec.seed

    def run(self, indices: np.ndarray) -> np.ndarray:
        rows = np.empty((len(indices), len(FIELDS) + 1))
        n = self.model.world.n
        for r, k in enumerate(indices):
            person_rng, planner_rng = trial_rngs(self.seed, int(k))
            self.policy.reseed(planner_rng)
            self.person.rng = person_rng  # the person draws everything from its ``rng``
            result = self.runner.run(self.person, int(k) % n)
            rows[r] = (k, result.desired, result.picked, result.time_s, result.questions)
        return rows


_workers: dict[str, Worker] = {}


def worker_for(spec: RunSpec) -> Worker:
    key = spec.key()
    if key not in _workers:
        _workers.clear()  # one run at a time per process
        _workers[key] = Worker(spec)
    return _workers[key]


def run_chunk(spec: RunSpec, indices: np.ndarray) -> np.ndarray:
    """Trials ``indices`` of ``spec``: rows of (index, desired, picked, time_s, questions)."""
    return worker_for(spec).run(indices)


def chunks(trials: int, workers: int) -> list[np.ndarray]:
    """Trial indices in chunks small enough for a live progress bar and an even spread."""
    size = max(1, min(250, math.ceil(trials / (workers * 8))))
    return [np.arange(start, min(start + size, trials)) for start in range(0, trials, size)]


Progress = Callable[[int], None]


def run_trials(
    spec: RunSpec,
    trials: int,
    workers: int | None = None,
    executor: str = "local",
    address: str | None = None,
    progress: Progress | None = None,
) -> Trials:
    """Run ``trials`` trials of ``spec``; ``progress(k)`` is told as each ``k`` trials finish."""
    check_trials(trials)
    workers = default_workers() if workers is None else workers
    if workers < 1:
        raise UserError(f"--workers must be at least 1 (got {workers})")
    worker_for(spec)  # compile here first: mistakes show at once, and forked workers inherit it
    parts = chunks(trials, workers)
    if executor == "ray":
        done = _ray(spec, parts, workers, address)
    elif executor == "local":
        done = _local(spec, parts, workers)
    else:
        raise UserError(f"unknown executor {executor!r} (known: {', '.join(EXECUTORS)})")
    rows = []
    for part in done:
        rows.append(part)
        if progress is not None:
            progress(len(part))
    table = np.concatenate(rows)
    table = table[np.argsort(table[:, 0], kind="stable")]
    return Trials(table[:, 1].astype(int), table[:, 2].astype(int), table[:, 3], table[:, 4].astype(int))


def _local(spec: RunSpec, parts: list[np.ndarray], workers: int) -> Iterator[np.ndarray]:
    if workers == 1 or len(parts) == 1:
        for part in parts:
            yield run_chunk(spec, part)
        return
    with ProcessPoolExecutor(max_workers=min(workers, len(parts))) as pool:
        futures = [pool.submit(run_chunk, spec, part) for part in parts]
        for future in as_completed(futures):
            yield future.result()


def _ray(spec: RunSpec, parts: list[np.ndarray], workers: int, address: str | None) -> Iterator[np.ndarray]:
    try:
        import ray
    except ImportError:
        raise UserError("--executor ray needs Ray: pip install 'deixis[ray]'") from None
    if not ray.is_initialized():
        options = {"address": address} if address else {"num_cpus": workers}
        ray.init(ignore_reinit_error=True, include_dashboard=False, log_to_driver=False, **options)
    remote = ray.remote(run_chunk)
    shared = ray.put(spec)
    pending = [remote.remote(shared, part) for part in parts]
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        yield ray.get(ready[0])
