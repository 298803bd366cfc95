"""The session loop: at the domain's rate, gather what every source produced, make one
time update and one measurement update (or, for what arrives after a period's step, a
measurement update alone), and let the robot decide when the rules of a turn
(``dialog.turns``) say it may.

Sources run in threads of their own and hand observations over through a queue, so a
slow source never stalls a step; a source that can be polled (the simulated person) is
asked in the step instead, so that its observations land in the step they belong to.

There is one time update per tick period (1 / ``rate_hz``), whatever arrives: a sticky
transition drifts as the clock says. When every source runs in a thread, a period's step runs
as soon as its first observation arrives instead of at the period's end, and an observation
that arrives after that step, within the same period, is taken in at once by a step of its
own that is a measurement update alone (``time_update`` false in its ``belief`` event), so a
recognised word reaches the belief within the time of a step. With a polled source the
steps stay on the tick grid, as the simulator's do (docs/session.md). The
robot plans with the sensors its sources have (``dialog.sensors``): in a chat it waits for
the person's turns, with a streaming source it decides at its decision epochs.

A trial's interaction begins with its first observation; a pick ends the trial once it is
carried out and the next one starts; a trial times out only if the session has a
``timeout_s`` (the studies' 30 s; an interactive session has none). The session ends
after ``trials`` trials, or once every source has reached the end of its input and the
robot has acted on everything it heard.

Every event goes to the listeners (the log, ``--json``, the headless printer, the TUI);
a listener or plugin that raises is reported and dropped, and the session goes on. A
plugin call (a modality, the transition, the policy's ``decide``, a feedback kind's
``perform``) that takes longer than ``plugin_budget_s`` (one step period, but at least
``MIN_PLUGIN_BUDGET_S``, by default) is abandoned and its plugin disabled, so the loop keeps
its rate; a session whose policy is taken out so has no robot to decide, and stops (its
``end_reason`` names the policy, and ``deixis run`` exits 1). A
listener marked ``essential`` (the log) that fails stops the session instead
(``end_reason`` says why), and a dropped listener is also reported on standard error, so
that no printer is ever lost silently.
"""

from __future__ import annotations

import queue
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from dialog.actions import PICK
from dialog.evidence import moved_nothing, no_evidence_reason, said
from dialog.filter import BeliefFilter
from dialog.hookspecs import StepRecord
from dialog.inputs import RunningSource
from dialog.model import DialogModel
from dialog.observation import Observation, unusable
from dialog.sensors import Sensors
from dialog.session.events import event
from dialog.turns import Floor, Handovers, TurnRules, decide_and_act, heard_in

Listener = Callable[[dict[str, Any]], None]

# A built-in likelihood takes well under a millisecond, but a busy machine can keep its thread
# waiting longer than a 71 ms step, or 250 ms (seen in CI: PVD's response, then its language,
# disabled for the rest of a TUI session by one such wait; the garbage collector's pauses are
# not counted, ``dialog.guard``). Half a second stalls the loop once for a plugin that hangs,
# which a person barely notices; a modality lost for the session costs far more.
MIN_PLUGIN_BUDGET_S = 0.5


@dataclass
class LoopStats:
    steps: int = 0
    periods: int = 0  # the steps that made their period's time update (the others: a measurement update alone)
    busy_s: float = 0.0  # time spent inside steps
    elapsed_s: float = 0.0
    decision_s: list[float] = field(default_factory=list)

    @property
    def idle_fraction(self) -> float:
        return 1.0 - self.busy_s / self.elapsed_s if self.elapsed_s > 0 else 1.0

    @property
    def steps_per_s(self) -> float:
        return self.steps / self.elapsed_s if self.elapsed_s > 0 else 0.0

    @property
    def periods_per_s(self) -> float:
        """Time updates a second: the domain's ``rate_hz`` unless the loop falls behind. The first
        period begins at the start, so the rate counts those after it (a 0.15 s session at 14 Hz
        holds three periods: 13 a second, where counting the first made it 20)."""
        return max(self.periods - 1, 0) / self.elapsed_s if self.elapsed_s > 0 else 0.0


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
        timeout_s: float | None = None,
        clock: Callable[[], float] | None = None,
        settings: dict[str, Any] | None = None,
        sensors: Sensors | None = None,
        plugin_budget_s: float | None = None,
        policy_for: Callable[[Sensors], Any] | None = None,
    ):
        self.model, self.policy, self.sources = model, policy, list(sources)
        self.listeners = list(listeners)
        self.rate_hz = rate_hz or model.domain.rate_hz
        # a plugin call that takes longer than a step is abandoned and its plugin disabled (dialog.guard)
        model.faults.budget_s = plugin_budget_s or max(1.0 / self.rate_hz, MIN_PLUGIN_BUDGET_S)
        self.trials = trials
        self.policy_for = policy_for  # the policy for other sensors (a source redeclared what it delivers)
        self._redeclared = threading.Event()
        self.sensors = sensors or Sensors.of(model, [s.delivers for s in self.sources])
        self.rules = TurnRules.of(model, self.sensors, timeout_s)
        self._t0 = time.monotonic()
        self.clock = clock or (lambda: time.monotonic() - self._t0)
        self.settings = settings or {}
        self.filter = BeliefFilter(model, sensors=self.sensors)
        self.inbox: queue.SimpleQueue[tuple[Observation, ...]] = queue.SimpleQueue()
        self._arrived = threading.Event()  # set by every observation a source hands over
        self.stop_event = threading.Event()
        self.stats = LoopStats()
        self.trial = 0
        self.floor = Floor(self.rules, 0.0)
        self.trials_done = 0
        self.handovers = Handovers(model)  # picks so far: the next trial's prior (context models)
        self._threads: list[threading.Thread] = []
        self._new_trial = threading.Event()
        self._turn_offered = True
        self.end_reason = "stopped"
        self.lost_listeners: list[str] = []  # listeners that raised and were dropped (a front end exits non-zero)
        self.lost_policy: str | None = None  # the policy taken out (it overran its budget): the session stopped
        self._disabled_told: set[str] = set()  # the plugins taken out whose ``disabled`` event is out

    @property
    def timeout_s(self) -> float | None:
        return self.rules.timeout_s

    def redeclared(self) -> None:
        """A source changed what it delivers: replan with the new sensors at the next step (thread-safe)."""
        self._redeclared.set()

    def _replan(self, now: float) -> None:
        """Plan with the sensors the sources declare now: new rules of a turn, filter and policy."""
        sensors = Sensors.of(self.model, [s.delivers for s in self.sources])
        if sensors == self.sensors or self.policy_for is None:
            return
        try:
            policy = self.policy_for(sensors)
        except Exception as exc:  # a policy that cannot plan for them (a solved file): keep the old one
            self.error("policy", f"cannot plan for the new sensors ({sensors.describe()}): {exc}")
            return
        self.sensors, self.policy = sensors, policy
        self.rules = self.floor.rules = TurnRules.of(self.model, sensors, self.rules.timeout_s)
        self.filter.use_sensors(sensors)
        self.emit(event("sensors", t=round(now, 6), sensors=sensors.to_json()))

    def request_new_trial(self) -> None:
        """Abandon the trial under way at the next step and start a new one (thread-safe)."""
        self._new_trial.set()

    def stop(self) -> None:
        """End the session at the next step (thread-safe)."""
        self.stop_event.set()
        self._arrived.set()  # a loop waiting for an observation wakes up to stop

    # events -------------------------------------------------------------------
    def emit(self, record: dict[str, Any]) -> None:
        for listener in list(self.listeners):
            try:
                listener(record)
            except Exception as exc:  # a broken listener must not end the session, unless it is the log
                self.listeners.remove(listener)
                name = getattr(listener, "__name__", repr(listener))
                self.lost_listeners.append(name)
                if getattr(listener, "essential", False):
                    self.end_reason = f"{name} failed: {exc}"
                    self.stop_event.set()
                    message = f"{exc}; the session stops"
                else:
                    message = f"listener raised {exc!r}; removed"
                print(f"deixis: {name}: {message}", file=sys.stderr)
                self.emit(event("error", source=name, message=message, t=round(self.clock(), 6)))

    def error(self, source: str, message: str) -> None:
        self.emit(event("error", source=source, message=message, t=round(self.clock(), 6)))

    def _tell_disabled(self, now: float) -> None:
        """A ``disabled`` event for each plugin taken out since the last (``dialog.guard``): replay
        takes it out there too, as a plugin that overran its budget may not overrun it again."""
        disabled = self.model.faults.disabled
        if len(disabled) == len(self._disabled_told):  # every step asks: nothing new, almost always
            return
        for name, fault in list(disabled.items()):
            if name not in self._disabled_told:
                self._disabled_told.add(name)
                self.emit(event("disabled", plugin=name, reason=fault.problem, t=round(now, 6)))

    # sources --------------------------------------------------------------------
    def _hand_over(self, *observations: Observation) -> None:
        """What a source's thread calls with its observations: queue them, as one, and wake the
        loop; the observations of one call (a chat turn's words and gesture) reach one step."""
        self.inbox.put(observations)
        self._arrived.set()

    def _run_source(self, source: RunningSource) -> None:
        try:
            source.run(self._hand_over, self.stop_event)
        except Exception as exc:  # a source's failure is reported; the others go on
            self.error(source.name or type(source).__name__, f"stopped: {exc}")

    def _start_sources(self) -> None:
        for source in self.sources:
            if source.polled:
                continue
            thread = threading.Thread(
                target=self._run_source, args=(source,), name=f"source-{source.name}", daemon=True
            )
            thread.start()
            self._threads.append(thread)

    def _sources_done(self) -> bool:
        return not any(s.polled for s in self.sources) and all(not t.is_alive() for t in self._threads)

    def _tell_sources(self, method: str, *args: Any) -> None:
        for source in self.sources:
            try:
                getattr(source, method)(*args)
            except Exception as exc:
                self.error(source.name or type(source).__name__, f"{method} raised {exc!r}")

    # trials ---------------------------------------------------------------------
    def _start_trial(self, now: float) -> None:
        self.trial += 1
        self.floor = Floor(self.rules, now)
        prior, which = self.handovers.prior()
        self.filter.reset(prior)
        self.emit(event("trial", trial=self.trial, status="started", t=round(now, 6), prior=which))
        for source, message in self.model.faults.drain():
            self.error(source, message)
        self._tell_disabled(now)
        self._tell_sources("trial_started", self.trial, now)
        self._turn_offered = False

    def _end_trial(self, now: float, status: str, item: int | None) -> None:
        ids = self.model.item_ids
        began = self.floor.addressed_at if self.floor.addressed_at is not None else self.floor.started
        self.emit(
            event(
                "trial",
                trial=self.trial,
                status=status,
                item=None if item is None else ids[item],
                t=round(now, 6),
                duration_s=round(now - began, 6),
            )
        )
        self.trials_done += 1

    # one step -------------------------------------------------------------------
    def _gather(self, now: float) -> list[Observation]:
        observations = []
        for source in self.sources:
            if source.polled:
                try:
                    observations.extend(source.poll(now))
                except Exception as exc:
                    self.error(source.name or type(source).__name__, f"poll raised {exc!r}")
        while True:
            try:
                observations.extend(self.inbox.get_nowait())
            except queue.Empty:
                break
        usable = []
        for obs in observations:  # a garbled observation from a source is refused at the door, by name
            problem = unusable(obs) if isinstance(obs, Observation) else f"{obs!r} is not an Observation"
            if problem:
                self.error(getattr(obs, "source", "") or "input", f"an observation was ignored: {problem}")
            else:
                usable.append(obs)
        return usable

    def step(self, now: float, time_update: bool = True) -> None:
        """One step of the loop at time ``now`` (seconds since the session started); without
        ``time_update``, a measurement update of what arrived since the period's step."""
        if self._redeclared.is_set():
            self._redeclared.clear()
            self._replan(now)
        if self._new_trial.is_set():
            self._new_trial.clear()
            self._end_trial(now, "abandoned", None)
            self._start_trial(now)
        observations = self._gather(now)
        self.stats.steps += 1
        self.stats.periods += time_update
        step = self.stats.steps
        for obs in observations:
            self.emit(event("observation", step=step, t=round(now, 6), observation=obs.to_json()))
        result = self.filter.step(observations, now, time_update=time_update)
        for err in result.errors:
            self.error(err.source, err.message)
        self._tell_disabled(now)
        told = moved_nothing(result)
        heard = heard_in(result, self.model.world)
        for obs in result.ignored:
            if obs not in told:
                self.error(obs.source or "input", f"no modality reads observations of kind {obs.kind!r}; ignored")
        for obs in told:
            # read in the question pending when it was made, as the filter read it (docs/model.md §5d)
            reason = no_evidence_reason(obs, self.model, self.filter.context_for(obs, now), taken=obs in heard)
            observation = obs.to_json()
            self.emit(
                event("no_evidence", step=step, t=round(now, 6), observation=observation, said=said(obs), reason=reason)
            )
        belief = event("belief", step=step, trial=self.trial, t=round(now, 6), belief=result.belief.as_dict())
        if not time_update:
            belief["time_update"] = False
        self.emit(belief)
        record: StepRecord = {
            "step": step,
            "time": now,
            "belief": result.belief,
            "observations": observations,
            "action": None,
            "time_update": time_update,
        }
        self.floor.heard(heard, now, self.model.world)
        if self.floor.may_decide(now):
            record["action"] = self._decide(now, step)
        elif observations and not heard:  # nothing understood: the person goes on
            self._turn_offered = False
        if not self._turn_offered and self.floor.picked is None and now >= self.floor.action_end:
            self._turn_offered = True
            self._tell_sources("person_turn", now)
        ended = self.floor.ended(now)
        if ended:
            if ended == "picked" and self.floor.picked is not None:
                self.handovers.handed(self.floor.picked)
            self._end_trial(now, ended, self.floor.picked)
            self._next_trial_or_stop(now)
        for failure in self.model.registry.notify("step_completed", session=self, step=record):
            self.error(failure.plugin, failure.message)

    def _decide(self, now: float, step: int):
        act = decide_and_act(self.model, self.filter, self.policy, self.floor, now, perform=True)
        for source, message in act.errors:
            self.error(source, message)
        self._tell_disabled(now)
        self.stats.decision_s.append(act.decision_s)
        values = None if act.values is None else {k: round(v, 6) for k, v in act.values.items()}
        self.emit(
            event(
                "action",
                step=step,
                trial=self.trial,
                t=round(now, 6),
                action=act.action.to_json(self.model.item_ids),
                text=act.text,
                values=values,
                decision_ms=round(act.decision_s * 1000, 4),
                waiting_for=self.floor.waiting_for(),
            )
        )
        self._turn_offered = act.action.kind == PICK  # a pick's trial ends; the next trial offers the turn
        self._tell_sources("robot_acted", act.action, act.text, now)
        who = getattr(self.policy, "made_by", "policy")
        if who in self.model.faults.disabled:  # it overran its budget: no robot decides any more
            self.lost_policy = who
            self.end_reason = f"{who}: {self.model.faults.disabled[who].problem}; the session stops"
            self.stop_event.set()
        return act.action

    def _next_trial_or_stop(self, now: float) -> None:
        if self.trials is not None and self.trials_done >= self.trials:
            self.end_reason = "trials"
            self.stop_event.set()
            return
        self._start_trial(now)

    def _input_over(self, now: float) -> bool:
        """Every source has ended and the robot has acted on all it heard."""
        if not self._sources_done() or not self.inbox.empty():
            return False
        return not self.floor.addressed or (self.floor.picked is None and self.floor.responded(now))

    # the loop -------------------------------------------------------------------
    def _wait_for_step(self, period_start: float, period_end: float, early: bool) -> bool:
        """Wait for the next step. True when it is the next period's, with the period's time
        update: at ``period_end``, or, when ``early``, at the first observation queued from
        ``period_start`` on. False when an observation is queued before ``period_start`` (the
        last step ran early, in the period before): it is taken in at once, by a measurement
        update alone, and the period's time update waits for the period."""
        if not early:
            time.sleep(max(0.0, period_end - self.clock()))
            return True
        if self._wait_for_arrival(period_start):
            return False
        self._wait_for_arrival(period_end)
        return True

    def _wait_for_arrival(self, until: float) -> bool:
        """Wait until an observation is queued or the session stops (True), or until ``until`` (False)."""
        while (left := until - self.clock()) > 0:
            if not self.inbox.empty() or self.stop_event.is_set():
                return True
            self._arrived.clear()
            if self.inbox.empty():  # nothing came between the check and the clear
                self._arrived.wait(left)
        return False

    def run(self) -> LoopStats:
        period = 1.0 / self.rate_hz
        self.emit(event("session", t=0.0, **self.settings))
        for failure in self.model.registry.notify("session_started", session=self):
            self.error(failure.plugin, failure.message)
        self._start_trial(self.clock())
        self._start_sources()
        next_tick = period_start = self.clock()
        early = not any(s.polled for s in self.sources)  # a period's step may run at its first arrival
        time_update = True  # the next step is its period's first
        reason = "stopped"
        try:
            while not self.stop_event.is_set():
                now = self.clock()
                began = time.perf_counter()
                self.step(now, time_update)
                self.stats.busy_s += time.perf_counter() - began
                self.stats.elapsed_s = self.clock()
                if self.stop_event.is_set():
                    break
                if self._input_over(now):
                    reason = self.end_reason = "end of input"
                    break
                if time_update:
                    period_start, next_tick = next_tick, next_tick + period
                    if self.clock() >= next_tick:
                        next_tick = self.clock()  # fell behind: do not try to catch up in a burst
                        continue
                time_update = self._wait_for_step(period_start, next_tick, early)
        except KeyboardInterrupt:
            reason = self.end_reason = "interrupted"
        finally:
            if self.stop_event.is_set() and reason == "stopped":
                reason = self.end_reason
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
