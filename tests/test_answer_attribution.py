"""Answers are about the question the person heard (docs/model.md §5d).

An observation that carries ``made_at`` is read with the question pending when it was made;
one without it, with the question pending when the filter takes it in. FETCH's response model
(table 4.1): a "no" to a question about j has likelihood 0.01 for j and 0.99 for every other item
(p_l is common to every item and cancels), so from a uniform belief over the six items a "no"
about j leaves j at 0.01 / (5 · 0.99 + 0.01) = 0.01 / 4.96 and every other item at 0.99 / 4.96.
"""

from __future__ import annotations

import numpy as np
import pytest

from dialog.actions import Action
from dialog.context import Question
from dialog.domain import load_domain
from dialog.filter import BeliefFilter
from dialog.model import compile_model
from dialog.observation import Observation, speech
from dialog.sim.config import SimulationConfig
from dialog.sim.person import SimulatedPerson
from dialog.speech.asr import RecognizedWord
from plugins.speech_input import word_observation


@pytest.fixture(scope="module")
def fetch():
    return compile_model(load_domain("fetch"), "unambiguous")


def no_about(j: int, n: int = 6) -> np.ndarray:
    probs = np.full(n, 0.99)
    probs[j] = 0.01
    return probs / probs.sum()


def two_questions(model) -> BeliefFilter:
    """The robot asks about item 2 at t = 1 s, then about item 0 at t = 2 s."""
    filt = BeliefFilter(model)
    filt.asked(Question("point", 2), 1.0)
    filt.asked(Question("point", 0), 2.0)
    return filt


def test_an_answer_begun_before_a_second_question_counts_for_the_first(fetch):
    filt = two_questions(fetch)
    late_no = speech(["no"], time=3.0, source="sim", made=1.5)  # said at 1.5 s, heard at 3.0 s
    np.testing.assert_allclose(filt.step([late_no], 3.0).belief.probs, no_about(2), rtol=1e-12)
    assert filt.context_for(late_no, 3.0).question == Question("point", 2)


def test_an_answer_without_its_onset_is_about_the_question_pending_when_it_is_heard(fetch):
    filt = two_questions(fetch)
    np.testing.assert_allclose(filt.step([speech(["no"], 3.0)], 3.0).belief.probs, no_about(0), rtol=1e-12)
    begun_after = speech(["no"], time=3.0, made=2.5)  # begun after the second question: about it
    np.testing.assert_allclose(two_questions(fetch).step([begun_after], 3.0).belief.probs, no_about(0), rtol=1e-12)


def test_one_step_may_answer_both_questions(fetch):
    """A "no" to item 2 and a "no" to item 0, heard in one step: both count, each for its own question."""
    filt = two_questions(fetch)
    step = filt.step([speech(["no"], 3.0, made=1.5), speech(["no"], 3.0, made=2.4)], 3.0)
    probs = np.full(6, 0.99 * 0.99)
    probs[[0, 2]] = 0.01 * 0.99
    np.testing.assert_allclose(step.belief.probs, probs / probs.sum(), rtol=1e-12)
    assert len(step.evidence) == 2


def test_an_answer_made_before_any_question_is_no_answer(fetch):
    filt = BeliefFilter(fetch)
    filt.asked(Question("point", 2), 1.0)
    early = speech(["no"], time=1.6, made=0.2)  # a misheard word of the request, said before the question
    step = filt.step([early], 1.6)
    np.testing.assert_allclose(step.belief.probs, np.full(6, 1 / 6), rtol=1e-12)
    assert step.uninformative == (early,)


def test_a_made_at_that_is_not_a_time_is_ignored(fetch):
    for bad in ("1.5", float("nan"), True, None):
        obs = Observation("speech", {"words": ["no"], "made_at": bad}, 3.0)
        probs = two_questions(fetch).step([obs], 3.0).belief.probs
        np.testing.assert_allclose(probs, no_about(0), rtol=1e-12)


def test_the_made_at_survives_the_log(fetch):
    logged = Observation.from_json(speech(["no"], 3.0, "sim", made=1.5).to_json())
    np.testing.assert_allclose(two_questions(fetch).step([logged], 3.0).belief.probs, no_about(2), rtol=1e-12)


def test_a_new_trial_forgets_the_questions(fetch):
    filt = two_questions(fetch)
    filt.reset()
    filt.asked(Question("point", 4), 1.0)
    np.testing.assert_allclose(filt.step([speech(["no"], 3.0, made=0.5)], 3.0).belief.probs, np.full(6, 1 / 6))


def test_the_simulated_person_stamps_each_word_with_its_onset(fetch):
    config = SimulationConfig.model_validate({"speech": {"word_error_rate": 0.0}, "gesture": {"p_point": 0.0}})
    person = SimulatedPerson(fetch, config, np.random.default_rng(3))
    person.start_trial(1, 0.0)
    person.robot_acted(Action("point", 1), 4.0)
    heard = person.observations(100.0)
    spoken = [w for w in person.transcript if w.heard is not None]
    assert [o.data["made_at"] for o in heard] == pytest.approx([w.start for w in spoken])
    assert all(o.time > o.data["made_at"] for o in heard)


def test_a_recognised_word_is_made_at_its_start_in_the_audio():
    word = RecognizedWord("yes", start_s=2.0, end_s=2.3)
    assert word_observation(word, now=13.1, source="wav:x", audio_start=10.0).data["made_at"] == pytest.approx(12.0)
    assert "made_at" not in word_observation(RecognizedWord("yes"), 13.1, "mic", 10.0).data
