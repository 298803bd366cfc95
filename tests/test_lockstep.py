"""The lockstep simulator (dialog/sim/lockstep.py) against the per-trial runner, and its fast paths.

The distribution tests are two-sample tests with fixed seeds: each statistic's difference is
compared with its standard error from the two samples' sizes and variances, at a family-wise
error of 0.001 (Bonferroni over the statistics compared: z < 3.4 for four), and the trial
times' distributions with the two-sample Kolmogorov-Smirnov test at 0.001 (the critical
distance 1.95 · sqrt((n + m) / (n m))). Sizes are set by time: the runner's trials cost about
3 ms each here.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from dialog.belief import Belief
from dialog.context import BatchContext, Question, StepContext
from dialog.domain import load_domain
from dialog.filter import BeliefFilter
from dialog.model import compile_model
from dialog.observation import ray, speech
from dialog.rowwise import row_max, row_min, row_sum
from dialog.sim.lockstep import BLOCK, WordTable, lockstep_problem
from dialog.sim.runner import RunSpec, Worker, run_trials
from dialog.sim.speech import Speaker

Z_FAMILY = 3.4  # two-sided, 0.001 / 4 per statistic
KS_001 = 1.95  # c(α) of the two-sample Kolmogorov-Smirnov test at α = 0.001


def two_sample_z(a: np.ndarray, b: np.ndarray) -> float:
    """Welch's z for the difference of two means (large samples)."""
    return float((a.mean() - b.mean()) / math.sqrt(a.var(ddof=1) / len(a) + b.var(ddof=1) / len(b)))


def ks_distance(a: np.ndarray, b: np.ndarray) -> float:
    """The largest distance between the two samples' empirical distribution functions."""
    grid = np.sort(np.concatenate([a, b]))
    fa = np.searchsorted(np.sort(a), grid, side="right") / len(a)
    fb = np.searchsorted(np.sort(b), grid, side="right") / len(b)
    return float(np.abs(fa - fb).max())


def both_ways(layout: str, policy: str | None, lockstep_trials: int, runner_trials: int, seed: int = 3):
    worker = Worker(RunSpec(load_domain("fetch"), layout, policy=policy, seed=seed, person="simple"))
    assert worker.lockstep is not None
    fast, _ = worker.run(range(lockstep_trials))
    worker.lockstep = None  # the per-trial runner, as for any run the lockstep cannot take
    slow, _ = worker.run(range(runner_trials))
    return fast, slow


@pytest.mark.parametrize(("layout", "policy", "runner_trials"), [("ambiguous", None, 1500), ("unambiguous", None, 900)])
def test_lockstep_trials_are_distributed_as_the_runners(layout, policy, runner_trials):
    fast, slow = both_ways(layout, policy, BLOCK, runner_trials)
    assert np.array_equal(fast[:, 0], np.arange(BLOCK) % 6)  # trial k wants item k mod n, as the runner's
    for column in (2, 3):  # time, questions
        assert abs(two_sample_z(fast[:, column], slow[:, column])) < Z_FAMILY, column
    correct = [x[:, 0] == x[:, 1] for x in (fast, slow)]
    p = (correct[0].sum() + correct[1].sum()) / (len(fast) + len(slow))
    se = math.sqrt(p * (1 - p) * (1 / len(fast) + 1 / len(slow)))
    assert abs(correct[0].mean() - correct[1].mean()) < Z_FAMILY * se
    n, m = len(fast), len(slow)
    assert ks_distance(fast[:, 2], slow[:, 2]) < KS_001 * math.sqrt((n + m) / (n * m))


def test_the_baselines_in_lockstep_are_distributed_as_the_runners():
    fast, slow = both_ways("ambiguous", "always-ask", BLOCK // 2, 900)
    for column in (2, 3):
        assert abs(two_sample_z(fast[:, column], slow[:, column])) < Z_FAMILY, column
    n, m = len(fast), len(slow)
    assert ks_distance(fast[:, 2], slow[:, 2]) < KS_001 * math.sqrt((n + m) / (n * m))


def test_a_different_distribution_is_caught():
    """The tests above can fail: the same comparison between two layouts' trials fails by far."""
    fetch = load_domain("fetch")
    ambiguous, _ = Worker(RunSpec(fetch, "ambiguous", seed=3, person="simple")).run(range(BLOCK // 4))
    unambiguous, _ = Worker(RunSpec(fetch, "unambiguous", seed=3, person="simple")).run(range(BLOCK // 4))
    assert abs(two_sample_z(ambiguous[:, 2], unambiguous[:, 2])) > 10 * Z_FAMILY


def test_the_same_seed_gives_the_same_trials_whatever_the_workers():
    spec = RunSpec(load_domain("fetch"), "ambiguous", seed=5, person="simple")
    one = run_trials(spec, BLOCK + 300, workers=1)
    two = run_trials(spec, BLOCK + 300, workers=2)
    for field in ("desired", "picked", "time_s", "questions"):
        assert np.array_equal(getattr(one, field), getattr(two, field)), field
    other = run_trials(RunSpec(load_domain("fetch"), "ambiguous", seed=6, person="simple"), 300, workers=1)
    assert not np.array_equal(one.time_s[:300], other.time_s)


def test_what_cannot_run_in_lockstep_falls_back_to_the_runner():
    fetch = load_domain("fetch")
    assert Worker(RunSpec(fetch, "ambiguous", person="simple")).lockstep is not None
    assert Worker(RunSpec(fetch, "ambiguous", person="realistic")).lockstep is not None  # test_lockstep_realistic
    assert Worker(RunSpec(fetch, "ambiguous", person="simple", policy="qmdp")).lockstep is None
    pvd = Worker(RunSpec(load_domain("pvd"), person="simple"))
    assert pvd.lockstep is None  # the pragmatic speaker, PVD's responses, the person's gaze
    reason = lockstep_problem(pvd.model, pvd.policy, "simple", "start")
    assert reason is not None and "language" in reason


# the fast paths, each against the plain one -------------------------------------------------


def test_rowwise_reductions_equal_numpys_bit_for_bit():
    rng = np.random.default_rng(0)
    for n in range(1, 41):
        rows = rng.normal(size=(300, n)) * 10.0 ** rng.uniform(-8, 8, size=(300, n))
        assert np.array_equal(row_sum(rows), np.add.reduce(rows, axis=1)), n
        assert np.array_equal(row_max(rows), np.maximum.reduce(rows, axis=1)), n
        assert np.array_equal(row_min(rows), np.minimum.reduce(rows, axis=1)), n
        flags = rows > 0
        assert np.array_equal(row_sum(flags), flags.sum(axis=1)), n
    assert np.array_equal(row_max(np.array([[1.0, np.nan, 0.0]])), np.array([np.nan]), equal_nan=True)


def test_the_response_samplers_table_gives_the_plain_samplers_rows(monkeypatch):
    import plugins.response as response

    model = compile_model(load_domain("fetch"), "ambiguous")
    modality = model.modalities["response"]
    rng = np.random.default_rng(1)
    m = 500
    batch = BatchContext(model.feedback_kinds, np.where(rng.random(m) < 0.3, -1, 0), rng.integers(0, 6, m), np.ones(m))
    items = rng.integers(0, 6, m)
    fast = modality.sample_likelihoods(items, batch, np.random.default_rng(2))
    monkeypatch.setattr(response, "OUTCOME_TABLE_CELLS", 0)
    plain = modality.sample_likelihoods(items, batch, np.random.default_rng(2))
    assert np.array_equal(fast, plain)


def test_the_ray_banks_one_gather_gives_the_masked_rows():
    model = compile_model(load_domain("fetch"), "ambiguous")
    gesture = model.modalities["gesture"]
    items = np.arange(600) % 6
    every = BatchContext(model.feedback_kinds, np.full(600, -1), np.zeros(600, int), np.full(600, np.inf))
    fast = gesture.sample_likelihoods(items, every, np.random.default_rng(4))
    draws = np.random.default_rng(4).integers(0, gesture.BANK, 600)
    assert np.array_equal(fast, gesture._bank[items, draws])


def test_lockstep_word_and_ray_rows_give_the_filters_beliefs():
    """The filter's belief after steps of words, answers and rays, and the lockstep's from its
    tables (each word's row, each answer's row in the question it was made under, each ray's row)."""
    model = compile_model(load_domain("fetch"), "ambiguous")
    world = model.world
    table = WordTable(model, Speaker(world, _config(model)), _config(model))
    gesture = model.modalities["gesture"]
    rng = np.random.default_rng(7)
    words = list(table.words)
    filt = BeliefFilter(model)
    log = np.full(world.n, -np.log(world.n))
    for step in range(40):
        now = 0.5 * step
        if step == 10:
            filt.asked(Question("point", 2), now)
        observations, total = [], np.zeros(world.n)
        for word in rng.choice(words, int(rng.integers(0, 3))):
            observations.append(speech([str(word)], now))
            code = table.code[str(word)]
            total += table.language[code]
            if step >= 10 and table.polarity[code]:
                total += table.answers[0, 2, int(table.polarity[code] < 0)]
        for _ in range(int(rng.integers(0, 3))):
            target = world.positions[int(rng.integers(world.n))] + rng.normal(0, 0.05, 3)
            direction = target - world.head
            direction /= np.linalg.norm(direction)
            observations.append(ray("gesture", world.head, direction, now))
            rows, far = gesture.joint_ray_rows(tuple(map(float, world.head)), direction[None, :])
            if not far[0]:
                total += rows[0] - rows[0, 0]
        filt.step(observations, now)
        log = log + total
        log = log - log.max()
        log -= np.log(np.exp(log).sum())
        np.testing.assert_allclose(filt.belief.probs, Belief(world.item_ids, log).probs, rtol=0, atol=1e-12)


def test_a_single_rays_row_is_the_modalitys():
    model = compile_model(load_domain("fetch"), "ambiguous")
    world, gesture = model.world, model.modalities["gesture"]
    direction = world.positions[3] - world.head
    direction /= np.linalg.norm(direction)
    rows, far = gesture.joint_ray_rows(tuple(map(float, world.head)), direction[None, :])
    plain = gesture.log_likelihood([ray("gesture", world.head, direction)], StepContext())
    assert not far[0]
    np.testing.assert_allclose(rows[0], plain, rtol=1e-13)


def _config(model):
    from dialog.sim.config import SimulationConfig

    return SimulationConfig.model_validate(model.domain.simulation)


@pytest.mark.parametrize("person", ["simple", "realistic"])  # 14 Hz frames, and the skeleton tracker's 30 Hz
def test_a_held_gesture_makes_the_frames_the_persons_segment_makes(monkeypatch, person):
    """Every stroke time a request can give (multiples of a word's 0.4 s, whose ends round either way
    of the tick grid) yields, tick by tick, as many frames as ``dialog.sim.rays.Segment.frames``."""
    from dialog.sim.lockstep import _Block
    from dialog.sim.rays import RayMaker

    worker = Worker(RunSpec(load_domain("fetch"), "ambiguous", person=person))
    ls = worker.lockstep
    assert ls is not None and ls.gesture is not None
    m, hold, rate = 120, ls.config.gesture.hold_s, ls.rate_hz
    block = _Block(ls, np.zeros(m, dtype=np.int64), np.random.default_rng(0), np.zeros((m, 2)))
    block.g_next, block.g_end, block.g_aim = np.full((m, 1), np.inf), np.full((m, 1), -np.inf), np.zeros((m, 1, 2))
    block.g_drift = np.full((m, 1, 2), np.nan)
    block.gest[:] = 0.0
    strokes = 0.4 * np.arange(m) / 3
    block.point(np.arange(m), strokes, hold)
    counted = np.zeros((1, ls.n))
    counted[0, 1] = 1.0  # each frame adds 1 to item 1's row (less item 0's 0): the count of frames
    monkeypatch.setattr(
        ls.gesture, "joint_ray_rows", lambda origin, d: (np.repeat(counted, len(d), 0), np.zeros(len(d), bool))
    )
    ticks = int((strokes.max() + hold) * rate) + 3
    maker = RayMaker(ls.world, ls.config.gesture.model_copy(update={"frame_hz": 1 / ls.frame_period}), "gesture")
    segments = [maker.segment(0, float(s), hold, np.random.default_rng(1)) for s in strokes]
    expected = np.zeros(m)
    for k in range(ticks):
        block.take_rays(k / rate)
        for r, segment in enumerate(segments):
            if segment.next_time < segment.end:
                expected[r] += len(segment.frames(k / rate, np.random.default_rng(2)))
    assert np.array_equal(block.gest[:, 1], expected)
    assert not np.isfinite(block.g_next).any()  # every gesture is over, and its column free


def test_simulate_says_which_engine_ran_the_trials(capsys):
    from dialog.commands import main

    for args, engine in ((["--person", "simple", "--trials", "300"], "lockstep"), (["--trials", "12"], "per trial")):
        assert main(["simulate", "fetch", "--layout", "ambiguous", "--workers", "1", "--json", *args]) == 0
        assert json.loads(capsys.readouterr().out)["engine"] == engine
