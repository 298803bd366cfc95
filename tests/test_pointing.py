"""Gesture and gaze against hand-derived values: the Gaussian on the angle (4.7, 7.9, 7.10), the
0.3 rad no-gesture threshold (4.3.2, 3.5), two rays in one step (3.2), gaze ignored after a question."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dialog.context import BatchContext, Question, StepContext
from dialog.observation import ray

# Three items on the unit circle around the hand (the origin) at angles 0, 0.2 and 0.5 rad, so a
# ray from the hand at angle psi is |psi - phi| from each item.
PHI = (0.0, 0.2, 0.5)
DOMAIN = """
name: rays
items:
  - {{id: a, words: [left]}}
  - {{id: b, words: [middle]}}
  - {{id: c, words: [right]}}
layouts:
  table:
    items:
      a: [1.0, 0.0, 0.0]
      b: [{cb}, {sb}, 0.0]
      c: [{cc}, {sc}, 0.0]
    person: {{head: [0.0, 0.0, 0.0], hand: [0.0, 0.0, 0.0]}}
    robot: {{face: [3.0, 0.0, 0.5]}}
modalities:
  gesture: {gesture}
  gaze: {gaze}
""".format(
    cb=math.cos(0.2),
    sb=math.sin(0.2),
    cc=math.cos(0.5),
    sc=math.sin(0.5),
    gesture="{gesture}",
    gaze="{gaze}",
)
HAND = (0.0, 0.0, 0.0)
NO_QUESTION = StepContext()


def domain(gesture: str = "{}", gaze: str = "{}") -> str:
    return DOMAIN.replace("{gesture}", gesture).replace("{gaze}", gaze)


def at(psi: float, kind: str = "gesture", origin=HAND):
    return ray(kind, origin, (math.cos(psi), math.sin(psi), 0.0))


def gaussian(theta: float, sigma: float) -> float:
    """N(theta; 0, sigma^2) written out."""
    return math.exp(-(theta**2) / (2 * sigma**2)) / (sigma * math.sqrt(2 * math.pi))


def probs(modality, observations, ctx=NO_QUESTION):
    return np.exp(modality.log_likelihood(observations, ctx))


@pytest.fixture(scope="module")
def model(build):
    return build(domain())


@pytest.fixture(scope="module")
def gesture(model):
    return model.modalities["gesture"]


@pytest.fixture(scope="module")
def gaze(model):
    return model.modalities["gaze"]


def test_gesture_gaussian_eq_4_7(gesture):
    # psi = 0.05: theta = 0.05, 0.15, 0.45 (c is beyond 0.3, but a is not, so it is a gesture)
    expected = [0.1 * gaussian(t, 0.15) for t in (0.05, 0.15, 0.45)]
    assert probs(gesture, [at(0.05)]) == pytest.approx(expected, rel=1e-9)
    # a direction need not be a unit vector
    scaled = ray("gesture", HAND, (3 * math.cos(0.05), 3 * math.sin(0.05), 0.0))
    assert probs(gesture, [scaled]) == pytest.approx(expected, rel=1e-9)


def test_no_gesture_threshold(gesture):
    # psi = -0.29: a is 0.29 < 0.3 away, a gesture
    assert probs(gesture, [at(-0.29)]) == pytest.approx([0.1 * gaussian(t, 0.15) for t in (0.29, 0.49, 0.79)], rel=1e-9)
    # psi = -0.31: every item is more than 0.3 away, no gesture: 1 - p_g = 0.9
    assert probs(gesture, [at(-0.31)]) == pytest.approx([0.9, 0.9, 0.9], rel=1e-12)
    assert probs(gesture, [at(math.pi)]) == pytest.approx([0.9, 0.9, 0.9], rel=1e-12)
    assert probs(gesture, []) == pytest.approx([0.9, 0.9, 0.9], rel=1e-12)


def test_two_rays_multiply_eq_3_2(gesture):
    # psi = 0.05 and psi = 0.3 (theta 0.3, 0.1, 0.2)
    first = [0.1 * gaussian(t, 0.15) for t in (0.05, 0.15, 0.45)]
    second = [0.1 * gaussian(t, 0.15) for t in (0.3, 0.1, 0.2)]
    both = probs(gesture, [at(0.05), at(0.3)])
    assert both == pytest.approx([f * s for f, s in zip(first, second, strict=True)], rel=1e-9)
    # one arm down at the side (no gesture, 0.9), the other pointing
    assert probs(gesture, [at(0.05), at(-1.0)]) == pytest.approx([0.9 * f for f in first], rel=1e-9)


def test_ray_origin_is_the_observations(gesture):
    # from (-1, 0, 0), on the circle, the inscribed angle to a point at phi is phi / 2:
    # a ray along +x is 0, 0.1 and 0.25 from the items
    observation = ray("gesture", (-1.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    assert probs(gesture, [observation]) == pytest.approx([0.1 * gaussian(t, 0.15) for t in (0.0, 0.1, 0.25)], rel=1e-9)


def test_chapter_3_arms(build):
    """Chapter 3: sigma = 1.0 rad; two arms, each a ray, multiply."""
    arms = build(domain(gesture="{sigma: 1.0, p_g: 0.5, threshold: 3.2}")).modalities["gesture"]
    expected = [(0.5 * gaussian(abs(0.1 - p), 1.0)) * (0.5 * gaussian(abs(-0.4 - p), 1.0)) for p in PHI]
    assert probs(arms, [at(0.1), at(-0.4)]) == pytest.approx(expected, rel=1e-9)


def test_gaze_eq_7_10(gaze):
    expected = [0.8 * gaussian(t, 0.02) for t in (0.19, 0.01, 0.31)]
    assert probs(gaze, [at(0.19, "gaze")]) == pytest.approx(expected, rel=1e-9)
    assert probs(gaze, []) == pytest.approx([0.2] * 3, rel=1e-12)


def test_gaze_ignored_for_one_second_after_a_question(gaze, gesture):
    observation = [at(0.19, "gaze")]
    informative = probs(gaze, observation)
    for since in (0.0, 0.5, 0.999):
        ctx = StepContext(Question("point", 1), since)
        assert probs(gaze, observation, ctx) == pytest.approx([1.0, 1.0, 1.0], abs=0)
        assert probs(gaze, [], ctx) == pytest.approx([1.0, 1.0, 1.0], abs=0)  # absence too
        assert probs(gesture, [at(0.05)], ctx) == pytest.approx(probs(gesture, [at(0.05)]), rel=1e-12)
    for since in (1.0, 1.5, math.inf):
        ctx = StepContext(Question("point", 1), since)
        assert probs(gaze, observation, ctx) == pytest.approx(informative, rel=1e-12)


def test_compiled_config_options(build):
    sharp = build(domain(gaze="{sigma: 0.05, p_g: 0.6, ignore_after_question_s: 2.0}")).modalities["gaze"]
    assert probs(sharp, [at(0.25, "gaze")]) == pytest.approx(
        [0.6 * gaussian(t, 0.05) for t in (0.25, 0.05, 0.25)], rel=1e-9
    )
    assert probs(sharp, [at(0.25, "gaze")], StepContext(Question("look", 0), 1.5)) == pytest.approx([1.0] * 3)


# --- sampling ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def pvd_gesture(build):
    return build(domain(gesture="{sigma: 0.06, p_g: 0.5}")).modalities["gesture"]


def angle_between(u, v) -> float:
    u, v = np.asarray(u, float), np.asarray(v, float)
    return float(np.arccos(np.clip(u @ v / (np.linalg.norm(u) * np.linalg.norm(v)), -1.0, 1.0)))


def test_sample_angle_noise_has_sd_sigma(pvd_gesture):
    rng = np.random.default_rng(21)
    n, item, sigma = 20_000, 1, 0.06
    true = np.array([math.cos(0.2), math.sin(0.2), 0.0])
    angles, offsets, made = [], [], 0
    for _ in range(n):
        observations = pvd_gesture.sample(item, NO_QUESTION, rng)
        if not observations:
            continue
        made += 1
        (observation,) = observations
        assert observation.kind == "gesture"
        assert observation.data["origin"] == pytest.approx(HAND)
        direction = np.array(observation.data["direction"])
        angles.append(angle_between(direction, true))
        offsets.append(direction / np.linalg.norm(direction) - true)
    assert made / n == pytest.approx(0.5, abs=5 * math.sqrt(0.25 / n))
    squares = np.square(angles)
    # theta = |N(0, sigma^2)|: E[theta^2] = sigma^2 with SD sigma^2 sqrt(2 / m); E[theta] = sigma sqrt(2 / pi)
    assert squares.mean() == pytest.approx(sigma**2, abs=5 * sigma**2 * math.sqrt(2 / made))
    assert np.mean(angles) == pytest.approx(
        sigma * math.sqrt(2 / math.pi), abs=5 * sigma * math.sqrt((1 - 2 / math.pi) / made)
    )
    # the turn has no preferred axis: the mean offset is about zero in every direction
    assert np.abs(np.mean(offsets, axis=0)).max() < 5 * sigma / math.sqrt(made)


def test_sampled_rays_have_the_likelihood_of_their_angle(pvd_gesture):
    rng = np.random.default_rng(22)
    for _ in range(200):
        (observation,) = [o for o in pvd_gesture.sample(2, NO_QUESTION, rng)] or [None]
        if observation is None:
            continue
        direction = observation.data["direction"]
        thetas = [angle_between(direction, (math.cos(p), math.sin(p), 0.0)) for p in PHI]
        expected = [0.5 * gaussian(t, 0.06) for t in thetas] if min(thetas) <= 0.3 else [0.5] * 3
        assert probs(pvd_gesture, [observation]) == pytest.approx(expected, rel=1e-6)


def test_sample_likelihoods_match_the_model(pvd_gesture):
    rng = np.random.default_rng(23)
    m, item, sigma, p_g = 20_000, 0, 0.06, 0.5
    rows = pvd_gesture.sample_likelihoods(np.full(m, item), BatchContext.repeat(NO_QUESTION, m, ()), rng)
    assert rows.shape == (m, 3) and np.all(np.isfinite(rows)) and np.all(rows >= 0)
    none = np.all(rows == 1 - p_g, axis=1)
    pointed = rows[~none]
    # rows come from a bank of rays made once per item; the bank's size bounds the precision
    bank = getattr(pvd_gesture, "BANK", m)
    assert len(pointed) / m == pytest.approx(p_g, abs=5 * math.sqrt(p_g * (1 - p_g) / bank))
    # recover the angle to the desired item from its likelihood: log L = log(p_g N(theta; 0, sigma^2))
    theta2 = -2 * sigma**2 * (np.log(pointed[:, item]) - math.log(p_g) + math.log(sigma * math.sqrt(2 * math.pi)))
    assert theta2.min() > -1e-9
    assert theta2.mean() == pytest.approx(sigma**2, abs=5 * sigma**2 * math.sqrt(2 / (p_g * bank)))
    # and every pointed row is the model's likelihood of a ray theta away from a: the others follow
    for row, t2 in zip(pointed[:50], theta2[:50], strict=True):
        assert row[item] == pytest.approx(p_g * gaussian(math.sqrt(max(t2, 0.0)), sigma), rel=1e-6)


def test_sample_likelihoods_ignore_gaze_after_a_question(gaze):
    rng = np.random.default_rng(24)
    m = 100
    since = np.where(np.arange(m) % 2 == 0, 0.5, 5.0)
    batch = BatchContext(("point",), np.zeros(m, dtype=int), np.zeros(m, dtype=int), since)
    rows = gaze.sample_likelihoods(np.full(m, 1), batch, rng)
    assert np.all(rows[since < 1.0] == 1.0)
    assert not np.all(rows[since >= 1.0] == 1.0)


@pytest.mark.parametrize(
    "direction, origin",
    [
        ((0.0, 0.0, 0.0), HAND),
        ((math.nan, 1.0, 0.0), HAND),
        ((math.inf, 0.0, 0.0), HAND),
        ((1.0, 0.0, 0.0), (math.nan, 0.0, 0.0)),
    ],
)
def test_a_ray_without_a_direction_is_no_ray(gesture, direction, origin):
    """A tracker's bad frame (zero or NaN direction, NaN origin) is "no gesture", never NaN."""
    assert probs(gesture, [ray("gesture", origin, direction)]) == pytest.approx([0.9] * 3, rel=1e-12)
    assert probs(gesture, [ray("gesture", origin, direction), at(0.05)]) == pytest.approx(
        [0.9 * 0.1 * gaussian(t, 0.15) for t in (0.05, 0.15, 0.45)], rel=1e-9
    )


def test_huge_and_tiny_directions(gesture):
    expected = [0.1 * gaussian(t, 0.15) for t in (0.05, 0.15, 0.45)]
    for scale in (1e-150, 1e200):
        observation = ray("gesture", HAND, (scale * math.cos(0.05), scale * math.sin(0.05), 0.0))
        assert probs(gesture, [observation]) == pytest.approx(expected, rel=1e-9)


def test_rays_from_other_origins_agree_with_the_layouts(gesture):
    """The hand's unit vectors are made once; a ray from anywhere else computes its own."""
    shifted = (1e-12, 0.0, 0.0)  # not the hand, so not precomputed
    for psi in (-0.2, 0.05, 0.33):
        here = probs(gesture, [at(psi)])
        there = probs(gesture, [at(psi, origin=shifted)])
        assert there == pytest.approx(here, rel=1e-6)


def test_constant_rows_are_not_shared_state(gesture, gaze):
    far = at(-1.0)
    assert probs(gesture, [far, far]) == pytest.approx([0.81] * 3, rel=1e-12)
    assert probs(gesture, [far]) == pytest.approx([0.9] * 3, rel=1e-12)
    assert probs(gesture, []) == pytest.approx([0.9] * 3, rel=1e-12)
    ignored = gaze.log_likelihood([], StepContext(Question("point", 0), 0.0))
    with pytest.raises(ValueError):
        ignored[0] = 1.0  # the constants handed out are read-only
    assert probs(gaze, [], StepContext(Question("point", 0), 0.0)) == pytest.approx([1.0] * 3, abs=0)


def test_many_rays_in_one_step_add_up_like_single_rays():
    """A held gesture gives several rays a step; their joint likelihood is the product (eq. 3.2)."""
    from dialog.domain import load_domain
    from dialog.model import compile_model

    model = compile_model(load_domain("fetch"), layout="ambiguous")
    gesture, world = model.modalities["gesture"], model.world
    rng = np.random.default_rng(3)
    for _ in range(100):
        rays = [
            ray("gesture", world.head, world.positions[rng.integers(world.n)] - world.head + rng.normal(0, 0.05, 3))
            for _ in range(rng.integers(3, 9))
        ]
        rays += [ray("gesture", [0.1, 2.0, 0.5], [0.0, -1.0, -0.2]), ray("gesture", world.head, [0.0, 0.0, 0.0])]
        one_by_one = sum(gesture.log_likelihood([r], StepContext()) for r in rays)
        np.testing.assert_allclose(gesture.log_likelihood(rays, StepContext()), one_by_one, rtol=1e-12)


# --- at the limits (docs/reliability.md) ------------------------------------------------------------


def test_held_rays_at_p_g_one_stay_finite(build):
    """Three rays a step go through one product; with p_g = 1 and none of them far, log(1 - p_g) = -inf
    must not be multiplied by zero far rays (0 · -inf is NaN)."""
    certain = build(domain(gesture="{p_g: 1.0}")).modalities["gesture"]
    rays = [at(0.05), at(0.05), at(0.3)]
    single = [0.1 * gaussian(t, 0.15) / 0.1 for t in (0.05, 0.15, 0.45)]  # p_g = 1: N(θ) alone
    third = [gaussian(t, 0.15) for t in (0.3, 0.1, 0.2)]
    expected = [s * s * t for s, t in zip(single, third, strict=True)]
    assert probs(certain, rays) == pytest.approx(expected, rel=1e-9)
    assert probs(certain, [at(-1.0)] * 3) == pytest.approx([0.0] * 3, abs=0)  # three far rays: impossible


@pytest.mark.parametrize("sigma", [1e-6, 1e6])
def test_sigma_at_its_bounds(build, sigma):
    """σ = 1e-6 rad still sees a ray typed straight at an item (angle ~1e-8); σ = 1e6 is flat and finite."""
    modality = build(domain(gesture=f"{{sigma: {sigma}}}")).modalities["gesture"]
    straight = modality.log_likelihood([at(0.0)], NO_QUESTION)  # straight at a
    peak = math.log(0.1) - math.log(sigma * math.sqrt(2 * math.pi))
    assert straight[0] == pytest.approx(peak, abs=1e-3)
    assert np.all(np.isfinite(straight) | (straight == -np.inf)) and not np.any(straight == np.inf)
    rows = modality.sample_likelihoods(np.arange(3), BatchContext.repeat(NO_QUESTION, 3, ()), np.random.default_rng(0))
    assert np.all(np.isfinite(rows)) and np.all(rows >= 0)


@pytest.mark.parametrize(
    "option, message",
    [
        ("{sigma: 5.0e-324}", "modalities.gesture.sigma: at least 1e-06 rad"),
        ("{sigma: 1.0e+308}", "modalities.gesture.sigma: at most 1e+06 rad"),
        ("{threshold: 1.0e-9}", "modalities.gesture.threshold: at least 1e-06 rad"),
        ("{sigma: .nan}", "modalities.gesture.sigma: should be a finite number, not"),
        (
            "{ignore_after_question_s: .inf}",
            "modalities.gesture.ignore_after_question_s: should be a finite number, not",
        ),
    ],
)
def test_options_past_their_limits_are_refused_at_validation(option, message):
    from dialog.domain import DomainError, parse_domain

    with pytest.raises(DomainError) as info:
        parse_domain(domain(gesture=option))
    assert message in str(info.value)


ON_ITEM = """
name: on_item
items:
  - {id: glass_1, words: [glass]}
  - {id: cup, words: [cup]}
layouts:
  table:
    items: {glass_1: [0.1, 0.5, 0.0], cup: [0.3, 0.5, 0.0]}
    person: {head: [0.0, 2.0, 0.8], hand: [0.1, 0.5, 0.0]}
    robot: {face: [0.0, 0.0, 0.9]}
modalities:
  gesture: {origin: ORIGIN}
"""


def test_a_joint_on_an_item_is_refused_at_validation():
    from dialog.domain import DomainError, parse_domain

    with pytest.raises(DomainError) as info:
        parse_domain(ON_ITEM.replace("ORIGIN", "hand"))
    assert str(info.value) == (
        "<string>:12: modalities.gesture.origin: layouts.table.person.hand is at item glass_1's position: "
        "rays from it have no direction"
    )
    parse_domain(ON_ITEM.replace("ORIGIN", "head"))  # the model's rays start at the head: nothing wrong


def test_a_joint_on_an_item_is_refused_at_compile_too(build):
    from dialog.model import ModelError

    with pytest.raises(
        ModelError,
        match=r"modality 'gesture' \(plugin plugins.pointing\) failed to compile the domain: layouts.table.person.hand is at item glass_1",
    ):
        build(ON_ITEM.replace("ORIGIN", "hand"))


def test_a_ray_from_another_joint_on_an_item_is_finite(build):
    """Rays start at the head; one from the hand, which is on glass_1, sees glass_1 at 90° (no direction)."""
    gesture = build(ON_ITEM.replace("ORIGIN", "head")).modalities["gesture"]
    toward_cup = ray("gesture", (0.1, 0.5, 0.0), (1.0, 0.0, 0.0))  # from the hand straight at the cup
    assert probs(gesture, [toward_cup]) == pytest.approx(
        [0.1 * gaussian(math.pi / 2, 0.15), 0.1 * gaussian(0.0, 0.15)], rel=1e-9
    )
