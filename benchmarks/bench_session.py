"""The live loop: how much of each step is idle at the domain's rate, how fast it can go,
and the latency from a word arriving to the belief that includes it.

    python benchmarks/bench_session.py [--seconds 5]

A synthetic source emits a word, a pointing ray and a gaze ray every 50 ms (all
four modalities busy, with a question pending after the robot asks), on the 6-item
PVD and FETCH domains. The baseline, measured in the same process, is the bare
``BeliefFilter.step`` with the same observations: the loop's cost over it is the
policy, the events and the thread hand-over.
"""

from __future__ import annotations

import argparse
import threading
import time

import numpy as np

from dialog.domain import load_domain
from dialog.filter import BeliefFilter
from dialog.inputs import RunningSource
from dialog.model import compile_model
from dialog.observation import ray, speech
from dialog.policy import resolve_policy
from dialog.session.loop import Session


class Chatter(RunningSource):
    """Words, pointing and gaze at the first item, every ``every_s`` seconds."""

    name = "chatter"

    def __init__(self, model, clock, seconds: float, every_s: float = 0.05):
        self.model, self.clock, self.seconds, self.every_s = model, clock, seconds, every_s

    def observations(self, now: float):
        world = self.model.world
        target = world.positions[0]
        word = world.items[0].words[now.__hash__() % len(world.items[0].words)]
        return [
            speech([word], now, self.name),
            ray("gesture", world.hand, target - world.hand, now, self.name),
            ray("gaze", world.head, target - world.head, now, self.name),
        ]

    def run(self, emit, stop: threading.Event) -> None:
        while not stop.is_set() and self.clock() < self.seconds:
            for observation in self.observations(self.clock()):
                emit(observation)
            stop.wait(self.every_s)


def measure(domain_name: str, seconds: float, rate_hz: float | None) -> dict[str, float]:
    model = compile_model(load_domain(domain_name))
    latencies: list[float] = []

    def listen(record):
        if record["event"] == "observation" and record["observation"]["kind"] == "speech":
            latencies.append(record["t"] - record["observation"]["time"])

    session = Session(model, resolve_policy(model, None), [], [listen], rate_hz=rate_hz, timeout_s=1e9)
    session.sources = [Chatter(model, session.clock, seconds)]
    stats = session.run()
    lat = np.array(latencies) * 1000
    return {
        "steps_per_s": stats.steps_per_s,
        "idle": stats.idle_fraction,
        "step_ms": stats.busy_s / max(stats.steps, 1) * 1000,
        "latency_mean_ms": float(lat.mean()),
        "latency_max_ms": float(lat.max()),
    }


def baseline_step_ms(domain_name: str, repeats: int = 2000) -> float:
    model = compile_model(load_domain(domain_name))
    chatter = Chatter(model, lambda: 0.0, 0.0)
    filt = BeliefFilter(model)
    observations = chatter.observations(0.5)
    started = time.perf_counter()
    for _ in range(repeats):
        filt.reset()
        filt.step(observations, 0.5)
    return (time.perf_counter() - started) / repeats * 1000


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0)
    args = parser.parse_args(argv)
    print("| domain | rate | steps/s | idle | ms per step | × bare filter step | word→belief latency mean / max (ms) |")
    print("|---|---|---|---|---|---|---|")
    for name in ("pvd", "fetch"):
        base = baseline_step_ms(name)
        for label, rate in (("14 Hz", None), ("flat out", 1e6)):
            r = measure(name, args.seconds, rate)
            print(
                f"| {name} | {label} | {r['steps_per_s']:.1f} | {r['idle']:.1%} | {r['step_ms']:.3f} | "
                f"{r['step_ms'] / base:.1f} | {r['latency_mean_ms']:.1f} / {r['latency_max_ms']:.1f} |"
            )


if __name__ == "__main__":
    main()
