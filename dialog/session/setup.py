"""Build a live session from command-line settings, and rebuild its model for replay.

The model is compiled, the input sources are opened, and the policy is made for the
sensors those sources have (``dialog.sensors``): a chat plans for turns, a simulated
person for the thesis's streams. The ``session`` event records everything needed to
rebuild the same model and policy: the domain's full text (so a replay does not depend
on the file still being there), the layout, the feedback and modality choices, the
sensors, the policy spec and the seed.
"""

from __future__ import annotations

import dataclasses
import itertools
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

from pydantic import ValidationError

from dialog.domain import Domain, parse_domain
from dialog.domain.errors import DomainError, Problem
from dialog.errors import UserError, first_validation_error
from dialog.inputs import InputError, RunningSource, SourceContext, split_spec
from dialog.model import DialogModel, component_label
from dialog.sensors import Sensors
from dialog.session.events import FORMAT, VERSION, SessionHeader
from dialog.session.log import LogWriter
from dialog.session.loop import Session
from dialog.sim.config import SimulationConfig
from dialog.spec import ModelSpec
from dialog.transition import COUNTS_KEY

DEFAULT: Literal["default"] = "default"


@dataclass(frozen=True)
class SessionSettings(ModelSpec):
    """Which model and policy (``ModelSpec``), and how the session runs."""

    inputs: Sequence[str] = ("text",)
    rate_hz: float | None = None
    trials: int | None = None
    # a trial with no pick after this long times out; None: never (an interactive session);
    # DEFAULT: the simulation section's timeout_s (30 s, the studies') with a ``sim`` input, else never
    timeout_s: float | None | Literal["default"] = DEFAULT
    options: dict[str, Any] = field(default_factory=dict)  # asr, vosk_model, ...


def trial_timeout(settings: SessionSettings, model: DialogModel) -> float | None:
    """The session's trial timeout in seconds, or None for none (see ``SessionSettings``)."""
    if settings.timeout_s != DEFAULT:
        return settings.timeout_s  # type: ignore[return-value]
    if any(split_spec(spec)[0] == "sim" for spec in settings.inputs):
        return SimulationConfig.model_validate(model.domain.simulation).timeout_s
    return None


def session_record(
    settings: SessionSettings, model: DialogModel, sensors: Sensors, inputs: list[str]
) -> dict[str, Any]:
    """The ``session`` event: the spec's record (``ModelSpec.record``) and how the session runs."""
    return {
        "format": FORMAT,
        "version": VERSION,
        **settings.record(model),
        "rate_hz": settings.rate_hz or model.domain.rate_hz,
        "timeout_s": trial_timeout(settings, model),
        "inputs": inputs,
        "sensors": sensors.to_json(),
    }


def open_source(spec: str, context: SourceContext) -> RunningSource:
    """Open one input (``wav:FILE``); a source that cannot start raises a ``UserError``."""
    registry = context.model.registry
    name, argument = split_spec(spec)
    if not registry.has("input", name):
        raise UserError(f"unknown input {name!r} (known: {', '.join(registry.names('input'))})")
    plugin = registry.get("input", name)
    label = component_label(registry, "input", name)
    try:
        source = plugin.open(argument, context)
    except UserError:  # concatenated, not unpacked: mypy rejects a starred tuple here
        raise
    except Exception as exc:  # a plugin's bug: named, as every plugin failure is
        raise InputError(f"{label} failed to open {spec!r}: {exc!r}") from None
    if not isinstance(source, RunningSource):
        raise InputError(f"{label}: open should give a RunningSource, not {source!r:.80}")
    source.name = source.name or spec
    if not source.delivers:
        source.delivers = plugin.delivers
    return source


def declared_sensors(model: DialogModel, inputs: list[str]) -> Sensors:
    """The sensors a session with these input specs would have, from the sources' declarations."""
    registry = model.registry
    for spec in inputs:
        if not registry.has("input", split_spec(spec)[0]):
            raise UserError(f"unknown input {split_spec(spec)[0]!r} (known: {', '.join(registry.names('input'))})")
    return Sensors.of(model, [registry.get("input", split_spec(spec)[0]).delivers for spec in inputs])


SOLVE_DEFAULTS = ("sim", "text")  # the inputs docs/perseus.md solves for: tried first
MOST_INPUTS = 3  # the most --input options a suggested ``deixis solve`` combines


def inputs_for(model: DialogModel, sensors: Sensors) -> list[str] | None:
    """The fewest installed inputs whose declarations give ``sensors`` (``declared_sensors``), as
    ``deixis solve --input`` takes them; None when no combination does (a bridge client's own streams)."""
    installed = model.registry.names("input")
    names = [n for n in SOLVE_DEFAULTS if n in installed] + [n for n in installed if n not in SOLVE_DEFAULTS]
    for size in range(1, MOST_INPUTS + 1):
        for combination in itertools.combinations(names, size):
            if declared_sensors(model, list(combination)) == sensors:
                return list(combination)
    return None


@dataclass
class Assembled:
    """A session ready to run, its log writer (close it when the session ends) and the
    inputs that could not start (``keep_going``), by spec, with the reason."""

    session: Session
    writer: LogWriter | None
    failed: dict[str, str]


def assemble_session(
    settings: SessionSettings,
    listeners: list,
    log: str | None = None,
    *,
    text_lines=None,
    report: Callable[[str], None] | None = None,
    keep_going: bool = False,
) -> Assembled:
    """The model, the sources, the policy for their sensors, and the session for ``settings``.

    With ``log``, a ``LogWriter`` is the first listener. ``text_lines`` feeds the ``text``
    source (the TUI's chat box); ``report`` is told about bad input a source meets (by
    default it becomes an ``error`` event). With ``keep_going`` an input that cannot start
    is left out with its reason; otherwise its ``UserError`` propagates.
    """
    model = settings.compile()
    started = time.monotonic()
    holder: list[Session] = []

    def clock() -> float:
        return time.monotonic() - started

    def reported(message: str) -> None:
        if holder:
            holder[0].error("text", message)

    def redeclared() -> None:
        if holder:
            holder[0].redeclared()

    context = SourceContext(
        model, clock, settings.options, text_lines=text_lines, report=report or reported, redeclared=redeclared
    )
    sources, opened, failed = [], [], {}
    for spec in settings.inputs:
        try:
            sources.append(open_source(spec, context))
        except UserError as exc:
            if not keep_going:
                raise
            failed[spec] = str(exc)
        else:
            opened.append(spec)
    sensors = Sensors.of(model, [source.delivers for source in sources])
    policy = settings.policy_for(model, sensors)
    writer = LogWriter(log) if log else None
    session = Session(
        model,
        policy,
        sources,
        [writer, *listeners] if writer else list(listeners),
        rate_hz=settings.rate_hz,
        trials=settings.trials,
        timeout_s=trial_timeout(settings, model),
        clock=clock,
        settings=session_record(settings, model, sensors, opened),
        sensors=sensors,
        policy_for=lambda new: settings.policy_for(model, new),
    )
    holder.append(session)
    return Assembled(session, writer, failed)


def logged_domain(header: SessionHeader, where: str, registry: Any = None) -> Domain:
    """The domain a logged session ran with, parsed from the log's text as ``LOG:LINE (logged domain)``,
    its relative paths (a context model's counts) starting in the folder the session's file was in.

    A counts file that is not there (any more) is named with what to do; a log made before the header
    recorded the folder looks in the shipped domains' folder, as every domain once did."""
    try:
        return parse_domain(header.domain_text, f"{where} (logged domain)", registry, header.domain_folder)
    except DomainError as exc:
        raise DomainError([_with_folder(problem, header) for problem in exc.problems]) from None


def _with_folder(problem: Problem, header: SessionHeader) -> Problem:
    if problem.path != COUNTS_KEY:
        return problem
    if header.domain_folder is None:
        note = "the log does not record the folder of the session's domain (an older log): the shipped domains' is used"
    else:
        note = f"the session's domain was in {header.domain_folder}"
    advice = "put the counts file the session used there (the command in its source.rebuild makes it again)"
    return dataclasses.replace(problem, message=f"{problem.message}; {note}: {advice} to replay or fit this log")


def model_from_record(record: dict[str, Any], where: str = "<log>") -> tuple[DialogModel, Any]:
    """The model and policy a logged session ran with; ``where`` (``LOG:LINE``) names the header.

    Every mistake is one ``UserError`` line naming ``where``; the logged domain's text is
    parsed as ``LOG:LINE (logged domain)``, not as the file it was read from, which
    may have changed since or never have been on this machine.
    """
    if record.get("format") != FORMAT or record.get("version") != VERSION or type(record.get("version")) is not int:
        raise UserError(
            f"{where}: not a {FORMAT} log of version {VERSION} "
            f"(found {record.get('format')!r} version {record.get('version')!r})"
        )
    try:
        header = SessionHeader.model_validate(record)
    except ValidationError as exc:
        raise UserError(f"{where}: the 'session' event is malformed: {first_validation_error(exc)}") from None
    try:
        spec = ModelSpec.from_record(logged_domain(header, where), header)
        model = spec.compile()
        policy = spec.policy_for(model, record_sensors(record, model))
    except DomainError as exc:
        more = f" (and {len(exc.problems) - 1} more)" if len(exc.problems) > 1 else ""
        raise UserError(f"{exc.problems[0]}{more}") from None
    except RecursionError:  # an alias that contains itself
        raise UserError(f"{where} (logged domain): nested too deeply (an alias that contains itself?)") from None
    except UserError as exc:
        raise UserError(f"{where}: {exc}") from None
    return model, policy


def record_sensors(record: dict[str, Any], model: DialogModel) -> Sensors:
    """The sensors a logged session planned for (logs made before sensors: all streamed)."""
    if "sensors" not in record:
        return Sensors.streaming(model)
    try:
        return Sensors.with_modes(model, record["sensors"])
    except (TypeError, ValueError, AttributeError) as exc:
        raise UserError(f"the session's sensors are malformed: {exc}") from None
