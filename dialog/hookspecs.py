"""The hooks a Deixis plugin may implement (docs/plugins.md is the reference).

Every component hook receives a ``register`` callback, so the core owns names,
duplicate detection and error reporting (the shape of simonw/llm's hookspecs): call
``register(obj)`` once per component; ``obj.name`` is the name domain files and
command lines use. A plugin module implements any subset of the hooks with
``@dialog.hookimpl``; a function marked with a name not defined here stops start-up.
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
    """Register observation modalities: instances of ``dialog.modality.Modality`` subclasses.

    Each has ``name``, ``reads`` (the observation kinds it consumes), ``Config`` (a
    pydantic model for its domain section), ``compile(config, context)`` returning a
    ``CompiledModality``, and optionally ``commands()`` (chat commands such as ``/point``).
    """


@hookspec
def register_feedback(register: Register) -> None:
    """Register feedback kinds, the robot's questions: ``dialog.feedback.FeedbackKind`` instances.

    ``compile(config, world)`` returns a ``CompiledFeedback`` with the question's reward,
    duration, interpretation matrix ``Pr(k | j)`` and its line of text per item.
    """


@hookspec
def register_solvers(register: Register) -> None:
    """Register solvers: ``dialog.solver.Solver`` instances, ``solve(pomdp, config, rng) -> Policy``."""


@hookspec
def register_inputs(register: Register) -> None:
    """Register input sources: ``dialog.inputs.InputSource`` instances, ``open(argument, context)``."""


@hookspec
def register_transitions(register: Register) -> None:
    """Register transition models for the belief's time update: ``dialog.transition.Transition`` instances."""


@hookspec
def register_asr_engines(register: Register) -> None:
    """Register speech recognisers for the ``wav`` and ``mic`` inputs: ``dialog.speech.asr.AsrEngine`` instances."""


@hookspec
def register_commands(register: Register) -> None:
    """Register ``deixis`` commands: ``dialog.command.Command`` instances (``name``, ``help``,
    ``add_arguments(parser)``, ``run(args) -> int``). ``deixis NAME`` runs one; a name a
    built-in command has is refused."""


@hookspec
def session_started(session: Any) -> None:
    """Called once when a live session (``deixis run``, the TUI) or a script run starts.

    ``session.model`` is the session's ``DialogModel`` (a script passes its ``BeliefFilter``,
    which has ``model`` too). The simulator does not call the lifecycle hooks. An implementation that raises is
    reported by name and receives no further lifecycle calls.
    """


@hookspec
def step_completed(session: Any, step: Any) -> None:
    """Called after every belief update and decision, with the step's record.

    ``step`` is a dict: ``step`` (its index), ``time`` (seconds), ``belief`` (the belief
    after the step), ``observations`` and ``action`` (the action chosen, or None). Keep it
    fast: it runs inside the session's loop.
    """
