"""An observation that arrives after its period's step is taken in at once, by a measurement
update alone: one time update per period still, and replay follows the log's steps."""

from __future__ import annotations

import json
import threading
from types import MappingProxyType

import numpy as np
import pytest

from dialog.belief import Belief
from dialog.commands.run import run_headless
from dialog.domain import load_domain
from dialog.filter import BeliefFilter
from dialog.inputs import STREAMED, RunningSource
from dialog.model import compile_model
from dialog.observation import ray, speech
from dialog.policy import resolve_policy
from dialog.sensors import Sensors
from dialog.session.log import read_log
from dialog.session.loop import Session
from dialog.session.replay import replay
from dialog.session.setup import SessionSettings

STAY = 0.9995  # tabletop's sticky transition, per step (eq. 3.7)


def tabletop_filter():
    model = compile_model(load_domain("tabletop"))
    filt = BeliefFilter(model)
    filt.reset(Belief.from_probs(model.item_ids, [0.4, 0.3, 0.2, 0.1]))
    return model, filt


def a_ray_at(model, item: str):
    world = model.world
    target = world.positions[world.index(item)]
    return ray("gesture", world.hand, target - world.hand, 0.1)


def test_a_measurement_step_makes_no_time_update():
    model, filt = tabletop_filter()
    prior = filt.belief.probs.copy()
    observation = a_ray_at(model, "metal_spoon")
    likelihood = np.exp(model.modalities["gesture"].log_likelihood([observation], filt.context(0.1)))
    filt.step([observation], 0.1, time_update=False)
    expected = prior * likelihood / (prior * likelihood).sum()
    np.testing.assert_allclose(filt.belief.probs, expected, rtol=1e-12)


def test_a_full_step_makes_the_sticky_time_update_first():
    model, filt = tabletop_filter()
    prior = filt.belief.probs.copy()
    observation = a_ray_at(model, "metal_spoon")
    likelihood = np.exp(model.modalities["gesture"].log_likelihood([observation], filt.context(0.1)))
    filt.step([observation], 0.1)
    predicted = STAY * prior + (1 - STAY) / 3 * (1 - prior)  # four items: the rest moves to the other three
    expected = predicted * likelihood / (predicted * likelihood).sum()
    np.testing.assert_allclose(filt.belief.probs, expected, rtol=1e-12)


def test_a_streamed_modality_s_silence_is_read_once_a_period():
    """Every modality streams here (no sensors given): a full step asks the silent ones; a
    measurement step asks only the modality its observation belongs to."""
    model = compile_model(load_domain("pvd"))
    filt = BeliefFilter(model)
    asked: list[tuple[str, int]] = []
    for name, modality in model.modalities.items():
        own = modality.log_likelihood

        def counted(observations, ctx, name=name, own=own):
            asked.append((name, len(observations)))
            return own(observations, ctx)

        modality.log_likelihood = counted  # type: ignore[method-assign]
    filt.step([a_ray_at(model, "glass_1")], 0.1)
    assert sorted(asked) == [("gaze", 0), ("gesture", 1), ("language", 0), ("response", 0)]
    asked.clear()
    filt.step([a_ray_at(model, "glass_2")], 0.15, time_update=False)
    assert asked == [("gesture", 1)]


def run_tabletop(tmp_path, *turns: str):
    path = tmp_path / "turns.txt"
    path.write_text("\n".join(turns) + "\n")
    log = tmp_path / "session.jsonl"
    settings = SessionSettings("tabletop", inputs=[f"text:{path}"], rate_hz=2, seed=3)
    assert run_headless(settings, log=str(log)) == 0
    return log, read_log(log)[0]


def test_a_turn_after_its_period_s_step_reaches_the_belief_at_once(tmp_path):
    """At 2 Hz a period is 0.5 s: the turn at 0.05 s takes the period's step, those at 0.15 s
    and 0.3 s are taken in as they come (before, they waited for the period at 0.5 s)."""
    log, events = run_tabletop(
        tmp_path, "@0.05 /point metal_bowl", "@0.15 /point metal_bowl", "@0.3 /point metal_spoon"
    )
    observed = {e["step"]: e for e in events if e["event"] == "observation"}
    beliefs = {e["step"]: e for e in events if e["event"] == "belief"}
    assert len(observed) == 3
    for event in observed.values():
        assert event["t"] - event["observation"]["time"] < 0.15, event  # well inside the 0.5 s period
    first, *later = sorted(observed)
    assert "time_update" not in beliefs[first]
    assert [beliefs[s].get("time_update") for s in later] == [False, False]
    # one time update per period: the step at the start, the first period's, and at most the
    # periods the session lasted after it
    full = [e for e in beliefs.values() if e.get("time_update", True)]
    end = next(e for e in events if e["event"] == "end")
    assert len(full) <= 2 + end["t"] / 0.5


def test_replay_follows_the_measurement_steps_of_a_log(tmp_path):
    log, _ = run_tabletop(tmp_path, "@0.05 /point metal_bowl", "@0.15 /point metal_spoon")
    assert replay(str(log)).ok
    # the same log read as if every step had made a time update differs at the measurement step
    stripped = tmp_path / "stripped.jsonl"
    lines = [json.loads(line) for line in log.read_text().splitlines()]
    for line in lines:
        line.pop("time_update", None)
    stripped.write_text("".join(json.dumps(line) + "\n" for line in lines))
    result = replay(str(stripped))
    assert not result.ok and "belief differs" in (result.mismatch or "")


def tabletop_whose_gesture_silence_tells(silence: np.ndarray):
    """Tabletop (every modality streams: no sensors given) with a gesture modality whose silence
    is evidence, Pr(no ray in a period | item) = ``silence``, as a third-party sensor's may be."""
    model = compile_model(load_domain("tabletop"))
    gesture = model.modalities["gesture"]
    own = gesture.log_likelihood

    def log_likelihood(observations, ctx):
        with np.errstate(divide="ignore"):
            return np.log(silence) if not observations else own(observations, ctx)

    gesture.log_likelihood = log_likelihood  # type: ignore[method-assign]
    return model, own


def test_a_period_s_observations_give_one_belief_whether_they_come_in_a_burst_or_spread():
    """Found in review: the word takes the period's step, in which the gesture was silent; its
    ray comes 20 ms later. The period reads as the word and the ray, as one burst does."""
    model, ray_log_likelihood = tabletop_whose_gesture_silence_tells(np.array([0.2, 0.9, 0.9, 0.9]))
    word = speech(["spoon"], 0.1)
    pointing = a_ray_at(model, "metal_spoon")
    burst = BeliefFilter(model)
    burst.step([word, pointing], 0.1)
    spread = BeliefFilter(model)
    spread.step([word], 0.1)
    spread.step([pointing], 0.12, time_update=False)
    # by hand: the uniform belief is unchanged by the sticky time update; the gesture reported
    ctx = burst.context(0.1)
    log = model.modalities["language"].log_likelihood([word], ctx) + ray_log_likelihood([pointing], ctx)
    expected = np.exp(log - log.max()) / np.exp(log - log.max()).sum()
    np.testing.assert_allclose(burst.belief.probs, expected, rtol=1e-12)
    np.testing.assert_allclose(spread.belief.probs, expected, rtol=1e-12)


def test_an_item_its_silence_ruled_out_stays_ruled_out():
    model, _ = tabletop_whose_gesture_silence_tells(np.array([0.0, 0.9, 0.9, 0.9]))
    filt = BeliefFilter(model)
    filt.step([speech(["spoon"], 0.1)], 0.1)
    filt.step([a_ray_at(model, "blue_bowl")], 0.12, time_update=False)
    probs = filt.belief.probs
    assert probs[0] == 0.0 and np.all(np.isfinite(probs)) and probs.sum() == pytest.approx(1.0)


class StreamedWords(RunningSource):
    """Speech that streams (a recogniser's), a few words and then the end of its input."""

    name = "words"
    delivers = MappingProxyType({"speech": STREAMED})

    def __init__(self, clock, words):
        self.clock, self.words = clock, words

    def run(self, emit, stop) -> None:
        for word in self.words:
            if stop.wait(0.05):
                return
            emit(speech([word], self.clock(), self.name))


def test_a_streamed_session_whose_robot_waits_ends_with_its_input():
    """Found in review: with speech streaming the robot's decision after the last word may be a
    wait; with the input over it would wait for nothing, so the session ends there."""
    model = compile_model(load_domain("fetch"))
    sensors = Sensors.of(model, [StreamedWords.delivers])
    session = Session(model, resolve_policy(model, "no-feedback"), [], rate_hz=40, sensors=sensors)
    session.sources = [StreamedWords(session.clock, ["bowl"])]  # two bowls: short of the threshold, it waits
    ended = threading.Event()
    runner = threading.Thread(target=lambda: (session.run(), ended.set()), daemon=True)
    runner.start()
    if not ended.wait(10.0):
        session.stop()
        raise AssertionError("the session went on waiting after its input ended")
    assert session.end_reason == "end of input"


def test_a_turn_s_observations_are_handed_over_together_and_reach_one_step():
    """Found in CI (a TUI snapshot): "the glass /point glass_1" handed over one observation at a
    time could meet a step between its word and its gesture, and the robot answered half the
    turn. A source gives a turn's observations in one ``emit`` call, and the loop queues them as one."""
    from dialog.inputs import SourceContext
    from plugins.text_input import TextSource

    model = compile_model(load_domain("pvd"))
    calls: list[tuple] = []
    source = TextSource(["the glass /point glass_1"], SourceContext(model, lambda: 0.0), paced=False)
    source.run(lambda *observations: calls.append(observations), threading.Event())
    assert [[o.kind for o in call] for call in calls] == [["speech", "gesture"]]

    session = Session(model, resolve_policy(model, None), [])
    session._hand_over(*calls[0])
    assert [o.kind for o in session._gather(0.0)] == ["speech", "gesture"]


def test_the_loops_rate_counts_the_periods_after_the_first():
    """The first period begins at the start: a 0.15 s session at 14 Hz (periods at 0, 1/14, 2/14 s)
    runs at 2 / 0.15 periods a second, not 3 / 0.15 (20 Hz on a 14 Hz domain)."""
    from dialog.session.loop import LoopStats

    assert LoopStats(periods=3, elapsed_s=0.15).periods_per_s == pytest.approx(2 / 0.15)
    assert LoopStats(periods=1401, elapsed_s=100.0).periods_per_s == pytest.approx(14.0)
    assert LoopStats(periods=0, elapsed_s=0.0).periods_per_s == 0.0
