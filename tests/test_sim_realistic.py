"""The realistic simulated person: its statistics are those docs/simulation.md documents.

Each statistical check draws enough samples for its own parameter and allows four standard
errors (a check fails by chance about once in 16,000 runs, and never with the fixed seeds).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dialog.actions import Action
from dialog.domain import load_domain
from dialog.model import compile_model
from dialog.observation import ray, speech
from dialog.pomdp import compile_pomdp
from dialog.sim.config import SimulationConfig
from dialog.sim.people import make_person
from dialog.sim.realistic import RealisticPerson
from dialog.sim.runner import RunSpec, Worker, participant_size, run_trials
from dialog.sim.trial import TrialRunner
from dialog.solver import Decision, Policy

K = 4.0


@pytest.fixture(scope="module")
def pvd():
    return compile_model(load_domain("pvd"))


def config(**sections) -> SimulationConfig:
    speech_section = {"word_error_rate": 0.0, **sections.pop("speech", {})}
    return SimulationConfig.model_validate({"speech": speech_section, "gaze": {"enabled": True}, **sections})


def person(model, seed=0, **sections) -> RealisticPerson:
    made = make_person("realistic", model, config(**sections), np.random.default_rng(seed))
    assert isinstance(made, RealisticPerson)
    return made


def test_fixations_have_the_documented_gamma_durations(pvd):
    """Mean 275 ms, SD 100 ms (Rayner 1998; the SD an assumption): the SE of the mean is σ/√n, and of
    the SD about σ/2 · √(2/(n−1) + κ/n) with the gamma's excess kurtosis κ = 6 / shape."""
    p = person(pvd)
    eyes, rng, n = p.eyes, np.random.default_rng(1), 4000
    eyes.start(0.0, rng)
    durations = []
    for k in range(n):  # one fixation on the duck at a time, each after the last
        begin, end = eyes.look(0, 10.0 * k, rng)
        durations.append(end - begin)
    mean, sd = 0.275, 0.1
    kurtosis = 6 / (mean / sd) ** 2
    assert abs(np.mean(durations) - mean) <= K * sd / math.sqrt(n)
    assert abs(np.std(durations, ddof=1) - sd) <= K * sd / 2 * math.sqrt(2 / (n - 1) + kurtosis / n)


def test_saccades_follow_the_main_sequence(pvd):
    """From the robot's face to the duck: 21 ms + 2.2 ms per degree of the angle between them, seen from the head."""
    p = person(pvd)
    eyes = p.eyes
    eyes.start(0.0, np.random.default_rng(2))
    head, face, duck = pvd.world.head, pvd.world.face, pvd.world.positions[0]
    u, v = (face - head) / np.linalg.norm(face - head), (duck - head) / np.linalg.norm(duck - head)
    degrees = math.degrees(math.acos(u @ v))
    assert eyes.arrival(0, 1.0) == pytest.approx(1.0 + 0.021 + 0.0022 * degrees)


def test_the_eyes_compare_the_markers_and_lead_the_name_by_the_eye_voice_span(pvd):
    """With p_compare = 1 a request for a marker is preceded by looks at all three; its first item word
    begins 0.9 s after the last look at the wanted marker began, and then the eyes go to the robot."""
    wanted = pvd.world.index("marker_2")
    markers = {pvd.world.index(m) for m in ("marker_1", "marker_2", "marker_3")}
    request = {"p_deictic_only": 0.0, "p_relational": 0.0}
    for seed in range(20):
        p = person(pvd, seed, request=request, realistic={"gaze": {"p_compare": 1.0}})
        p.start_trial(wanted, 0.0)
        item_word = next(w for w in p.transcript if w.role == "item")
        before = [f for f in p.eyes.fixations if 0 <= f.start < item_word.start]
        assert {f.target for f in before} == markers
        last_other = max(k for k, f in enumerate(before) if f.target != wanted)
        last_look = before[last_other + 1]
        assert last_look.target == wanted
        # the carrier "hand me the" (3 words at 2.5 words/s) starts no earlier than the countdown
        if last_look.start + 0.9 >= 1.2:
            assert item_word.start - last_look.start == pytest.approx(0.9)
        else:
            assert item_word.start == pytest.approx(1.2)
        after = [f for f in p.eyes.fixations if f.start >= item_word.start]
        assert [f.target for f in after] == [-1]  # the listener


def test_each_person_has_a_calibration_and_a_pointing_offset_of_the_documented_size(pvd):
    """|offset|² of an isotropic 2-D normal is exponential with mean rms²: SE rms² / √n."""
    p, n = person(pvd), 3000
    gaze, pointing = [], []
    for k in range(n):
        p.meet(np.random.default_rng(100 + k))
        gaze.append(p.eyes.calibration.copy())
        pointing.append(p.pointing_offset.copy())
    r = p.config.realistic
    for offsets, rms2 in (
        (np.array(gaze), r.gaze.calibration_sd**2),
        (np.array(pointing), r.gesture.person_sd**2 + r.gesture.tracker_sd**2),
    ):
        squared = (offsets**2).sum(axis=1)
        assert abs(squared.mean() - rms2) <= K * rms2 / math.sqrt(n)
        assert np.all(np.abs(offsets.mean(axis=0)) <= K * math.sqrt(rms2 / 2 / n))


def test_a_participant_keeps_their_offsets_for_their_18_trials_whatever_the_worker():
    spec = RunSpec(load_domain("pvd"), seed=5)
    worker = Worker(spec)
    size = participant_size(worker.model.world.n)
    seen = []
    for k in range(2 * size):
        worker.prepare(k)
        seen.append(worker.person.eyes.calibration.copy())
    assert all(np.array_equal(seen[0], s) for s in seen[:size])
    assert all(np.array_equal(seen[size], s) for s in seen[size:])
    assert not np.array_equal(seen[0], seen[size])
    other = Worker(spec)  # another worker, starting in the middle of the second participant
    other.prepare(size + 4)
    assert np.array_equal(other.person.eyes.calibration, seen[size])


def _offsets(maker, item: int, frames) -> np.ndarray:
    """Each frame's angular offset from the item in its tangent basis (exact: d = cos|o| u + sin|o| ô)."""
    d = np.array([f.data["direction"] for f in frames])
    e1, e2 = maker.bases[item]
    sideways = np.column_stack([d @ e1, d @ e2])
    size = np.arccos(np.clip(d @ maker.directions[item], -1, 1))
    scale = np.where(size > 0, size / np.maximum(np.sin(size), 1e-300), 1.0)
    return sideways * scale[:, None]


def test_a_held_gestures_drift_is_an_ornstein_uhlenbeck_process(pvd):
    """Drift only: each axis has variance drift_sd²/2 and frames Δ apart correlate by exp(−Δ/τ)."""
    sections = {
        "gesture": {"aim_sd": 0.0, "jitter_sd_per_m": 0.0, "hold_s": 1.0},
        "realistic": {"gesture": {"drift_sd": 0.02, "drift_s": 0.5}},
    }
    p = person(pvd, 3, **sections)
    p.pointing_offset = np.zeros(2)
    p.desired, rng, n = 0, np.random.default_rng(4), 1500
    first, later = [], []
    lag = 6  # frames: 0.2 s at 30 Hz
    for _ in range(n):
        frames = p._gesture(0.0).frames(10.0, rng)
        o = _offsets(p.pointing, 0, frames)
        first.append(o[0])
        later.append(o[lag])
    first, later = np.array(first), np.array(later)
    variance = 0.02**2 / 2
    assert abs(first.var(axis=0, ddof=1) - variance).max() <= K * variance * math.sqrt(2 / (n - 1))
    rho = math.exp(-lag / 30 / 0.5)
    covariance = (first * later).mean(axis=0)
    assert abs(covariance - rho * variance).max() <= K * variance * math.sqrt((1 + rho**2) / n)


def test_frames_of_a_held_gesture_share_their_aim_and_the_persons_offset(pvd):
    """Aim and jitter (no drift): frames 1 s apart covary by aim²/2 per axis, around the person's offset."""
    sections = {"gesture": {"hold_s": 2.0}, "realistic": {"gesture": {"drift_sd": 0.0}}}
    p = person(pvd, 5, **sections)
    p.pointing_offset = np.array([0.03, -0.02])
    p.desired, rng, n = 0, np.random.default_rng(6), 2000
    aim, jitter = p.config.gesture.aim_sd, p.config.gesture.jitter_sd_per_m * p.pointing.distances[0]
    pairs = []
    for _ in range(n):
        o = _offsets(p.pointing, 0, p._gesture(0.0).frames(10.0, rng))
        pairs.append((o[0], o[30]))
    a, b = np.array(pairs).transpose(1, 0, 2)
    total = (aim**2 + jitter**2) / 2
    np.testing.assert_allclose(a.mean(axis=0), p.pointing_offset, atol=K * math.sqrt(total / n))
    covariance = ((a - p.pointing_offset) * (b - p.pointing_offset)).mean(axis=0)
    assert abs(covariance - aim**2 / 2).max() <= K * total * math.sqrt(2 / n)


def test_a_question_draws_the_gaze_to_the_item_read_then_back_to_the_robot(pvd):
    p = person(pvd, 7, answer={"p_refine_after_no": 0.0})
    duck, glass = pvd.world.index("duck"), pvd.world.index("glass_1")
    p.start_trial(duck, 0.0)
    p.robot_acted(Action("highlight", glass), 5.0)
    c = p.config.realistic.gaze
    later = [f for f in p.eyes.fixations if f.start >= 5.0]
    assert later[0].target == glass and later[0].start == pytest.approx(p.eyes.arrival(glass, 5.0 + c.latency_s))
    assert [f.target for f in later][-2:] == [duck, -1]  # the wanted item compared, then the listener


class Scripted(Policy):
    def __init__(self, actions):
        self.actions, self.beliefs = list(actions), []

    def decide(self, belief, ctx):
        self.beliefs.append(belief.probs.copy())
        return Decision(self.actions.pop(0) if self.actions else Action("wait"))


class Stub:
    """A gaze ray at glass_1 made at 0.5 s, and the word "duck" heard at 2.0 s."""

    def __init__(self, model):
        self.model, self.sent = model, set()

    def start_trial(self, desired, time):
        self.sent.clear()

    def _all(self):
        head, glass = self.model.world.head, self.model.world.positions[self.model.world.index("glass_1")]
        return [ray("gaze", head, glass - head, 0.5, "stub"), speech(["duck"], 2.0, "stub", 1.0)]

    def observations(self, until):
        out = [o for o in self._all() if o.time <= until and o.time not in self.sent]
        self.sent.update(o.time for o in out)
        return out

    def robot_acted(self, action, time):
        pass

    def next_time(self):
        times = [o.time for o in self._all() if o.time not in self.sent]
        return min(times, default=math.inf)


@pytest.mark.parametrize(("clock", "took"), [("start", 1.0), ("heard", 0.5)])
def test_the_heard_clock_opens_the_trial_at_the_first_word(pvd, clock, took):
    """start: the gaze at 0.5 s opens the trial, a wait of 0.5 s, the pick at 1.0 s. heard: nothing
    before the word at 2.0 s is taken in, the pick comes 0.5 s later and the time counts from 2.0 s."""
    policy = Scripted([Action("wait"), Action("pick", 0)])
    runner = TrialRunner(pvd, compile_pomdp(pvd), policy, 30.0)
    result = runner.run(Stub(pvd), 0, clock)
    assert result.time_s == pytest.approx(took) and result.correct
    glass = pvd.world.index("glass_1")
    first = policy.beliefs[0]
    assert (first[glass] > 0.5) == (clock == "start")  # the gaze moved the belief only when it was seen


def test_the_realistic_person_runs_the_same_on_one_or_two_workers():
    spec = RunSpec(load_domain("pvd"), feedback=("highlight",), seed=2, person="realistic", clock="heard")
    one, two = run_trials(spec, 40, workers=1), run_trials(spec, 40, workers=2)
    for name in ("picked", "time_s", "questions"):
        np.testing.assert_array_equal(getattr(one, name), getattr(two, name))


def test_the_simple_person_is_untouched_by_participants():
    """The runner's participants (``meet``) draw nothing for the simple person: its trials are those of a
    bare person stepped trial by trial with each trial's own generators, as before participants existed."""
    from dialog.policy import resolve_policy
    from dialog.sim.person import SimulatedPerson
    from dialog.sim.runner import trial_rngs

    domain = load_domain("fetch")
    rows = run_trials(RunSpec(domain, "ambiguous", seed=4, person="simple"), 24, workers=1)
    model = compile_model(domain, "ambiguous")
    policy = resolve_policy(model, None, seed=4)
    runner = TrialRunner(model, compile_pomdp(model), policy, 30.0)
    bare = SimulatedPerson(model, SimulationConfig.model_validate(domain.simulation), np.random.default_rng(4))
    for k in range(24):
        person_rng, planner_rng = trial_rngs(4, k)
        policy.reseed(planner_rng)
        bare.rng = person_rng
        result = runner.run(bare, k % 6)
        assert (result.picked, result.time_s, result.questions) == (rows.picked[k], rows.time_s[k], rows.questions[k])


def test_simulate_and_study_run_either_person_and_say_which(capsys, tmp_path):
    import json

    from dialog.commands import main

    assert main(["simulate", "pvd", "--trials", "18", "--workers", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["person"] == "realistic"  # the default
    assert main(["study", "pvd", "--trials", "6", "--workers", "1", "--json", "--person", "simple"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {r["person"] for r in rows} == {"simple"} and {r["clock"] for r in rows} == {"heard"}
    assert main(["study", "fetch", "--trials", "20", "--workers", "1", "--conditions", "pomdp,no-feedback"]) == 0
    out = capsys.readouterr().out
    assert "20 trials per policy and layout (1 simulated person of 18 trials and one of 2)" in out
    assert "Verdicts:" in out and "Rule: an ordering is reproduced" in out


def test_plot_writes_the_participants_and_one_trials_traces(capsys, tmp_path):
    pytest.importorskip("matplotlib")
    from dialog.commands import main
    from dialog.sim.traces import record_trial, traced_trial

    target = tmp_path / "pvd.png"
    assert main(["simulate", "pvd", "--trials", "18", "--workers", "1", "--plot", str(target)]) == 0
    assert "pvd-traces.png" in capsys.readouterr().out
    for path in (target, tmp_path / "pvd-traces.png"):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the traced trial is the run's own trial, run again (a run of 18: per trial), the first that asks
    spec = RunSpec(load_domain("pvd"), seed=0, person="realistic")
    trials = run_trials(spec, 18, workers=1)
    trace = traced_trial(spec)
    k = trace.trial
    assert (trace.result.picked, trace.result.time_s) == (trials.picked[k], trials.time_s[k])
    asked = [int(i) for i in range(18) if trials.questions[i] > 0]
    assert k == (asked[0] if asked else 0)
    assert record_trial(spec, k).result == trace.result
    assert "gaze" in {o.kind for o in trace.made} and trace.acted[-1][1].kind == "pick"


def test_the_live_source_takes_a_person_and_a_seed(pvd):
    from dialog.inputs import InputError, SourceContext
    from dialog.sim.person import SimulatedPerson
    from plugins.sim_input import SimInput

    context = SourceContext(pvd, lambda: 0.0)
    assert isinstance(SimInput().open("realistic:5", context).person, RealisticPerson)
    simple = SimInput().open("7", context).person
    assert type(simple) is SimulatedPerson
    for bad in ("bogus", "realistic:5:6", "simple:x"):
        with pytest.raises(InputError, match="a random seed"):
            SimInput().open(bad, context)


def test_the_tangent_basis_is_the_cross_products_it_writes_out():
    """``tangent_basis`` spells out up × d and d × h: the same values as np.cross and
    np.linalg.norm give, so the people's rays did not change; unit, perpendicular, h horizontal."""
    from dialog.sim.rays import tangent_basis

    rng = np.random.default_rng(5)
    up = np.array([0.0, 0.0, 1.0])
    directions = rng.normal(size=(2000, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    for d in [*directions, np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])]:
        h, v = tangent_basis(d)
        crossed = np.cross(up, d)
        expected = crossed / np.linalg.norm(crossed) if np.linalg.norm(crossed) >= 1e-9 else np.array([1.0, 0, 0])
        np.testing.assert_array_equal(h, expected)
        np.testing.assert_array_equal(v, np.cross(d, expected))
        assert h[2] == 0.0 and abs(h @ d) < 1e-15 and abs(v @ d) < 1e-15 and abs(v @ v - 1) < 1e-15
