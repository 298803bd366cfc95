"""The simulated person's other modalities: every enabled one it does not make itself.

The people of ``dialog.sim.person`` make speech, pointing and gaze. For every other modality
the model enables (a domain's, or one ``--modalities`` adds), they ask the modality's plugin
for a ``dialog.modality.Behaviour`` (a ``behaviour`` another plugin registered for it, else
``Modality.behaviour``; by default its own ``sample`` at every tick) and pass each one the trial, the robot's actions and the clock.

Every call into a behaviour is guarded as the filter guards a modality (``dialog.guard``,
through the model's ``faults``): one that raises, or returns something that is not a list of
this modality's observations at finite times up to ``until``, is reported under its plugin's
name (``deixis-nod: simulated nod``) and left out for the rest of the run; the person and the
trials go on without it, and ``deixis simulate`` exits 1.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from dialog.actions import Action
from dialog.guard import PluginFault
from dialog.modality import Behaviour
from dialog.model import DialogModel
from dialog.observation import Observation

MADE_BY_THE_PERSON = frozenset({"speech", "gesture", "gaze"})  # what dialog.sim.person makes itself


@dataclass
class Simulated:
    """One modality's behaviour, the kinds it may make, and the name its faults go under."""

    modality: str
    reads: frozenset[str]
    fault_name: str
    behaviour: Any


def fault_name(model: DialogModel, modality: str, kind: str = "modality") -> str:
    """``PLUGIN: simulated MODALITY``: the plugin that provides the modality's person (the modality's own
    plugin, or the one that registered a ``behaviour`` for it), and what failed."""
    component = model.registry.components.get((kind, modality))
    plugin = component.plugin if component is not None else modality
    return f"{plugin}: simulated {modality}"


class Behaviours:
    """The behaviours of a model's modalities that the person does not make itself, guarded."""

    def __init__(self, model: DialogModel):
        self.model, self.faults = model, model.faults
        self.active: list[Simulated] = []
        for name, compiled in model.modalities.items():
            reads = frozenset(model.reads[name])
            if reads <= MADE_BY_THE_PERSON:
                continue
            kind = "behaviour" if model.registry.has("behaviour", name) else "modality"  # another plugin's person first
            where = fault_name(model, name, kind)
            made = self._call(where, "behaviour", model.registry.get(kind, name).behaviour, compiled, model)
            if made is not None and not isinstance(made, Behaviour):
                problem = f"behaviour() returned {made!r:.60}, not a dialog.modality.Behaviour"
                self.faults.disable(where, problem, what="behaviour")
            elif made is not None:
                self.active.append(Simulated(name, reads, where, made))

    def __bool__(self) -> bool:
        return bool(self.active)

    def _call(self, where: str, method: str, fn: Callable[..., Any], *args: Any) -> Any:
        """``fn(*args)``; None, and the behaviour reported and left out, when it raises."""
        if where in self.faults.disabled:
            return None
        try:
            return self.faults.call(where, fn, *args)
        except PluginFault as fault:
            self._drop(where, f"{method} {fault}")
        except SystemExit as exc:  # a plugin does not end the run (in a pool's worker it would hang it)
            self._drop(where, f"{method} raised {exc!r}")
        return None

    def _drop(self, where: str, problem: str) -> None:
        self.faults.disable(where, problem, what="behaviour")  # reported once
        self.active = [s for s in self.active if s.fault_name != where]

    def start_trial(self, desired: int, time: float, rng: np.random.Generator) -> None:
        """Each behaviour starts the trial with a generator of its own, spawned from the person's
        (spawning draws nothing, so the person's own draws are as without these modalities)."""
        for simulated, own in zip(list(self.active), rng.spawn(len(self.active)), strict=True):
            b = simulated.behaviour
            self._call(simulated.fault_name, "start_trial", b.start_trial, desired, time, own)

    def robot_acted(self, action: Action, time: float, reading: int | None) -> None:
        for simulated in list(self.active):
            b = simulated.behaviour
            self._call(simulated.fault_name, "robot_acted", b.robot_acted, action, time, reading)

    def observations(self, until: float) -> list[Observation]:
        out: list[Observation] = []
        for s in list(self.active):
            made = self._call(s.fault_name, "observations", s.behaviour.observations, until)
            if made is None:
                continue
            problem = _unusable(made, s.reads, until)
            if problem:
                self._drop(s.fault_name, f"observations({until:g}) returned {problem}")
                continue
            out.extend(made)
        return out

    def next_time(self) -> float:
        times = [math.inf]
        for s in list(self.active):
            at = self._call(s.fault_name, "next_time", s.behaviour.next_time)
            if at is None:
                continue
            if isinstance(at, bool) or not isinstance(at, (int, float)) or math.isnan(at):
                self._drop(s.fault_name, f"next_time() returned {at!r}, not a time")
                continue
            times.append(float(at))
        return min(times)


def _unusable(made: Any, reads: frozenset[str], until: float) -> str | None:
    """What is wrong with a behaviour's ``observations(until)``, or None."""
    if not isinstance(made, list):
        return f"a {type(made).__name__}, not a list of observations"
    for o in made:
        if not isinstance(o, Observation):
            return f"{o!r:.60}, not an Observation"
        if o.kind not in reads:
            return f"an observation of kind {o.kind!r}, which the modality does not read"
        if not isinstance(o.time, (int, float)) or not math.isfinite(o.time) or o.time > until + 1e-9:
            return f"an observation at {o.time!r}, not a finite time up to {until:g}"
    return None
