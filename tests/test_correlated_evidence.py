"""Gesture and gaze evidence from correlated frames (``evidence: effective``, plugins/pointing.py).

With ``effective`` a frame's log-likelihood is scaled by w = min(1, 1 / (frame_hz · correlation_s))
and the planners' one ray per step by min(1, 1 / (rate_hz · correlation_s)); ``frames`` (the
thesis) keeps every frame at weight 1.
"""

from __future__ import annotations

import numpy as np
import pytest

from dialog.context import BatchContext, StepContext
from dialog.domain import Domain, load_domain
from dialog.model import compile_model
from dialog.observation import ray


def pvd(**gaze) -> object:
    domain = load_domain("pvd").model_dump()
    domain["modalities"]["gaze"] |= gaze
    return compile_model(Domain.model_validate(domain), feedback=[])


def frames_at(model, item: str, k: int, rng) -> list:
    head = model.world.head
    target = model.world.positions[model.world.index(item)]
    return [ray("gaze", head, target - head + rng.normal(0, 0.01, 3)) for _ in range(k)]


def test_effective_evidence_scales_each_frame_by_its_effective_sample_size():
    thesis, effective = pvd(), pvd(evidence="effective", frame_hz=30.0, correlation_s=0.25)
    gaze_t, gaze_e = thesis.modalities["gaze"], effective.modalities["gaze"]
    assert gaze_e.frame_weight == pytest.approx(1 / 7.5) and gaze_t.frame_weight == 1.0
    rays = frames_at(thesis, "glass_1", 5, np.random.default_rng(1))
    for batch in (rays[:1], rays[:2], rays):  # one ray, two (the short path), many (the matrix product)
        expected = gaze_t.log_likelihood(batch, StepContext()) / 7.5
        np.testing.assert_allclose(gaze_e.log_likelihood(batch, StepContext()), expected, rtol=1e-12)


def test_the_planner_expects_what_the_filter_will_take_in():
    """One sampled ray per step, raised to min(1, 1 / (14 Hz · 0.25 s)) = 2/7: the same draws as the thesis's."""
    thesis, effective = pvd(), pvd(evidence="effective", correlation_s=0.25)
    items = np.arange(6).repeat(20)
    batch = BatchContext.repeat(StepContext(), len(items), ())
    rows_t = thesis.modalities["gaze"].sample_likelihoods(items, batch, np.random.default_rng(4))
    rows_e = effective.modalities["gaze"].sample_likelihoods(items, batch, np.random.default_rng(4))
    assert effective.modalities["gaze"].step_weight == pytest.approx(1 / 3.5)
    np.testing.assert_allclose(rows_e, rows_t ** (1 / 3.5), rtol=1e-12)


def test_a_correlation_shorter_than_a_frame_is_the_thesis():
    model = pvd(evidence="effective", frame_hz=30.0, correlation_s=0.01)
    gaze = model.modalities["gaze"]
    assert gaze.frame_weight == 1.0 and gaze.step_weight == 1.0
