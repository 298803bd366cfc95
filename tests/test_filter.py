"""BeliefFilter: the product rule, symmetry, questions and time, and plugins that return garbage."""

from __future__ import annotations

import types

import numpy as np
import pytest

from dialog import hookimpl
from dialog.belief import Belief
from dialog.context import Question
from dialog.filter import BeliefFilter
from dialog.modality import CompiledModality, Modality
from dialog.observation import Observation, ray, speech

# a and b: the same words, mirror images in the plane x = 0, where the person stands
MIRROR = """
name: mirror
items:
  - {id: a, words: [red, cup]}
  - {id: b, words: [red, cup]}
  - {id: c, words: [blue, cup, tall]}
layouts:
  table:
    items: {a: [-0.2, 0.0, 0.0], b: [0.2, 0.0, 0.0], c: [0.0, 0.3, 0.0]}
    person: {head: [0.0, -1.5, 0.6], hand: [0.0, -1.2, 0.3]}
    robot: {face: [0.0, 0.8, 0.5]}
modalities:
  language: {LANGUAGE}
  response: {}
  gesture: {}
  gaze: {}
"""


def mirror(language: str = "{}") -> str:
    return MIRROR.replace("{LANGUAGE}", language)


def point(model, target, kind="gesture"):
    origin = model.world.hand if kind == "gesture" else model.world.head
    return ray(kind, origin, np.asarray(target, float) - origin)


def posterior(model, observations, now=0.0):
    return BeliefFilter(model).step(observations, now).belief.probs


@pytest.fixture(scope="module", params=["{model: unigram}", "{model: pragmatic}"])
def model(request, build):
    return build(mirror(request.param))


# --- the product rule and symmetry ---------------------------------------------------------------------


@pytest.mark.parametrize(
    "words, targets",
    [
        (["red", "cup"], [(0.15, 0.05, 0.0)]),
        (["blue"], [(-0.2, 0.0, 0.0)]),
        (["tall", "cup", "the"], [(0.0, 0.2, 0.0), (0.1, 0.0, 0.05)]),  # two arms
    ],
)
def test_product_rule(model, words, targets):
    """From a uniform prior, posterior(speech and gesture) ∝ posterior(speech) · posterior(gesture)."""
    said = [speech(words)]
    pointed = [point(model, t) for t in targets]
    alone_s, alone_g = posterior(model, said), posterior(model, pointed)
    product = alone_s * alone_g
    together = posterior(model, said + pointed)
    assert together == pytest.approx(product / product.sum(), rel=1e-9)
    assert not np.allclose(together, alone_s) and not np.allclose(together, alone_g)  # both told us something


def test_product_rule_with_gaze_and_an_answer(build, feedback, questions):
    model = questions(build(mirror()), {"point": feedback("point", np.eye(3))})
    parts = [
        [speech(["cup"])],
        [point(model, (0.1, 0.1, 0.0))],
        [point(model, (0.2, 0.0, 0.0), "gaze")],
        [speech(["no"])],
    ]

    def after(observations):
        filt = BeliefFilter(model)
        filt.asked(Question("point", 1), now=-5.0)
        return filt.step(observations, now=0.0).belief.probs

    product = np.prod([after(p) for p in parts], axis=0)
    assert after([o for p in parts for o in p]) == pytest.approx(product / product.sum(), rel=1e-9)


def test_symmetry(model):
    """Mirror items with the same words get equal belief after a gesture at the mirror axis."""
    for observations in (
        [point(model, (0.0, 0.0, 0.0))],
        [point(model, (0.0, 0.0, 0.0)), speech(["red", "cup"])],
        [point(model, (0.0, 0.1, 0.0), "gaze"), point(model, (0.0, -0.1, 0.0))],
    ):
        probs = posterior(model, observations)
        assert probs[0] == pytest.approx(probs[1], rel=1e-12)
        assert not np.allclose(probs, 1 / 3, rtol=1e-3)  # the rays did move the belief
    # mirror gestures give mirror beliefs
    left, right = (
        posterior(model, [point(model, (-0.1, 0, 0))]),
        posterior(model, [point(model, (0.1, 0, 0))]),
    )
    assert left == pytest.approx(right[[1, 0, 2]], rel=1e-12)
    assert left[0] > left[1]


# --- questions, time, what nobody reads -------------------------------------------------------------------


def test_answers_use_the_last_question(build, feedback, questions):
    model = questions(build(mirror()), {"point": feedback("point", np.eye(3))})
    filt = BeliefFilter(model)
    assert filt.step([speech(["yes"])]).belief.probs == pytest.approx([1 / 3] * 3)  # no question: no evidence
    filt.asked(Question("point", 2), now=1.0)
    probs = filt.step([speech(["yes"])], now=2.0).belief.probs
    # fetch: 0.99 for c, 0.01 for a and b (p_l and the rest cancel)
    assert probs == pytest.approx([0.01 / 1.01, 0.01 / 1.01, 0.99 / 1.01], rel=1e-9)
    filt.reset()
    assert filt.question is None and filt.belief.probs == pytest.approx([1 / 3] * 3)


def test_gaze_ignored_for_one_second_after_a_question(build):
    model = build(mirror())
    filt = BeliefFilter(model)
    filt.asked(Question("point", 0), now=10.0)
    look = [point(model, (0.2, 0.0, 0.0), "gaze")]
    assert filt.step(look, now=10.5).belief.probs == pytest.approx([1 / 3] * 3, rel=1e-12)
    assert filt.step(look, now=10.999).belief.probs == pytest.approx([1 / 3] * 3, rel=1e-12)
    assert filt.step(look, now=11.0).belief.probs[1] > 0.9


def test_unread_observations_are_reported(build):
    model = build(mirror())
    nod = Observation("nod", {"yes": True})
    result = BeliefFilter(model).step([nod, speech(["red"])])
    assert result.ignored == (nod,)
    assert result.errors == ()


def test_impossible_evidence_keeps_the_belief(build):
    model = build(mirror("{model: unigram, p_l: 1.0}"))  # an empty utterance has probability 0
    filt = BeliefFilter(model)
    filt.step([speech(["blue"])])
    before = filt.belief.probs
    result = filt.step([])
    assert [e.source for e in result.errors] == ["filter"]
    assert "probability zero" in result.errors[0].message
    assert filt.belief.probs == pytest.approx(before, rel=1e-15)
    assert filt.disabled == set()


# --- plugins that misbehave --------------------------------------------------------------------------------


class Garbage(CompiledModality):
    def __init__(self, n: int, output):
        self.n, self.output = n, output

    def likelihood(self, observations, ctx):
        if callable(self.output):
            return self.output(self.n)
        return self.output


class GarbageLog(Garbage):
    def log_likelihood(self, observations, ctx):
        return self.likelihood(observations, ctx)


def boom(n):
    raise RuntimeError("plugin bug")


BAD = {
    "nan_words": (GarbageLog, lambda n: np.full(n, np.nan), "returned NaN"),
    "plus_inf": (GarbageLog, lambda n: np.full(n, np.inf), "+inf"),
    "negative": (Garbage, lambda n: -np.ones(n), "negative"),
    "short": (Garbage, lambda n: np.ones(n - 1), "shape (2,)"),
    "matrix": (GarbageLog, lambda n: np.zeros((n, n)), "shape (3, 3)"),
    "nan_linear": (Garbage, lambda n: [0.5, float("nan"), 0.5], "returned NaN"),
    "raises": (Garbage, boom, "RuntimeError"),
}


def bad_plugin_module():
    module = types.ModuleType("bad_plugins")

    def make(name, compiled_class, output):
        class Bad(Modality):
            reads = ("speech",)
            description = "returns garbage"

            def compile(self, config, context):
                return compiled_class(context.world.n, output)

        Bad.name = name
        return Bad()

    @hookimpl
    def register_modalities(register):
        for name, (compiled_class, output, _) in BAD.items():
            register(make(name, compiled_class, output))

    module.register_modalities = register_modalities
    return module


@pytest.mark.parametrize("bad", sorted(BAD))
def test_garbage_is_reported_by_name_and_disabled(build, registry_with, bad):
    registry = registry_with(bad_plugin_module())
    text = MIRROR.replace("  language: {LANGUAGE}\n", f"  language: {{}}\n  {bad}: {{}}\n")
    model = build(text, registry=registry)
    assert list(model.modalities) == ["language", bad, "response", "gesture", "gaze"]
    filt = BeliefFilter(model)
    result = filt.step([speech(["blue"])])
    assert len(result.errors) == 1
    (error,) = result.errors
    assert error.source == bad and str(error).startswith(f"{bad}: ")
    assert BAD[bad][2] in error.message and "disabled" in error.message
    assert filt.disabled == {bad}
    # the others kept working in the same step: "blue" is only c's word
    expected = BeliefFilter(build(mirror())).step([speech(["blue"])]).belief.probs
    assert result.belief.probs == pytest.approx(expected, rel=1e-12)
    # and go on without it, with no second report
    again = filt.step([point(model, (-0.2, 0.0, 0.0))])
    assert again.errors == ()
    assert again.belief.probs[0] > again.belief.probs[1]
    assert np.all(np.isfinite(again.belief.probs)) and again.belief.probs.sum() == pytest.approx(1.0, abs=1e-12)


def test_a_good_linear_plugin_counts(build, registry_with):
    """A third-party modality with only ``likelihood`` contributes its vector (zeros allowed)."""
    module = types.ModuleType("good_plugin")

    class Fixed(Modality):
        name = "fixed"
        reads = ("nod",)

        def compile(self, config, context):
            return Garbage(context.world.n, lambda n: np.array([0.0, 0.5, 0.25]))

    @hookimpl
    def register_modalities(register):
        register(Fixed())

    module.register_modalities = register_modalities
    text = MIRROR.replace("  language: {LANGUAGE}\n", "  fixed: {}\n")
    model = build(text, registry=registry_with(module))
    result = BeliefFilter(model).step([])
    assert result.errors == ()
    assert result.belief.probs == pytest.approx([0.0, 2 / 3, 1 / 3], rel=1e-12)
    assert BeliefFilter(model, Belief.uniform(model.item_ids)).step([Observation("nod")]).ignored == ()


def test_a_failing_transition_is_reported_and_skipped(build, registry_with):
    from dialog.transition import CompiledTransition, Transition

    class Broken(CompiledTransition):
        def predict(self, probs):
            return probs - 1.0  # negative "probabilities"

    class BrokenPlugin(Transition):
        name = "broken"

        def compile(self, config, world):
            return Broken()

    module = types.ModuleType("broken_transition")

    @hookimpl
    def register_transitions(register):
        register(BrokenPlugin())

    module.register_transitions = register_transitions
    model = build(mirror() + "transition: {name: broken}\n", registry=registry_with(module))
    filt = BeliefFilter(model)
    result = filt.step([speech(["blue"])])
    assert [e.source for e in result.errors] == ["broken"] and "transition disabled" in result.errors[0].message
    assert result.belief.probs.argmax() == 2  # the measurement update still happened
    assert filt.step([speech(["blue"])]).errors == ()


def test_nan_found_in_the_sum_names_every_culprit(build, registry_with):
    """Two modalities returning garbage in one step: both are named, the rest still count."""
    registry = registry_with(bad_plugin_module())
    text = MIRROR.replace("  language: {LANGUAGE}\n", "  language: {}\n  nan_words: {}\n  plus_inf: {}\n")
    filt = BeliefFilter(build(text, registry=registry))
    result = filt.step([speech(["blue"])])
    assert sorted(e.source for e in result.errors) == ["nan_words", "plus_inf"]
    assert filt.disabled == {"nan_words", "plus_inf"}
    assert result.belief.probs.argmax() == 2 and np.all(np.isfinite(result.belief.probs))


def test_a_plugin_that_raises_while_compiling_is_named_in_one_error(registry_with):
    """A third-party modality's compile bug is a ModelError naming it (the CLI prints one line)."""
    import types

    from dialog import hookimpl
    from dialog.modality import Modality
    from dialog.model import ModelError
    from tests.conftest import compile_yaml

    class Broken(Modality):
        name = "broken"
        reads = ("broken",)

        def compile(self, config, context):
            raise RuntimeError("no calibration file")

    module = types.ModuleType("broken_plugin")
    module.register_modalities = hookimpl(lambda register: register(Broken()))
    registry = registry_with(module)
    text = "name: b\nitems:\n  - {id: a, words: [cup]}\nmodalities:\n  broken: {}\n"
    with pytest.raises(
        ModelError,
        match=r"modality 'broken' \(plugin broken_plugin\) failed to compile the domain: no calibration file",
    ):
        compile_yaml(text, registry=registry)
