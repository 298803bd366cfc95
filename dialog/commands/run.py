"""Run a live session: input sources feed the belief at the domain's rate, the robot acts.

Without ``--headless`` the session opens in the TUI; ``--headless`` reads text turns
from standard input (``--input text``, the default) and prints what happens;
``--json`` prints one JSON event per line instead (the same events as ``--log``).
"""

from __future__ import annotations

from dialog.commands.common import add_model_arguments, add_policy_arguments
from dialog.errors import UserError
from dialog.model import parse_list_option
from dialog.session.setup import SessionSettings

NAME = "run"
HELP = "run a live session (the TUI, or --headless)"


def add_arguments(parser, default_domain: str | None = None, headless: bool = True) -> None:
    """``run``'s options; the TUI (``headless=False``) leaves out --headless and --json."""
    add_model_arguments(parser, default_domain)
    add_policy_arguments(parser)
    parser.add_argument(
        "--input",
        action="append",
        metavar="SOURCE",
        dest="inputs",
        help="an input source: text, text:FILE, wav:FILE, mic, sim (repeatable; default text)",
    )
    parser.add_argument(
        "--asr", metavar="ENGINE", help="speech recogniser for wav/mic: pocketsphinx or vosk (default pocketsphinx)"
    )
    parser.add_argument(
        "--vosk-model", metavar="DIR", help="vosk model directory (or DEIXIS_VOSK_MODEL, or the config file)"
    )
    parser.add_argument("--log", metavar="FILE", help="append every event to this JSONL file")
    parser.add_argument("--trials", type=int, metavar="N", help="end the session after N trials")
    parser.add_argument("--rate", type=float, metavar="HZ", help="steps per second (default: the domain's rate_hz)")
    if headless:
        parser.add_argument(
            "--headless", action="store_true", help="no TUI: read text turns from stdin and print events"
        )
        parser.add_argument("--json", action="store_true", help="with --headless: one JSON event per line")
    else:
        parser.set_defaults(headless=False, json=False)


def settings_from(args) -> SessionSettings:
    if args.rate is not None and not args.rate > 0:
        raise UserError(f"--rate must be a positive number of steps per second (got {args.rate:g})")
    if args.trials is not None and args.trials < 1:
        raise UserError(f"--trials must be at least 1 (got {args.trials})")
    return SessionSettings(
        domain=args.domain,
        layout=args.layout,
        feedback=parse_list_option(args.feedback),
        modalities=parse_list_option(args.modalities),
        policy=args.policy,
        seed=args.seed,
        inputs=args.inputs or ["text"],
        rate_hz=args.rate,
        trials=args.trials,
        options={"asr": args.asr, "vosk_model": args.vosk_model},
    )


def run(args) -> int:
    settings = settings_from(args)
    if not args.headless:
        from plugins.tui.app import run_tui

        return run_tui(settings, log=args.log)
    return run_headless(settings, log=args.log, json_lines=args.json)


def run_headless(settings: SessionSettings, log: str | None = None, json_lines: bool = False) -> int:
    import sys

    from dialog.session.console import HeadlessPrinter, JsonPrinter
    from dialog.session.setup import assemble_session, open_sources, source_context

    session, writer = assemble_session(settings, [JsonPrinter() if json_lines else HeadlessPrinter()], log)
    try:
        session.sources = open_sources(settings, source_context(session, settings))
        session.run()
    finally:
        if writer:
            writer.close()
    if session.stats.steps and not json_lines:
        stats = session.stats
        print(f"deixis: {stats.steps_per_s:.1f} steps/s, {stats.idle_fraction:.1%} idle", file=sys.stderr)
    return 0
