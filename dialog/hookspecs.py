"""The hooks a Deixis plugin may implement.

Every component hook receives a ``register`` callback, so the core owns names,
duplicate detection and error reporting (the shape of simonw/llm's hookspecs).
A plugin module implements any subset of them with ``@dialog.hookimpl``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pluggy

hookspec = pluggy.HookspecMarker("deixis")
hookimpl = pluggy.HookimplMarker("deixis")

Register = Callable[[Any], None]


@hookspec
def register_modalities(register: Register) -> None:
    """Register observation modalities (subclasses of ``dialog.modality.Modality``)."""


@hookspec
def register_feedback(register: Register) -> None:
    """Register feedback kinds, the robot's questions (``dialog.feedback.FeedbackKind``)."""


@hookspec
def register_solvers(register: Register) -> None:
    """Register solvers (``dialog.solver.Solver``)."""


@hookspec
def register_inputs(register: Register) -> None:
    """Register input sources (``dialog.inputs.InputSource``)."""


@hookspec
def register_transitions(register: Register) -> None:
    """Register transition models for the belief's time update (``dialog.transition.Transition``)."""


@hookspec
def register_asr_engines(register: Register) -> None:
    """Register speech recognisers for the ``wav`` and ``mic`` inputs (``dialog.asr.AsrEngine``)."""


@hookspec
def session_started(session: Any) -> None:
    """Called once when a session (script, live run or simulated trial batch) starts."""


@hookspec
def step_completed(session: Any, step: Any) -> None:
    """Called after every belief update and decision, with the step's record."""
