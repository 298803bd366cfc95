"""The realistic person in lockstep (dialog/sim/eye_plans.py, dialog/sim/lockstep.py) against the
realistic person trial by trial (dialog/sim/realistic.py).

Three checks: the eye plans are the person's own eyes, fixation for fixation, when the draws are
made degenerate (no landing offsets, fixations of their mean length, every comparison made); the
drift of a held gesture continues across the lockstep's ticks as an Ornstein-Uhlenbeck process;
and whole trials are distributed as the per-trial runner's. A realistic participant's offsets are
held for their 18 trials, so trials are not independent: the distribution test's units are
participants (their accuracy, mean time and mean questions), compared with Welch's z at a
family-wise 0.001, as in tests/test_lockstep.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dialog.actions import Action
from dialog.domain import load_domain
from dialog.sim.config import SimulationConfig
from dialog.sim.eye_plans import EyePlans
from dialog.sim.lockstep import BLOCK, _Block, lockstep_problem
from dialog.sim.participants import participant_size
from dialog.sim.people import make_person
from dialog.sim.rays import offset_directions, tangent_basis
from dialog.sim.realistic import RealisticPerson, drift_frames
from dialog.sim.runner import RunSpec, Worker
from tests.test_lockstep import KS_001, Z_FAMILY, ks_distance, two_sample_z


def degenerate(p_compare: float, fixation_s: float = 0.275) -> SimulationConfig:
    """Eyes whose every draw is (all but) certain: no landing offset, each fixation ``fixation_s`` long."""
    gaze = {"landing_sd": 0.0, "fixation_mean_s": fixation_s, "fixation_sd_s": 1e-9, "p_compare": p_compare}
    return SimulationConfig.model_validate({"realistic": {"gaze": gaze}, "answer": {"p_respond": 0.0}})


def referring_lead(words, words_per_s: float) -> float:
    """The time from a request's first word to the one that refers (the first item word, or the last)."""
    roles = [w.role for w in words]
    return (roles.index("item") if "item" in roles else len(roles) - 1) / words_per_s


@pytest.mark.parametrize("p_compare", [0.0, 1.0])
@pytest.mark.parametrize(("question_s", "again_s"), [(0.3, 4.0), (1.1, 2.0), (3.0, 3.4)])
@pytest.mark.parametrize("fixation_s", [0.275, 0.285])
def test_the_eye_plans_are_the_realistic_persons_eyes(p_compare, question_s, again_s, fixation_s):
    """A request at 0, a question at ``question_s`` (during the request's looks, or after), a request
    again at ``again_s`` (cutting what the question's looks planned, or after them): the same fixations
    at the same times on the same targets, and the same time for the word that refers."""
    fetch = Worker(RunSpec(load_domain("fetch"), "ambiguous", person="realistic"))
    ls = fetch.lockstep
    assert ls is not None and ls.moves_eyes
    config = degenerate(p_compare, fixation_s)
    world = fetch.model.world
    kind = fetch.model.feedback_kinds[0]
    words_per_s = config.speech.words_per_s
    for desired in range(world.n):
        person = make_person("realistic", fetch.model, config, np.random.default_rng(desired))
        assert isinstance(person, RealisticPerson) and person.eyes is not None
        person.start_trial(desired, 0.0)
        first = list(person.transcript)
        person.robot_acted(Action(kind, (desired + 2) % world.n), question_s)
        reading = person.readings[-1][1]
        person._request(again_s, first=False)  # what a repeat, or a refinement after a "no", does
        again = person.transcript[len(first) :]

        plans = EyePlans(
            world.head, np.vstack([world.positions, world.face]), config.realistic.gaze, config.gaze.drawn_s, 1
        )
        rng, row, item = np.random.default_rng(99), np.array([0]), np.array([desired])
        plans.begin(row)
        lead = referring_lead(first, words_per_s)
        refers = plans.request(row, item, ls.others[item], np.zeros(1), np.full(1, lead), rng)
        assert refers[0] - lead == pytest.approx(first[0].start, abs=1e-6)
        plans.attend(row, np.array([reading]), item, question_s, rng)
        lead = referring_lead(again, words_per_s)
        refers = plans.request(row, item, ls.others[item], np.full(1, again_s), np.full(1, again_s + lead), rng)
        assert refers[0] - lead == pytest.approx(again[0].start, abs=1e-6)

        count = plans.count[0]
        expected = [(f.start, f.target % (world.n + 1)) for f in person.eyes.fixations]
        assert [int(t) for t in plans.target[0, :count]] == [t for _, t in expected]
        assert plans.start[0, :count] == pytest.approx([s for s, _ in expected], abs=1e-6)


def test_a_dwell_ends_as_the_persons_does():
    """``look_until`` against ``Eyes.look(until=...)`` for dwells of every length up to 2 s, those that
    end less than a saccade after a fixation (no refixation then) among them: the same end, the same
    fixations."""
    worker = Worker(RunSpec(load_domain("fetch"), "ambiguous", person="realistic"))
    world, config = worker.model.world, degenerate(1.0)
    person = make_person("realistic", worker.model, config, np.random.default_rng(0))
    assert isinstance(person, RealisticPerson) and person.eyes is not None
    eyes, targets = person.eyes, np.vstack([world.positions, world.face])
    ends = np.linspace(0.05, 2.0, 400)
    plans = EyePlans(world.head, targets, config.realistic.gaze, 1.0, len(ends))
    rng, rows = np.random.default_rng(1), np.arange(len(ends))
    plans.begin(rows)
    at = plans.look_until(rows, np.full(len(ends), 2), np.zeros(len(ends)), ends, rng)
    for r, until in enumerate(ends):
        eyes.start(0.0, rng)
        assert eyes.look(2, 0.0, rng, until=float(until))[1] == pytest.approx(at[r], abs=1e-6)
        assert plans.start[r, : plans.count[r]] == pytest.approx([f.start for f in eyes.fixations], abs=1e-6)


def test_a_saccade_from_a_fixation_that_landed_off_centre_is_timed_from_where_the_eyes_point():
    """``EyePlans.arrival`` after fixations with real landing offsets (the degenerate draws have none):
    the saccade's angle from the direction ``Eyes`` gives such a fixation, to every target, the face too."""
    worker = Worker(RunSpec(load_domain("fetch"), "ambiguous", person="realistic"))
    world = worker.model.world
    gaze = SimulationConfig.model_validate({"realistic": {"gaze": {"landing_sd": 0.2}}}).realistic.gaze
    targets, n, m = np.vstack([world.positions, world.face]), world.n, 300
    plans = EyePlans(world.head, targets, gaze, 1.0, m)
    rows = np.arange(m)
    plans.begin(rows)
    was, to = rows % n, (7 * rows + 3) % (n + 1)
    plans._append(rows, was, np.zeros((m, 1)), np.ones(m, dtype=np.int64), np.random.default_rng(5))
    offsets = np.random.default_rng(5).normal(0.0, gaze.landing_sd / math.sqrt(2.0), (m, 2))  # the same draws
    true = (targets - world.head) / np.linalg.norm(targets - world.head, axis=1, keepdims=True)
    expected = []
    for r in rows:
        direction = offset_directions(true[was[r]], tangent_basis(true[was[r]]), offsets[r : r + 1])[0]
        degrees = math.degrees(math.acos(np.clip(direction @ true[to[r]], -1.0, 1.0)))
        expected.append(1.0 + gaze.saccade_base_s + gaze.saccade_per_degree_s * degrees)
    assert plans.arrival(rows, to, np.ones(m)) == pytest.approx(expected, abs=1e-9)


def test_the_eye_plans_cut_nothing_that_started_before_a_look():
    """A look at t keeps the fixations begun before t and drops those planned from t on."""
    fetch = load_domain("fetch")
    worker = Worker(RunSpec(fetch, "ambiguous", person="realistic"))
    world, config = worker.model.world, degenerate(1.0)
    plans = EyePlans(world.head, np.vstack([world.positions, world.face]), config.realistic.gaze, 1.0, 2)
    rng, rows = np.random.default_rng(0), np.arange(2)
    plans.begin(rows)
    at = plans.look_until(rows, np.array([0, 1]), np.zeros(2), np.full(2, 2.0), rng)
    assert np.all(at >= 2.0 - config.realistic.gaze.saccade_base_s)
    before = plans.count.copy()
    assert np.all(before > 3)  # the face since ever, then several fixations on the item
    cut_at = plans.start[0, 2] + 1e-3  # inside the second fixation on the item
    plans.look(np.array([0]), np.array([3]), np.array([cut_at]), rng)
    assert plans.count[0] == 4 and plans.target[0, 3] == 3  # two kept on the item, then the new one
    assert plans.count[1] == before[1]  # the other trial's plan is untouched


def test_a_held_gestures_drift_continues_across_the_ticks():
    """The realistic person's drift, made a few frames a tick (30 Hz frames on a 14 Hz tick), is one
    Ornstein-Uhlenbeck chain per gesture: each frame keeps exp(-Δ/τ) of the last (lag-one correlation),
    at the stationary RMS, at the frames that begin a tick as at the others."""
    worker = Worker(RunSpec(load_domain("fetch"), "ambiguous", person="realistic"))
    ls = worker.lockstep
    assert ls is not None
    m = 4000
    block = _Block(ls, np.zeros(m, dtype=np.int64), np.random.default_rng(0), np.zeros((m, 2)))
    block.g_drift[:] = np.nan
    rows, columns = np.arange(m), np.zeros(m, dtype=np.int64)
    chunks, tick_starts, made = [], [], 0
    for k in range(40):
        count = np.full(m, 2 + (k % 3 == 0))  # 2 or 3 frames a tick, as 30 Hz frames fall on 14 Hz ticks
        gesture = np.repeat(rows, count)
        first = np.cumsum(count) - count
        chunks.append(
            block.drift(rows * block.g_next.shape[1] + columns, count, gesture, first).reshape(m, int(count[0]), 2)
        )
        tick_starts.append(made)
        made += int(count[0])
    drift = np.concatenate(chunks, axis=1)[..., 0]  # (gestures, frames), one axis
    r = ls.config.realistic.gesture
    keep = math.exp(-ls.frame_period / r.drift_s)
    sd = r.drift_sd / math.sqrt(2.0)
    assert drift.std() == pytest.approx(sd, rel=0.02)
    lag = [np.corrcoef(drift[:, j - 1], drift[:, j])[0, 1] for j in range(1, drift.shape[1])]
    se = (1 - keep * keep) / math.sqrt(m)
    assert np.all(np.abs(np.array(lag) - keep) < 5 * se)
    at_ticks = np.array([lag[j - 1] for j in tick_starts[1:]])
    assert abs(at_ticks.mean() - keep) < 5 * se / math.sqrt(len(at_ticks))
    # a NaN drift (no frame yet) starts from the stationary distribution: the first shock itself
    shocks = np.ones((2, 1, 2))  # two frames of one gesture
    assert np.array_equal(drift_frames(np.full((1, 2), np.nan), shocks, 0.5)[0, 0], [1.0, 1.0])


def test_realistic_lockstep_trials_are_distributed_as_the_runners():
    spec = RunSpec(load_domain("fetch"), "ambiguous", seed=3, person="realistic")
    worker = Worker(spec)
    assert worker.lockstep is not None
    size = participant_size(worker.model.world.n)
    fast, _ = worker.run(range(BLOCK // size * size))
    worker.lockstep = None  # the per-trial runner
    slow, _ = worker.run(range(100 * size))

    def by_participant(rows: np.ndarray) -> dict[str, np.ndarray]:
        rows = rows.reshape(-1, size, rows.shape[1])
        return {
            "accuracy": (rows[..., 0] == rows[..., 1]).mean(1),
            "time": rows[..., 2].mean(1),
            "questions": rows[..., 3].mean(1),
        }

    a, b = by_participant(fast), by_participant(slow)
    for name in a:
        assert abs(two_sample_z(a[name], b[name])) < Z_FAMILY, name
    n, m = len(a["time"]), len(b["time"])
    assert ks_distance(a["time"], b["time"]) < KS_001 * math.sqrt((n + m) / (n * m))


def test_the_realistic_persons_gaze_keeps_a_run_trial_by_trial():
    """With an eye tracker the person's gaze is evidence the lockstep does not make: the per-trial runner runs."""
    fetch = load_domain("fetch")
    watched = fetch.model_copy(update={"simulation": {**fetch.simulation, "gaze": {"enabled": True}}})
    worker = Worker(RunSpec(watched, "ambiguous", person="realistic"))
    assert worker.lockstep is None
    assert lockstep_problem(worker.model, worker.policy, "realistic", "start") == "the person's gaze"
