"""The settings the TUI's keys switch to: the next layout, the next solver, the microphone.

Each returns new ``SessionSettings`` (the session is then rebuilt with them) and a line
for the transcript, or None and the reason when there is nothing to switch to.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from dialog.inputs import split_spec
from dialog.model import DialogModel
from dialog.session.setup import SessionSettings

MIC = "mic"


def cycle(options: Sequence[str], current: str | None) -> str:
    """The option after ``current`` (the first one when ``current`` is not among them)."""
    if current is not None and current in options:
        return options[(list(options).index(current) + 1) % len(options)]
    return options[0]


def next_layout(settings: SessionSettings, model: DialogModel) -> tuple[SessionSettings | None, str]:
    layouts = list(model.domain.layouts)
    if len(layouts) < 2:
        have = f"one layout ({layouts[0]})" if layouts else "no layouts"
        return None, f"domain {model.domain.name} has {have}: nothing to switch to"
    layout = cycle(layouts, model.world.layout_name)
    return replace(settings, layout=layout), f"layout {layout}"


def next_policy(settings: SessionSettings, model: DialogModel) -> tuple[SessionSettings, str]:
    solvers = model.registry.names("solver")
    policy = cycle(solvers, settings.policy or model.domain.policy.name)
    return replace(settings, policy=policy), f"policy {policy}"


def with_feedback(settings: SessionSettings, kinds: Sequence[str]) -> tuple[SessionSettings, str]:
    return replace(settings, feedback=list(kinds)), f"feedback {', '.join(kinds) or 'none'}"


def toggle_microphone(settings: SessionSettings) -> tuple[SessionSettings, str]:
    others = [spec for spec in settings.inputs if split_spec(spec)[0] != MIC]
    if len(others) < len(settings.inputs):
        return replace(settings, inputs=others), "microphone off"
    return replace(settings, inputs=[*settings.inputs, MIC]), "microphone on"
