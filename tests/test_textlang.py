"""The chat text language: words, /point and /gaze (an item or X Y Z), several commands per turn, errors."""

from __future__ import annotations

import numpy as np
import pytest

from dialog.context import StepContext
from dialog.filter import BeliefFilter
from dialog.modality import ChatCommand, ChatCommandError
from dialog.observation import Observation
from dialog.textlang import TextInputError, parse_turn
from dialog.words import speech_words

DOMAIN = """
name: chat
items:
  - {id: marker_1, words: [red, marker]}
  - {id: marker_2, words: [red, marker]}
  - {id: duck, words: [yellow, duck]}
layouts:
  table:
    items: {marker_1: [-0.3, 0.0, 0.0], marker_2: [0.0, 0.0, 0.0], duck: [0.3, 0.1, 0.0]}
    person: {head: [0.0, -1.5, 0.6], hand: [0.2, -1.2, 0.3]}
    robot: {face: [0.0, 0.8, 0.5]}
modalities: {language: {}, response: {}, gesture: {}, gaze: {}}
"""
VOICE_ONLY = """
name: shop
items:
  - {id: tea, words: [tea]}
  - {id: coffee, words: [coffee]}
"""
HAND, HEAD = np.array([0.2, -1.2, 0.3]), np.array([0.0, -1.5, 0.6])
CTX = StepContext()


@pytest.fixture(scope="module")
def model(build):
    return build(DOMAIN)


def parse(model, text, **kwargs):
    return parse_turn(text, model.commands, model.world, **kwargs)


def unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def assert_ray(observation, kind, origin, target):
    assert observation.kind == kind
    assert observation.data["origin"] == pytest.approx(list(origin))
    assert unit(observation.data["direction"]) == pytest.approx(unit(np.asarray(target) - origin), abs=1e-12)


def test_words_are_speech(model):
    (observation,) = parse(model, "The RED one, please!")
    assert observation.kind == "speech"
    assert list(observation.data["words"]) == ["the", "red", "one", "please"]
    assert speech_words("don't stop-it / _ 42") == ["don't", "stop-it", "42"]
    assert parse(model, "") == [] and parse(model, "  / ... ") == []


def test_point_at_an_item_and_at_a_point(model):
    (gesture,) = parse(model, "/point marker_2")
    assert_ray(gesture, "gesture", HAND, [0.0, 0.0, 0.0])
    (gesture,) = parse(model, "/point 0.1 -0.2 0.05")
    assert_ray(gesture, "gesture", HAND, [0.1, -0.2, 0.05])
    (gesture,) = parse(model, "/POINT duck")
    assert_ray(gesture, "gesture", HAND, [0.3, 0.1, 0.0])


def test_gaze_at_an_item_and_at_a_point(model):
    (gaze,) = parse(model, "/gaze duck")
    assert_ray(gaze, "gaze", HEAD, [0.3, 0.1, 0.0])
    (gaze,) = parse(model, "/gaze -1 0 0")
    assert_ray(gaze, "gaze", HEAD, [-1.0, 0.0, 0.0])


def test_several_commands_in_one_turn(model):
    observations = parse(model, "the red one /point marker_2 /gaze 0.3 0.1 0 yes", time=2.5, source="tui")
    assert [o.kind for o in observations] == ["speech", "gesture", "gaze"]
    assert list(observations[0].data["words"]) == ["the", "red", "one", "yes"]
    assert_ray(observations[1], "gesture", HAND, [0.0, 0.0, 0.0])
    assert_ray(observations[2], "gaze", HEAD, [0.3, 0.1, 0.0])
    assert all(o.time == 2.5 and o.source == "tui" for o in observations)


def test_a_command_takes_what_it_needs_and_leaves_the_rest_as_speech(model):
    speech, gesture = parse(model, "/point marker_1 that one")
    assert list(speech.data["words"]) == ["that", "one"]
    assert_ray(gesture, "gesture", HAND, [-0.3, 0.0, 0.0])
    speech, gesture = parse(model, "/point 1 2 3 4 duck")
    assert list(speech.data["words"]) == ["4", "duck"]
    assert_ray(gesture, "gesture", HAND, [1.0, 2.0, 3.0])


def test_unknown_command_names_the_known_ones(model):
    with pytest.raises(TextInputError) as info:
        parse(model, "yes /nod")
    assert str(info.value) == "unknown command /nod (commands: /gaze, /point)"


def test_a_point_needs_three_numbers(model):
    with pytest.raises(TextInputError, match=r"/point X Y Z needs three numbers \(got 2\)"):
        parse(model, "/point 1 2")


@pytest.mark.parametrize("text", ["/point teapot", "/gaze teapot red"])
def test_unknown_item_names_the_known_ones(model, text):
    with pytest.raises(TextInputError) as info:
        parse(model, text)
    message = str(info.value)
    assert "unknown item" in message
    assert "marker_1, marker_2, duck" in message


@pytest.mark.parametrize("text", ["/point", "/gaze /point duck", "the red /point"])
def test_missing_target(model, text):
    with pytest.raises(TextInputError) as info:
        parse(model, text)
    assert "needs an item id or X Y Z" in str(info.value) and "marker_1, marker_2, duck" in str(info.value)


@pytest.mark.parametrize("text", ["/point 0.2 -1.2 0.3", "/gaze 0 -1.5 0.6"])
def test_no_direction(model, text):
    with pytest.raises(TextInputError, match="no direction"):
        parse(model, text)


@pytest.mark.parametrize("text", ["/point nan 0 0", "/gaze 0 inf 0", "/point 1e999 0 0"])
def test_non_finite_target(model, text):
    with pytest.raises(TextInputError, match="finite"):
        parse(model, text)


def test_voice_only_domain_has_no_spatial_commands(build):
    shop = build(VOICE_ONLY)
    assert shop.commands == {}
    with pytest.raises(TextInputError, match=r"unknown command /point \(commands: none\)"):
        parse_turn("/point tea", shop.commands, shop.world)
    (observation,) = parse_turn("tea please", shop.commands, shop.world)
    assert list(observation.data["words"]) == ["tea", "please"]


def test_a_plugins_own_command(model):
    def nod(args, world):
        if args[:1] == ["twice"]:
            return Observation("nod", {"count": 2}), 1
        if args and args[0] not in {"once"}:
            raise ChatCommandError(f"/nod takes once or twice, not {args[0]!r}")
        return Observation("nod", {"count": 1}), min(len(args), 1)

    commands = dict(model.commands) | {"nod": ChatCommand("nod", "/nod [once|twice]", "a head nod", nod)}
    observations = parse_turn("/nod twice sure /point duck", commands, model.world)
    assert [o.kind for o in observations] == ["speech", "nod", "gesture"]
    assert observations[1].data["count"] == 2
    with pytest.raises(TextInputError, match="once or twice"):
        parse_turn("/nod thrice", commands, model.world)


def test_a_turn_moves_the_belief(model):
    filt = BeliefFilter(model)
    probs = filt.step(parse(model, "the yellow one /point duck")).belief.probs
    assert probs.argmax() == 2 and probs[2] > 0.9


def test_chat_rays_start_where_the_models_rays_start(build):
    """/point and /gaze start at the joint the domain's gesture.origin and gaze.origin name."""
    model = build(DOMAIN.replace("gesture: {}, gaze: {}", "gesture: {origin: head}, gaze: {origin: hand}"))
    (gesture,) = parse(model, "/point duck")
    assert_ray(gesture, "gesture", HEAD, [0.3, 0.1, 0.0])
    (gaze,) = parse(model, "/gaze 0 0 0")
    assert_ray(gaze, "gaze", HAND, [0.0, 0.0, 0.0])
    with pytest.raises(TextInputError, match="/point at the person's head, where the ray starts, has no direction"):
        parse(model, "/point 0 -1.5 0.6")


def test_a_typed_point_at_an_item_is_the_models_ideal_gesture_at_it():
    """FETCH points from the head through the wrist (eq. 4.7): /point ITEM is a ray from the head
    through the item, 0 rad from it, so it has the model's peak p_g N(0; 0, σ²) = 0.1 / (0.15 √(2π))."""
    from dialog.domain import load_domain
    from dialog.model import compile_model

    model = compile_model(load_domain("fetch"), layout="ambiguous")
    (gesture,) = parse(model, "/point marker_1")
    assert gesture.data["origin"] == pytest.approx(list(model.world.head))
    likelihood = np.exp(model.modalities["gesture"].log_likelihood([gesture], CTX))
    marker = model.world.index("marker_1")
    assert likelihood[marker] == pytest.approx(0.1 / (0.15 * np.sqrt(2 * np.pi)), rel=1e-9)
    assert likelihood.argmax() == marker
    # and the rays the planners sample for marker_1 start there too (p_g = 0.1: some steps have one)
    rng = np.random.default_rng(1)
    sampled = [o for _ in range(100) for o in model.modalities["gesture"].sample(marker, CTX, rng)]
    assert sampled and all(o.data["origin"] == pytest.approx(list(model.world.head)) for o in sampled)
