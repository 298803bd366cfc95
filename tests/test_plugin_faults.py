"""Plugins fail alone, on every path: the filter, the planner, the simulator, the live loop and chat commands.

A faulty modality (it raises while sampling for the planner, samples NaN, lists outcomes that
are not a distribution, or sleeps through its likelihood) is named once, taken out of the
filter and the planner alike, and the session goes on: ``deixis script`` prints one line and
the robot still acts, ``deixis simulate`` reports it and exits 1, and the live loop keeps its
rate past a plugin that overruns its time budget.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from dialog.commands import main
from dialog.guard import PluginFault, PluginFaults, PluginOverrun
from dialog.modality import ChatCommand, CompiledModality, Modality, Outcomes
from dialog.observation import Observation

FAULTS = ("raise", "nan", "outcomes", "slow")


class Faulty(CompiledModality):
    """Reads ``tap`` observations (a flat likelihood) and misbehaves as ``fault`` says."""

    answers_questions = True  # so that a chat's planner calls it too

    def __init__(self, n: int, fault: str):
        self.n, self.fault = n, fault

    def log_likelihood(self, observations, ctx):
        if self.fault == "slow" and observations:
            time.sleep(2.0)
        return np.zeros(self.n)

    def sample(self, item, ctx, rng):
        return []

    def sample_likelihoods(self, items, batch, rng):
        if self.fault == "raise":
            raise RuntimeError("planner boom")
        if self.fault == "none":  # a forgotten return
            return None
        if self.fault == "nan":
            return np.full((len(items), self.n), np.nan)
        return np.ones((len(items), self.n))

    def discrete_outcomes(self, batch):
        if self.fault == "raise":
            raise RuntimeError("outcomes boom")
        if self.fault == "outcomes":  # probabilities that do not sum to 1
            return Outcomes(np.full((1, 2, self.n), 0.9), np.ones((1, 2, self.n)))
        return None  # continuous: the planner samples it


class ContextFree(Faulty):
    """Sampled for the planner by ``sample_likelihoods`` itself (a modality that reads no context)."""

    depends_on_context = False


def tap_parse(fault: str):
    """``/tap``'s ``parse``: raises, or answers with something else, as ``fault`` says."""
    if fault == "parse":
        raise RuntimeError("parse boom")
    if fault == "parse answer":
        return "tapped", 0
    if fault == "parse data":  # words that are not strings: what the live session's door refuses
        return Observation("speech", {"words": [["glass"]]}), 0
    return Observation("tap", {}), np.int64(1)  # a count from numpy is a count


def faulty_plugin(fault: str):
    import types

    from dialog import hookimpl

    class Tap(Modality):
        name = "tap"
        reads = ("tap",)

        def compile(self, config, context):
            if fault == "compile type":
                return "not compiled"
            return (ContextFree if fault == "none" else Faulty)(context.world.n, fault)

        def commands(self):
            if fault == "commands":
                raise RuntimeError("commands boom")
            return (ChatCommand("tap", "/tap", "a tap", lambda args, world: tap_parse(fault)),)

    module = types.ModuleType(f"faulty_{fault}")
    module.register_modalities = hookimpl(lambda register: register(Tap()))
    for kind, component in odd_components(fault).items():
        setattr(module, f"register_{kind}", hookimpl(lambda register, component=component: register(component)))
    return module


def odd_components(fault: str) -> dict[str, object]:
    """A feedback kind ``odd``, a solver ``odd`` and an input ``odd`` that misbehave as ``fault`` says."""
    from dialog.actions import PICK, Action
    from dialog.feedback import CompiledFeedback, FeedbackKind
    from dialog.inputs import InputSource
    from dialog.solver import Decision, Policy, Solver

    class OddPolicy(Policy):
        def decide(self, belief, ctx):
            if fault == "decide raise":
                raise RuntimeError("decide boom")
            if fault == "decide wordy":  # words a line's parser would read as a plugin disabled
                raise RuntimeError("now disabled (from trial 9)")
            if fault == "decide slow":
                time.sleep(2.0)
            top = int(np.argmax(belief.probs))
            if fault == "decide numpy":
                return Decision(Action(PICK, np.int64(top)))
            return Decision(Action(PICK, top) if belief.probs[top] > 0.9 else Action("odd", top))

    class OddSolver(Solver):
        name = "odd"

        def solve(self, pomdp, config, rng):
            if fault == "solve raise":
                raise RuntimeError("solve boom")
            return None if fault == "solve none" else OddPolicy()

    class OddFeedback(FeedbackKind):
        name, spatial = "odd", False

        def compile(self, config, world):
            n = world.n
            matrix, phrases, reward = np.eye(n), tuple(f"odd {j}?" for j in range(n)), config.reward
            if fault == "compile none":
                return None
            if fault == "compile nan":
                matrix = np.full((n, n), np.nan)
            if fault == "compile shape":
                matrix = np.eye(n + 1)
            if fault == "compile sum":
                matrix = 3 * np.eye(n)
            if fault == "compile phrases":
                phrases = ("only one",)
            if fault == "compile reward":
                reward = float("nan")
            return CompiledFeedback("odd", reward, config.duration_s, matrix, phrases)

        def perform(self, feedback, item, world):
            if fault == "perform slow":
                time.sleep(2.0)
            return 42 if fault == "perform int" else feedback.describe(item)

    class OddInput(InputSource):
        name, delivers = "odd", {}

        def open(self, argument, context):
            if fault == "open raise":
                raise RuntimeError("open boom")
            return None  # a forgotten return

    return {"feedback": OddFeedback(), "solvers": OddSolver(), "inputs": OddInput()}


DOMAIN = """
name: tapping
items:
  - {id: glass_1, words: [glass]}
  - {id: glass_2, words: [glass]}
  - {id: duck, words: [duck]}
modalities:
  language: {}
  response: {model: pvd}
  tap: {}
feedback:
  speak: {}
"""


@pytest.fixture
def domain_with(tmp_path, monkeypatch):
    def make(fault: str) -> str:
        from dialog import registry as registry_module

        registry = registry_module.build_registry([faulty_plugin(fault)], entry_points=False)
        monkeypatch.setattr(registry_module, "default_registry", lambda: registry)
        monkeypatch.setattr("dialog.model.default_registry", lambda: registry)
        monkeypatch.setattr("dialog.domain.crossref.default_registry", lambda: registry, raising=False)
        path = tmp_path / f"{fault}.yaml"
        path.write_text(DOMAIN)
        return str(path)

    return make


def test_a_modality_whose_commands_raise_is_named_in_one_line(domain_with, capsys):
    assert main(["script", domain_with("commands"), "glass"]) == 1
    err = capsys.readouterr().err
    assert (
        err == "deixis: error: modality plugin 'tap' failed to list its chat commands: RuntimeError('commands boom')\n"
    )


@pytest.mark.parametrize(
    ("fault", "why"),
    [
        ("parse", "failed to read its arguments: RuntimeError('parse boom')"),
        ("parse answer", "should answer (an Observation, how many of its 1 arguments it used), not ('tapped', 0)"),
        (
            "parse data",
            "answered an observation that cannot be used: its data is not what a speech observation carries: "
            'words.0: Input should be a valid string, not a list ["glass"]',
        ),
    ],
)
def test_a_chat_command_that_fails_loses_only_its_turn(domain_with, fault, why, capsys):
    """Its plugin named as the turn's error; the turns after it are taken in as usual."""
    assert main(["script", domain_with(fault), "glass", "/tap duck", "duck"]) == 1
    out = capsys.readouterr().out
    assert f"error: /tap: modality plugin 'tap' {why}" in out
    duck_rows = [float(line.split()[1].rstrip("%")) for line in out.splitlines() if line.split()[:1] == ["duck"]]
    assert len(duck_rows) == 2 and duck_rows[1] > duck_rows[0]  # the last turn moved the belief


def test_a_chat_command_may_count_its_arguments_with_a_numpy_integer(domain_with, capsys):
    assert main(["script", domain_with("numpy count"), "glass /tap duck"]) == 0
    assert "error:" not in capsys.readouterr().out


def test_a_chat_command_that_raises_does_not_stop_a_text_source(domain_with, tmp_path):
    """In a live session the text source reads on: the turn after the faulty one reaches the belief."""
    from dialog.session.log import read_log
    from dialog.session.setup import SessionSettings, assemble_session

    turns = tmp_path / "turns.txt"
    turns.write_text("@0.05 glass\n@0.1 /tap duck\n@0.15 duck\n")
    log = tmp_path / "parse.jsonl"
    assembled = assemble_session(
        SessionSettings(domain_with("parse"), inputs=[f"text:{turns}"], rate_hz=20), [], str(log)
    )
    assembled.session.run()
    assembled.writer.close()
    events = read_log(log)[0]
    errors = [e["message"] for e in events if e["event"] == "error"]
    assert errors == [
        "'/tap duck': /tap: modality plugin 'tap' failed to read its arguments: RuntimeError('parse boom')"
    ]
    words = [e["observation"]["data"].get("words") for e in events if e["event"] == "observation"]
    assert ["duck"] in words


@pytest.mark.parametrize("fault", ["raise", "nan", "outcomes"])
def test_a_planner_fault_in_a_script_is_one_line_and_the_robot_still_acts(domain_with, fault, capsys):
    path = domain_with(fault)
    assert main(["script", path, "duck"]) == 0
    out = capsys.readouterr().out
    faults = [line for line in out.splitlines() if "plugin error: tap:" in line]
    assert len(faults) == 1 and "modality disabled" in faults[0], out
    assert "robot: pick(duck)" in out  # the robot decided without it
    assert "Traceback" not in out


def test_a_fault_found_by_the_planner_takes_the_modality_out_of_the_filter_too(domain_with):
    from dialog.domain import load_domain
    from dialog.filter import BeliefFilter
    from dialog.model import compile_model
    from dialog.policy import resolve_policy
    from dialog.sensors import Sensors

    model = compile_model(load_domain(domain_with("raise")))
    sensors = Sensors.chat(model)
    policy = resolve_policy(model, None, sensors=sensors)  # making it asks the modality for its outcomes
    filt = BeliefFilter(model, sensors=sensors)
    step = filt.step([Observation("speech", {"words": ["glass"]})])
    assert [(e.source, e.message) for e in step.errors] == [
        ("tap", "listing its outcomes raised RuntimeError('outcomes boom'); modality disabled")
    ]
    assert "tap" in model.faults.disabled and "tap" in filt.disabled
    policy.decide(filt.belief, filt.context(0.0))  # the planner goes on without it
    assert model.faults.drain() == []  # reported once


def test_simulate_reports_a_modality_fault_and_exits_1(domain_with, capsys):
    path = domain_with("nan")
    assert main(["simulate", path, "--trials", "6", "--workers", "1"]) == 1
    err = capsys.readouterr().err
    assert (  # the modality and its plugin ('plugin tap' named the modality as a plugin)
        "deixis: modality 'tap' (plugin faulty_nan): sampled likelihoods were NaN, infinite or negative; "
        "modality disabled (from trial 1); the trials after it ran without it\n"
    ) in err
    assert "the trials after it ran without it" in err


def test_a_call_over_its_budget_is_abandoned_and_the_plugin_disabled():
    faults = PluginFaults(budget_s=0.05)
    started = time.perf_counter()
    with pytest.raises(PluginFault, match="took longer than its 50 ms budget"):
        faults.call("sleepy", time.sleep, 2.0)
    assert time.perf_counter() - started < 0.5
    assert faults.call("quick", sum, [1, 2]) == 3  # a fresh helper takes the next call
    with pytest.raises(PluginFault, match="raised ValueError"):
        faults.call("bad", int, "x")


def test_the_live_loop_keeps_its_rate_past_a_slow_likelihood(domain_with, tmp_path):
    """A likelihood that sleeps 2 s: the turn after it is read on time, and the plugin is named."""
    from dialog.session.log import read_log
    from dialog.session.setup import SessionSettings, assemble_session

    turns = tmp_path / "turns.txt"
    turns.write_text("@0.1 glass\n@0.3 /tap\n@0.6 duck\n")
    domain = domain_with("slow")
    from dialog.modality import ChatCommand

    def tap(args, world):
        return Observation("tap", {}), 0

    import dialog.model as model_module

    compile_model = model_module.compile_model

    def with_tap(*args, **kwargs):
        model = compile_model(*args, **kwargs)
        model.commands["tap"] = ChatCommand("tap", "/tap", "a tap", tap)
        return model

    model_module.compile_model = with_tap
    try:
        log = tmp_path / "slow.jsonl"
        settings = SessionSettings(domain, inputs=[f"text:{turns}"], rate_hz=20)
        assembled = assemble_session(settings, [], str(log))
        assembled.session.model.faults.budget_s = 0.05  # one step, under the default's half second
        assembled.session.run()
        assembled.writer.close()
    finally:
        model_module.compile_model = compile_model
    events = read_log(log)[0]
    errors = [e for e in events if e["event"] == "error" and e["source"] == "tap"]
    assert len(errors) == 1 and "budget" in errors[0]["message"] and "modality disabled" in errors[0]["message"]
    disabled = [e for e in events if e["event"] == "disabled"]
    assert [(e["plugin"], "budget" in e["reason"]) for e in disabled] == [("tap", True)]
    # replay takes the plugin out where the session did, instead of waiting on it and reading it
    from dialog.session.replay import replay

    started = time.perf_counter()
    assert replay(str(log)).ok
    assert time.perf_counter() - started < 1.5
    duck = next(e for e in events if e["event"] == "observation" and e["observation"]["data"].get("words") == ["duck"])
    assert duck["t"] - duck["observation"]["time"] < 0.2  # read at the next steps, not 2 s late
    end = events[-1]
    assert end["steps"] >= 0.8 * 20 * end["t"]  # the loop kept its 20 Hz all along


def test_a_garbled_observation_from_a_source_is_refused_at_the_door_and_the_log_stays_json(tmp_path):
    from dialog.inputs import STREAMED, RunningSource
    from dialog.observation import MADE_AT, ray
    from dialog.session.log import read_log
    from dialog.session.loop import Session
    from dialog.session.replay import replay
    from dialog.session.setup import SessionSettings, assemble_session

    class Garbled(RunningSource):
        name, delivers = "garbled", {"*": STREAMED}

        def run(self, emit, stop):
            emit(ray("gesture", [0.0, 2.0, 1.0], [float("nan"), 0.0, 0.0], 0.01, "garbled"))
            emit(Observation("speech", {"words": ["duck"], "confidence": [float("inf")]}, 0.02, "garbled"))
            emit("not an observation")
            emit(Observation("speech", {"words": "the duck"}, 0.02, "garbled"))  # not a list: what replay refuses
            emit(Observation("gaze", {"origin": [0.0, 2.0], "direction": [0.0, -1.0, 0.0]}, 0.02, "garbled"))
            emit(Observation("speech", {"words": ["the", "duck"], MADE_AT: "soon"}, 0.03, "garbled"))  # ignored
            stop.wait(0.5)

    log = tmp_path / "garbled.jsonl"
    assembled = assemble_session(SessionSettings("pvd", inputs=["text:/dev/null"], trials=1, rate_hz=20), [], str(log))
    session: Session = assembled.session
    session.sources.append(Garbled())
    session.run()
    assembled.writer.close()
    events = read_log(log)[0]
    ignored = [e["message"] for e in events if e["event"] == "error" and "was ignored" in e["message"]]
    assert len(ignored) == 5 and "finite numbers" in ignored[0]
    assert ignored[3] == (
        "an observation was ignored: its data is not what a speech observation carries: words: Input "
        'should be a valid list, not a string "the duck"'
    )
    assert "its data is not what a gaze observation carries: origin: List should have at least 3 items" in ignored[4]
    assert any(e["event"] == "trial" and e["status"] == "picked" for e in events)  # the session went on
    assert replay(str(log)).ok


@pytest.mark.parametrize(("rate_hz", "budget_s"), [(14, 0.5), (50, 0.5), (1, 1.0)])
def test_a_live_call_s_budget_is_a_step_but_never_under_half_a_second(rate_hz, budget_s):
    """A busy machine can keep a thread waiting longer than a 71 ms step: not a reason to lose a modality."""
    from dialog.session.setup import SessionSettings, assemble_session

    assembled = assemble_session(SessionSettings("pvd", inputs=["text:/dev/null"], rate_hz=rate_hz), [], None)
    assert assembled.session.model.faults.budget_s == budget_s


class FakeCollections:
    seconds = 0.0


@pytest.mark.parametrize("paused_s", [0.0, 1.0])
def test_the_garbage_collector_s_pause_during_a_call_is_not_the_plugin_s(paused_s):
    """A call done 0.3 s after it began, with a 0.1 s budget: over it, unless the collector stopped
    every thread for a second meanwhile (a large process's full collection can outlast a step)."""
    import threading

    from dialog.guard import _Call, _waited

    call, collections = _Call(), FakeCollections()

    def run() -> None:
        collections.seconds += paused_s
        time.sleep(0.3)
        call.finish(True, None)

    thread = threading.Thread(target=run)
    thread.start()
    assert _waited(call, 0.1, collections, 0.0) == (paused_s > 0)
    thread.join()


@pytest.mark.parametrize(
    ("fault", "problem"),
    [
        ("compile none", "compile should give a CompiledFeedback, not None"),
        ("compile nan", "its interpretation holds NaN, infinite or negative probabilities"),
        ("compile shape", "its interpretation should be a (3, 3) array of numbers (one row per item), not (4, 4)"),
        ("compile sum", "its interpretation's rows should each sum to 1 (Pr(k | j)); one is off by 2"),
        ("compile phrases", "its phrases should be 3 strings, one per item, not ('only one',)"),
        ("compile reward", "its reward is not a finite number: nan"),
    ],
)
def test_a_feedback_kind_that_compiles_garbage_is_named_at_start_up(domain_with, fault, problem, capsys):
    """Not blamed on the response modality that reads its matrix, nor found later as a traceback."""
    assert main(["script", domain_with(fault), "--feedback", "odd", "glass", "no"]) == 1
    err = capsys.readouterr().err
    assert err == f"deixis: error: feedback 'odd' (plugin faulty_{fault}) failed to compile the domain: {problem}\n"


@pytest.mark.parametrize(
    ("fault", "problem"),
    [
        ("solve raise", "solve raised RuntimeError('solve boom')"),
        ("solve none", "solve should give a dialog.solver.Policy, not None"),
    ],
)
@pytest.mark.parametrize("command", ["script", "simulate"])
def test_a_solver_that_fails_to_make_a_policy_is_one_line(domain_with, fault, problem, command, capsys):
    args = ["glass"] if command == "script" else ["--trials", "2", "--workers", "1"]
    assert main([command, domain_with(fault), "--policy", "odd", *args]) == 1
    err = capsys.readouterr().err
    assert err == f"deixis: error: solver 'odd' (plugin faulty_{fault}) failed to make a policy: {problem}\n"


def test_a_modality_or_input_that_gives_the_wrong_type_is_named(domain_with, capsys):
    from dialog.errors import UserError
    from dialog.session.setup import SessionSettings, assemble_session

    assert main(["script", domain_with("compile type"), "glass"]) == 1
    assert capsys.readouterr().err == (
        "deixis: error: modality 'tap' (plugin faulty_compile type) failed to compile the domain: "
        "compile should give a CompiledModality, not 'not compiled'\n"
    )
    with pytest.raises(
        UserError, match=r"^input 'odd' \(plugin faulty_x\): open should give a RunningSource, not None$"
    ):
        assemble_session(SessionSettings(domain_with("x"), inputs=["odd"]), [], None)
    with pytest.raises(  # one wording, the component and its plugin, for every way it fails
        UserError,
        match=r"^input 'odd' \(plugin faulty_open raise\) failed to open 'odd:x': RuntimeError\('open boom'\)$",
    ):
        assemble_session(SessionSettings(domain_with("open raise"), inputs=["odd:x"]), [], None)


def test_a_policy_fault_names_its_solver_and_a_numpy_item_is_an_item(domain_with, capsys):
    assert main(["script", domain_with("decide raise"), "--policy", "odd", "glass"]) == 0
    out = capsys.readouterr().out
    assert (
        "plugin error: solver 'odd' (plugin faulty_decide raise): decide raised RuntimeError('decide boom'); "
        "the robot waits instead" in out
    )
    assert main(["script", domain_with("decide numpy"), "--policy", "odd", "duck"]) == 0
    assert "robot: pick(duck)" in capsys.readouterr().out


def test_simulate_says_what_a_failing_policy_did(domain_with, capsys):
    """The robot waited where its policy failed: the trials did not run 'without' it."""
    assert main(["simulate", domain_with("decide raise"), "--policy", "odd", "--trials", "2", "--workers", "1"]) == 1
    err = capsys.readouterr().err
    assert err.startswith(
        "deixis: solver 'odd' (plugin faulty_decide raise): decide raised RuntimeError('decide boom')"
    )
    assert "the robot waits instead (from trial 1)" in err and "without it" not in err


def test_a_forgotten_return_in_planner_sampling_takes_the_modality_out(domain_with, capsys):
    assert main(["simulate", domain_with("none"), "--trials", "4", "--workers", "1"]) == 1
    err = capsys.readouterr().err
    assert "deixis: modality 'tap' (plugin faulty_none): sampled likelihoods were a NoneType, not an array" in err
    assert "the trials after it ran without it" in err


def live_session(domain: str, tmp_path, *args: str, budget_s: float = 0.05):
    """``deixis run`` of ``domain`` on the timed turns ``args``, with a plugin budget of ``budget_s``;
    the session and its log's events (which must replay)."""
    from dialog.session.log import read_log
    from dialog.session.replay import replay
    from dialog.session.setup import SessionSettings, assemble_session

    turns = tmp_path / "turns.txt"
    turns.write_text("\n".join(args) + "\n")
    log = tmp_path / "live.jsonl"
    settings = SessionSettings(domain, inputs=[f"text:{turns}"], rate_hz=20, **{"feedback": ["odd"], "policy": "odd"})
    assembled = assemble_session(settings, [], str(log))
    assembled.session.model.faults.budget_s = budget_s
    assembled.session.run()
    assembled.writer.close()
    assert replay(str(log)).ok  # a session never writes a log it cannot replay
    return assembled.session, read_log(log)[0]


def test_a_policy_over_its_budget_stops_the_live_session_in_one_line(domain_with, tmp_path):
    started = time.perf_counter()
    session, events = live_session(domain_with("decide slow"), tmp_path, "@0.05 glass", "@0.3 duck")
    assert time.perf_counter() - started < 1.5  # not the 2 s the policy sleeps
    who = "solver 'odd' (plugin faulty_decide slow)"
    errors = [(e["source"], e["message"]) for e in events if e["event"] == "error"]
    assert errors == [(who, "decide took longer than its 50 ms budget per call; policy disabled")]
    assert session.lost_policy == who
    assert events[-1]["reason"] == f"{who}: decide took longer than its 50 ms budget per call; the session stops"
    action = next(e for e in events if e["event"] == "action")
    assert action["action"]["kind"] == "wait" and action["decision_ms"] < 1000


@pytest.mark.parametrize(
    ("fault", "problem"),
    [
        ("perform slow", "took longer than its 50 ms budget per call"),
        ("perform int", "should give the question as a line of text, not 42"),
    ],
)
def test_a_feedback_kind_whose_perform_fails_is_named_once_and_its_questions_stay_text(
    domain_with, tmp_path, fault, problem
):
    session, events = live_session(domain_with(fault), tmp_path, "@0.05 glass", "@0.9 no", "@1.5 glass")
    errors = [(e["source"], e["message"]) for e in events if e["event"] == "error"]
    assert errors == [(f"feedback 'odd' (plugin faulty_{fault})", f"perform {problem}; its perform disabled")]
    texts = [e["text"] for e in events if e["event"] == "action" and e["action"]["kind"] == "odd"]
    assert texts and all(text.startswith("odd ") for text in texts)  # the kind's phrase, never 42
    end = events[-1]
    assert end["steps"] >= 0.6 * 20 * end["t"]  # the loop kept its rate


def test_a_guarded_call_inside_a_guarded_call_is_timed_apart():
    """A policy whose ``decide`` waits on a slow modality: the modality overruns, not the policy."""
    faults = PluginFaults(budget_s=0.2)

    def decide():
        with pytest.raises(PluginFault, match="budget"):
            faults.call("modality", time.sleep, 1.0)
        return "decided"

    assert faults.call("policy", decide) == "decided"


@pytest.mark.parametrize("budget_s", [None, 0.5])
@pytest.mark.parametrize("policy", [None, object()])
def test_a_policy_without_a_working_decide_is_a_fault_not_a_crash(budget_s, policy):
    """Looking ``decide`` up is part of the guarded call: in a live session (a budget) as in a script."""
    from dialog.domain import load_domain
    from dialog.filter import BeliefFilter
    from dialog.model import compile_model
    from dialog.turns import decide_and_act

    model = compile_model(load_domain("pvd"))
    model.faults.budget_s = budget_s
    act = decide_and_act(model, BeliefFilter(model), policy, None, 0.0)
    assert act.action.kind == "wait"
    assert [source for source, _ in act.errors] == ["policy"]
    assert "decide raised AttributeError" in act.errors[0][1] and "the robot waits instead" in act.errors[0][1]


def test_a_decide_making_many_quick_guarded_calls_is_held_to_its_budget():
    """Twenty calls of 50 ms, each within a 100 ms budget: the waits on calls that end in time are
    the policy's own, so it is abandoned after a few of them, not excused all 20 (it took 1 s).
    Once abandoned it is told to stop, so it makes no guarded calls while the next tests run."""
    import threading

    faults, made, stop = PluginFaults(budget_s=0.1), [], threading.Event()

    def decide():
        for _ in range(20):
            if stop.is_set():
                break
            faults.call("modality", time.sleep, 0.05)
            made.append(1)
        return "decided"

    with pytest.raises(PluginOverrun):
        faults.call("policy", decide)
    stop.set()
    assert len(made) < 20  # abandoned while it still had calls to make


@pytest.mark.parametrize("budget_s", [None, 0.1])
def test_a_disabled_plugin_is_not_called_again(budget_s):
    """A ``decide`` that calls a failing modality again and again after it was disabled: it is run
    once, so, when it overruns, its overrun excuses the policy once (each run excused 0.1 s more:
    ten ran 1 s under a 0.1 s budget)."""
    faults, ran = PluginFaults(budget_s=budget_s), []

    def slow() -> None:
        ran.append(1)
        if budget_s is None:
            raise RuntimeError("boom")
        time.sleep(0.3)

    def decide():
        for _ in range(10):
            try:
                faults.call("tap", slow)
            except PluginFault:
                faults.disable("tap", "overran")
        return "decided"

    faults.call("policy", decide)
    assert len(ran) == 1
    with pytest.raises(PluginFault, match="disabled"):
        faults.call("tap", slow)


def test_the_collector_s_pauses_during_a_nested_overrun_are_excused_once(monkeypatch):
    """A nested call that overruns while the collector pauses for a second: its caller's deadline
    already excuses the pause, so the wait excused for the overrun leaves it out (it was counted
    twice, and the caller ran a second more than the bound)."""
    import threading

    from dialog import guard
    from dialog.guard import _on_helper

    paused_s, collections, release = 1.0, FakeCollections(), threading.Event()
    monkeypatch.setattr(guard, "_timing", [collections])
    faults, seen = PluginFaults(budget_s=0.1), []

    def slow() -> None:
        collections.seconds += paused_s  # as ``_Collections`` counts a pause
        release.wait(5.0)

    def decide():
        began = time.perf_counter()
        with pytest.raises(PluginOverrun):
            faults.call("modality", slow)
        seen.append((_on_helper.call.excused, time.perf_counter() - began))
        return "decided"

    try:
        assert faults.call("policy", decide) == "decided"
    finally:
        release.set()
    excused, waited = seen[0]
    assert excused <= waited - paused_s


def test_a_guarded_call_from_a_plugin_s_own_thread_gets_a_helper_of_its_own():
    """A ``decide`` that calls a quick modality from a thread of its own (a pool): the call is timed
    as a top-level one, on a fresh helper; it used to queue behind the ``decide`` waiting on it,
    and both were declared overruns. Two threads calling at once do not queue either."""
    import threading

    faults, results = PluginFaults(budget_s=0.5), []

    def worker() -> None:
        results.append(faults.call("modality", sum, [1, 2]))

    def decide():
        thread = threading.Thread(target=worker)
        thread.start()
        thread.join()
        return "decided"

    assert faults.call("policy", decide) == "decided"
    assert results == [3]
    release = threading.Event()
    slow = threading.Thread(target=faults.call, args=("slow", release.wait, 5.0))
    slow.start()
    try:
        assert faults.call("quick", sum, [1, 2]) == 3  # while the slow one runs
    finally:
        release.set()
        slow.join()


def test_what_a_fault_did_is_recorded_not_read_back_from_its_words(domain_with, capsys):
    """A policy that failed (the robot waited) whose exception says 'disabled (from trial': still not
    a plugin the trials ran without. Each fault is a record: its kind, label and whether it is out."""
    args = ["--policy", "odd", "--trials", "2", "--workers", "1"]
    assert main(["simulate", domain_with("decide wordy"), *args]) == 1
    err = capsys.readouterr().err
    assert "the robot waits instead (from trial 1)" in err and "without it" not in err
    from dialog.domain import load_domain
    from dialog.guard import Fault
    from dialog.model import compile_model

    model = compile_model(load_domain(domain_with("nan")))
    model.faults.disable("tap", "sampled likelihoods were NaN")
    model.faults.report("solver 'odd' (plugin faulty_nan)", "decide raised KeyError(1)")
    assert list(model.faults.found.values()) == [
        Fault("modality", "tap", "modality 'tap' (plugin faulty_nan)", "sampled likelihoods were NaN"),
        Fault(
            "policy",
            "solver 'odd' (plugin faulty_nan)",
            "solver 'odd' (plugin faulty_nan)",
            "decide raised KeyError(1)",
            False,
        ),
    ]
    assert model.faults.drain() == [  # the loops' pairs: the name the filter knows it by, the message
        ("tap", "sampled likelihoods were NaN; modality disabled"),
        ("solver 'odd' (plugin faulty_nan)", "decide raised KeyError(1); the robot waits instead"),
    ]
