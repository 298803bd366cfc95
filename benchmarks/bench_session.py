"""The live loop: how much of each step is idle at the domain's rate, how fast it can go,
and the latency from a word arriving to the belief that includes it.

    python benchmarks/bench_session.py [--seconds 5] [--quick] [--json]

A synthetic source in a thread of its own emits a word, a pointing ray and a gaze ray, three
times a second (a recogniser's pace) or every 50 ms (faster than the loop's 14 Hz: all four
modalities busy, with a question pending after the robot asks), on the 6-item PVD and FETCH
domains. The baseline, measured in the same process, is the bare ``BeliefFilter.step`` with
the same observations: the loop's cost over it is the policy, the events and the thread
hand-over. A word's latency runs from the source handing it over to the belief that includes
it going out to the listeners: a period's step runs at its first observation, and an
observation after it in the same period is taken in at once by a measurement update alone
(dialog/session/loop.py), so a word never waits for a tick; it may wait for the step under
way (a decision). Target (issue 14): within 5 ms.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Sequence
from pathlib import Path

if __package__ in (None, ""):  # run as a script from a checkout, or by `deixis bench`
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from harness import FULL, Budget, calls, cli, per_unit, ratio_text, row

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


def run_session(domain_name: str, seconds: float, rate_hz: float | None, every_s: float) -> dict:
    """The loop with a ``Chatter`` every ``every_s`` for ``seconds``: its stats and each word's latency."""
    model = compile_model(load_domain(domain_name))
    latencies: list[float] = []
    words: list[float] = []  # when this step's words were handed over

    def listen(record):
        if record["event"] == "observation" and record["observation"]["kind"] == "speech":
            words.append(record["observation"]["time"])
        elif record["event"] == "belief":  # the belief that includes them, as it goes out
            now = session.clock()
            latencies.extend(now - handed for handed in words)
            words.clear()

    session = Session(model, resolve_policy(model, None), [], [listen], rate_hz=rate_hz, timeout_s=1e9)
    session.sources = [Chatter(model, session.clock, seconds, every_s)]
    stats = session.run()
    return {"stats": stats, "latencies": latencies, "rate_hz": session.rate_hz}


def baseline_step_s(domain_name: str, budget: Budget) -> list[float]:
    model = compile_model(load_domain(domain_name))
    chatter = Chatter(model, lambda: 0.0, 0.0)
    filt = BeliefFilter(model)
    observations = chatter.observations(0.5)

    def step() -> None:
        filt.reset()
        filt.step(observations, 0.5)

    return per_unit(calls(step), budget, warm=10)


EVERY_50_MS = "a word, a ray and a gaze every 50 ms"
# (rate, its rate_hz, input, its period): the domain's 14 Hz at both paces, and the loop with no sleep
RUNS = (
    ("14 Hz", None, "words 3/s", 1 / 3),
    ("14 Hz", None, EVERY_50_MS, 0.05),
    ("flat out", 1e6, EVERY_50_MS, 0.05),
)


def results(budget: Budget = FULL, seconds: float | None = None) -> list[dict]:
    seconds = seconds or budget.scaled(5.0, 0.6)
    rows = []
    for name in ("pvd", "fetch"):
        base = baseline_step_s(name, budget)
        for label, rate, pace, every in RUNS:
            run = run_session(name, seconds, rate, every)
            stats = run["stats"]
            step_s = stats.busy_s / max(stats.steps, 1)
            common = {"domain": name, "rate": label, "pace": pace, "steps_per_s": stats.steps_per_s}
            rows.append(
                row(
                    f"live loop step, {name}, {label}, {pace}",
                    6,
                    "loop step",
                    [step_s],
                    "a bare filter step",
                    base,
                    idle=stats.idle_fraction,
                    **common,
                )
            )
            lat = run["latencies"] or [float("nan")]
            rows.append(
                row(
                    f"word → belief latency, {name}, {label}, {pace}",
                    6,
                    "word",
                    lat,
                    mean_s=float(np.mean(lat)),
                    words=len(run["latencies"]),
                    period_s=1 / run["rate_hz"],
                    **common,
                )
            )
    return rows


def table(rows: list[dict]) -> str:
    lines = [
        "| domain | rate | input | steps/s | idle | ms per step | × bare filter step | word→belief latency mean / max (ms) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    steps = [r for r in rows if r["unit"] == "loop step"]
    words = [r for r in rows if r["unit"] == "word"]
    for step, word in zip(steps, words, strict=True):
        lines.append(
            f"| {step['domain']} | {step['rate']} | {step['pace']} | {step['steps_per_s']:.1f} | {step['idle']:.1%} | "
            f"{step['median_s'] * 1000:.3f} | {ratio_text(step['ratio'])} | {word['mean_s'] * 1000:.1f} / {word['max_s'] * 1000:.1f} |"
        )
    return "\n".join(lines)


def add_arguments(parser) -> None:
    parser.add_argument("--seconds", type=float, default=None, help="seconds per session (default 5, quick 0.6)")


def main(argv: Sequence[str] | None = None) -> int:
    return cli(__doc__, results, table, argv, add_arguments)


if __name__ == "__main__":
    sys.exit(main())
