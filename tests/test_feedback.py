"""Feedback kinds: the interpretation models Pr(k | j) (eq. 7.4-7.6 and the speak decision)."""

from __future__ import annotations

import math

import numpy as np
import pytest

LOOK = """
name: look
items:
  - {id: a, words: [a]}
  - {id: b, words: [b]}
  - {id: c, words: [c]}
layouts:
  t:
    items: {a: [0.5, 1.0, 0.0], b: [1.0, 1.0, 0.0], c: [-0.5, 1.0, 0.0]}
    person: {head: [0, 3, 1], hand: [0, 2.5, 0.5]}
    robot: {face: [0.0, 0.0, 0.0]}
feedback:
  look: {w0: 6, w1: 6}
  point: {}
  highlight: {}
"""


def test_look_follows_eq_7_6_with_the_robots_sides(build):
    model = build(LOOK)
    look = model.feedback["look"].interpretation
    # a and b are right of the face (x > 0), c is left: M(a, c) = M(b, c) = 0.
    d_a, d_b = math.hypot(0.5, 1.0), math.hypot(1.0, 1.0)
    ang_ab = math.atan2(1.0, 0.5) - math.atan2(1.0, 1.0)  # both in the z = 0 plane
    w_aa, w_ab = 1 / d_a, 1 / (d_b * (1 + 6 * ang_ab) ** 6)
    w_ba, w_bb = 1 / (d_a * (1 + 6 * ang_ab) ** 6), 1 / d_b
    expected = np.array(
        [
            [w_aa / (w_aa + w_ab), w_ab / (w_aa + w_ab), 0.0],
            [w_ba / (w_ba + w_bb), w_bb / (w_ba + w_bb), 0.0],
            [0.0, 0.0, 1.0],
        ]
    )
    np.testing.assert_allclose(look, expected, rtol=1e-12, atol=1e-15)


def test_point_and_highlight_are_exact(build):
    model = build(LOOK)
    for kind in ("point", "highlight"):
        np.testing.assert_array_equal(model.feedback[kind].interpretation, np.eye(3))


SPEAK = """
name: shop
items:
  - {id: duck, words: [duck], attributes: {colour: yellow, type: duck}}
  - {id: red_marker, words: [marker, red], attributes: {colour: red, type: marker}}
  - {id: blue_marker, words: [marker, blue], attributes: {colour: blue, type: marker}}
  - {id: glass_1, words: [glass], attributes: {type: glass}}
  - {id: glass_2, words: [glass], attributes: {type: glass}}
  - {id: thing, name: odd thing, words: [thing]}
feedback:
  speak: {}
"""


def test_speak_names_the_shortest_description_and_is_uniform_over_what_it_fits(build):
    model = build(SPEAK)  # voice-only: speak needs no positions
    speak = model.feedback["speak"]
    assert speak.spoken == (
        "the duck?",
        "the red marker?",
        "the blue marker?",
        "the glass?",
        "the glass?",
        "the odd thing?",
    )
    expected = np.eye(6)
    expected[3:5, 3:5] = 0.5  # "the glass?" fits both glasses
    np.testing.assert_array_equal(speak.interpretation, expected)


def test_spatial_feedback_needs_a_layout(build):
    from dialog.model import ModelError

    with pytest.raises(ModelError, match="needs item positions"):
        build(SPEAK.replace("speak: {}", "point: {}"))


def test_a_kind_switched_off_with_no_stays_off_and_needs_no_layout():
    from dialog.domain import parse_domain
    from dialog.model import compile_model

    text = SPEAK.replace("speak: {}", "speak: {}\n  point: {enabled: no, reward: -6}")
    model = compile_model(parse_domain(text))  # a voice-only domain may keep a disabled spatial kind
    assert list(model.feedback) == ["speak"]


# --- at the limits (docs/reliability.md) ------------------------------------------------------------


def test_look_without_angular_noise_weighs_by_distance(build):
    """w1 = 0: (1 + w0·ang)^0 = 1, so Pr_l(k | j) ∝ M(k, j) / d_k, whatever w0 (even 1e308)."""
    look = build(LOOK.replace("{w0: 6, w1: 6}", "{w0: 1.0e+308, w1: 0}")).feedback["look"].interpretation
    d_a, d_b = math.hypot(0.5, 1.0), math.hypot(1.0, 1.0)
    right = [1 / d_a / (1 / d_a + 1 / d_b), 1 / d_b / (1 / d_a + 1 / d_b), 0.0]
    np.testing.assert_allclose(look, [right, right, [0.0, 0.0, 1.0]], rtol=1e-12, atol=1e-15)


def test_look_with_huge_noise_is_exact_not_nan(build):
    """w0 = w1 = 1e308: (1 + w0·ang)^w1 overflows for every other item; each row keeps its own."""
    look = build(LOOK.replace("{w0: 6, w1: 6}", "{w0: 1.0e+308, w1: 1.0e+308}")).feedback["look"].interpretation
    np.testing.assert_array_equal(look, np.eye(3))


FACE_ON_ITEM = LOOK.replace("robot: {face: [0.0, 0.0, 0.0]}", "robot: {face: [1.0, 1.0, 0.0]}")


def test_a_face_on_an_item_is_refused_at_validation_and_at_compile(build):
    from dialog.domain import DomainError, parse_domain
    from dialog.model import ModelError

    with pytest.raises(DomainError) as info:
        parse_domain(FACE_ON_ITEM)
    assert str(info.value) == (
        "<string>:13: feedback.look: layouts.t.robot.face is at item b's position: the robot cannot look at it"
    )
    parse_domain(FACE_ON_ITEM.replace("look: {w0: 6, w1: 6}", "look: {enabled: false}"))  # not asked: no problem
    with pytest.raises(
        ModelError,
        match=r"feedback 'look' \(plugin plugins.feedback\) failed to compile the domain: layouts.t.robot.face",
    ):
        build(FACE_ON_ITEM)


@pytest.mark.parametrize("option", ["w0: .inf", "w1: .nan"])
def test_look_options_are_finite(option):
    from dialog.domain import DomainError, parse_domain

    with pytest.raises(DomainError, match=r"feedback\.look\.w[01]: should be a finite number, not"):
        parse_domain(LOOK.replace("{w0: 6, w1: 6}", "{" + option + "}"))
