"""Shared fixtures: small domains compiled straight from YAML text, hand-made feedback kinds.

Domains go through ``Domain.model_validate`` and ``compile_model`` (not ``load_domain``), so
phase-two validation of plugins still being written does not get in the way. The registry
holds the built-in plugins; third-party entry points are left out.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
import yaml

from dialog.domain.schema import Domain
from dialog.feedback import CompiledFeedback
from dialog.modality import CompileContext
from dialog.model import compile_model
from dialog.registry import build_registry
from plugins.response import Response


def make_registry(*extra_modules):
    """A registry of the built-in plugins plus ``extra_modules`` (no third-party entry points)."""
    return build_registry(extra_modules, entry_points=False)


@functools.cache
def _default_registry():
    return make_registry()


def compile_yaml(text: str, registry=None, **kwargs):
    """A DialogModel from a domain's YAML text."""
    domain = Domain.model_validate(yaml.safe_load(text))
    return compile_model(domain, registry=registry or _default_registry(), **kwargs)


def hand_feedback(name: str, interpretation) -> CompiledFeedback:
    """A feedback kind built by hand: only its interpretation matrix ``Pr(k | j)`` matters here."""
    matrix = np.asarray(interpretation, dtype=float)
    return CompiledFeedback(name, -1.0, 1.0, matrix, tuple(f"{name} {j}?" for j in range(len(matrix))))


def with_feedback(model, kinds):
    """Give ``model`` the hand-made feedback ``kinds`` ({name: CompiledFeedback}) and recompile its
    response modality against them (the feedback plugins are not needed)."""
    model.feedback = dict(kinds)
    options = model.domain.modalities.get("response")
    if options is not None:
        response = Response()
        compiled = response.compile(
            response.Config.model_validate(options), CompileContext(model.world, model.feedback)
        )
        compiled.name = "response"
        model.modalities["response"] = compiled
    return model


@pytest.fixture(scope="session")
def build():
    return compile_yaml


@pytest.fixture(scope="session")
def registry_with():
    return make_registry


@pytest.fixture(scope="session")
def feedback():
    return hand_feedback


@pytest.fixture(scope="session")
def questions():
    return with_feedback
