"""A third-party modality is fitted through the hook alone: it declares ``fit_parameters`` and
keeps the default ``fit_terms``, which recompiles it for every value tried. A plugin whose hook
raises is named in one line and left out."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from pydantic import BaseModel, ConfigDict, Field

from dialog import CompiledModality, Modality, hookimpl
from dialog.errors import UserError
from dialog.fit.fitting import fit_logs
from dialog.fit.terms import FitParameter
from tests.conftest import make_registry
from tests.test_fit import WAIT, Trial, header, pick, write

DOMAIN = """\
name: taps
items:
  - {id: a, words: [left]}
  - {id: b, words: [middle]}
  - {id: c, words: [right]}
modalities:
  tap: {accuracy: 0.9}
feedback: {}
"""


class TapConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    accuracy: float = Field(0.9, gt=0.0, lt=1.0)


class CompiledTap(CompiledModality):
    def __init__(self, config, world):
        self.config, self.n, self.world = config, world.n, world

    def likelihood(self, observations, ctx):
        """A tap hits the wanted item with ``accuracy``, each other with the rest shared out."""
        row = np.ones(self.n)
        for o in observations:
            hit = self.world.index(o.data["item"])
            row = row * np.where(
                np.arange(self.n) == hit, self.config.accuracy, (1 - self.config.accuracy) / (self.n - 1)
            )
        return row


class Tap(Modality):
    name = "tap"
    reads = ("tap",)
    Config = TapConfig

    def compile(self, config, context):
        return CompiledTap(config, context.world)

    def fit_parameters(self, config):
        return (FitParameter("accuracy", 0.0, 1.0),)


class BrokenTap(Tap):
    def fit_parameters(self, config):
        raise RuntimeError("no idea")


@hookimpl
def register_modalities(register):
    register(Tap())


def tap(item: str) -> dict:
    return {"kind": "tap", "data": {"item": item}, "time": 0}


def log_of_taps(tmp_path) -> str:
    """Four taps for a wanted a: three on a, one on c."""
    events = [
        {
            **header(DOMAIN),
            "domain": "taps",
            "layout": None,
            "feedback": [],
            "modalities": ["tap"],
            "sensors": {"tap": "streamed"},
        }
    ]
    one = Trial(1, events)
    one.at(0.0, tap("a"), tap("a"), action=WAIT)
    one.at(0.5, tap("c"), action=pick("a"))
    one.picked("a", 0.5, "a")
    two = Trial(2, events, one.step, 1.0)
    two.at(1.0, tap("a"), action=pick("a"))
    two.picked("a", 1.0, "a")
    events.append({"event": "end", "reason": "trials", "t": 1.0, "steps": 3})
    return write(tmp_path / "taps.jsonl", events)


def test_a_third_party_modality_is_fitted_through_the_default_terms(tmp_path):
    """The likelihood is acc³·((1 − acc)/2), largest at acc = 3/4."""
    registry = make_registry(sys.modules[__name__])
    result = fit_logs([log_of_taps(tmp_path)], holdout=0.0, registry=registry)
    (slot,) = result.estimate.slots
    assert slot.name == "tap.accuracy"
    assert result.estimate.values["tap"]["accuracy"] == pytest.approx(0.75, abs=1e-5)


class Broken:
    @staticmethod
    @hookimpl
    def register_modalities(register):
        register(BrokenTap())


def test_a_plugin_whose_hook_raises_is_named_and_left_out(tmp_path):
    registry = make_registry(Broken)
    with pytest.raises(UserError, match=r"^--params: unknown parameter 'tap.accuracy' \(this model can fit: none\)$"):
        fit_logs([log_of_taps(tmp_path)], params=["tap.accuracy"], holdout=0.0, registry=registry)
    result = fit_logs([log_of_taps(tmp_path)], holdout=0.0, registry=registry)
    assert result.problem.notes == ["plugin tap: fit_parameters raised RuntimeError('no idea'); not fitted"]
    assert result.estimate.slots == []
