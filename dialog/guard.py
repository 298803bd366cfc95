"""Calls into plugins, guarded the same way on every path: the filter, the planner, the simulator.

A modality or transition that raises, returns something unusable (the wrong shape, NaN,
a negative likelihood) or, in a live session, takes longer than its time budget is
named once, taken out of the filter and the planner alike for the rest of the session,
and the session goes on. ``PluginFaults`` lives on the compiled ``DialogModel``, so
everything that uses one model (a session's filter and policy, a simulator worker's
trials) shares what it knows; each loop reports the faults as they are found
(``drain``): an ``error`` event, a line of ``deixis script``, a count in ``deixis simulate``.

The time budget applies where the clock is real (``deixis run``, the TUI): a call runs
on a helper thread and the loop waits for it at most ``budget_s``; a call that overruns
is abandoned (Python cannot stop it; its result, when it comes, is dropped), reported with
how long it was allowed, and its plugin is disabled, so the loop keeps its rate. Batch
commands (scripts, simulations, replay) have no budget and call plugins directly.

Guarded calls nest: a policy's ``decide`` runs on a helper and calls modalities through the
guard again, each on a helper one level deeper. A nested call that overruns is named itself, and
the time its caller waited on it is not the caller's: a slow modality is named, not the policy
that called it. A nested call that ends in time is the caller's own time, so a ``decide`` making
many quick calls is still held to its budget (``_waited`` gives the bound, for one level of
nesting). A call is nested when it is made on the helper thread its caller runs on (the guard
finds the caller through ``threading.local``): a guarded call a plugin makes from a thread of its
own is timed as a top-level call, within its own budget on a helper of its own, and the caller's
wait on it is the caller's own time.
"""

from __future__ import annotations

import gc
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any


class PluginFault(Exception):
    """A guarded call failed; the message says how (the caller decides what comes of it: ``PluginFaults``)."""


class PluginOverrun(PluginFault):
    """A guarded call took longer than its budget (it was abandoned)."""


TAKEN_OUT = {  # what of a component of each kind a fault takes out of the session
    "modality": "modality",
    "transition": "transition",
    "policy": "policy",
    "feedback": "its perform",  # its questions stay their line of text
    "behaviour": "its simulated observations",
}


@dataclass(frozen=True)
class Fault:
    """One plugin fault, as found: what failed (``kind``, a key of ``TAKEN_OUT``; ``name``, the key
    the guard knows it by), who a summary line names (``label``: the component and its plugin),
    how (``problem``), whether it is out for the rest of the session (``disabled``; a policy that
    failed once is asked again, the robot having waited) and, in a simulation, the trial it was
    first found in. Its lines are formatted here, in one place."""

    kind: str
    name: str
    label: str
    problem: str
    disabled: bool = True
    trial: int | None = None

    @property
    def message(self) -> str:
        """What happened and what came of it (the line's text after the label): the loops report it
        with the fault's ``name`` (``drain``), ``line`` puts the label before it."""
        if self.disabled:
            then = f"; {TAKEN_OUT.get(self.kind, self.kind)} disabled"
        elif self.kind == "policy":
            then = "; the robot waits instead"
        else:  # an error the guard did not make (``found_fault``): as it was said
            then = ""
        found = "" if self.trial is None else f" (from trial {self.trial})"
        return f"{self.problem}{then}{found}"

    @property
    def line(self) -> str:
        """The line ``deixis simulate`` and ``deixis study`` print for it."""
        after = "; the trials after it ran without it" if self.disabled and self.trial is not None else ""
        return f"{self.label}: {self.message}{after}"


def note_faults(noted: dict[str, Fault], faults: PluginFaults, errors, trial: int) -> None:
    """Add to ``noted`` the first fault of each source among a simulated trial's ``errors``
    ((source, message) pairs), found in ``trial``."""
    for source, message in errors:
        if source not in noted:
            noted[source] = found_fault(faults, source, message, trial)


def found_fault(faults: PluginFaults, source: str, message: str, trial: int | None = None) -> Fault:
    """The record of what a loop reported as ``(source, message)``, found in ``trial``: the guard's,
    or, for an error it did not make (an observation the filter ignored), one that keeps it as said."""
    fault = faults.found.get(source) or Fault("error", source, source, message, disabled=False)
    return replace(fault, trial=trial)


@dataclass
class PluginFaults:
    """The plugins taken out of a model's session, why, and what has not been reported yet.

    Faults are keyed by the name the guard's callers look a component up by: a modality's or a
    transition's own name (the filter and the planner ask by it, and a log's ``disabled`` event
    carries it), a policy by its ``made_by``, a feedback kind by its ``component_label``, a simulated
    behaviour by ``PLUGIN: simulated MODALITY`` (so that no two kinds share a key). Each is a
    ``Fault``, which names it fully."""

    budget_s: float | None = None  # per call, in a live session; None: no budget
    registry: Any = field(default=None, repr=False)  # the model's, for the labels of modalities and transitions
    disabled: dict[str, Fault] = field(default_factory=dict)
    found: dict[str, Fault] = field(default_factory=dict)  # every fault by its key, the first of each
    _new: list[Fault] = field(default_factory=list)
    _watchdogs: dict[int, _Watchdog] = field(default_factory=dict, repr=False)  # by nesting depth
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def disable(self, name: str, problem: str, what: str = "modality") -> None:
        """Take ``name``, a component of kind ``what`` (a key of ``TAKEN_OUT``), out of the session, once, with the reason."""
        with self._lock:
            if name in self.disabled:
                return
            fault = Fault(what, name, self._label(what, name), problem)
            self.disabled[name] = fault
            self.found.setdefault(name, fault)
            self._new.append(fault)

    def report(self, name: str, problem: str, what: str = "policy") -> None:
        """A fault of ``name`` that leaves it in (a policy's decision that failed): reported each time."""
        with self._lock:
            fault = Fault(what, name, self._label(what, name), problem, disabled=False)
            self.found.setdefault(name, fault)
            self._new.append(fault)

    def drain(self) -> list[tuple[str, str]]:
        """The faults found since the last call, as (name, message) pairs, each once."""
        with self._lock:
            new, self._new = self._new, []
        return [(fault.name, fault.message) for fault in new]

    def _label(self, kind: str, name: str) -> str:
        """Who a summary line names for the component of ``kind`` the guard knows as ``name``.
        A simulated behaviour's key, ``PLUGIN: simulated MODALITY``, begins with a plugin's name,
        so it is said to be one (``plugin deixis-nod: simulated nod``, as the loader's lines name
        plugins); a modality or a transition is named with the plugin that provides it. A policy's
        key (its ``made_by``, ``solver 'NAME' (plugin PLUGIN)``) and a feedback kind's (its
        ``component_label``) are made as labels by their callers, since the guard alone could not
        tell which plugin made a policy."""
        if kind == "behaviour":
            return f"plugin {name}"
        if kind in ("modality", "transition") and self.registry is not None:
            from dialog.model import component_label  # dialog.model imports this module

            return component_label(self.registry, kind, name)
        return name  # a policy's ``made_by`` and a feedback kind's key are labels already

    def call(self, name: str, fn: Callable[..., Any], *args: Any) -> Any:
        """``fn(*args)``, within the budget when there is one; ``PluginFault`` when it raises or
        overruns, or at once, without calling it, when ``name`` is disabled: a plugin taken out is
        out of every path, and a caller that calls a slow one again is not excused its overrun
        again (each nested overrun extends the caller's deadline, ``_waited``)."""
        if name in self.disabled:
            raise PluginFault("was not called: it is disabled")
        if self.budget_s is None:
            try:
                return fn(*args)
            except Exception as exc:  # a plugin's bug: the caller disables it
                raise PluginFault(f"raised {exc!r}") from None
        depth = getattr(_on_helper, "depth", 0)  # a guarded call made inside one goes one helper deeper
        with self._lock:
            watchdog = self._watchdogs.get(depth) or self._watchdogs.setdefault(depth, _Watchdog(depth + 1))
        return watchdog.run(fn, args, self.budget_s)


class _Call:
    """One guarded call on a helper: whether it is done and how, and the guarded calls it makes
    (nested) that are still open or that overran. Its waiter and the helper it runs on (where the
    nested calls' waiters run) share it: every field is read and written under ``changed``."""

    def __init__(self) -> None:
        self.changed = threading.Condition()
        self.done = False
        self.outcome: tuple[bool, Any] | None = None
        self.nested_since: float | None = None  # when the nested call under way began (they are made on
        # the helper's thread, so one at a time)
        self.excused = 0.0  # the seconds waited on nested calls that overran (they are blamed, not this one)

    def finish(self, ok: bool, value: Any) -> None:
        with self.changed:
            self.done, self.outcome = True, (ok, value)
            self.changed.notify_all()

    def nested_began(self, at: float) -> None:
        with self.changed:
            self.nested_since = at

    def nested_ended(self, excused: float) -> None:
        """The nested call is over; ``excused``: the seconds waited on it, when it overran, less the
        collector's pauses meanwhile (this call's deadline excuses those already)."""
        with self.changed:
            self.nested_since = None
            self.excused += excused
            self.changed.notify_all()


_on_helper = threading.local()  # on a helper thread: its ``depth`` and the ``_Call`` it runs


class _Watchdog:
    """Runs calls on helper threads (of nesting ``depth``) and waits for each at most its budget."""

    def __init__(self, depth: int = 1) -> None:
        self.depth = depth
        self._idle: list[queue.SimpleQueue] = []  # the requests of each helper that waits for a call
        self._collections = _collections()
        self._lock = threading.Lock()

    def _helper(self) -> queue.SimpleQueue:
        """An idle helper's requests, or a fresh helper's: a call never queues behind another (two
        threads calling at once, or a plugin's own thread calling while the plugin's call runs)."""
        with self._lock:
            if self._idle:
                return self._idle.pop()
        requests: queue.SimpleQueue = queue.SimpleQueue()
        threading.Thread(target=_serve, args=(requests, self.depth), name="plugin-watchdog", daemon=True).start()
        return requests

    def run(self, fn: Callable[..., Any], args: tuple, budget_s: float) -> Any:
        requests = self._helper()
        call = _Call()
        collected = self._collections.seconds
        caller: _Call | None = getattr(_on_helper, "call", None)  # the guarded call this one is made in, if any
        began = time.perf_counter()
        if caller is not None:
            caller.nested_began(began)
        requests.put((fn, args, call))
        in_time = False
        try:
            in_time = _waited(call, budget_s, self._collections, collected)
        finally:
            if caller is not None:
                paused = self._collections.seconds - collected
                caller.nested_ended(0.0 if in_time else max(0.0, time.perf_counter() - began - paused))
        if not in_time:
            requests.put(None)  # the helper stops once the call it is stuck in returns
            raise PluginOverrun(f"took longer than its {budget_s * 1000:.0f} ms budget per call")
        with self._lock:
            self._idle.append(requests)
        ok, value = call.outcome  # type: ignore[misc]
        if not ok:
            raise PluginFault(f"raised {value!r}")
        return value


def _waited(call: _Call, budget_s: float, collections: _Collections, collected: float) -> bool:
    """Whether ``call`` was done within ``budget_s`` of its own time. Not its own: the cyclic garbage
    collector's pauses meanwhile (which stop every thread, and can outlast a step in a large
    process), and the waits on the guarded calls it made that overran (less the pauses meanwhile,
    counted once; each takes its plugin out, and the guard runs no call of a disabled plugin). A
    nested call still open at the deadline is waited for (it ends, in time or abandoned, by its own
    bound): were it to overrun, it would be the one to blame. A nested call that ended in time is
    the caller's own time: a ``decide`` that makes many quick calls is judged by all of them, and
    one begun after the deadline is not waited for. So, with one level of nesting (nested calls
    that make no guarded calls themselves, each abandoned by ``budget_s`` plus the pauses), a call
    is abandoned by ``(2 + m) × budget_s`` plus the collector's pauses, ``m`` the nested calls that
    overran (docs/reliability.md). Deeper, each nested call's own bound takes the place of
    ``budget_s`` in its term."""
    began = time.perf_counter()
    with call.changed:
        while not call.done:
            deadline = began + budget_s + (collections.seconds - collected) + call.excused
            now = time.perf_counter()
            if now < deadline:
                call.changed.wait(deadline - now)
            elif call.nested_since is not None and call.nested_since < deadline:
                call.changed.wait(budget_s)  # it ends, in time or abandoned, by its own bound
            else:
                return False
    return True


class _Collections:
    """The seconds the cyclic garbage collector has run in this process (``gc.callbacks``: two clock reads a collection)."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self._began = 0.0
        gc.callbacks.append(self._timed)

    def _timed(self, phase: str, info: dict) -> None:
        if phase == "start":
            self._began = time.perf_counter()
        else:
            self.seconds += time.perf_counter() - self._began


_timing: list[_Collections] = []  # the one timer, made when a live session first guards a call


def _collections() -> _Collections:
    if not _timing:
        _timing.append(_Collections())
    return _timing[0]


def _serve(requests: queue.SimpleQueue, depth: int) -> None:
    _on_helper.depth = depth
    while (request := requests.get()) is not None:
        fn, args, _on_helper.call = request
        try:
            value = fn(*args)
        except Exception as exc:
            _on_helper.call.finish(False, exc)
        else:
            _on_helper.call.finish(True, value)
