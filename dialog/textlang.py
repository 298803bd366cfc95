"""The text-input language every text source shares (script, stdin, files, the TUI).

A turn is words and chat commands: ``the red one /point marker_2``. Plain words are
speech; ``/NAME ARGS`` runs the chat command a modality registered (the built-in
``/point`` and ``/gaze``; a third-party modality may add ``/nod``). A command takes
the arguments it needs and leaves the rest as speech.
"""

from __future__ import annotations

from collections.abc import Mapping
from numbers import Integral

from dialog.errors import UserError
from dialog.modality import ChatCommand, ChatCommandError, Commands
from dialog.observation import Observation, speech, unusable
from dialog.words import speech_words
from dialog.world import UnknownItem, World


class TextInputError(UserError, ValueError):
    """A turn that cannot be understood; the message is meant for the person typing."""


def parse_turn(
    text: str, commands: Mapping[str, ChatCommand], world: World, time: float = 0.0, source: str = "text"
) -> list[Observation]:
    tokens = text.split()
    observations: list[Observation] = []
    words: list[str] = []
    spoken: list[str] = []  # the tokens the words came from, as typed
    i = 0
    while i < len(tokens):
        token = tokens[i]
        if token.startswith("/") and len(token) > 1:
            name = token[1:].lower()
            command = commands.get(name)
            if command is None:
                raise TextInputError(_unknown_command(name, commands))
            args = _args_until_next_command(tokens[i + 1 :])
            observation, used = _run_command(name, command, args, world, commands)
            typed = " ".join(tokens[i : i + 1 + used])
            observations.append(Observation(observation.kind, observation.data, time, source, typed))  # typed now
            i += 1 + used
        else:
            words.extend(speech_words(token))
            spoken.append(token)
            i += 1
    if words:
        said = speech(words, time, source)
        observations.insert(0, Observation(said.kind, said.data, time, source, " ".join(spoken)))
    return observations


def _run_command(
    name: str, command: ChatCommand, args: list[str], world: World, commands: Mapping[str, ChatCommand]
) -> tuple[Observation, int]:
    """``/name args`` through its plugin's ``parse``: bad arguments are the typist's error, and so
    is a plugin that raises or answers with something else, named, so that only this turn is lost."""
    try:
        observation, used = command.parse(args, world)
    except (ChatCommandError, UnknownItem) as exc:
        raise TextInputError(str(exc)) from None
    except Exception as exc:
        raise TextInputError(f"/{name}: {_owner(name, commands)} failed to read its arguments: {exc!r}") from None
    count = used if isinstance(used, Integral) and not isinstance(used, bool) else None  # numpy's integers too
    if not isinstance(observation, Observation) or count is None or not 0 <= count <= len(args):
        raise TextInputError(
            f"/{name}: {_owner(name, commands)} should answer (an Observation, how many of its "
            f"{len(args)} arguments it used), not ({observation!r}, {used!r})"
        )
    problem = unusable(Observation(observation.kind, observation.data))  # its data: the time is the turn's
    if problem is not None:
        raise TextInputError(
            f"/{name}: {_owner(name, commands)} answered an observation that cannot be used: {problem}"
        )
    return observation, int(count)


def _owner(name: str, commands: Mapping[str, ChatCommand]) -> str:
    owner = commands.owners.get(name) if isinstance(commands, Commands) else None
    return "its modality plugin" if owner is None else f"modality plugin {owner!r}"


def _args_until_next_command(tokens: list[str]) -> list[str]:
    args = []
    for token in tokens:
        if token.startswith("/") and len(token) > 1:
            break
        args.append(token)
    return args


def _unknown_command(name: str, commands: Mapping[str, ChatCommand]) -> str:
    """Why ``/name`` is not a command here: an installed modality this session does not use has it
    (say how to use it), or nothing does."""
    owner = commands.dormant.get(name) if isinstance(commands, Commands) else None
    if owner is not None:
        return (
            f"/{name} is a command of modality {owner!r}, installed but not used here: add it with "
            f"--modalities (with the domain's others) or a modalities.{owner} section in the domain"
        )
    known = ", ".join(f"/{c}" for c in sorted(commands)) or "none"
    return f"unknown command /{name} (commands: {known})"
