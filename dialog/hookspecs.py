"""The hooks a Deixis plugin may implement (docs/plugins.md is the reference).

Every component hook receives a ``register`` callback, so the core owns names,
duplicate detection and error reporting (the shape of simonw/llm's hookspecs): call
``register(obj)`` once per component; ``obj.name`` is the name domain files and
command lines use. A plugin module implements any subset of the hooks with
``@dialog.hookimpl``; a function marked with a name not defined here stops start-up.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Protocol, TypedDict

import pluggy

if TYPE_CHECKING:
    from dialog.actions import Action
    from dialog.belief import Belief
    from dialog.command import Command
    from dialog.feedback import FeedbackKind
    from dialog.inputs import InputSource
    from dialog.modality import Modality, SimulatedModality
    from dialog.model import DialogModel
    from dialog.observation import Observation
    from dialog.sensors import Sensors
    from dialog.solver import Solver
    from dialog.speech.asr import AsrEngine
    from dialog.transition import Transition

hookspec = pluggy.HookspecMarker("deixis")
hookimpl = pluggy.HookimplMarker("deixis")

# the register callback of each component hook: it takes one instance of the kind's base class
RegisterModality = Callable[["Modality"], None]
RegisterFeedback = Callable[["FeedbackKind"], None]
RegisterSolver = Callable[["Solver"], None]
RegisterInput = Callable[["InputSource"], None]
RegisterTransition = Callable[["Transition"], None]
RegisterAsrEngine = Callable[["AsrEngine"], None]
RegisterCommand = Callable[["Command"], None]
RegisterBehaviour = Callable[["SimulatedModality"], None]


class SessionInfo(Protocol):
    """What ``session_started`` and ``step_completed`` receive as ``session``: a live session
    (``dialog.session.loop.Session``) or a script's ``BeliefFilter``, both with these."""

    @property
    def model(self) -> DialogModel: ...

    @property
    def sensors(self) -> Sensors | None: ...


class StepRecord(TypedDict):
    """What ``step_completed`` receives as ``step``: one step of a session or a script."""

    step: int  # its index, from 1
    time: float  # seconds since the session started
    belief: Belief  # the belief after the step
    observations: Sequence[Observation]  # what the step took in
    action: Action | None  # what the robot decided in the step, if it decided
    time_update: bool  # False: a measurement update alone, of what arrived after its period's step


@hookspec
def register_modalities(register: RegisterModality) -> None:
    """Register observation modalities: instances of ``dialog.modality.Modality`` subclasses.

    Each has ``name``, ``reads`` (the observation kinds it consumes), ``Config`` (a
    pydantic model for its domain section), ``compile(config, context)`` returning a
    ``CompiledModality``, and optionally ``commands()`` (chat commands such as ``/point``) and
    ``behaviour(compiled, model)`` (how a simulated person makes its observations).
    """


@hookspec
def register_feedback(register: RegisterFeedback) -> None:
    """Register feedback kinds, the robot's questions: ``dialog.feedback.FeedbackKind`` instances.

    ``compile(config, world)`` returns a ``CompiledFeedback`` with the question's reward,
    duration, interpretation matrix ``Pr(k | j)`` and its line of text per item.
    """


@hookspec
def register_solvers(register: RegisterSolver) -> None:
    """Register solvers: ``dialog.solver.Solver`` instances, ``solve(pomdp, config, rng) -> Policy``."""


@hookspec
def register_inputs(register: RegisterInput) -> None:
    """Register input sources: ``dialog.inputs.InputSource`` instances, ``open(argument, context)``."""


@hookspec
def register_transitions(register: RegisterTransition) -> None:
    """Register transition models for the belief's time update: ``dialog.transition.Transition`` instances."""


@hookspec
def register_asr_engines(register: RegisterAsrEngine) -> None:
    """Register speech recognisers for the ``wav`` and ``mic`` inputs: ``dialog.speech.asr.AsrEngine`` instances."""


@hookspec
def register_commands(register: RegisterCommand) -> None:
    """Register ``deixis`` commands: ``dialog.command.Command`` instances (``name``, ``help``,
    ``add_arguments(parser)``, ``run(args) -> int``). ``deixis NAME`` runs one; a name a
    built-in command has is refused."""


@hookspec
def register_behaviours(register: RegisterBehaviour) -> None:
    """Register simulated people's ways of making a modality's observations: ``dialog.modality.SimulatedModality``
    instances (``name``: the modality's, ``behaviour(compiled, model) -> Behaviour``). One registered for a
    modality replaces that modality's own ``Modality.behaviour`` in simulation."""


@hookspec
def session_started(session: SessionInfo) -> None:
    """Called once when a live session (``deixis run``, ``deixis serve``, the TUI) or a script run starts.

    ``session.model`` is the session's ``DialogModel`` and ``session.sensors`` what it plans with
    (``SessionInfo``). The simulator does not call the lifecycle hooks (thousands of trials a
    second). An implementation that raises is reported by name and receives no further
    lifecycle calls.
    """


@hookspec
def step_completed(session: SessionInfo, step: StepRecord) -> None:
    """Called after every belief update and decision, with the step's record (``StepRecord``:
    ``step``, ``time``, ``belief``, ``observations``, ``action``, ``time_update``). Keep it fast: it runs inside
    the session's loop.
    """
