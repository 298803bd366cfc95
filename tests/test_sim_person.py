"""The simulated person's statistics match its parameters, within binomial or normal SDs.

Each check draws enough samples for its own parameter and allows four standard errors,
so a check fails by chance about once in 16,000 runs (and never with the fixed seeds).
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest

from dialog.actions import Action
from dialog.domain import load_domain
from dialog.model import compile_model
from dialog.sim.config import SimulationConfig
from dialog.sim.person import SimulatedPerson
from dialog.sim.rays import RayMaker
from dialog.sim.speech import Speaker

K = 4.0  # standard errors allowed


def within_binomial(count: int, n: int, p: float) -> bool:
    return abs(count - n * p) <= K * math.sqrt(n * p * (1 - p)) + 1e-9


@pytest.fixture(scope="module")
def fetch_unambiguous():
    return compile_model(load_domain("fetch"), "unambiguous")


@pytest.fixture(scope="module")
def fetch_ambiguous():
    return compile_model(load_domain("fetch"), "ambiguous")


def clean(**sections) -> SimulationConfig:
    """A person with no recognition errors (so what is said is what is heard), and the given changes."""
    speech = {"word_error_rate": 0.0, **sections.pop("speech", {})}
    return SimulationConfig.model_validate({"speech": speech, **sections})


def test_item_words_follow_the_zipf_weights_and_the_word_counts(fetch_unambiguous):
    config = clean(request={"p_deictic_only": 0.0, "p_relational": 0.0})
    speaker, rng = Speaker(fetch_unambiguous.world, config), np.random.default_rng(1)
    item = fetch_unambiguous.world.index("marker_1")
    vocabulary = fetch_unambiguous.world.items[item].words
    n = 6000
    firsts, counts = Counter(), Counter()
    for _ in range(n):
        request = speaker.request(item, True, 0, rng)
        words = [w for w, role in request.words if role == "item"]
        firsts[words[0]] += 1
        counts[len(words)] += 1
        assert len(set(words)) == len(words) and set(words) <= set(vocabulary)
    weights = 1.0 / np.arange(1, len(vocabulary) + 1)
    for word, w in zip(vocabulary, weights / weights.sum(), strict=True):
        assert within_binomial(firsts[word], n, w), (word, firsts[word], n * w)
    for k, p in enumerate(config.request.word_counts, start=1):
        assert within_binomial(counts[k], n, p), (k, counts[k], n * p)


def test_deictic_and_relational_requests_come_at_their_rates(fetch_unambiguous):
    config = clean(request={"p_deictic_only": 0.3, "p_relational": 0.4})
    speaker, rng, n = Speaker(fetch_unambiguous.world, config), np.random.default_rng(2), 5000
    item = fetch_unambiguous.world.index("spoon_2")
    requests = [speaker.request(item, True, 0, rng) for _ in range(n)]
    deictic = sum(r.item_words == 0 for r in requests)
    assert within_binomial(deictic, n, 0.3)
    named = [r for r in requests if r.item_words > 0]
    relational = [r for r in named if any(role == "landmark" for _, role in r.words)]
    assert within_binomial(len(relational), len(named), 0.4)
    landmark = {w for r in relational for w, role in r.words if role == "landmark"}
    assert landmark == {"marker"}  # spoon_2's nearest item of another kind is marker_2 (45 cm)
    # a repeat refines: one item word more than the last request, never deictic
    assert all(speaker.request(item, False, 1, rng).item_words == 2 for _ in range(50))


def test_recognition_errors_come_at_the_word_error_rate(fetch_unambiguous):
    config = SimulationConfig.model_validate(
        {"speech": {"word_error_rate": 0.2, "deletion_share": 0.3, "in_vocabulary_share": 0.5}}
    )
    speaker, rng, n = Speaker(fetch_unambiguous.world, config), np.random.default_rng(3), 20000
    heard = [speaker.recognise("yes", rng) for _ in range(n)]
    errors = [h for h in heard if h != "yes"]
    assert within_binomial(len(errors), n, 0.2)
    deleted = sum(h is None for h in errors)
    assert within_binomial(deleted, len(errors), 0.3)
    replaced = [h for h in errors if h is not None]
    in_vocabulary = sum(h in speaker.domain_words for h in replaced)
    assert within_binomial(in_vocabulary, len(replaced), 0.5)
    assert {h for h in replaced if h not in speaker.domain_words} <= {"hand", "and", "the", "uh"}


def _angles(maker: RayMaker, item: int, n: int, rng) -> np.ndarray:
    """The angle to the item of the first frame of ``n`` fresh gestures."""
    directions = []
    for _ in range(n):
        frame = maker.segment(item, 0.0, 1.0, rng).frames(0.0, rng)[0]
        directions.append(frame.data["direction"])
    d = np.array(directions)
    return np.arccos(np.clip(d @ maker.directions[item], -1.0, 1.0))


def test_pointing_noise_grows_with_distance_as_configured(fetch_unambiguous, fetch_ambiguous):
    """Angle² has mean aim² + (k·d)² and SD equal to that mean (a scaled χ² with 2 degrees)."""
    config = clean(gesture={"origin": "head"})
    rng, n, rms = np.random.default_rng(4), 3000, {}
    for name, model in (("unambiguous", fetch_unambiguous), ("ambiguous", fetch_ambiguous)):
        maker = RayMaker(model.world, config.gesture, "gesture")
        item = model.world.index("marker_1")
        expected = config.gesture.aim_sd**2 + (config.gesture.jitter_sd_per_m * maker.distances[item]) ** 2
        mean_square = float(np.mean(_angles(maker, item, n, rng) ** 2))
        assert abs(mean_square - expected) <= K * expected / math.sqrt(n), (
            name,
            mean_square,
            expected,
        )
        rms[name] = math.sqrt(mean_square)
    assert rms["ambiguous"] > rms["unambiguous"] * 1.15


def test_a_held_gesture_keeps_its_aim_and_jitters_frame_by_frame(fetch_ambiguous):
    config = clean(gesture={"origin": "head", "hold_s": 200.0})
    maker, rng = (
        RayMaker(fetch_ambiguous.world, config.gesture, "gesture"),
        np.random.default_rng(5),
    )
    segment = maker.segment(0, 0.0, config.gesture.hold_s, rng)
    frames = segment.frames(1e9, rng)
    assert len(frames) == round(config.gesture.hold_s * config.gesture.frame_hz)
    d = np.array([f.data["direction"] for f in frames])
    e1, e2 = maker.bases[0]
    offsets = np.column_stack([d @ e1, d @ e2])  # small angles: the components of the offset
    n, sd = len(offsets), maker.jitter_sd(0) / math.sqrt(2)
    np.testing.assert_allclose(offsets.mean(axis=0), segment.aim, atol=K * sd / math.sqrt(n))
    for axis in range(2):
        variance = np.var(offsets[:, axis], ddof=1)
        assert abs(variance - sd**2) <= K * sd**2 * math.sqrt(2 / (n - 1))


def _answers(model, question: Action, desired: int, config, n: int, seed: int) -> Counter:
    person, said = SimulatedPerson(model, config, np.random.default_rng(seed)), Counter()
    for _ in range(n):
        person.start_trial(desired, 0.0)
        person.robot_acted(question, 0.0)
        words = [w.word for w in person.transcript if w.role == "answer"]
        said[words[0] if words else None] += 1
    return said


def test_answers_follow_the_persons_own_reading_of_the_question():
    """Pr(yes) = p_respond (r p_truthful + (1 - r)(1 - p_truthful)), r = Pr_look(desired | asked)."""
    model = compile_model(load_domain("pvd"), feedback=["look", "point"])
    config = clean(answer={"p_respond": 0.9, "p_truthful": 0.97, "p_refine_after_no": 0.0})
    look = model.feedback["look"].interpretation
    marker_2, marker_3 = model.world.index("marker_2"), model.world.index("marker_3")
    assert 0.05 < look[marker_3, marker_2] < 0.5  # markers 10 cm apart: a look is misread, not always
    n = 4000
    for kind, asked in (
        ("look", marker_3),
        ("look", marker_2),
        ("point", marker_3),
        ("point", marker_2),
    ):
        r = look[asked, marker_2] if kind == "look" else float(asked == marker_2)
        said = _answers(model, Action(kind, asked), marker_2, config, n, seed=6)
        p_yes = 0.9 * (r * 0.97 + (1 - r) * 0.03)
        assert within_binomial(said["yes"], n, p_yes), (kind, asked, said, p_yes)
        assert within_binomial(said[None], n, 0.1)


def test_words_take_time_and_reach_the_robot_after_the_recogniser(fetch_unambiguous):
    config = clean(
        request={"p_deictic_only": 0.0, "p_relational": 0.0},
        gesture={"origin": "head", "p_point": 0.0},
    )
    person = SimulatedPerson(fetch_unambiguous, config, np.random.default_rng(7))
    person.start_trial(2, 0.0)
    words = list(person.transcript)
    length, delay = 1 / config.speech.words_per_s, config.speech.asr_delay_s
    assert [w.start for w in words] == pytest.approx([k * length for k in range(len(words))])
    first_heard = person.next_time()
    assert first_heard == pytest.approx(length + delay)
    assert person.observations(first_heard - 1e-6) == []
    got = person.observations(words[-1].end + delay)
    assert [o.data["words"][0] for o in got] == [w.word for w in words]
    assert [o.time for o in got] == pytest.approx([w.end + delay for w in words])
    assert all(o.source == "sim" and o.kind == "speech" for o in got)
    assert person.observations(words[-1].end + delay) == []  # each observation once


def test_silence_brings_a_refined_repeat_and_a_pick_ends_everything(fetch_unambiguous):
    config = clean(request={"p_deictic_only": 0.0, "p_relational": 0.0, "word_counts": (1.0, 0.0, 0.0)})
    person = SimulatedPerson(fetch_unambiguous, config, np.random.default_rng(8))
    person.start_trial(0, 0.0)
    end = person.transcript[-1].end
    person.observations(end + config.repeat_after_s - 1e-6)
    assert sum(w.role == "item" for w in person.transcript) == 1
    person.observations(end + config.repeat_after_s + 2.0)
    items = [w for w in person.transcript if w.role == "item"]
    assert len(items) == 3 and items[1].start == pytest.approx(
        end + config.repeat_after_s + 3 / config.speech.words_per_s
    )
    person.robot_acted(Action("pick", 0), end + 5.0)
    assert person.observations(1e9) == [] and person.next_time() == math.inf


def test_gaze_is_drawn_to_the_item_the_person_read_the_question_as():
    model = compile_model(load_domain("pvd"), feedback=["highlight"])
    config = clean(
        gaze={"enabled": True, "aim_sd": 0.0, "jitter_sd_per_m": 0.0},
        answer={"p_refine_after_no": 1.0},
    )
    person = SimulatedPerson(model, config, np.random.default_rng(9))
    duck, glass = model.world.index("duck"), model.world.index("glass_2")
    person.start_trial(duck, 0.0)
    person.observations(0.5)
    person.robot_acted(Action("highlight", glass), 0.5)
    gaze = [o for o in person.observations(0.5 + config.gaze.drawn_s + 0.2) if o.kind == "gaze"]
    maker = person.looking
    targets = {
        int(np.argmax(maker.directions @ np.array(o.data["direction"])))
        for o in gaze
        if o.time < 0.5 + config.gaze.drawn_s
    }
    assert targets == {glass}
    assert all(o.time < 0.5 + config.gaze.drawn_s for o in gaze)  # then at the robot: no ray at an item
    # the "no" is followed by a refined request, with the gaze back on the duck
    later = [o for o in person.observations(10.0) if o.kind == "gaze"]
    assert later and {int(np.argmax(maker.directions @ np.array(o.data["direction"]))) for o in later} == {duck}
