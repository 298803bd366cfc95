"""Belief updates per second: one ``BeliefFilter.step`` with all four modalities.

    python benchmarks/bench_belief.py [--sizes 6 70 1000] [--quick] [--json]

Each step carries a speech observation ("the red marker yes"), a pointing ray, a gaze
ray and, a question having been asked a few seconds earlier, a yes/no answer, on
synthetic spatial domains of 6, 70 and 1,000 items. The baseline, measured in the same
process, is the same math written by hand in tight plain numpy (the log-likelihood sum
and the normalisation), with the domain's tables made beforehand and the observations
already arrays: the ratio is what the framework's generality costs. The process is pinned to
one core while it runs. Targets (issue 14): 500,000 updates/s at 6 items, 100,000 at 1,000.

A second row per size measures the same steps as the lockstep simulator takes them
(``dialog.sim.lockstep``): ``BATCH`` trials' beliefs as one matrix, each word's and answer's
row from ``WordTable`` (made once from the modalities' own ``log_likelihood``), each ray's from
``CompiledRay.joint_ray_rows``, the rows summed and normalised by ``normalised_rows``
(``dialog.filter``); its baseline is the single-step filter's, and the figure is per belief
update (one trial's step), not per batch.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

if __package__ in (None, ""):  # run as a script from a checkout, or by `deixis bench`
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from harness import FULL, Budget, cli, interleaved, one_core, row

from dialog.context import Question
from dialog.domain.schema import Domain
from dialog.feedback import CompiledFeedback
from dialog.filter import BeliefFilter, normalised_rows
from dialog.modality import CompileContext
from dialog.model import DialogModel, compile_model
from dialog.observation import Observation, ray, speech
from dialog.sim.config import SimulationConfig
from dialog.sim.lockstep import WordTable
from dialog.sim.speech import Speaker

TARGETS = {6: 500_000, 1000: 100_000}
COLOURS = ("red", "green", "blue", "black", "silver", "yellow", "white", "orange")
TYPES = ("marker", "bowl", "spoon", "cup", "glass", "duck", "plate", "knife", "fork")
POOL = 64  # distinct observation sets, cycled through
BATCH = 4096  # trials whose beliefs a batched step updates at once (fewer on many items: see ``batch_rows``)
CACHE_CELLS = 1 << 17  # a batch's (rows × items) matrix kept to about 1 MiB, in cache


def batch_rows(n: int) -> int:
    """Beliefs a batched step takes at once: ``BATCH``, fewer when their matrices would leave the cache."""
    return max(64, min(BATCH, CACHE_CELLS // n))


def synthetic_domain(n: int) -> dict:
    """``n`` items on a grid 10 cm apart, each with a colour, a type and its own id word."""
    side = math.ceil(math.sqrt(n))
    items, positions = [], {}
    for i in range(n):
        item_id = f"item_{i}"
        items.append(
            {
                "id": item_id,
                "words": [
                    COLOURS[i % len(COLOURS)],
                    TYPES[(i // len(COLOURS)) % len(TYPES)],
                    f"w{i}",
                ],
            }
        )
        row, col = divmod(i, side)
        positions[item_id] = [0.1 * (col - (side - 1) / 2), 0.1 * row, 0.0]
    return {
        "name": f"synthetic-{n}",
        "items": items,
        "layouts": {
            "grid": {
                "items": positions,
                "person": {"head": [0.0, -1.2, 0.6], "hand": [0.15, -0.9, 0.3]},
                "robot": {"face": [0.0, 0.1 * side + 0.5, 0.5]},
            }
        },
        "modalities": {"language": {}, "response": {}, "gesture": {}, "gaze": {}},
    }


def build_model(n: int) -> DialogModel:
    """The domain compiled, with an exact ``point`` question (an identity interpretation)."""
    model = compile_model(Domain.model_validate(synthetic_domain(n)))
    point = CompiledFeedback("point", -6.0, 2.0, np.eye(n), tuple(f"point {i}?" for i in model.item_ids))
    model.feedback = {"point": point}
    plugin = model.registry.get("modality", "response")
    response = plugin.compile(plugin.Config(), CompileContext(model.world, model.feedback))
    response.name = "response"
    model.modalities["response"] = response
    return model


def observation_pool(model: DialogModel, rng: np.random.Generator) -> list[list[Observation]]:
    world = model.world
    pool = []
    for k in range(POOL):
        target = world.positions[rng.integers(world.n)]
        words = ["the", COLOURS[k % len(COLOURS)], "marker", "yes" if k % 2 else "no"]
        pool.append(
            [
                speech(words),
                ray("gesture", world.hand, target - world.hand + rng.normal(0.0, 0.03, 3)),
                ray("gaze", world.head, target - world.head + rng.normal(0.0, 0.01, 3)),
            ]
        )
    return pool


def deixis_updates(model: DialogModel, pool: list[list[Observation]]) -> Callable[[int], None]:
    filt = BeliefFilter(model)

    def run(steps: int) -> None:
        filt.reset()
        filt.asked(Question("point", 0), now=-5.0)  # more than 1 s ago: gaze counts
        step = filt.step
        for i in range(steps):
            step(pool[i % POOL], 0.0)

    return run


def baseline_updates(model: DialogModel, pool: list[list[Observation]]) -> Callable[[int], None]:
    """The same math by hand in tight numpy, with what depends only on the domain made beforehand
    (log word table, log answer rows, unit vectors to the items from the head and the hand) and
    the observations already arrays: the log-likelihoods summed, then the log belief normalised."""
    world, n = model.world, model.world.n
    alpha, p_l, p_g, sigma_g, p_e, sigma_e, threshold = 0.2, 0.95, 0.1, 0.15, 0.8, 0.02, 0.3
    m = world.word_matrix
    log_words = np.log((m + alpha) / (m.sum(axis=0) + alpha * len(world.vocabulary)))
    first_words = np.log(p_l) + log_words
    index = world.word_index
    p_yes = np.full(n, 0.01)
    p_yes[0] = 0.99  # asked about item 0 with an exact question
    answer_rows = {True: np.log(p_l) + np.log(p_yes), False: np.log(p_l) + np.log1p(-p_yes)}

    def units_from(origin):
        to = world.positions - origin
        return to / np.linalg.norm(to, axis=1, keepdims=True)

    units_g, units_e = units_from(world.hand), units_from(world.head)
    far = np.cos(threshold)
    peak_g, peak_e = (
        np.log(p_g / (sigma_g * np.sqrt(2 * np.pi))),
        np.log(p_e / (sigma_e * np.sqrt(2 * np.pi))),
    )
    none_g, none_e = np.log1p(-p_g), np.log1p(-p_e)
    prepared = []
    for speech_o, gesture_o, gaze_o in pool:
        words = list(speech_o.data["words"])
        rows = [index[w] for w in words if w in index]
        gd, ed = (np.array(o.data["direction"]) for o in (gesture_o, gaze_o))
        prepared.append((rows, "yes" in words, gd / np.linalg.norm(gd), ed / np.linalg.norm(ed)))

    def ray_log(units, direction, peak, none, sigma):
        cos = units @ direction
        if cos.max() < far:
            return none
        theta = np.arccos(np.clip(cos, -1.0, 1.0, out=cos), out=cos)
        theta *= theta
        theta *= -1.0 / (2 * sigma**2)
        theta += peak
        return theta

    def run(steps: int) -> None:
        log = np.full(n, -np.log(n))
        for i in range(steps):
            rows, yes, gd, ed = prepared[i % POOL]
            total = first_words[rows[0]]
            for word in rows[1:]:
                total = total + log_words[word]
            total = total + answer_rows[yes]
            total = total + ray_log(units_g, gd, peak_g, none_g, sigma_g)
            total = total + ray_log(units_e, ed, peak_e, none_e, sigma_e)
            log = log + total
            log -= log.max()
            log -= np.log(np.exp(log).sum())

    return run


class BatchedSteps:
    """The pool's steps for ``BATCH`` beliefs at once, from the lockstep simulator's tables: the
    question (point, 0) asked long enough ago that gaze counts, as in ``deixis_updates``."""

    def __init__(self, model: DialogModel, pool: list[list[Observation]]):
        world = model.world
        self.model, self.n = model, world.n
        config = SimulationConfig()
        self.table = WordTable(model, Speaker(world, config), config)
        self.gesture, self.gaze = model.modalities["gesture"], model.modalities["gaze"]
        self.batch = batch_rows(world.n)
        rows = np.arange(self.batch) % len(pool)
        unknown = int(self.table.oov[0])  # a word outside the vocabulary: no evidence, as any other
        codes = [[self.table.code.get(w, unknown) for w in steps[0].data["words"]] for steps in pool]
        self.words = np.array(codes)[rows]  # (BATCH, words)

        def directions(k: int) -> tuple[tuple[float, ...], np.ndarray]:
            d = np.array([steps[k].data["direction"] for steps in pool], dtype=float)[rows]
            return tuple(map(float, pool[0][k].data["origin"])), d / np.linalg.norm(d, axis=1, keepdims=True)

        self.pointing, self.looking = directions(1), directions(2)
        self.log = np.full((self.batch, self.n), -np.log(self.n))

    def step(self, m: int | None = None) -> np.ndarray:
        """One step of the first ``m`` beliefs: the log-likelihood rows summed, the rows normalised."""
        table, words = self.table, self.words[:m]
        total = table.language[words[:, 0]]
        for k in range(1, words.shape[1]):
            total += table.language[words[:, k]]
        polarity = table.polarity[words]
        for k in range(words.shape[1]):  # answers, in the context of the question (point, 0)
            said = polarity[:, k] != 0
            if said.any():
                total[said] += table.answers[0, 0, (polarity[said, k] < 0).astype(np.int64)]
        for modality, (origin, directions) in ((self.gesture, self.pointing), (self.gaze, self.looking)):
            rows, far = modality.joint_ray_rows(origin, directions[:m])
            rows -= rows[:, :1]
            rows[far] = 0.0
            total += rows
        total += self.log[:m]
        log, possible = normalised_rows(total)
        self.log[:m][possible] = log[possible]
        return self.log[:m]

    def run(self, updates: int) -> None:
        done = 0
        while done < updates:
            m = min(self.batch, updates - done)
            self.step(m)
            done += m


def results(budget: Budget = FULL, sizes: Sequence[int] = (6, 70, 1000), seed: int = 0) -> list[dict]:
    restore = one_core()
    try:
        rows = []
        for n in sizes:
            model = build_model(n)
            pool = observation_pool(model, np.random.default_rng(seed))
            batched = BatchedSteps(model, pool)
            ours, base, many = interleaved(
                [deixis_updates(model, pool), baseline_updates(model, pool), batched.run], budget, warm=50
            )
            rows.append(
                row(
                    f"belief update, all four modalities, batched: {batched.batch:,} trials' beliefs a step (lockstep)",
                    n,
                    "belief update",
                    many,
                    "the filter's single step",
                    ours,
                    target_per_s=TARGETS.get(n),
                    batched=batched.batch,
                    vary="items",
                    x=n,
                    series="belief update, batched (lockstep)",
                )
            )
            rows.append(
                row(
                    "belief update, all four modalities",
                    n,
                    "belief update",
                    ours,
                    "hand-written numpy",
                    base,
                    target_per_s=TARGETS.get(n),
                    vary="items",
                    x=n,
                    series="belief update",
                )
            )
        return rows
    finally:
        restore()


def table(rows: list[dict]) -> str:
    batched = {r["n_items"]: r for r in rows if r.get("batched")}
    rows = [r for r in rows if not r.get("batched")]
    lines = [
        f"{'items':>6}  {'deixis/s':>10}  {'µs/update':>9}  {'numpy/s':>10}  {'µs/update':>9}  {'ratio':>6}  {'target/s':>9}",
    ]
    for r in rows:
        target = f"{r['target_per_s']:,}" if r["target_per_s"] else "-"
        ours, base = r["median_s"], r["baseline_median_s"]
        lines.append(
            f"{r['n_items']:>6}  {1 / ours:>10,.0f}  {ours * 1e6:>9.1f}  {1 / base:>10,.0f}"
            f"  {base * 1e6:>9.1f}  {base / ours:>6.2f}  {target:>9}"
        )
    lines.append("ratio: deixis updates/s over the plain-numpy baseline's (1.00: as fast as hand-written numpy)")
    if batched:
        lines += ["", f"{'items':>6}  {'batched/s':>10}  {'µs/update':>9}  {'× single':>8}  {'target/s':>9}"]
        for n, r in batched.items():
            target = f"{r['target_per_s']:,}" if r["target_per_s"] else "-"
            lines.append(
                f"{n:>6}  {1 / r['median_s']:>10,.0f}  {r['median_s'] * 1e6:>9.2f}  "
                f"{r['baseline_median_s'] / r['median_s']:>8.1f}  {target:>9}"
            )
        sizes = ", ".join(f"{r['batched']:,}" for r in batched.values())
        lines.append(f"batched: {sizes} trials' beliefs updated in one step, as the lockstep simulator updates them")
    return "\n".join(lines)


def add_arguments(parser) -> None:
    parser.add_argument("--sizes", type=int, nargs="+", default=[6, 70, 1000], help="numbers of items")


def main(argv: Sequence[str] | None = None) -> int:
    return cli(__doc__, results, table, argv, add_arguments)


if __name__ == "__main__":
    sys.exit(main())
