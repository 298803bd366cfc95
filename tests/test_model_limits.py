"""Every built-in observation model at the limits its options allow (docs/reliability.md).

A Hypothesis property: options drawn across each plugin's whole allowed range (read off its
pydantic ``Config``: bounds, literals, integers), a model compiled with them, and random
observations, contexts and sampled rows. Every ``log_likelihood`` must be finite or -inf (never
NaN, never +inf) with shape (n,), and every ``sample_likelihoods`` row finite and non-negative.
Options a ``Config`` refuses are not drawn again (``assume``); that they are refused with a
message is the business of the tests of each plugin.
"""

from __future__ import annotations

import math
import sys
import typing
from collections import Counter

import annotated_types
import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel

from dialog.context import BatchContext, Question, StepContext
from dialog.domain.schema import Domain
from dialog.model import compile_model
from dialog.observation import Observation, ray, speech
from dialog.registry import build_registry
from plugins.pointing import FINEST_ANGLE, WIDEST_SIGMA

REGISTRY = build_registry((), entry_points=False)
MODALITIES = ("language", "response", "gesture", "gaze")
FEEDBACK = ("point", "look", "highlight", "speak")
BIGGEST = sys.float_info.max

# four items, words shared so that word classes overlap (a collision: "plastic" = "duck" + "marker")
DOMAIN = {
    "name": "limits",
    "items": [
        {"id": "duck", "words": ["duck", "plastic", "yellow"], "attributes": {"type": "duck"}},
        {"id": "marker", "words": ["marker", "plastic", "red"], "attributes": {"type": "marker"}},
        {"id": "cup", "words": ["cup", "red"], "attributes": {"type": "cup", "colour": "red"}},
        {"id": "cup_2", "words": ["cup", "blue"], "attributes": {"type": "cup", "colour": "blue"}},
    ],
    "layouts": {
        "table": {
            "items": {
                "duck": [-0.4, 0.6, 0.05],
                "marker": [-0.1, 0.6, 0.0],
                "cup": [0.2, 0.6, 0.05],
                "cup_2": [0.5, 0.7, 0.05],
            },
            "person": {"head": [0.0, 2.6, 0.9], "hand": [-0.1, 2.1, 0.5], "elbow": [-0.2, 2.3, 0.6]},
            "robot": {"face": [0.0, 0.0, 0.9]},
        }
    },
}
WORDS = ["duck", "plastic", "yellow", "marker", "red", "cup", "blue", "yes", "no", "the", "sure", "nope"]
POINTS = [[0.0, 2.6, 0.9], [-0.1, 2.1, 0.5], [-0.2, 2.3, 0.6], [-0.4, 0.6, 0.05], [0.0, 0.0, 0.0], [math.nan, 0, 0]]

FOUND: Counter = Counter()


def _bounds(info) -> dict:
    out = {}
    for meta in info.metadata:
        if isinstance(meta, annotated_types.Ge):
            out["min_value"] = meta.ge
        elif isinstance(meta, annotated_types.Gt):
            out["min_value"], out["exclude_min"] = meta.gt, True
        elif isinstance(meta, annotated_types.Le):
            out["max_value"] = meta.le
        elif isinstance(meta, annotated_types.Lt):
            out["max_value"], out["exclude_max"] = meta.lt, True
    return out


# ranges a Config's validators narrow beyond its declared bounds (their messages are tested elsewhere)
NARROWED = {"sigma": {"min_value": FINEST_ANGLE, "max_value": WIDEST_SIGMA}, "threshold": {"min_value": FINEST_ANGLE}}


def options(config: type[BaseModel]) -> st.SearchStrategy[dict]:
    """Values for every numeric, boolean and literal option of ``config``, over its allowed range."""
    fields = {}
    for name, info in config.model_fields.items():
        kind, bounds = info.annotation, _bounds(info) | NARROWED.get(name, {})
        if typing.get_origin(kind) is typing.Literal:
            fields[name] = st.sampled_from(typing.get_args(kind))
        elif kind is bool:
            fields[name] = st.booleans()
        elif kind is int:
            fields[name] = st.integers(bounds.get("min_value"), bounds.get("max_value"))
        elif kind is float:
            bounds.setdefault("min_value", -BIGGEST)
            bounds.setdefault("max_value", BIGGEST)
            fields[name] = st.floats(**bounds, allow_nan=False, allow_infinity=False)
    return st.fixed_dictionaries(fields)


def all_options():
    sections = {name: options(REGISTRY.get("modality", name).Config) for name in MODALITIES}
    sections |= {name: options(REGISTRY.get("feedback", name).Config) for name in FEEDBACK}
    return st.fixed_dictionaries(sections)


def a_ray(kind: str):
    direction = st.one_of(
        st.sampled_from(
            [[0.0, -1.0, -0.3], [0.0, 0.0, 0.0], [1e-300, 0.0, 0.0], [1e300, 1e300, 0.0], [math.nan, 1, 0]]
        ),
        st.lists(st.floats(-10, 10), min_size=3, max_size=3),
    )
    return st.builds(lambda o, d: ray(kind, o, d), st.sampled_from(POINTS), direction)


OBSERVATIONS = st.lists(
    st.one_of(
        st.builds(speech, st.lists(st.sampled_from(WORDS), max_size=6)),
        a_ray("gesture"),
        a_ray("gaze"),
    ),
    max_size=5,
)


def contexts(kinds: tuple[str, ...], n: int):
    since = st.floats(0.0, math.inf, allow_nan=False)
    asked = st.builds(
        lambda k, i, s: StepContext(Question(k, i), s), st.sampled_from(kinds), st.integers(0, n - 1), since
    )
    return st.one_of(st.just(StepContext()), asked) if kinds else st.just(StepContext())


def check_row(name: str, values, n: int) -> None:
    values = np.asarray(values)
    FOUND["log-likelihoods"] += 1
    assert values.shape == (n,), f"{name}: shape {values.shape}"
    assert not np.any(np.isnan(values)), f"{name}: NaN in {values}"
    assert not np.any(values == np.inf), f"{name}: +inf in {values}"


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(sections=all_options(), data=st.data())
def test_every_model_stays_finite_at_its_limits(sections, data):
    if sections["language"]["model"] == "pragmatic" and sections["language"]["alpha"] > 1:  # the listener's α ≤ 1
        sections["language"]["alpha"] = data.draw(st.floats(0.0, 1.0, exclude_min=True))
    domain = dict(DOMAIN, modalities={m: sections[m] for m in MODALITIES}, feedback={f: sections[f] for f in FEEDBACK})
    model = compile_model(Domain.model_validate(domain), registry=REGISTRY)
    FOUND["models"] += 1
    n, kinds = model.world.n, tuple(model.feedback)
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    for name, compiled in model.modalities.items():
        kinds_read = model.reads[name]
        for _ in range(3):
            observations = [o for o in data.draw(OBSERVATIONS) if o.kind in kinds_read]
            ctx = data.draw(contexts(kinds, n))
            check_row(name, compiled.log_likelihood(observations, ctx), n)
            item = data.draw(st.integers(0, n - 1))
            sampled: list[Observation] = compiled.sample(item, ctx, rng)
            check_row(f"{name} (sampled {sampled})", compiled.log_likelihood(sampled, ctx), n)
        m = data.draw(st.integers(1, 40))
        items = rng.integers(0, n, m)
        kind = rng.integers(-1, len(kinds), m) if kinds else np.full(m, -1)
        batch = BatchContext(kinds, kind, rng.integers(0, n, m), rng.exponential(2.0, m))
        rows = compiled.sample_likelihoods(items, batch, rng)
        FOUND["sampled rows"] += m
        assert rows.shape == (m, n), f"{name}: rows {rows.shape}"
        assert np.all(np.isfinite(rows)) and np.all(rows >= 0), f"{name}: rows {rows}"


def test_what_the_property_tried():
    """Runs after the property (file order): it compiled models and looked at many vectors."""
    if not FOUND:
        pytest.skip("the property test did not run first")
    assert FOUND["models"] >= 50 and FOUND["log-likelihoods"] >= 50 * 4 * 6 and FOUND["sampled rows"] > 0
    print(f"\nobservation models at their limits: {dict(FOUND)}")


def test_the_domain_is_valid():
    from dialog.domain import parse_domain

    parse_domain(yaml.safe_dump(dict(DOMAIN, modalities={m: {} for m in MODALITIES})), registry=REGISTRY)
