"""Run a live session: input sources feed the belief at the domain's rate, the robot acts.

Without ``--headless`` the session opens in the TUI; ``--headless`` reads text turns
from standard input (``--input text``, the default) and prints what happens;
``--json`` prints one JSON event per line instead (the same events as ``--log``).
The robot plans with the sensors its inputs have: in a chat it answers every turn; with
``--input sim`` it plans as the thesis's robots did. An interactive session never times
out; piped or file input ends once its last turn has been answered.
"""

from __future__ import annotations

import sys

from dialog.commands import options
from dialog.commands.common import add_model_arguments, add_policy_arguments, spec_from
from dialog.errors import UserError
from dialog.session.setup import DEFAULT, SessionSettings


def timeout_option(text: str) -> float | None | str:
    """``--trial-timeout``: a positive number of seconds, ``none``, or ``default`` (its default)."""
    if text.strip().lower() == "none":
        return None
    if text == DEFAULT:
        return DEFAULT
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0 < value < float("inf"):
        import argparse

        raise argparse.ArgumentTypeError(f"expected a positive number of seconds or 'none', not {text!r}")
    return value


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
    parser.add_argument("--trials", type=options.trials, metavar="N", help="end the session after N trials")
    parser.add_argument(
        "--rate", type=options.rate_hz, metavar="HZ", help="steps per second (default: the domain's rate_hz)"
    )
    parser.add_argument(
        "--trial-timeout",
        type=timeout_option,
        default=DEFAULT,
        metavar="SECONDS|none",
        help="a trial with no pick after this long times out (default: none; with --input sim, "
        "the domain's simulation.timeout_s, 30 s as in the thesis's studies)",
    )
    if headless:
        parser.add_argument(
            "--headless", action="store_true", help="no TUI: read text turns from stdin and print events"
        )
        parser.add_argument("--json", action="store_true", help="with --headless: one JSON event per line")
    else:
        parser.set_defaults(headless=False, json=False)


def settings_from(args) -> SessionSettings:
    return SessionSettings.of(
        spec_from(args),
        inputs=args.inputs or ["text"],
        rate_hz=args.rate,
        trials=args.trials,
        timeout_s=args.trial_timeout,
        options={"asr": args.asr, "vosk_model": args.vosk_model},
    )


def run(args) -> int:
    settings = settings_from(args)
    if not args.headless:
        if not on_a_terminal():  # the TUI would write its screens into a pipe and wait for keys forever
            raise UserError(
                "the TUI needs a terminal, and standard input or output is not one: for turns from a pipe "
                f"or a file use deixis run {settings.domain} --headless (--json for JSON lines)"
            )
        from plugins.tui.app import run_tui

        return run_tui(settings, log=args.log)
    return run_headless(settings, log=args.log, json_lines=args.json)


def on_a_terminal() -> bool:
    return sys.stdin.isatty() and sys.stdout.isatty()


def run_headless(settings: SessionSettings, log: str | None = None, json_lines: bool = False) -> int:

    from dialog.session.console import HeadlessPrinter, JsonPrinter
    from dialog.session.setup import assemble_session

    assembled = assemble_session(settings, [JsonPrinter() if json_lines else HeadlessPrinter()], log)
    session, writer = assembled.session, assembled.writer
    try:
        session.run()
    finally:
        if writer:
            writer.close()
    if writer and writer.failure:
        raise UserError(writer.failure)  # the session stopped there; never report success on a lost log
    if session.stats.steps and not json_lines:
        stats = session.stats
        print(
            f"deixis: {stats.periods_per_s:.1f} Hz, {stats.steps:,} steps, {stats.idle_fraction:.1%} idle",
            file=sys.stderr,
        )
    return 1 if session.lost_listeners or session.lost_policy else 0  # reported, and never success
