"""Which model and policy: the one description a command, a session, a simulation and a log share.

A ``ModelSpec`` names a domain (a file, a shipped name, or a ``Domain`` already loaded, as a
study's what-if makes), the layout, the feedback kinds and modalities that restrict or extend
the domain's own, the policy (a solver or a policy file) and the seed. ``compile`` makes the
``DialogModel``, ``policy_for`` the policy planning for a session's sensors, ``record`` the
fields a session log stores (with the domain's full text, so that a replay does not depend on
the file), and ``from_record`` reads them back. ``deixis`` commands make one from their
``DOMAIN --layout --feedback --modalities --policy --seed`` options (``dialog.commands.common``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any, Self

if TYPE_CHECKING:
    from dialog.domain.schema import Domain
    from dialog.model import DialogModel
    from dialog.sensors import Sensors


@dataclass(frozen=True)
class ModelSpec:
    """``feedback`` and ``modalities``: None keeps the domain's; ``policy`` None: the domain's solver."""

    domain: str | Domain
    layout: str | None = None
    feedback: Sequence[str] | None = None  # kept as a tuple
    modalities: Sequence[str] | None = None
    policy: str | None = None
    seed: int = 0

    def __post_init__(self) -> None:  # lists from the command line or a log become tuples
        for name in ("feedback", "modalities"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, tuple):
                object.__setattr__(self, name, tuple(value))

    @cached_property
    def source(self) -> tuple[str, str]:
        """The domain's file name and full text (a loaded ``Domain`` is written out as YAML)."""
        if isinstance(self.domain, str):
            from dialog.domain.load import read_domain_file

            text, file = read_domain_file(self.domain)
            return file, text
        import yaml

        return f"<domain {self.domain.name}>", yaml.safe_dump(self.domain.model_dump(mode="json"), sort_keys=False)

    @cached_property
    def loaded(self) -> Domain:
        """The domain, validated (``DomainError`` naming the file and line of every mistake)."""
        if not isinstance(self.domain, str):
            return self.domain
        from dialog.domain.load import parse_domain

        file, text = self.source
        return parse_domain(text, file)

    def compile(self, registry: Any = None) -> DialogModel:
        from dialog.model import compile_model

        return compile_model(self.loaded, self.layout, self.feedback, registry, modalities=self.modalities)

    def policy_for(self, model: DialogModel, sensors: Sensors | None = None) -> Any:
        """The policy of ``policy`` and ``seed`` for ``model``, planning for ``sensors`` (None: all streamed)."""
        from dialog.policy import resolve_policy

        return resolve_policy(model, self.policy, seed=self.seed, sensors=sensors, command=self.command_arguments())

    def command_arguments(self) -> list[str]:
        """``DOMAIN`` and the ``--layout``, ``--feedback`` and ``--modalities`` this spec sets, as a
        command takes them (a refused policy file's advice names the ``deixis solve`` to run)."""
        args = [self.domain if isinstance(self.domain, str) else self.domain.name]
        if self.layout is not None:
            args += ["--layout", self.layout]
        if self.feedback is not None:
            args += ["--feedback", ",".join(self.feedback) or "none"]
        if self.modalities is not None:
            args += ["--modalities", ",".join(self.modalities)]
        return args

    def record(self, model: DialogModel) -> dict[str, Any]:
        """The fields a session log records about the model and the policy."""
        file, text = self.source
        return {
            "domain": model.domain.name,
            "domain_file": file,
            "domain_folder": model.domain.folder,
            "domain_path": model.domain.path,
            "domain_text": text,
            "layout": model.world.layout_name,
            "feedback": list(model.feedback),
            "modalities": list(model.modalities),
            "policy": self.policy or model.domain.policy.name,
            "seed": self.seed,
        }

    @classmethod
    def from_record(cls, domain: Domain, record: Any) -> ModelSpec:
        """The spec a logged session ran with (its domain parsed from the log's own text)."""
        return cls(domain, record.layout, record.feedback, record.modalities, record.policy, record.seed)

    @classmethod
    def of(cls, spec: ModelSpec, **extra: Any) -> Self:
        """``spec``'s fields with the fields a subclass adds (``RunSpec``'s person, a session's inputs) as keywords."""
        import dataclasses

        return cls(**{f.name: getattr(spec, f.name) for f in dataclasses.fields(ModelSpec)}, **extra)

    def with_(self, **changes: Any) -> Self:
        """A copy with some fields changed (the TUI's switches)."""
        import dataclasses

        return dataclasses.replace(self, **changes)
