"""Options shared by the commands that load a domain and decide."""

from __future__ import annotations

from dialog.commands import options
from dialog.errors import UserError
from dialog.spec import ModelSpec


def add_model_arguments(parser, default_domain: str | None = None) -> None:
    """DOMAIN and the options that shape the model; with ``default_domain`` DOMAIN may be left out."""
    help = f"a domain YAML file, or a shipped name: {', '.join(shipped_domains())}"
    if default_domain is None:
        parser.add_argument("domain", metavar="DOMAIN", help=help)
    else:
        parser.add_argument(
            "domain", metavar="DOMAIN", nargs="?", default=default_domain, help=f"{help} (default {default_domain})"
        )
    parser.add_argument("--layout", metavar="NAME", help="the layout to use (default: the domain's default)")
    parser.add_argument(
        "--feedback",
        metavar="KINDS",
        help="feedback kinds the robot may use, a comma list or 'none' (default: the domain's)",
    )
    parser.add_argument(
        "--modalities",
        metavar="NAMES",
        help="the modalities to use, a comma list: the domain's, or installed ones it lacks, with their defaults "
        "(default: the domain's)",
    )


def shipped_domains() -> list[str]:
    """The names of the domains shipped in ``domains/`` (what a bare DOMAIN may name), from its files."""
    from domains import DIRECTORY

    return sorted(path.stem for path in DIRECTORY.glob("*.yaml"))


def add_policy_arguments(parser) -> None:
    parser.add_argument(
        "--policy",
        metavar="NAME|FILE",
        help="a solver name (default: the domain's, sparse-sampling) or a solved policy file",
    )
    parser.add_argument(
        "--seed", type=options.seed, default=0, help="random seed for sampling planners, 0 to 2**63-1 (default 0)"
    )


def spec_from(args, policy: bool = True) -> ModelSpec:
    """The model (``add_model_arguments``) and, with ``policy``, the policy and seed
    (``add_policy_arguments``) the options name."""
    feedback, modalities = options.parse_list_option(args.feedback), modalities_from(args.modalities, args.domain)
    if not policy:
        return ModelSpec(args.domain, args.layout, feedback, modalities)
    return ModelSpec(args.domain, args.layout, feedback, modalities, args.policy, args.seed)


def modalities_from(text: str | None, domain: str) -> list[str] | None:
    """``--modalities`` of a command on ``domain`` (a file or a shipped name); None keeps the domain's. A list
    that names none (``''``, ``','``, ``none``) is refused, naming the domain's own: a robot with no modality
    takes nothing in, and every trial would time out."""
    names = options.parse_list_option(text)
    if names == []:
        own = ", ".join(ModelSpec(domain).loaded.modalities)
        raise UserError(
            f"--modalities {text!r} names no modality: give one or more, a comma list (the domain's: {own}), "
            "or leave it out for all of them"
        )
    return names
