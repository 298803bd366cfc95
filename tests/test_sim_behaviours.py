"""The simulated people make every enabled modality's observations, through ``Modality.behaviour``.

A third-party modality's default behaviour draws from its own ``sample`` at every tick, in
that tick's context; both people drive it and draw everything of their own as they would
without it; and a behaviour that raises or returns garbage is reported under its plugin's
name, left out, and ``deixis simulate`` exits 1.
"""

from __future__ import annotations

import math
import types

import numpy as np
import pytest

from dialog import hookimpl
from dialog.actions import WAIT, Action
from dialog.commands import main
from dialog.context import Question, StepContext
from dialog.errors import UserError
from dialog.modality import Behaviour, CompiledModality, Modality, SampledBehaviour
from dialog.observation import Observation
from dialog.sim.config import SimulationConfig
from dialog.sim.people import PEOPLE
from dialog.sim.runner import RunSpec, run_trials
from tests.conftest import compile_yaml, make_registry


class Recorder(CompiledModality):
    """Samples one ``tap`` per step, numbered, and keeps every (item, context) it was asked for."""

    def __init__(self) -> None:
        self.calls: list[tuple[int, StepContext]] = []

    def sample(self, item, ctx, rng):
        self.calls.append((item, ctx))
        return [Observation("tap", {"n": len(self.calls)})]


def test_the_default_behaviour_samples_every_tick_in_that_ticks_context():
    compiled = Recorder()
    behaviour = SampledBehaviour(compiled, rate_hz=10.0)
    behaviour.start_trial(2, 0.05, np.random.default_rng(0))
    assert behaviour.next_time() == pytest.approx(0.1)  # the first tick at or after the start
    made = behaviour.observations(0.35)
    assert [o.time for o in made] == pytest.approx([0.1, 0.2, 0.3])
    assert {o.source for o in made} == {"sim"} and [o.data["n"] for o in made] == [1, 2, 3]
    assert [ctx for _, ctx in compiled.calls] == [StepContext()] * 3
    behaviour.robot_acted(Action("highlight", 1), 0.3, 1)
    behaviour.robot_acted(Action(WAIT), 0.3, None)  # a wait leaves the question pending
    made = behaviour.observations(0.5)
    assert [o.time for o in made] == pytest.approx([0.4, 0.5])
    asked = [(item, ctx.question, ctx.since_question) for item, ctx in compiled.calls[3:]]
    assert [(i, q) for i, q, _ in asked] == [(2, Question("highlight", 1))] * 2
    assert [since for _, _, since in asked] == pytest.approx([0.1, 0.2])
    assert behaviour.next_time() == pytest.approx(0.6)


def test_a_behaviour_gives_what_it_planned_when_it_is_due():
    behaviour = Behaviour()
    behaviour.start_trial(0, 0.0, np.random.default_rng(0))
    assert behaviour.next_time() == math.inf
    behaviour.plan(Observation("nod", {"direction": "yes"}, 1.0))
    behaviour.plan(Observation("nod", {"direction": "no"}, 0.5))
    assert [o.time for o in behaviour.observations(0.7)] == [0.5]
    assert behaviour.next_time() == 1.0
    assert [o.time for o in behaviour.observations(2.0)] == [1.0] and behaviour.next_time() == math.inf


# --- a tap modality, on a small spatial domain --------------------------------------------

DOMAIN = """
name: tapping
items:
  - {id: glass_1, words: [glass]}
  - {id: glass_2, words: [glass]}
  - {id: duck, words: [duck]}
layouts:
  table:
    items: {glass_1: [-0.1, 0.5, 0.0], glass_2: [0.1, 0.5, 0.0], duck: [0.4, 0.5, 0.0]}
    person: {head: [0.0, 1.5, 0.4], hand: [0.0, 1.3, 0.1]}
    robot: {face: [0.0, 0.0, 0.5]}
modalities:
  language: {}
  response: {model: pvd}
  gesture: {}
  gaze: {}
feedback:
  highlight: {}
simulation:
  gaze: {enabled: true}
"""


class AlwaysTap(CompiledModality):
    """A tap on the wanted item in every step (evidence 9 : 1 for it); no tap is no evidence."""

    depends_on_context = False

    def __init__(self, n: int):
        self.n = n

    def likelihood(self, observations, ctx):
        if not observations:
            return np.ones(self.n)
        row = np.full(self.n, 0.1)
        row[observations[-1].data["item"]] = 0.9
        return row

    def sample(self, item, ctx, rng):
        return [Observation("tap", {"item": item})]


def tap_plugin(name: str = "taps", behaviour=None):
    """A plugin module with a ``tap`` modality; ``behaviour(compiled, model)`` replaces the default."""

    class Tap(Modality):
        reads = ("tap",)

        def compile(self, config, context):
            return AlwaysTap(context.world.n)

    Tap.name = "tap"
    if behaviour is not None:
        Tap.behaviour = lambda self, compiled, model: behaviour(compiled, model)  # type: ignore[method-assign]
    module = types.ModuleType(name)
    module.register_modalities = hookimpl(lambda register: register(Tap()))
    return module


def model_with(*modalities: str, plugin=None):
    return compile_yaml(DOMAIN, registry=make_registry(plugin or tap_plugin()), modalities=list(modalities))


@pytest.fixture
def installed(monkeypatch):
    """Make ``plugins`` the process's registry's, as if installed; returns its registry."""

    def install(*plugins):
        from dialog import registry as registry_module

        registry = make_registry(*plugins)
        monkeypatch.setattr(registry_module, "default_registry", lambda: registry)
        monkeypatch.setattr("dialog.model.default_registry", lambda: registry)
        monkeypatch.setattr("dialog.domain.crossref.default_registry", lambda: registry, raising=False)
        return registry

    return install


@pytest.mark.parametrize("person", sorted(PEOPLE))
def test_both_people_make_a_plugins_observations_at_every_tick(person):
    model = model_with("language", "response", "gesture", "gaze", "tap")
    someone = PEOPLE[person](model, SimulationConfig.model_validate(model.domain.simulation), np.random.default_rng(1))
    someone.start_trial(2, 0.0)
    taps = [o for o in someone.observations(1.0) if o.kind == "tap"]
    rate = model.domain.rate_hz
    assert len(taps) == math.floor(rate * 1.0) + 1  # ticks 0, 1/rate, ..., 1.0
    assert [o.time for o in taps] == pytest.approx([k / rate for k in range(len(taps))])
    assert {o.data["item"] for o in taps} == {2}
    assert someone.next_time() <= len(taps) / rate + 1e-9  # the next tap's tick, or a ray's frame before it


@pytest.mark.parametrize("person", sorted(PEOPLE))
def test_a_person_draws_its_own_observations_as_it_would_without_the_plugin(person):
    """The behaviours' generators are spawned from the person's, which draws nothing from it."""

    def made(*modalities: str) -> list[Observation]:
        model = model_with(*modalities)
        config = SimulationConfig.model_validate(model.domain.simulation)
        someone = PEOPLE[person](model, config, np.random.default_rng(7))
        someone.rng = np.random.default_rng(np.random.SeedSequence(7, spawn_key=(3, 0)))
        someone.start_trial(1, 0.0)
        return [o for o in someone.observations(3.0) if o.kind != "tap"]

    without, with_taps = (
        made("language", "response", "gesture", "gaze"),
        made("language", "response", "gesture", "gaze", "tap"),
    )
    assert len(without) > 40 and without == with_taps


def test_a_plugins_observations_reach_the_robot_in_simulated_trials(installed):
    installed(tap_plugin())
    spec = RunSpec(model_with("language", "tap").domain, modalities=("language", "tap"), person="simple", seed=2)
    trials = run_trials(spec, 9, workers=1)
    # a tap at tick 0 (evidence 9 : 1 for the wanted item) and another each tick: the robot picks
    # the wanted item at once or after one wait (0.5 s, by when 81 : 1 and more), long before the
    # person's first word is heard (a word's 0.4 s and the recogniser's 1.0 s)
    assert trials.correct.all() and (trials.time_s <= 0.5 + 1e-9).all() and not trials.faults


# --- faults ----------------------------------------------------------------------------


class Breaks(Behaviour):
    def __init__(self, how: str):
        self.how = how

    def observations(self, until):
        if self.how == "raises":
            raise RuntimeError("boom")
        if self.how == "other kind":
            return [Observation("speech", {"words": ["duck"]}, until)]
        if self.how == "future":
            return [Observation("tap", {"item": 0}, until + 5.0)]
        if self.how == "tuple":
            return (Observation("tap", {"item": 0}, until),)
        return []

    def next_time(self):
        return math.nan if self.how == "nan" else 0.0


FAULTS = {
    "raises": "observations raised RuntimeError('boom')",
    "other kind": "returned an observation of kind 'speech', which the modality does not read",
    "future": "returned an observation at 5.0, not a finite time up to 0",
    "tuple": "returned a tuple, not a list of observations",
    "nan": "next_time() returned nan, not a time",
}


@pytest.mark.parametrize("how", sorted(FAULTS))
def test_a_broken_behaviour_is_reported_under_its_plugin_and_left_out(how, installed):
    plugin = tap_plugin("breaks", behaviour=lambda compiled, model: Breaks(how))
    installed(plugin)
    seed = sorted(FAULTS).index(how)  # a run of its own (a worker serves one spec's trials and keeps it)
    spec = RunSpec(model_with("language", "tap", plugin=plugin).domain, modalities=("language", "tap"), seed=seed)
    trials = run_trials(spec, 6, workers=1)
    [(name, fault)] = trials.faults.items()
    message = fault.message
    assert name == "breaks: simulated tap" and fault.disabled and fault.trial == 1
    assert FAULTS[how] in message and message.endswith("its simulated observations disabled (from trial 1)")
    assert len(trials) == 6  # the trials went on without it


def test_a_behaviour_factory_that_raises_is_reported_and_simulate_exits_1(tmp_path, installed, capsys):
    def broken(compiled, model):
        raise ValueError("no person for taps")

    installed(tap_plugin("tapper", behaviour=broken))
    path = tmp_path / "tapping.yaml"
    path.write_text(DOMAIN)
    args = ["simulate", str(path), "--modalities", "language,tap", "--trials", "4", "--workers", "2"]
    assert main(args) == 1  # with a pool of workers too: nothing hangs
    err = capsys.readouterr().err
    assert "deixis: plugin tapper: simulated tap: behaviour raised ValueError('no person for taps')" in err
    assert "the trials after it ran without it" in err and "Traceback" not in err


def test_study_takes_modalities_and_the_kitchen_study_refuses_them(capsys):
    assert main(["study", "pvd", "--conditions", "mr", "--trials", "2", "--workers", "1", "--json",
                 "--modalities", "language,response"]) == 0  # fmt: skip
    import json

    [row] = json.loads(capsys.readouterr().out)
    assert row["modalities"] == ["language", "response"]
    assert main(["study", "kitchen", "--modalities", "language"]) == 1
    assert "the kitchen study has no --modalities" in capsys.readouterr().err


class Exits(Behaviour):
    def observations(self, until):
        raise SystemExit(3)


class ExitingTap(AlwaysTap):
    def likelihood(self, observations, ctx):
        if observations:
            raise SystemExit(4)
        return np.ones(self.n)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_plugin_that_calls_exit_neither_ends_nor_hangs_the_run(workers, installed):
    """A behaviour's exit is its fault alone; anything else's ends the run with one line, even in a pool
    (whose worker would otherwise die with the chunk it owes, and the run wait for it forever)."""
    plugin = tap_plugin("exits", behaviour=lambda compiled, model: Exits())
    installed(plugin)
    spec = RunSpec(
        model_with("language", "tap", plugin=plugin).domain, modalities=("language", "tap"), seed=20 + workers
    )
    faults = run_trials(spec, 8, workers=workers).faults
    assert (
        list(faults) == ["exits: simulated tap"]
        and "observations raised SystemExit(3)" in faults["exits: simulated tap"].message
    )

    class Tap(Modality):
        name, reads = "tap", ("tap",)

        def compile(self, config, context):
            return ExitingTap(context.world.n)

    module = types.ModuleType("exiting")
    module.register_modalities = hookimpl(lambda register: register(Tap()))
    installed(module)
    spec = RunSpec(
        model_with("language", "tap", plugin=module).domain, modalities=("language", "tap"), seed=30 + workers
    )
    with pytest.raises(UserError, match=r"a plugin called exit \(SystemExit\(4\)\) in trials? \d+"):
        run_trials(spec, 8, workers=workers)


# --- a person for another plugin's modality ---------------------------------------------------


def person_plugin(name: str, behaviour) -> types.ModuleType:
    """A separate plugin that registers a simulated person's taps (kind ``behaviour``, ``tap``)."""
    from dialog.modality import SimulatedModality

    class TapPerson(SimulatedModality):
        description = "taps as a hesitant person makes them"

        def behaviour(self, compiled, model):
            return behaviour(compiled, model)

    TapPerson.name = "tap"
    module = types.ModuleType(name)
    module.register_behaviours = hookimpl(lambda register: register(TapPerson()))
    return module


class OneWrongTap(Behaviour):
    """One tap, on the item after the wanted one, 0.2 s into each trial; the trials it began are kept."""

    began: list[int] = []

    def start_trial(self, desired, time, rng):
        super().start_trial(desired, time, rng)
        OneWrongTap.began.append(desired)
        self.plan(Observation("tap", {"item": (desired + 1) % 3}, time + 0.2))


def test_hook_register_behaviours(installed):
    """A separate plugin's person for the tap modality replaces the modality's own (a tap every
    tick on the wanted item): its one wrong tap is what the robot gets, in every trial."""
    from dialog.commands.plugins import rows

    OneWrongTap.began.clear()
    registry = installed(tap_plugin(), person_plugin("tap-person", lambda compiled, model: OneWrongTap()))
    assert any(r["kind"] == "behaviour" and r["name"] == "tap" and r["plugin"] == "tap-person" for r in rows(registry))
    model = compile_yaml(DOMAIN, registry=registry, modalities=["tap"])
    spec = RunSpec(model.domain, modalities=("tap",), person="simple", seed=11)
    trials = run_trials(spec, 6, workers=1)
    assert len(OneWrongTap.began) == 6 and not trials.faults
    # the only evidence is the wrong tap (9 : 1 for the item after the wanted one): every pick is wrong
    assert not trials.correct.any()


def test_a_separate_persons_fault_is_reported_under_its_own_plugin(installed):
    def broken(compiled, model):
        raise ValueError("cannot tap")

    registry = installed(tap_plugin(), person_plugin("tap-person", broken))
    spec = RunSpec(compile_yaml(DOMAIN, registry=registry).domain, modalities=("language", "tap"), seed=12)
    trials = run_trials(spec, 3, workers=1)
    [(name, fault)] = trials.faults.items()
    assert name == "tap-person: simulated tap" and "behaviour raised ValueError('cannot tap')" in fault.message
