"""The session loop: at the domain's rate, gather what every source produced, make one
time update and one measurement update, ask the policy, and carry out its action.

Sources run in threads of their own and hand observations over through a queue, so a
slow source never stalls a step. A trial's interaction begins with its first
observation (the thesis timed trials from the first word, 7.4); from then on the robot
decides at its decision epochs, as the POMDP's actions last: a ``wait`` holds for the
domain's ``actions.wait.duration_s``, a question for its ``duration_s`` and then its
``answer_wait_s`` of listening, cut short by a spoken yes or no; a pick ends the trial and the
next one starts; a trial with no pick after ``timeout_s`` (30 s, thesis 7.4.3) times
out. The session ends after ``trials`` trials, or once every source has reached the
end of its input and the trial under way is decided or timed out.

Every event goes to the listeners (the log, ``--json``, the headless printer, the TUI);
a listener or plugin that raises is reported and dropped, and the session goes on.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from dialog.acting import carry_out, check_action
from dialog.actions import PICK, WAIT, Action
from dialog.filter import BeliefFilter
from dialog.inputs import RunningSource
from dialog.model import DialogModel
from dialog.observation import Observation, answered
from dialog.session.events import event

Listener = Callable[[dict[str, Any]], None]


@dataclass
class LoopStats:
    steps: int = 0
    busy_s: float = 0.0  # time spent inside steps
    elapsed_s: float = 0.0
    decision_s: list[float] = field(default_factory=list)

    @property
    def idle_fraction(self) -> float:
        return 1.0 - self.busy_s / self.elapsed_s if self.elapsed_s > 0 else 1.0

    @property
    def steps_per_s(self) -> float:
        return self.steps / self.elapsed_s if self.elapsed_s > 0 else 0.0


class Session:
    def __init__(
        self,
        model: DialogModel,
        policy: Any,
        sources: Sequence[RunningSource],
        listeners: Sequence[Listener] = (),
        *,
        rate_hz: float | None = None,
        trials: int | None = None,
        timeout_s: float = 30.0,
        clock: Callable[[], float] | None = None,
        settings: dict[str, Any] | None = None,
    ):
        self.model, self.policy, self.sources = model, policy, list(sources)
        self.listeners = list(listeners)
        self.rate_hz = rate_hz or model.domain.rate_hz
        self.trials, self.timeout_s = trials, timeout_s
        self._t0 = time.monotonic()
        self.clock = clock or (lambda: time.monotonic() - self._t0)
        self.settings = settings or {}
        self.filter = BeliefFilter(model)
        self.inbox: queue.SimpleQueue[Observation] = queue.SimpleQueue()
        self.stop_event = threading.Event()
        self.stats = LoopStats()
        self.trial = 0
        self.trial_start = 0.0
        self.trial_observed = False
        self.busy_until = 0.0
        self.trials_done = 0
        self._threads: list[threading.Thread] = []
        self._new_trial = threading.Event()
        self.listening_after: float | None = None  # when the question ended, while its answer is awaited
        self.end_reason = "stopped"

    def request_new_trial(self) -> None:
        """Abandon the trial under way at the next step and start a new one (thread-safe)."""
        self._new_trial.set()

    def stop(self) -> None:
        """End the session at the next step (thread-safe)."""
        self.stop_event.set()

    # events -------------------------------------------------------------------
    def emit(self, record: dict[str, Any]) -> None:
        for listener in list(self.listeners):
            try:
                listener(record)
            except Exception as exc:  # a broken listener must not end the session
                self.listeners.remove(listener)
                self.emit(
                    event(
                        "error",
                        source=getattr(listener, "__name__", repr(listener)),
                        message=f"listener raised {exc!r}; removed",
                        t=self.clock(),
                    )
                )

    def error(self, source: str, message: str) -> None:
        self.emit(event("error", source=source, message=message, t=round(self.clock(), 6)))

    # sources --------------------------------------------------------------------
    def _run_source(self, source: RunningSource) -> None:
        try:
            source.run(self.inbox.put, self.stop_event)
        except Exception as exc:  # a source's failure is reported; the others go on
            self.error(source.name or type(source).__name__, f"stopped: {exc}")

    def _start_sources(self) -> None:
        for source in self.sources:
            thread = threading.Thread(
                target=self._run_source, args=(source,), name=f"source-{source.name}", daemon=True
            )
            thread.start()
            self._threads.append(thread)

    def _sources_done(self) -> bool:
        return all(not t.is_alive() for t in self._threads)

    def _tell_sources(self, method: str, *args: Any) -> None:
        for source in self.sources:
            try:
                getattr(source, method)(*args)
            except Exception as exc:
                self.error(source.name or type(source).__name__, f"{method} raised {exc!r}")

    # trials ---------------------------------------------------------------------
    def _start_trial(self, now: float) -> None:
        self.trial += 1
        self.trial_start, self.trial_observed, self.busy_until = now, False, now
        self.listening_after = None
        self.filter.reset()
        self.emit(event("trial", trial=self.trial, status="started", t=round(now, 6)))
        self._tell_sources("trial_started", self.trial, now)

    def _end_trial(self, now: float, status: str, item: int | None) -> None:
        ids = self.model.item_ids
        self.emit(
            event(
                "trial",
                trial=self.trial,
                status=status,
                item=None if item is None else ids[item],
                t=round(now, 6),
                duration_s=round(now - self.trial_start, 6),
            )
        )
        self.trials_done += 1

    # one step -------------------------------------------------------------------
    def _drain(self) -> list[Observation]:
        observations = []
        while True:
            try:
                observations.append(self.inbox.get_nowait())
            except queue.Empty:
                return observations

    def step(self, now: float) -> None:
        """One step of the loop at time ``now`` (seconds since the session started)."""
        if self._new_trial.is_set():
            self._new_trial.clear()
            self._end_trial(now, "abandoned", None)
            self._start_trial(now)
        observations = self._drain()
        self.stats.steps += 1
        step = self.stats.steps
        for obs in observations:
            self.emit(event("observation", step=step, t=round(now, 6), observation=obs.to_json()))
        if observations and not self.trial_observed:
            self.trial_observed, self.trial_start = True, now
        result = self.filter.step(observations, now)
        for err in result.errors:
            self.error(err.source, err.message)
        for obs in result.ignored:
            self.error(obs.source or "input", f"no modality reads observations of kind {obs.kind!r}; ignored")
        self.emit(event("belief", step=step, trial=self.trial, t=round(now, 6), belief=result.belief.as_dict()))
        record = {"step": step, "time": now, "belief": result.belief, "observations": observations, "action": None}
        trial = self.trial
        if self.listening_after is not None and answered(observations, self.model.world):
            # the answer came (even while the question was still being asked): decide once it is over
            self.busy_until, self.listening_after = max(now, self.listening_after), None
        if self.trial_observed and now >= self.busy_until:  # the robot acts once addressed
            record["action"] = self._decide(now, step)
        if self.trial == trial and self.trial_observed and now - self.trial_start >= self.timeout_s:
            self._end_trial(now, "timeout", None)
            self._next_trial_or_stop(now)
        for failure in self.model.registry.notify("step_completed", session=self, step=record):
            self.error(failure.plugin, failure.message)

    def _decide(self, now: float, step: int) -> Action:
        started = time.perf_counter()
        try:
            decision = self.policy.decide(self.filter.belief, self.filter.context(now))
            check_action(self.model, decision.action)
        except Exception as exc:  # a policy's bug: report it and wait (one wait, not every tick)
            self.error("policy", f"{exc!r}; waiting")
            self._perform(Action(WAIT), now)
            return Action(WAIT)
        elapsed = time.perf_counter() - started
        self.stats.decision_s.append(elapsed)
        action = decision.action
        text = self._perform(action, now)
        values = None if decision.values is None else {k: round(v, 6) for k, v in decision.values.items()}
        self.emit(
            event(
                "action",
                step=step,
                trial=self.trial,
                t=round(now, 6),
                action=action.to_json(self.model.item_ids),
                text=text,
                values=values,
                decision_ms=round(elapsed * 1000, 4),
            )
        )
        if action.kind == PICK:
            self._end_trial(now, "picked", action.item)
            self._next_trial_or_stop(now)
        return action

    def _perform(self, action: Action, now: float) -> str:
        """Carry out an action (``dialog.acting``) and time it; return its line of text."""
        if action.kind == WAIT:
            self.busy_until = now + self.model.domain.actions.wait.duration_s
            return carry_out(self.model, self.filter, action, now)
        try:
            text = carry_out(self.model, self.filter, action, now, perform=True)
        except Exception as exc:  # the feedback plugin failed: the question stays a line of text
            self.error(action.kind, f"perform raised {exc!r}")
            text = carry_out(self.model, self.filter, action, now)
        if action.is_question:
            feedback = self.model.feedback[action.kind]
            self.listening_after = now + feedback.duration_s
            self.busy_until = self.listening_after + feedback.answer_wait_s
        self._tell_sources("robot_acted", action, text, now)
        return text

    def _next_trial_or_stop(self, now: float) -> None:
        if self.trials is not None and self.trials_done >= self.trials:
            self.end_reason = "trials"
            self.stop_event.set()
            return
        self._start_trial(now)

    # the loop -------------------------------------------------------------------
    def run(self) -> LoopStats:
        period = 1.0 / self.rate_hz
        self.emit(event("session", t=0.0, **self.settings))
        for failure in self.model.registry.notify("session_started", session=self):
            self.error(failure.plugin, failure.message)
        self._start_trial(self.clock())
        self._start_sources()
        next_tick = self.clock()
        reason = "stopped"
        try:
            while not self.stop_event.is_set():
                now = self.clock()
                began = time.perf_counter()
                self.step(now)
                self.stats.busy_s += time.perf_counter() - began
                self.stats.elapsed_s = self.clock()
                if self.stop_event.is_set():
                    reason = self.end_reason
                    break
                if self._sources_done() and self.inbox.empty() and not self.trial_observed:
                    reason = "end of input"
                    break
                next_tick += period
                delay = next_tick - self.clock()
                if delay > 0:
                    time.sleep(delay)
                else:
                    next_tick = self.clock()  # fell behind: do not try to catch up in a burst
        except KeyboardInterrupt:
            reason = "interrupted"
        finally:
            self.stop_event.set()
            self.stats.elapsed_s = self.clock()
            self.emit(
                event(
                    "end",
                    reason=reason,
                    t=round(self.clock(), 6),
                    steps=self.stats.steps,
                    idle_fraction=round(self.stats.idle_fraction, 4),
                )
            )
        return self.stats
