"""The Deixis TUI: the panels, the keys, and the session it runs in a thread worker.

``run_tui(settings, log=None)`` is what ``deixis`` and ``deixis run DOMAIN`` call. A
switch (layout, policy, feedback kinds, microphone) builds a new session in a new
worker and, once it is built, stops the old one; the transcript goes on. A switch that
cannot be built is reported in the transcript and the running session goes on; a first
session that cannot be built ends the app and ``run_tui`` raises its error, so the
command line reports it as it reports any user error.
"""

from __future__ import annotations

from textual import work
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import ModalScreen
from textual.widgets import Footer, Input
from textual.worker import Worker, WorkerState

from dialog.actions import PICK, WAIT
from dialog.display import safe
from dialog.errors import UserError
from dialog.modality import ChatCommand
from dialog.model import DialogModel
from dialog.session.events import TRIAL_ENDINGS
from dialog.session.setup import SessionSettings
from dialog.textlang import TextInputError, parse_turn
from plugins.tui.belief import BeliefBars
from plugins.tui.bridge import SessionBridge
from plugins.tui.decision import DecisionPanel
from plugins.tui.feedback import FeedbackScreen
from plugins.tui.help import HelpScreen
from plugins.tui.live import CHAT, LiveSession, numbered_log, open_live
from plugins.tui.messages import Decided, NoEvidence, Observed, Problem, SessionEnded, TrialChanged
from plugins.tui.status import StatusLine
from plugins.tui.switches import next_layout, next_policy, toggle_microphone, with_feedback
from plugins.tui.tablemap import TableMap
from plugins.tui.transcript import Transcript

SESSION_KEYS = {"new_trial", "next_layout", "next_policy", "feedback", "microphone"}


def chat_hint(model: DialogModel) -> str:
    """What the chat box says while it is empty: the turns this domain understands (words only if a
    modality reads speech, yes or no only if one answers the robot's questions with it)."""
    hearing = [name for name, kinds in model.reads.items() if "speech" in kinds]
    answering = model.feedback and any(model.modalities[name].answers_questions for name in hearing)
    turns = [
        *(["type words"] if hearing else []),
        *(short_usage(model.commands[name]) for name in sorted(model.commands)),
    ]
    turns += ["yes or no"] if answering else []
    return safe(f"{', '.join(turns)} · f1 help")  # command names come from plugins


def short_usage(command: ChatCommand) -> str:
    """A command's usage, its first form only (``/point ITEM`` of ``/point ITEM | /point X Y Z``): the
    help (f1) lists them all. A usage that does not start with the command is the command alone."""
    first = command.usage.split("|")[0].strip()
    return first if first.split(" ")[0] == f"/{command.name}" else f"/{command.name}"


class DeixisApp(App[int]):
    """``steady`` makes screenshots repeatable: no live timings, no blinking cursor."""

    CSS_PATH = "app.tcss"
    TITLE = "deixis"
    ENABLE_COMMAND_PALETTE = False
    BINDINGS = [
        Binding(key, action, description, tooltip=tooltip)
        for key, action, description, tooltip in (
            ("ctrl+n", "new_trial", "new trial", "abandon this trial and start the next one"),
            ("ctrl+l", "next_layout", "layout", "switch to the domain's next layout"),
            ("ctrl+p", "next_policy", "policy", "switch to the next solver"),
            ("ctrl+f", "feedback", "feedback", "choose the kinds of question the robot may ask"),
            ("ctrl+r", "microphone", "mic", "turn speech input from the microphone on or off"),
            ("f1,ctrl+g", "help", "help", "this help"),
            ("ctrl+q", "quit", "quit", "stop the session and quit"),
        )
    ]

    def __init__(self, settings: SessionSettings, log: str | None = None, steady: bool = False):
        super().__init__()
        self.settings = settings  # the running session's
        self.wanted = settings  # the last asked for: a switch may be under way
        self.log_path, self.steady = log, steady
        self.live: LiveSession | None = None
        self.bridge: SessionBridge | None = None
        self.generation = 0
        self.start_error: Exception | None = None
        self._rate_sample: tuple[LiveSession | None, int, float] = (None, 0, 0.0)

    def compose(self) -> ComposeResult:
        with Horizontal(id="main"):
            yield Transcript(id="transcript")
            with Vertical(id="side"):
                yield BeliefBars(id="belief")
                yield TableMap(id="map")
                yield DecisionPanel(id="decision")
        yield Input(id="chat")
        yield StatusLine(id="status")
        yield Footer()

    def on_mount(self) -> None:
        self.transcript, self.beliefs = self.query_one(Transcript), self.query_one(BeliefBars)
        self.map, self.decision = self.query_one(TableMap), self.query_one(DecisionPanel)
        self.status, self.chat = self.query_one(StatusLine), self.query_one(Input)
        self.chat.cursor_blink = not self.steady
        self.chat.focus()
        if not self.steady:
            self.set_interval(1.0, self._measure_rate)
        self._open(self.settings)

    # the session --------------------------------------------------------------------
    def _open(self, settings: SessionSettings) -> None:
        """Build a session with ``settings`` in a worker; it replaces the running one once built."""
        self.generation += 1
        self.wanted = settings
        log = numbered_log(self.log_path, self.generation) if self.log_path else None
        self._build(settings, self.generation, log)

    @work(thread=True, exit_on_error=False, group="session")
    def _build(self, settings: SessionSettings, generation: int, log: str | None) -> None:
        bridge = SessionBridge(self, self.beliefs)
        try:
            live = open_live(settings, bridge, bridge.report, log)
        except UserError as exc:  # concatenated, not unpacked: mypy rejects a starred tuple here
            self._from_thread(self._not_built, generation, exc)
            return
        try:
            if self._from_thread(self._adopt, live, bridge, generation):
                live.session.run()
        finally:
            live.close()

    def _from_thread(self, callback, *args) -> bool:
        try:
            return bool(self.call_from_thread(callback, *args))
        except RuntimeError:  # the app has closed
            return False

    def _adopt(self, live: LiveSession, bridge: SessionBridge, generation: int) -> bool:
        if generation != self.generation or not self.is_running:
            return False  # a newer switch is under way, or the app is closing
        self._stop()
        self.live, self.bridge, self.settings = live, bridge, live.settings
        model = live.model
        self.beliefs.show_items(model.world.items)
        self.map.show_world(model.world)
        self.decision.clear()
        self.chat.placeholder = chat_hint(model)
        policy = live.settings.policy or model.domain.policy.name
        self.status.set(
            domain=model.domain.name,
            layout=model.world.layout_name,
            policy=policy,
            feedback=tuple(model.feedback),
            speech=live.speech,
            unavailable=live.speech_unavailable,
            asr=live.settings.options.get("asr"),
            periods_per_s=None,
            decision_ms=None,
            state="running",
        )
        asks = ", ".join(model.feedback) or "nothing"
        self.transcript.say("·", f"session: {model.world.layout_name or 'no layout'}, {policy}, asks by {asks}")
        for spec, reason in live.failed.items():
            self.transcript.say("error", f"{spec}: {reason}")
        self.refresh_bindings()
        return True

    def _not_built(self, generation: int, error: Exception) -> None:
        if self.live is None and generation == self.generation:
            self.start_error = error
            self.exit(1, return_code=1)
            return
        self.transcript.say("error", f"{error} (kept the running session)")
        if generation == self.generation:
            self.wanted = self.settings

    def _stop(self) -> None:
        if self.live is not None:
            assert self.bridge is not None  # adopted together with the session
            self.bridge.detach()
            self.live.stop()

    def on_worker_state_changed(self, event: Worker.StateChanged) -> None:
        if event.state == WorkerState.ERROR:
            self.transcript.say("error", f"the session failed: {event.worker.error!r}")
            self.status.set(state="failed")

    def _measure_rate(self) -> None:
        if self.live is None:
            return
        # the loop's rate: its periods' time updates, not the measurement steps between them
        periods, now = self.live.session.stats.periods, self.live.session.clock()
        live, last_periods, last_time = self._rate_sample
        if live is self.live and now > last_time:
            self.status.set(periods_per_s=(periods - last_periods) / (now - last_time))
        self._rate_sample = (self.live, periods, now)

    # what the loop tells ---------------------------------------------------------------
    def on_trial_changed(self, message: TrialChanged) -> None:
        if message.status == "started":
            prior = message.prior or "uniform"
            self.transcript.say("trial", str(message.trial) if prior == "uniform" else f"{message.trial}, from {prior}")
            self.map.clear()
            self.decision.new_trial(message.trial)
            self.beliefs.show_prior(prior)
            self.map.show_prior(prior)
            return
        outcome = {**TRIAL_ENDINGS, "picked": "done"}.get(message.status, message.status)
        took = "" if self.steady or message.duration_s is None else f" in {message.duration_s:.1f} s"
        self.transcript.say("trial", f"{message.trial} {outcome}{took}")

    def on_observed(self, message: Observed) -> None:
        """Speech from other inputs goes in the transcript (the chat's own turns are there
        already); rays go on the map."""
        words = " ".join(message.data.get("words", ()))
        if words and message.source != CHAT:
            self.transcript.hear(words, message.source)
        self.map.observed(message.kind, message.data)

    def on_decided(self, message: Decided) -> None:
        self.decision.show(message)
        if not self.steady:
            self.status.set(decision_ms=message.decision_ms)
        if message.kind == WAIT:
            return
        self.transcript.say("robot", message.text)
        if message.kind != PICK and self.live is not None:
            assert message.item is not None  # a question names an item
            self.map.robot_asked(message.kind, self.live.model.world.index(message.item))

    def on_no_evidence(self, message: NoEvidence) -> None:
        self.transcript.say("note", f"“{message.said}” moved nothing: {message.reason}")

    def on_problem(self, message: Problem) -> None:
        self.transcript.say("error", f"{message.source}: {message.message}")

    def on_session_ended(self, message: SessionEnded) -> None:
        self.transcript.say(
            "·",
            f"the session ended ({message.reason}) after {message.steps} steps; ctrl+n starts a new one",
        )
        self.status.set(state="ended")

    # the chat --------------------------------------------------------------------------
    def on_input_submitted(self, event: Input.Submitted) -> None:
        line = event.value.strip()
        event.input.clear()
        if not line:
            return
        if self.live is None or self.live.session.stop_event.is_set():
            self.transcript.say("error", "no session is running: ctrl+n starts one")
            return
        model = self.live.model
        try:
            parse_turn(line, model.commands, model.world)
        except TextInputError as exc:
            self.transcript.say("error", f"{line}: {exc}")
            return
        self.transcript.say("you", line)
        self.live.say(line)

    # keys ------------------------------------------------------------------------------
    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        """Keys are shown but do nothing while a dialog is open, and before a session runs."""
        if action in SESSION_KEYS | {"help"} and isinstance(self.screen, ModalScreen):
            return None
        if action in SESSION_KEYS and self.live is None:
            return None
        return True

    def action_new_trial(self) -> None:
        assert self.live is not None  # check_action disables the session keys until a session runs
        if self.live.session.stop_event.is_set():  # the session ended: start another
            self._open(self.settings)
        else:
            self.live.session.request_new_trial()

    def action_next_layout(self) -> None:
        assert self.live is not None  # check_action disables the session keys until a session runs
        settings, note = next_layout(self.wanted, self.live.model)
        self._switch(settings, note)

    def action_next_policy(self) -> None:
        assert self.live is not None  # check_action disables the session keys until a session runs
        self._switch(*next_policy(self.wanted, self.live.model))

    def action_microphone(self) -> None:
        self._switch(*toggle_microphone(self.wanted))

    def action_feedback(self) -> None:
        assert self.live is not None  # check_action disables the session keys until a session runs

        def chosen(kinds: list[str] | None) -> None:
            assert self.live is not None  # a session, once adopted, is only ever replaced by another
            if kinds is not None and kinds != list(self.live.model.feedback):
                self._switch(*with_feedback(self.wanted, kinds))

        self.push_screen(FeedbackScreen(self.live.model, self.live.model.feedback), chosen)

    def action_help(self) -> None:
        keys: dict[str, list[str]] = {}
        for binding in Binding.make_bindings(self.BINDINGS):
            keys.setdefault(binding.tooltip, []).append(self.get_key_display(binding))
        model = self.live.model if self.live is not None else None
        self.push_screen(HelpScreen([(" / ".join(k), d) for d, k in keys.items()], model))

    async def action_quit(self) -> None:
        self._stop()
        self.exit(0)

    def on_unmount(self) -> None:
        self._stop()

    def _switch(self, settings: SessionSettings | None, note: str) -> None:
        self.transcript.say("·", f"{note}…" if settings is not None else note)
        if settings is not None:
            self._open(settings)


def run_tui(settings: SessionSettings, log: str | None = None) -> int:
    """Open the TUI on ``settings``; a first session that cannot be built raises its error."""
    settings.compile()  # a missing or broken domain, layout or option is reported before the screen opens
    app = DeixisApp(settings, log=log)
    app.run()
    if app.start_error is not None:
        raise app.start_error
    return app.return_code or 0
