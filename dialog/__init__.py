"""Deixis: multimodal dialog managers built on MSF-POMDPs (Whitney, 2019).

The framework package, and the plugin API: everything a plugin touches is importable from
here (``from dialog import Modality, CompiledModality, hookimpl``), as ``__all__`` lists and
docs/plugins.md documents. The names are imported when first used, so that ``import dialog``
stays cheap. The package never imports Textual: the TUI in ``plugins.tui`` is one consumer
of it, like the simulator and the command line.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from dialog.hookspecs import hookimpl

__version__ = "0.1.0"

# public name -> the module that defines it
_API = {
    # hooks and what they pass
    "SessionInfo": "dialog.hookspecs",
    "StepRecord": "dialog.hookspecs",
    # observations and what a step knows besides them
    "Observation": "dialog.observation",
    "StepContext": "dialog.context",
    "BatchContext": "dialog.context",
    "Question": "dialog.context",
    "World": "dialog.world",
    "Belief": "dialog.belief",
    "Action": "dialog.actions",
    "WAIT": "dialog.actions",
    "PICK": "dialog.actions",
    # observation modalities
    "Modality": "dialog.modality",
    "CompiledModality": "dialog.modality",
    "CompileContext": "dialog.modality",
    "Outcomes": "dialog.modality",
    "ChatCommand": "dialog.modality",
    "ChatCommandError": "dialog.modality",
    "NoOptions": "dialog.modality",
    "frozen": "dialog.modality",
    "Behaviour": "dialog.modality",
    "SampledBehaviour": "dialog.modality",
    "SimulatedModality": "dialog.modality",
    # fitting (deixis fit)
    "FitParameter": "dialog.fit.terms",
    "Records": "dialog.fit.terms",
    "Terms": "dialog.fit.terms",
    # feedback kinds
    "FeedbackKind": "dialog.feedback",
    "FeedbackConfig": "dialog.feedback",
    "CompiledFeedback": "dialog.feedback",
    # solvers
    "Solver": "dialog.solver",
    "Policy": "dialog.solver",
    "Decision": "dialog.solver",
    "Pomdp": "dialog.pomdp",
    # input sources
    "InputSource": "dialog.inputs",
    "RunningSource": "dialog.inputs",
    "SourceContext": "dialog.inputs",
    "Delivery": "dialog.inputs",
    "STREAMED": "dialog.inputs",
    "IN_TURNS": "dialog.inputs",
    "ANY_KIND": "dialog.inputs",
    "InputError": "dialog.inputs",
    # transitions
    "Transition": "dialog.transition",
    "CompiledTransition": "dialog.transition",
    # speech recognisers
    "AsrEngine": "dialog.speech.asr",
    "Recognizer": "dialog.speech.asr",
    "RecognizedWord": "dialog.speech.asr",
    # commands
    "Command": "dialog.command",
    # errors meant for a person
    "UserError": "dialog.errors",
}

__all__ = [
    "__version__",
    "hookimpl",
    "SessionInfo",
    "StepRecord",
    "Observation",
    "StepContext",
    "BatchContext",
    "Question",
    "World",
    "Belief",
    "Action",
    "WAIT",
    "PICK",
    "Modality",
    "CompiledModality",
    "CompileContext",
    "Outcomes",
    "ChatCommand",
    "ChatCommandError",
    "NoOptions",
    "frozen",
    "Behaviour",
    "SampledBehaviour",
    "SimulatedModality",
    "FitParameter",
    "Records",
    "Terms",
    "FeedbackKind",
    "FeedbackConfig",
    "CompiledFeedback",
    "Solver",
    "Policy",
    "Decision",
    "Pomdp",
    "InputSource",
    "RunningSource",
    "SourceContext",
    "Delivery",
    "STREAMED",
    "IN_TURNS",
    "ANY_KIND",
    "InputError",
    "Transition",
    "CompiledTransition",
    "AsrEngine",
    "Recognizer",
    "RecognizedWord",
    "Command",
    "UserError",
]  # the same names as _API's (tests/test_plugins.py checks)


def __getattr__(name: str) -> Any:
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'dialog' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # imported once
    return value


if TYPE_CHECKING:  # what the names are, for type checkers and editors
    from dialog.actions import PICK, WAIT, Action
    from dialog.belief import Belief
    from dialog.command import Command
    from dialog.context import BatchContext, Question, StepContext
    from dialog.errors import UserError
    from dialog.feedback import CompiledFeedback, FeedbackConfig, FeedbackKind
    from dialog.fit.terms import FitParameter, Records, Terms
    from dialog.hookspecs import SessionInfo, StepRecord
    from dialog.inputs import (
        ANY_KIND,
        IN_TURNS,
        STREAMED,
        Delivery,
        InputError,
        InputSource,
        RunningSource,
        SourceContext,
    )
    from dialog.modality import (
        Behaviour,
        ChatCommand,
        ChatCommandError,
        CompileContext,
        CompiledModality,
        Modality,
        NoOptions,
        Outcomes,
        SampledBehaviour,
        SimulatedModality,
        frozen,
    )
    from dialog.observation import Observation
    from dialog.pomdp import Pomdp
    from dialog.solver import Decision, Policy, Solver
    from dialog.speech.asr import AsrEngine, RecognizedWord, Recognizer
    from dialog.transition import CompiledTransition, Transition
    from dialog.world import World
