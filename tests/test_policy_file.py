"""Policy files: a round trip, every refusal, and ``deixis solve`` / ``--policy FILE`` on the CLI."""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import pytest
from pydantic import BaseModel, ConfigDict, Field

from dialog.actions import WAIT, Action
from dialog.belief import Belief
from dialog.commands import main
from dialog.context import Question, StepContext
from dialog.errors import UserError
from dialog.policy_file import read_policy_file, write_policy_file
from dialog.pomdp import compile_pomdp
from dialog.sensors import Sensors
from dialog.session.setup import inputs_for
from dialog.solver import Decision, Policy, Solver, solver_policy
from tests.conftest import make_registry
from tests.test_plugins import plugin, registers

ROOT = Path(__file__).resolve().parents[1]

DOMAIN = """
name: pair
items:
  - {id: left, words: [cup, red]}
  - {id: right, words: [cup, blue]}
  - {id: far, words: [bowl]}
layouts:
  near:
    items: {left: [-0.1, 0.6, 0.0], right: [0.1, 0.6, 0.0], far: [0.5, 0.6, 0.0]}
    person: {head: [0.0, 2.0, 0.9], hand: [0.0, 1.6, 0.5]}
    robot: {face: [0.0, 0.0, 0.9]}
  wide:
    items: {left: [-0.5, 0.6, 0.0], right: [0.0, 0.6, 0.0], far: [0.5, 0.6, 0.0]}
    person: {head: [0.0, 2.0, 0.9], hand: [0.0, 1.6, 0.5]}
    robot: {face: [0.0, 0.0, 0.9]}
modalities:
  language: {model: unigram, p_l: 0.6}
  response: {model: pvd}
  gesture: {sigma: 0.1, p_g: 0.3}
feedback:
  highlight: {reward: -2.0}
  point: {reward: -6.0, enabled: false}
"""

OPTIONS = {"beliefs": 150, "samples_per_item": 16}


@pytest.fixture(scope="module")
def solved(build, tmp_path_factory):
    model = build(DOMAIN)
    policy = solver_policy(compile_pomdp(model), "perseus", OPTIONS, seed=0)
    path = tmp_path_factory.mktemp("policy") / "pair.json"
    write_policy_file(path, model, "perseus", OPTIONS, policy)
    return model, policy, path


def test_a_policy_file_decides_as_the_solved_policy(solved):
    model, policy, path = solved
    loaded = read_policy_file(path, model)
    beliefs = [[1 / 3] * 3, [0.6, 0.3, 0.1], [0.05, 0.9, 0.05]]
    contexts = [
        StepContext(),
        StepContext(Question("highlight", 1), 0.0),
        StepContext(Question("highlight", 2), 5.0),
    ]
    for probs in beliefs:
        belief = Belief.from_probs(model.item_ids, probs)
        for ctx in contexts:
            assert loaded.decide(belief, ctx) == policy.decide(belief, ctx)
            assert loaded.decide(belief, ctx).values == pytest.approx(policy.decide(belief, ctx).values)


def test_the_file_names_what_it_was_solved_for(solved):
    _, _, path = solved
    data = json.loads(path.read_text())
    assert (data["format"], data["version"], data["solver"]) == ("deixis-policy", 1, "perseus")
    assert (data["domain"]["name"], data["layout"], data["feedback"], data["items"]) == (
        "pair",
        "near",
        ["highlight"],
        ["left", "right", "far"],
    )
    assert len(data["domain"]["fingerprint"]) == 64
    assert {s["question"]["item"] for s in data["policy"]["sets"] if s["question"]} == {
        "left",
        "right",
        "far",
    }


def refusal(path, model) -> str:
    with pytest.raises(UserError) as exc:
        read_policy_file(path, model)
    return str(exc.value)


@pytest.mark.parametrize(
    "change, says",
    [
        (
            lambda text: text.replace("name: pair", "name: other"),
            "solved for domain 'pair', not 'other'",
        ),
        (
            lambda text: text.replace("words: [bowl]", "words: [bowl, dish]"),
            "different version of domain 'pair'",
        ),
    ],
)
def test_refuses_another_domain(solved, build, change, says):
    _, _, path = solved
    assert says in refusal(path, build(change(DOMAIN)))


def test_refuses_another_layout(solved, build):
    _, _, path = solved
    assert "solved for layout 'near', not 'wide'" in refusal(path, build(DOMAIN, layout="wide"))


@pytest.mark.parametrize("feedback, now", [([], "none"), (["highlight", "point"], "highlight, point")])
def test_refuses_another_feedback_set(solved, build, feedback, now):
    _, _, path = solved
    assert f"solved for feedback highlight, not {now}" in refusal(path, build(DOMAIN, feedback=feedback))


def test_refuses_another_set_of_modalities(solved, build):
    _, _, path = solved
    fewer = build(DOMAIN, modalities=["language", "response"])
    says = "solved with modalities language, response, gesture, not language, response (use --modalities)"
    assert says in refusal(path, fewer)


def rewrite(path, tmp_path, edit):
    data = json.loads(path.read_text())
    edit(data)
    out = tmp_path / "edited.json"
    out.write_text(json.dumps(data))
    return out


def test_refuses_another_format_version(solved, tmp_path):
    model, _, path = solved
    edited = rewrite(path, tmp_path, lambda d: d.update(version=2))
    assert "policy format version 2, but this Deixis reads version 1" in refusal(edited, model)


def test_refuses_what_is_not_a_policy_file(solved, tmp_path):
    model, _, path = solved
    (tmp_path / "notes.json").write_text("these are not the α-vectors you are looking for")
    assert "is not a policy file: it is not JSON" in refusal(tmp_path / "notes.json", model)
    (tmp_path / "list.json").write_text("[1, 2, 3]")
    assert "is not a policy file" in refusal(tmp_path / "list.json", model)
    assert "cannot read the policy file" in refusal(tmp_path / "missing.json", model)


def test_refuses_a_policy_file_of_the_wrong_shape(solved, tmp_path):
    model, _, path = solved
    no_items = rewrite(path, tmp_path, lambda d: d.pop("items"))
    assert "not a valid policy file: items: Field required" in refusal(no_items, model)

    def shorten(d):
        d["policy"]["sets"][0]["vectors"][0] = [1.0, 2.0]

    assert "the α-vector set for no question: needs one action per vector and vectors of 3 finite numbers" in refusal(
        rewrite(path, tmp_path, shorten), model
    )
    assert "one α-vector set for each" in refusal(rewrite(path, tmp_path, lambda d: d["policy"]["sets"].pop()), model)
    twice = rewrite(path, tmp_path, lambda d: d["policy"]["sets"].append(d["policy"]["sets"][0]))
    assert "the α-vector set for no question: given twice" in refusal(twice, model)


def test_refuses_a_set_past_the_settling_age(solved, tmp_path):
    model, _, path = solved

    def age_past(d):
        policy = d["policy"]
        settled = next(s for s in policy["sets"] if s["question"] is not None and s["age"] is None)
        settled["age"] = policy["settling_age"]

    says = refusal(rewrite(path, tmp_path, age_past), model)
    assert "is not a valid perseus policy: the α-vector set for highlight(" in says
    ages = json.loads(path.read_text())["policy"]["settling_age"]
    assert f"age {ages} is past the settling age, {ages}" in says


def test_deixis_solve_writes_a_policy_that_script_uses(tmp_path, capsys):
    domain = tmp_path / "pair.yaml"
    domain.write_text(DOMAIN)
    out = tmp_path / "pair.json"
    args = [
        "solve",
        str(domain),
        "--layout",
        "wide",
        "-o",
        str(out),
        "--option",
        "beliefs=150",
        "--option",
        "samples_per_item=16",
        "--input",
        "text",  # a script is a chat: solve for its sensors
    ]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "with perseus in" in printed and "value at the uniform belief" in printed and out.exists()
    assert main(["script", str(domain), "--layout", "wide", "--policy", str(out), "--json", "cup red"]) == 0
    turn = json.loads(capsys.readouterr().out.splitlines()[0])
    assert turn["action"]["kind"] in {"wait", "pick", "highlight"} and len(turn["values"]) == 1 + 3 + 3
    # the same file on another layout is refused with one line, no traceback
    assert main(["script", str(domain), "--policy", str(out), "cup"]) == 1
    assert "solved for layout 'wide', not 'near'" in capsys.readouterr().err
    # and a policy solved for the thesis's streams (the default) is refused by a chat, naming the sensors
    assert main([*args[:-2], "-o", str(tmp_path / "streams.json")]) == 0
    capsys.readouterr()
    streams = ["script", str(domain), "--layout", "wide", "--policy", str(tmp_path / "streams.json"), "cup"]
    assert main(streams) == 1
    assert "solved for sensors (streamed: " in capsys.readouterr().err


def test_deixis_solve_refuses_an_online_solver(tmp_path, capsys):
    domain = tmp_path / "pair.yaml"
    domain.write_text(DOMAIN)
    assert main(["solve", str(domain), "--solver", "sparse-sampling", "-o", str(tmp_path / "x.json")]) == 1
    assert "decides online" in capsys.readouterr().err


def test_a_refused_policy_names_the_solve_that_fits_and_that_command_works(tmp_path, capsys):
    domain = tmp_path / "pair.yaml"
    domain.write_text(DOMAIN)
    streams = tmp_path / "streams.json"
    small = ["--option", "beliefs=150", "--option", "samples_per_item=16"]
    assert main(["solve", str(domain), "--layout", "wide", "-o", str(streams), *small]) == 0
    capsys.readouterr()
    assert main(["script", str(domain), "--layout", "wide", "--policy", str(streams), "cup"]) == 1
    err = capsys.readouterr().err.strip()
    chat = tmp_path / "streams-text.json"  # a new file: the refused one still fits a simulation
    solved_as = "--option samples_per_item=16 --option beliefs=150"  # its options, not Perseus's defaults
    advice = f"make one with: deixis solve {domain} --layout wide --input text {solved_as} -o {chat}"
    assert err.endswith(advice), err
    assert main(shlex.split(advice.removeprefix("make one with: deixis "))) == 0
    assert main(["script", str(domain), "--layout", "wide", "--policy", str(chat), "--json", "cup"]) == 0
    capsys.readouterr()
    # and the chat's file, used by a simulation (every modality streamed), names --input sim
    assert main(["simulate", str(domain), "--layout", "wide", "--policy", str(chat), "--trials", "2"]) == 1
    assert f"--layout wide --input sim {solved_as} -o {tmp_path / 'streams-text-sim.json'}" in capsys.readouterr().err


def test_the_advice_spells_out_the_model_and_the_inputs_of_any_sensors(solved, build):
    model, _, path = solved
    speech = Sensors.with_modes(model, {"language": "streamed", "response": "streamed", "gesture": "turns"})
    assert inputs_for(model, speech) == ["text", "mic"]
    assert inputs_for(model, Sensors.streaming(model)) == ["sim"] and inputs_for(model, Sensors.chat(model)) == ["text"]
    with pytest.raises(UserError) as exc:
        read_policy_file(path, model, speech)
    says = "make one with: deixis solve pair --layout near --feedback highlight --modalities language,response,gesture"
    options = "--option beliefs=150 --option samples_per_item=16"  # as the file has them
    assert f"{says} --input text --input mic {options} -o {path.with_name('pair-text-mic.json')}" in str(exc.value)
    ray = Sensors.with_modes(model, {"language": "turns", "response": "turns", "gesture": "streamed"})
    assert inputs_for(model, ray) is None
    with pytest.raises(UserError) as exc:
        read_policy_file(path, model, ray)
    assert "no deixis solve --input gives these sensors; use --policy perseus" in str(exc.value)


PERSEUS_BLOCK = ROOT / "docs" / "perseus.md"


def test_the_perseus_docs_commands_work_as_written(tmp_path, monkeypatch, capsys):
    """The first code block of docs/perseus.md, in order, with smaller numbers so that it is quick."""
    text = PERSEUS_BLOCK.read_text()
    block = text.split("```\n", 2)[1]
    monkeypatch.chdir(tmp_path)
    for line in block.splitlines():
        args = shlex.split(line.split("#")[0])
        assert args[0] == "deixis"
        args = [a.replace("5000", "300") for a in args[1:]]
        if args[0] == "solve":
            args += ["--option", "beliefs=150", "--option", "samples_per_item=16"]
        if "--trials" in args:
            args[args.index("--trials") + 1] = "3"
        assert main(args) == 0, (line, capsys.readouterr().err)


def bad_field(solved, tmp_path, edit) -> str:
    model, _, path = solved
    return refusal(rewrite(path, tmp_path, edit), model)


@pytest.mark.parametrize(
    "edit, says",
    [
        (
            lambda d: d["options"].update(samples_per_item=10**9),
            "is not a valid policy file: options.samples_per_item: Input should be less than or equal to 4096",
        ),
        (lambda d: d["options"].update(depth=3), "is not a valid policy file: options.depth: Extra inputs"),
        (
            lambda d: d["policy"].update(samples_per_item=4097),
            "is not a valid perseus policy: samples_per_item: Input should be less than or equal to 4096",
        ),
        (lambda d: d["policy"].update(observation_seed=2**63), "observation_seed: Input should be less than"),
        (lambda d: d["policy"].update(settling_age=3), "settling_age: 3, but this model's is "),
        (lambda d: d["policy"]["sets"][0]["vectors"][0].__setitem__(0, 1e300), "within ±"),
        (lambda d: d["sensors"].update(gesture="bogus"), "is not a valid policy file: sensors: unknown sensor mode"),
        (lambda d: d["items"].reverse(), "is not a valid policy file: items: not this domain's, left, right, far"),
    ],
)
def test_every_field_is_checked_before_it_is_used(solved, tmp_path, edit, says):
    assert says in bad_field(solved, tmp_path, edit)


class Table(BaseModel):
    model_config = ConfigDict(extra="forbid")
    rows: int = Field(4, ge=1, le=64)


class TablePolicy(Policy):
    """A third-party offline solver's policy: it always waits, and saves its table's size."""

    def __init__(self, rows: int):
        self.rows = rows

    def decide(self, belief, ctx):
        return Decision(Action(WAIT))

    def to_payload(self):
        return {"rows": self.rows}


class TableSolver(Solver):
    name = "table"
    Config = Table

    def solve(self, pomdp, config, rng):
        return TablePolicy(config.rows)

    def load_policy(self, pomdp, payload):
        return TablePolicy(payload["rows"])  # a KeyError on a damaged file: its bug, reported in one line


@pytest.fixture(scope="module")
def third_party(build, tmp_path_factory):
    model = build(DOMAIN, registry=make_registry(plugin("table_plugin", register_solvers=registers(TableSolver()))))
    path = tmp_path_factory.mktemp("table") / "table.json"
    write_policy_file(path, model, "table", {"rows": 4}, solver_policy(compile_pomdp(model), "table", {}))
    return model, None, path  # shaped as ``solved``, for ``bad_field``


def test_a_third_party_solvers_file_is_checked_by_the_same_rules(third_party, tmp_path):
    model, _, path = third_party
    assert isinstance(read_policy_file(path, model), TablePolicy)
    assert "is not a valid policy file: options.rows: Input should be less than or equal to 64" in bad_field(
        third_party, tmp_path, lambda d: d["options"].update(rows=10**9)
    )
    says = bad_field(third_party, tmp_path, lambda d: d["policy"].clear())
    assert says.endswith(
        "edited.json: solver 'table' (plugin table_plugin) failed to load its policy: KeyError('rows')"
    )


def test_a_loaded_policy_is_checked_and_named_as_a_solved_one(third_party, build, tmp_path, monkeypatch):
    """Named after its solver and plugin (a fault of its ``decide`` says so); a ``load_policy`` that
    gives no ``Policy`` is one line, not a robot whose every decision fails."""
    model, _, path = third_party
    assert read_policy_file(path, model).made_by == "solver 'table' (plugin table_plugin)"
    monkeypatch.setattr(TableSolver, "load_policy", lambda self, pomdp, payload: None)
    with pytest.raises(UserError) as exc:
        read_policy_file(path, model)
    assert str(exc.value) == (
        f"{path}: solver 'table' (plugin table_plugin) failed to load its policy: "
        "load_policy should give a dialog.solver.Policy, not None"
    )


def test_the_advice_carries_the_refused_file_s_solver_options_and_seed(third_party, tmp_path):
    model, _, _ = third_party
    path = tmp_path / "table.json"
    policy = solver_policy(compile_pomdp(model), "table", {"rows": 9})
    write_policy_file(path, model, "table", {"rows": 9}, policy, seed=7)
    with pytest.raises(UserError) as exc:
        read_policy_file(path, model, Sensors.chat(model))
    assert str(exc.value).endswith(
        f"--input text --solver table --option rows=9 --seed 7 -o {tmp_path / 'table-text.json'}"
    )


def test_the_advice_starts_from_the_domain_s_options_and_spells_values_as_option_reads_them(tmp_path, capsys):
    """A domain whose policy section sets Perseus's options: the advice gives only what the file adds to
    them, and a float as YAML reads it back (JSON's 1e-05 is a string to YAML 1.1)."""
    domain = tmp_path / "pair.yaml"
    domain.write_text(DOMAIN + "policy: {name: perseus, beliefs: 150, samples_per_item: 16}\n")
    streams = tmp_path / "streams.json"
    assert main(["solve", str(domain), "--layout", "wide", "-o", str(streams), "--option", "tolerance=0.00001"]) == 0
    capsys.readouterr()
    assert main(["script", str(domain), "--layout", "wide", "--policy", str(streams), "cup"]) == 1
    advice = capsys.readouterr().err.strip().split("make one with: deixis ")[1]
    assert "--option tolerance=1.0e-05" in advice and "beliefs" not in advice, advice
    assert main(shlex.split(advice)) == 0
    made = json.loads((tmp_path / "streams-text.json").read_text())["options"]
    assert made == json.loads(streams.read_text())["options"]
