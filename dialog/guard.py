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
guard again, each on a helper one level deeper. The time a call spends waiting on the guarded
calls inside it is theirs, not its own: a slow modality is named, not the policy that called it.
"""

from __future__ import annotations

import gc
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any


class PluginFault(Exception):
    """A guarded call failed; the message says how (the plugin is disabled by then)."""


class PluginOverrun(PluginFault):
    """A guarded call took longer than its budget (it was abandoned)."""


@dataclass
class PluginFaults:
    """The plugins taken out of a model's session, why, and what has not been reported yet."""

    budget_s: float | None = None  # per call, in a live session; None: no budget
    disabled: dict[str, str] = field(default_factory=dict)
    _new: list[tuple[str, str]] = field(default_factory=list)
    _watchdogs: dict[int, _Watchdog] = field(default_factory=dict, repr=False)  # by nesting depth
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def disable(self, name: str, problem: str, what: str = "modality") -> None:
        """Take ``name`` out of the session, once, with the reason."""
        with self._lock:
            if name in self.disabled:
                return
            self.disabled[name] = problem
            self._new.append((name, f"{problem}; {what} disabled"))

    def drain(self) -> list[tuple[str, str]]:
        """The faults found since the last call, as (plugin, message) pairs, each once."""
        with self._lock:
            new, self._new = self._new, []
        return new

    def call(self, name: str, fn: Callable[..., Any], *args: Any) -> Any:
        """``fn(*args)``, within the budget when there is one; ``PluginFault`` when it raises or overruns."""
        if self.budget_s is None:
            try:
                return fn(*args)
            except Exception as exc:  # a plugin's bug: the caller disables it
                raise PluginFault(f"raised {exc!r}") from None
        depth = getattr(_on_helper, "depth", 0)  # a guarded call made inside one goes one helper deeper
        with self._lock:
            watchdog = self._watchdogs.get(depth) or self._watchdogs.setdefault(depth, _Watchdog(depth + 1))
        return watchdog.run(fn, args, self.budget_s)


@dataclass
class _Excused:
    """The seconds a guarded call has spent waiting on the guarded calls it made (not its own)."""

    seconds: float = 0.0
    since: float | None = None  # a nested call is under way since then

    def total(self, now: float) -> float:
        since = self.since
        return self.seconds + (0.0 if since is None else now - since)


_on_helper = threading.local()  # on a helper thread: its ``depth`` and the ``excused`` of the call it runs


class _Watchdog:
    """Runs calls on a helper thread (of nesting ``depth``) and waits for each at most its budget."""

    def __init__(self, depth: int = 1) -> None:
        self.depth = depth
        self._requests: queue.SimpleQueue | None = None
        self._collections = _collections()

    def run(self, fn: Callable[..., Any], args: tuple, budget_s: float) -> Any:
        if self._requests is None:
            self._requests = queue.SimpleQueue()
            threading.Thread(
                target=_serve, args=(self._requests, self.depth), name="plugin-watchdog", daemon=True
            ).start()
        done = threading.Event()
        outcome: list = []
        excused = _Excused()
        collected = self._collections.seconds
        caller = getattr(_on_helper, "excused", None)  # the guarded call this one is made in, if any
        if caller is not None:
            caller.since = time.perf_counter()
        self._requests.put((fn, args, done, outcome, excused))
        try:
            in_time = _waited(done, budget_s, self._collections, collected, excused)
        finally:
            if caller is not None and caller.since is not None:
                caller.seconds, caller.since = caller.total(time.perf_counter()), None
        if not in_time:
            self._requests.put(None)  # the helper stops once the call it is stuck in returns
            self._requests = None  # the next call gets a fresh helper
            raise PluginOverrun(f"took longer than its {budget_s * 1000:.0f} ms budget per call")
        ok, value = outcome[0]
        if not ok:
            raise PluginFault(f"raised {value!r}")
        return value


def _waited(
    done: threading.Event,
    budget_s: float,
    collections: _Collections,
    collected: float,
    excused: _Excused | None = None,
) -> bool:
    """Whether the call was done within ``budget_s`` of its own time: the cyclic garbage collector's
    pauses meanwhile (which stop every thread, and can outlast a step in a large process) are not
    the plugin's, nor is waiting on the guarded calls it makes (``excused``); both extend the wait."""
    began = time.perf_counter()
    excused = excused or _Excused()
    while True:
        now = time.perf_counter()
        left = began + budget_s + (collections.seconds - collected) + excused.total(now) - now
        if left <= 0:
            return done.is_set()
        if done.wait(left):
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
        fn, args, done, outcome, _on_helper.excused = request
        try:
            outcome.append((True, fn(*args)))
        except Exception as exc:
            outcome.append((False, exc))
        done.set()
