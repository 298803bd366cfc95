"""Build a live session from command-line settings, and rebuild its model for replay.

The ``session`` event records everything needed to rebuild the same model and policy:
the domain's full text (so a replay does not depend on the file still being there),
the layout, the feedback and modality choices, the policy spec and the seed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from dialog.domain import load_domain, parse_domain
from dialog.domain.errors import DomainError
from dialog.domain.load import resolve_shipped
from dialog.errors import UserError, first_validation_error, user_errors
from dialog.inputs import RunningSource, SourceContext, split_spec
from dialog.model import DialogModel, compile_model
from dialog.policy import resolve_policy
from dialog.session.events import FORMAT, VERSION, SessionHeader
from dialog.session.log import LogWriter
from dialog.session.loop import Session


@dataclass
class SessionSettings:
    domain: str
    layout: str | None = None
    feedback: list[str] | None = None
    modalities: list[str] | None = None
    policy: str | None = None
    seed: int = 0
    inputs: list[str] = field(default_factory=lambda: ["text"])
    rate_hz: float | None = None
    trials: int | None = None
    timeout_s: float = 30.0
    options: dict[str, Any] = field(default_factory=dict)  # asr, vosk_model, ...


def domain_path(spec: str) -> Path:
    path = Path(spec)
    return path if path.exists() else (resolve_shipped(spec) or path)


def build_model(settings: SessionSettings) -> tuple[DialogModel, str]:
    domain = load_domain(settings.domain)
    text = domain_path(settings.domain).read_text(encoding="utf-8")
    return compile_model(domain, settings.layout, settings.feedback, modalities=settings.modalities), text


def session_record(settings: SessionSettings, model: DialogModel, domain_text: str) -> dict[str, Any]:
    return {
        "format": FORMAT,
        "version": VERSION,
        "domain": model.domain.name,
        "domain_file": str(domain_path(settings.domain)),
        "domain_text": domain_text,
        "layout": model.world.layout_name,
        "feedback": list(model.feedback),
        "modalities": list(model.modalities),
        "policy": settings.policy or model.domain.policy.name,
        "seed": settings.seed,
        "rate_hz": settings.rate_hz or model.domain.rate_hz,
        "timeout_s": settings.timeout_s,
        "inputs": settings.inputs,
    }


def open_source(spec: str, context: SourceContext) -> RunningSource:
    """Open one input (``wav:FILE``); a source that cannot start raises a ``UserError``."""
    registry = context.model.registry
    name, argument = split_spec(spec)
    if not registry.has("input", name):
        raise UserError(f"unknown input {name!r} (known: {', '.join(registry.names('input'))})")
    source = registry.get("input", name).open(argument, context)
    source.name = source.name or spec
    return source


def open_sources(settings: SessionSettings, context: SourceContext) -> list[RunningSource]:
    return [open_source(spec, context) for spec in settings.inputs]


def assemble_session(
    settings: SessionSettings, listeners: list, log: str | None = None
) -> tuple[Session, LogWriter | None]:
    """The model, the policy and the session for ``settings``, with its sources still to open.

    With ``log``, a ``LogWriter`` is the first listener (close it when the session ends).
    """
    model, text = build_model(settings)
    policy = resolve_policy(model, settings.policy, seed=settings.seed)
    writer = LogWriter(log) if log else None
    session = Session(
        model,
        policy,
        [],
        [writer, *listeners] if writer else list(listeners),
        rate_hz=settings.rate_hz,
        trials=settings.trials,
        timeout_s=settings.timeout_s,
        settings=session_record(settings, model, text),
    )
    return session, writer


def source_context(session: Session, settings: SessionSettings, text_lines=None, report=None) -> SourceContext:
    """What the session's sources may use; bad input they meet becomes an ``error`` event."""
    return SourceContext(
        session.model,
        session.clock,
        settings.options,
        text_lines=text_lines,
        report=report or (lambda message: session.error("text", message)),
    )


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
        domain = parse_domain(header.domain_text, f"{where} (logged domain)")
        model = compile_model(domain, header.layout, header.feedback, modalities=header.modalities)
        policy = resolve_policy(model, header.policy, seed=header.seed)
    except DomainError as exc:
        more = f" (and {len(exc.problems) - 1} more)" if len(exc.problems) > 1 else ""
        raise UserError(f"{exc.problems[0]}{more}") from None
    except RecursionError:  # an alias that contains itself
        raise UserError(f"{where} (logged domain): nested too deeply (an alias that contains itself?)") from None
    except (UserError,) + user_errors() as exc:
        raise UserError(f"{where}: {exc}") from None
    return model, policy
