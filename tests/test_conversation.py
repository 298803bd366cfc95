"""The robot in a conversation: it plans over the sensors a session has (docs/model.md §5c).

A chat has no eye tracker and a person who has finished a typed turn says nothing more
until the robot answers, so the robot asks at once instead of waiting for evidence that
will not come; with a simulated person streaming every modality it plans as the thesis's
robots did. The exchanges here are the issue's must-shows, on every seed 0-19, through
``deixis script``, ``deixis run --headless`` with piped turns, and the TUI.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from dialog.commands import main
from dialog.context import BatchContext, StepContext
from dialog.domain import load_domain
from dialog.inputs import IN_TURNS, STREAMED
from dialog.model import compile_model
from dialog.pomdp import compile_pomdp
from dialog.sampling import sample_items
from dialog.sensors import Sensors
from dialog.session.log import read_log
from plugins.sim_input import SimInput
from plugins.text_input import Text

ROOT = Path(__file__).resolve().parent.parent
SEEDS = range(20)

# the must-show exchanges: (domain, options, turns, what the robot does after each turn)
MARKERS = ("pvd", [], ["the marker", "no", "no"], ["highlight marker", "highlight other marker", "pick third marker"])
GLASSES = ("pvd", [], ["the glass", "no"], ["highlight glass", "pick other glass"])
FETCH = ("fetch", ["--layout", "ambiguous"], ["the marker"], ["point marker"])


def script_actions(domain, options, turns, seed):
    assert main(["script", domain, *options, "--seed", str(seed), "--json", *turns]) == 0


def check_markers(actions):
    """highlight a marker; after "no" another marker; after "no" the third marker is picked."""
    markers = {"marker_1", "marker_2", "marker_3"}
    first, second, third = actions
    assert first["kind"] == "highlight" and first["item"] in markers, actions
    assert second["kind"] == "highlight" and second["item"] in markers - {first["item"]}, actions
    assert third == {"kind": "pick", "item": (markers - {first["item"], second["item"]}).pop()}, actions


def check_glasses(actions):
    glasses = {"glass_1", "glass_2"}
    first, second = actions
    assert first["kind"] == "highlight" and first["item"] in glasses, actions
    assert second == {"kind": "pick", "item": (glasses - {first["item"]}).pop()}, actions


def check_fetch(actions):
    assert actions[0]["kind"] == "point" and actions[0]["item"] in {"marker_1", "marker_2"}, actions


CASES = [(MARKERS, check_markers), (GLASSES, check_glasses), (FETCH, check_fetch)]


@pytest.mark.parametrize("case,check", CASES, ids=["markers", "glasses", "fetch-ambiguous"])
def test_deixis_script_ends_the_same_way_on_every_seed(case, check, capsys):
    domain, options, turns, _ = case
    endings = set()
    for seed in SEEDS:
        script_actions(domain, options, turns, seed)
        lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
        actions = [line["action"] for line in lines]
        check(actions)
        endings.add(json.dumps(actions))
    assert len(endings) == 1, endings  # not "within noise": the same for every seed


def headless(domain, options, turns, seed, tmp_path):
    log = tmp_path / f"{domain}-{seed}.jsonl"
    command = [sys.executable, str(ROOT / "cli.py"), "run", domain, *options, "--headless", "--seed", str(seed)]
    started = time.monotonic()
    done = subprocess.run(
        [*command, "--log", str(log)], input="\n".join(turns) + "\n", capture_output=True, text=True, timeout=60
    )
    took = time.monotonic() - started
    assert done.returncode == 0, done.stderr
    events = read_log(log)[0]
    return events, took


@pytest.mark.parametrize("case,check", CASES, ids=["markers", "glasses", "fetch-ambiguous"])
@pytest.mark.parametrize("seed", [0, 7, 19])
def test_piped_turns_into_a_headless_run_end_the_same_way(case, check, seed, tmp_path):
    domain, options, turns, _ = case
    events, took = headless(domain, options, turns, seed, tmp_path)
    actions = [e for e in events if e["event"] == "action"]
    check([a["action"] for a in actions])
    observed = [e for e in events if e["event"] == "observation"]
    # the robot answers every turn in the step that took the turn in
    assert [a["step"] for a in actions] == [o["step"] for o in observed]
    session = events[0]
    assert set(session["sensors"].values()) == {"turns"} and session["timeout_s"] is None
    end = events[-1]
    assert end["event"] == "end" and end["reason"] == "end of input"
    # the session ends once the last turn is answered, not at a 30 s timeout: its last answer
    # comes within the robot's actions' own durations (a question takes 1 s or 2.5 s)
    assert end["t"] - observed[-1]["t"] < 5.0 and took < 20.0


def test_a_piped_session_exits_within_5_s_of_its_last_answer(tmp_path):
    events, took = headless("pvd", [], ["the marker", "no", "no"], 0, tmp_path)
    last_answer = [e for e in events if e["event"] == "observation"][-1]["t"]
    assert events[-1]["t"] - last_answer < 5.0
    assert took - events[-1]["t"] < 5.0  # and the process with it


def test_the_tui_asks_answers_and_picks(tmp_path):
    """The Pilot drives the chat box, typing each answer at once; the log shows the question in
    the step of the request, and each later reply once the question before is over."""
    import asyncio

    from dialog.session.setup import SessionSettings
    from plugins.tui.app import DeixisApp

    log = tmp_path / "tui.jsonl"

    async def talk() -> None:
        app = DeixisApp(SessionSettings("pvd"), log=str(log), steady=True)
        async with app.run_test(size=(100, 30)) as pilot:
            await wait_until(pilot, lambda: app.live is not None)
            for turn in MARKERS[2]:
                count = len(actions_in(log))
                app.chat.value = turn
                await pilot.press("enter")
                await wait_until(pilot, lambda c=count: len(actions_in(log)) > c)
            await wait_until(pilot, lambda: "picks" in " ".join(s.text for s in app.transcript.lines))
            app.live.stop()

    asyncio.run(talk())
    events = read_log(log)[0]
    actions = [e for e in events if e["event"] == "action"]
    check_markers([a["action"] for a in actions])
    observed = [e for e in events if e["event"] == "observation"]
    assert actions[0]["step"] == observed[0]["step"]
    highlight_s, tick = 1.0, 1 / 14  # pvd's highlight duration and rate
    for before, turn, reply in zip(actions[:-1], observed[1:], actions[1:], strict=True):
        assert reply["t"] <= max(turn["t"], before["t"] + highlight_s) + 1.5 * tick


async def wait_until(pilot, condition, timeout: float = 10.0) -> None:
    for _ in range(int(timeout / 0.02)):
        if condition():
            return
        await pilot.pause(0.02)
    raise AssertionError("timed out")


def actions_in(log: Path) -> list:
    if not log.exists():
        return []
    return [e for e in read_log(log)[0] if e["event"] == "action"]


def test_what_carries_no_evidence_is_said_and_opens_no_trial(capsys):
    assert main(["script", "pvd", "the banana", "no", "the glass"]) == 0
    out = capsys.readouterr().out
    assert "'the banana': no word the robot knows" in out
    assert "'no': an answer, but no question is pending" in out
    assert out.count("robot:") == 1  # only "the glass" opened the trial


# --- the sensors -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def pvd():
    return compile_model(load_domain("pvd"))


def test_sources_declare_how_they_deliver_and_the_session_plans_with_it(pvd):
    assert Sensors.of(pvd, [SimInput.delivers]) == Sensors.streaming(pvd)
    chat = Sensors.of(pvd, [Text.delivers])
    assert chat == Sensors.chat(pvd) and chat.turn_based
    assert chat.planned_in_reply("response") and not chat.planned_in_reply("gaze")
    assert not any(chat.planned_always(name) for name in pvd.modalities)
    with_mic = Sensors.of(pvd, [Text.delivers, {"speech": STREAMED}])
    assert with_mic.modes == {"language": "streamed", "response": "streamed", "gesture": "turns", "gaze": "turns"}
    assert Sensors.of(pvd, [{"speech": IN_TURNS}]).modes["gaze"] == "absent"


def old_sample_children(pomdp, probs, batch, width, rng):
    """The thesis's planner as it was before sensors: every modality at every step."""
    m, a, n = len(probs), len(pomdp.nonterminal), pomdp.n
    items = sample_items(probs, width, rng)
    children = pomdp.child_contexts(batch, width)
    per_action = np.broadcast_to(items.reshape(m, 1, width), (m, a, width)).reshape(-1)
    shared = BatchContext.repeat(StepContext(), m * width, pomdp.kinds)
    likelihood = np.ones((m, a, width, n))
    for modality in pomdp.model.modalities.values():
        if modality.depends_on_context:
            likelihood *= modality.sample_likelihoods(per_action, children, rng).reshape(m, a, width, n)
        else:
            likelihood *= modality.sample_likelihoods(items, shared, rng).reshape(m, 1, width, n)
    posterior = (probs[:, None, None, :] * likelihood).reshape(-1, n)
    return posterior / posterior.sum(axis=1, keepdims=True)


@pytest.mark.parametrize("domain,layout", [("pvd", None), ("fetch", "ambiguous"), ("tabletop", None)])
def test_with_every_modality_streamed_the_planner_is_the_thesis_s(domain, layout):
    model = compile_model(load_domain(domain), layout)
    pomdp = compile_pomdp(model, Sensors.of(model, [SimInput.delivers]))
    assert pomdp.waiting_pays and not pomdp.exact and list(pomdp.expanded) == list(pomdp.nonterminal)
    probs = np.random.default_rng(1).dirichlet(np.ones(model.world.n), size=3)
    batch = BatchContext.repeat(StepContext(), 3, pomdp.kinds)
    new, _ = pomdp.sample_children(probs, batch, 10, np.random.default_rng(5))
    old = old_sample_children(pomdp, probs, batch, 10, np.random.default_rng(5))
    np.testing.assert_allclose(new, old, rtol=1e-12)  # the same draws; the planner's products in another order


def test_in_a_chat_waiting_is_dominated_and_answers_are_exact(pvd):
    pomdp = compile_pomdp(pvd, Sensors.chat(pvd))
    assert not pomdp.waiting_pays and pomdp.exact
    assert 0 not in pomdp.expanded  # wait
    # the reply to a highlight of marker_1 with belief 1/3 on each marker: yes, no or nothing
    probs = np.array([[0, 1 / 3, 0, 0, 1 / 3, 1 / 3]])
    posterior, weights, _ = pomdp.enumerate_children(probs, BatchContext.repeat(StepContext(), 1, pomdp.kinds))
    row = list(pomdp.expanded).index(
        pomdp.actions.index(next(a for a in pomdp.actions if a.label(pvd.item_ids) == "highlight(marker_1)"))
    )
    p_r, p_rc = 0.6, 0.999
    yes = p_r * (p_rc / 3 + (1 - p_rc) * 2 / 3)  # eq. 7.7, 7.8 averaged over the belief
    np.testing.assert_allclose(weights[row], [1 - p_r, yes, p_r - yes])
    np.testing.assert_allclose(posterior.reshape(len(pomdp.expanded), 3, -1)[row, 0], probs[0])  # nothing: unchanged


# --- one set of rules for every loop -----------------------------------------------------


def test_the_live_loop_and_the_simulator_agree_on_a_fake_clock():
    """The live session with a simulated person, stepped on the tick grid, and the simulator
    with the same person and seeds, make the same decisions at the same times."""
    from dialog.policy import resolve_policy
    from dialog.session.loop import Session
    from dialog.sim.config import SimulationConfig
    from dialog.sim.person import SimulatedPerson
    from dialog.sim.trial import TrialRunner
    from plugins.sim_input import RunningPerson

    model = compile_model(load_domain("fetch"), "ambiguous")
    config = SimulationConfig.model_validate(model.domain.simulation)
    rate = model.domain.rate_hz
    for seed, desired in [(3, 2), (4, 5), (11, 0)]:
        sensors = Sensors.streaming(model)
        live_policy = resolve_policy(model, None, seed=seed, sensors=sensors)
        source = RunningPerson.__new__(RunningPerson)
        source.person = SimulatedPerson(model, config, np.random.default_rng(seed))
        source.next_item = lambda d=desired: d
        source.order = []
        records = []
        session = Session(model, live_policy, [source], [records.append], trials=1, timeout_s=30.0, clock=lambda: 0.0)
        session._start_trial(0.0)
        k = 0
        while not session.stop_event.is_set():
            session.step(k / rate)
            k += 1
        live = [(r["t"], r["action"]["kind"], r["action"]["item"]) for r in records if r["event"] == "action"]

        sim_policy = resolve_policy(model, None, seed=seed, sensors=sensors)
        runner = TrialRunner(model, compile_pomdp(model, sensors), sim_policy, 30.0)
        decisions = []
        original = sim_policy.decide

        def recording(belief, ctx, original=original, decisions=decisions):
            decision = original(belief, ctx)
            decisions.append(decision)
            return decision

        sim_policy.decide = recording
        person = SimulatedPerson(model, config, np.random.default_rng(seed))
        times = []
        acted = person.robot_acted

        def noting(action, now, acted=acted, times=times):
            times.append(now)
            acted(action, now)

        person.robot_acted = noting
        result = runner.run(person, desired)
        ids = model.item_ids
        simulated = [
            (round(t, 6), d.action.kind, None if d.action.item is None else ids[d.action.item])
            for t, d in zip(times, decisions, strict=True)
        ]
        assert live == simulated, seed
        picked = [r for r in records if r["event"] == "trial" and r["status"] == "picked"]
        assert picked and picked[0]["item"] == ids[result.picked]


def test_a_source_that_starts_streaming_is_planned_for_and_replay_follows(tmp_path):
    """A source redeclares what it delivers (a headset starts sending gaze): the session replans
    from its next step, logs a ``sensors`` event, and replay rebuilds the same policy there."""
    from dialog.inputs import ANY_KIND, InputSource, RunningSource
    from dialog.observation import speech
    from dialog.registry import build_registry
    from dialog.session.replay import replay
    from dialog.session.setup import SessionSettings, assemble_session

    class Headset(RunningSource):
        polled = False

        def __init__(self, context):
            self.context, self.delivers = context, {ANY_KIND: IN_TURNS}

        def run(self, emit, stop):
            emit(speech(["the", "glass"], self.context.clock(), "headset"))
            stop.wait(0.3)
            self.delivers = {ANY_KIND: STREAMED}  # from now on it streams everything
            self.context.redeclared()
            stop.wait(0.3)
            emit(speech(["no"], self.context.clock(), "headset"))
            stop.wait(0.5)

    class HeadsetInput(InputSource):
        name = "headset"

        def open(self, argument, context):
            return Headset(context)

    import types

    from dialog import hookimpl

    module = types.ModuleType("headset_plugin")
    module.register_inputs = hookimpl(lambda register: register(HeadsetInput()))
    registry = build_registry([module], entry_points=False)
    import dialog.model as model_module

    original = model_module.default_registry
    model_module.default_registry = lambda: registry
    try:
        log = tmp_path / "headset.jsonl"
        assembled = assemble_session(SessionSettings("pvd", inputs=["headset"], trials=1, rate_hz=20), [], str(log))
        assembled.session.run()
        assembled.writer.close()
        events = read_log(log)[0]
        changes = [e for e in events if e["event"] == "sensors"]
        assert len(changes) == 1 and set(changes[0]["sensors"].values()) == {"streamed"}
        assert assembled.session.sensors.all_streamed
        assert replay(str(log)).ok
    finally:
        model_module.default_registry = original
