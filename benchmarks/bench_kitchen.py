"""Belief updates per second on the 70-item kitchen, with the bigram prior (chapter 3's context).

    python benchmarks/bench_kitchen.py [--quick] [--json]

Two rates, each against a baseline measured in the same process:

- *step*: one ``BeliefFilter.step`` within a request (the kitchen's modalities: a spoken word,
  a pointing ray from the hand, no answer), as ``deixis bench belief`` measures it;
- *request*: a new request's prior, ``trial_prior(transition, ids, history)`` (the bigram
  after the last item handed over, docs/context.md), then that step.

The baselines are the same math by hand in tight numpy: the domain's tables made beforehand
(log word rows, unit vectors from the hand, the log bigram matrix), the observations already
arrays; the log-likelihoods summed onto the log prior, then normalised. The ratio is what the
framework's generality costs. The process is pinned to one core while it runs.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from pathlib import Path

if __package__ in (None, ""):  # run as a script from a checkout, or by `deixis bench`
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from harness import FULL, Budget, cli, interleaved, one_core, row

from dialog.domain import load_domain
from dialog.filter import BeliefFilter
from dialog.model import DialogModel, compile_model
from dialog.observation import Observation, ray, speech
from dialog.transition import trial_prior

POOL = 64  # distinct requests, cycled through


def request_pool(model: DialogModel, rng: np.random.Generator) -> list[tuple[int, list[Observation]]]:
    """(the item handed over before, the request's observations): a word of the desired item, a ray near it."""
    world = model.world
    pool = []
    for _ in range(POOL):
        desired, before = rng.integers(world.n, size=2)
        word = world.items[desired].words[0]
        target = world.positions[desired] - world.hand + rng.normal(0.0, 0.03, 3)
        pool.append((int(before), [speech(["the", word]), ray("gesture", world.hand.tolist(), target.tolist())]))
    return pool


def deixis_steps(model: DialogModel, pool) -> Callable[[int], None]:
    filt = BeliefFilter(model)

    def run(steps: int) -> None:
        filt.reset()
        step = filt.step
        for i in range(steps):
            step(pool[i % POOL][1], 0.0)

    return run


def deixis_requests(model: DialogModel, pool) -> Callable[[int], None]:
    filt = BeliefFilter(model)
    transition, ids = model.transition, model.item_ids

    def run(steps: int) -> None:
        step = filt.step
        for i in range(steps):
            before, observations = pool[i % POOL]
            filt.belief = trial_prior(transition, ids, [before])
            step(observations, 0.0)

    return run


def baseline(model: DialogModel, pool, with_prior: bool) -> Callable[[int], None]:
    """The same math by hand: log word rows, the ray's Gaussian in angle, the log bigram row."""
    world, n = model.world, model.world.n
    language, gesture = model.domain.modalities["language"], model.domain.modalities["gesture"]
    alpha, p_l = language["alpha"], language["p_l"]
    sigma, p_g, threshold = gesture["sigma"], gesture["p_g"], gesture["threshold"]
    m = world.word_matrix
    first_words = np.log(p_l) + np.log((m + alpha) / (m.sum(axis=0) + alpha * len(world.vocabulary)))
    no_answer = np.full(n, np.log(1 - model.domain.modalities["response"]["p_r"]))
    to_items = world.positions - world.hand
    units = to_items / np.linalg.norm(to_items, axis=1, keepdims=True)
    peak, none, far = np.log(p_g / (sigma * np.sqrt(2 * np.pi))), np.log1p(-p_g), np.cos(threshold)
    log_bigram = np.log(np.array([model.transition.prior([k]) for k in range(n)]))
    index = world.word_index
    prepared = []
    for before, (said, pointed) in pool:
        rows = [index[w] for w in said.data["words"] if w in index]
        direction = np.array(pointed.data["direction"])
        prepared.append((before, rows[0], direction / np.linalg.norm(direction)))

    def run(steps: int) -> None:
        log = np.full(n, -np.log(n))
        for i in range(steps):
            before, row, direction = prepared[i % POOL]
            if with_prior:
                log = log_bigram[before].copy()
            cos = units @ direction
            if cos.max() < far:
                ray_log = none
            else:
                theta = np.arccos(np.clip(cos, -1.0, 1.0, out=cos), out=cos)
                theta *= theta
                theta *= -1.0 / (2 * sigma**2)
                theta += peak
                ray_log = theta
            log = log + first_words[row] + no_answer + ray_log
            log -= log.max()
            log -= np.log(np.exp(log).sum())

    return run


def results(budget: Budget = FULL, seed: int = 0) -> list[dict]:
    model = compile_model(load_domain("kitchen"))
    pool = request_pool(model, np.random.default_rng(seed))
    restore = one_core()
    try:
        step, step_base, request, request_base = interleaved(
            [
                deixis_steps(model, pool),
                baseline(model, pool, with_prior=False),
                deixis_requests(model, pool),
                baseline(model, pool, with_prior=True),
            ],
            budget,
            warm=50,
        )
    finally:
        restore()
    n = model.world.n
    return [
        row("kitchen: belief update (a word, a ray)", n, "belief update", step, "hand-written numpy", step_base),
        row(
            "kitchen: request (bigram prior + belief update)", n, "request", request, "hand-written numpy", request_base
        ),
    ]


def table(rows: list[dict]) -> str:
    lines = [f"{'kitchen, 70 items':<30}  {'deixis/s':>10}  {'µs':>6}  {'numpy/s':>10}  {'µs':>6}  {'ratio':>6}"]
    for r, what in zip(rows, ("step", "request (bigram prior + step)"), strict=True):
        ours, base = r["median_s"], r["baseline_median_s"]
        lines.append(
            f"{what:<30}  {1 / ours:>10,.0f}  {ours * 1e6:>6.1f}  {1 / base:>10,.0f}  {base * 1e6:>6.1f}  {base / ours:>6.2f}"
        )
    lines.append("ratio: deixis over the plain-numpy baseline's rate (1.00: as fast as hand-written numpy)")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    return cli(__doc__, results, table, argv)


if __name__ == "__main__":
    sys.exit(main())
