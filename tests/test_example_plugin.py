"""The example third-party plugin, examples/deixis-nod, installed as its own distribution.

pip installs it into a temporary folder (``--target``); ``deixis`` then runs in a
subprocess with that folder on ``PYTHONPATH``, so the ``nod`` modality is found only
through its entry point in the folder's dist-info, as it would be after
``pip install deixis-nod``. The model itself is checked in this process against
values derived by hand from the formulas in its docstring.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import json
import os
import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
import yaml
from pydantic import BaseModel

from dialog.context import BatchContext, Question, StepContext
from dialog.domain.schema import Domain
from dialog.feedback import CompiledFeedback
from dialog.modality import CompileContext, Modality
from dialog.model import compile_model
from dialog.registry import build_registry
from dialog.textlang import parse_turn

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "deixis-nod"
DEMO = EXAMPLE / "demo.yaml"
P_NOD, RELIABILITY = 0.5, 0.9  # demo.yaml's modalities.nod


def _builds_without_isolation() -> bool:
    """setuptools can build a wheel from the environment itself (it needs ``wheel`` before 70.1)."""
    try:
        setuptools_version = metadata.version("setuptools")
    except metadata.PackageNotFoundError:
        return False
    release = tuple(int(part) for part in setuptools_version.split(".")[:2] if part.isdigit())
    return release >= (70, 1) or importlib.util.find_spec("wheel") is not None


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """A folder holding deixis-nod as pip installs it: the module and its dist-info."""
    if importlib.util.find_spec("pip") is None:
        pytest.skip("pip is not available to install examples/deixis-nod as a distribution")
    work = tmp_path_factory.mktemp("deixis-nod")
    source = work / "src"  # a copy, so that the build leaves nothing in the repository
    shutil.copytree(EXAMPLE, source, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
    target = work / "site"
    command = [
        sys.executable,
        "-m",
        "pip",
        "install",
        "--no-deps",
        "--quiet",
        "--disable-pip-version-check",
        "--target",
        str(target),
    ]
    if _builds_without_isolation():
        # fast; otherwise pip fetches setuptools for the build
        command.append("--no-build-isolation")
    result = subprocess.run([*command, str(source)], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, f"pip could not install examples/deixis-nod:\n{result.stdout}\n{result.stderr}"
    return target


@pytest.fixture(scope="module")
def deixis_nod(site):
    """The installed module, imported in this process (for the model's unit tests)."""
    sys.path.insert(0, str(site))
    try:
        module = importlib.import_module("deixis_nod")
    finally:
        sys.path.remove(str(site))
    assert Path(module.__file__).parent == site
    return module


def deixis(*args: str, site: Path | None = None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "DEIXIS_TRACE_HOOKS")}
    if site is not None:
        env["PYTHONPATH"] = str(site)
    return subprocess.run(
        [sys.executable, str(ROOT / "cli.py"), *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def script(*turns: str, site: Path, policy: str | None = None) -> list[dict]:
    options = [] if policy is None else ["--policy", policy]
    result = deixis("script", str(DEMO), "--json", *options, *turns, site=site)
    assert result.returncode == 0, result.stderr
    lines = [json.loads(line) for line in result.stdout.splitlines()]
    assert [line["turn"] for line in lines] == list(turns)
    assert not any("error" in line or "plugin_errors" in line for line in lines), lines
    return lines


# --- packaging and discovery ---------------------------------------------------------


def test_the_example_installs_as_a_distribution_with_one_entry_point(site):
    [dist] = list(metadata.distributions(path=[str(site)]))
    assert dist.metadata["Name"] == "deixis-nod"
    assert [(ep.group, ep.name, ep.value) for ep in dist.entry_points] == [("deixis", "nod", "deixis_nod")]
    assert sorted(p.name for p in site.iterdir() if not p.name.startswith("__")) == [
        f"deixis_nod-{dist.version}.dist-info",
        "deixis_nod.py",
    ]


def test_deixis_plugins_finds_nod_through_its_entry_point(site, deixis_nod):
    result = deixis("plugins", "--json", site=site)
    assert result.returncode == 0, result.stderr
    assert "deixis-nod" not in result.stderr  # no failure reported for it
    [row] = [row for row in json.loads(result.stdout) if row["name"] == "nod"]
    assert row["kind"] == "modality"
    assert row["plugin"] == "deixis-nod"
    [dist] = list(metadata.distributions(path=[str(site)]))
    assert row["version"] == dist.version == deixis_nod.__version__  # the distribution's version
    without = deixis("plugins", "--json")
    assert "nod" not in {row["name"] for row in json.loads(without.stdout)}


def test_the_demo_domain_validates_only_with_the_plugin_installed(site):
    ok = deixis("validate", str(DEMO), site=site)
    assert ok.returncode == 0, ok.stdout + ok.stderr
    missing = deixis("validate", str(DEMO))
    assert missing.returncode == 1
    assert "modalities.nod: unknown modality plugin 'nod'" in missing.stdout + missing.stderr


# --- driven through deixis script -------------------------------------------------------


def answered(prior: dict[str, float], action: dict | None, direction: str) -> dict[str, float]:
    """The belief after a nod ("yes") or shake ("no"), by the model's formula, given the last action.

    demo.yaml enables only ``highlight``, whose interpretation is exact: Pr(nod | i_d) is
    p_nod·reliability for the item asked about and p_nod·(1 − reliability) for the others.
    The language modality sees no words, which is the same for every item.
    """
    ids = list(prior)
    if action is None or action["kind"] == "wait":
        return prior
    if action["kind"] == "pick":  # a new trial, and no question pending: no evidence
        return {i: 1 / len(ids) for i in ids}
    assert action["kind"] == "highlight", action
    right = RELIABILITY if direction == "yes" else 1 - RELIABILITY
    weights = {i: prior[i] * P_NOD * (right if i == action["item"] else 1 - right) for i in ids}
    total = sum(weights.values())
    return {i: w / total for i, w in weights.items()}


def test_a_nod_with_no_question_pending_carries_no_evidence(site):
    [first] = script("/nod", site=site, policy="no-feedback")
    assert first["belief"] == pytest.approx({"glass_1": 1 / 3, "glass_2": 1 / 3, "duck": 1 / 3})


def test_a_nod_confirms_the_question_just_asked_and_a_shake_denies_it(site):
    glass, nod = script("glass", "/nod", site=site, policy="always-ask")
    assert glass["belief"]["glass_1"] == pytest.approx(glass["belief"]["glass_2"])
    # always-ask asks about the top item (the first of a tie)
    assert glass["action"] == {"kind": "highlight", "item": "glass_1"}
    assert nod["belief"] == pytest.approx(answered(glass["belief"], glass["action"], "yes"))
    assert nod["belief"]["glass_1"] > 0.85

    glass, shake = script("glass", "/shake", site=site, policy="always-ask")
    assert shake["belief"] == pytest.approx(answered(glass["belief"], glass["action"], "no"))
    assert shake["belief"]["glass_2"] > shake["belief"]["glass_1"] * 8


def test_nods_follow_whatever_the_domain_policy_asks(site):
    """With the domain's own solver every turn's /nod or /shake answers the previous turn's action."""
    turns = ["glass", "/nod", "glass", "/shake", "/nod"]
    lines = script(*turns, site=site)
    assert any(line["action"]["kind"] == "highlight" for line in lines[:-1]), "the solver never asked"
    for previous, line in zip(lines, lines[1:], strict=False):
        if line["turn"] in ("/nod", "/shake"):
            direction = "yes" if line["turn"] == "/nod" else "no"
            assert line["belief"] == pytest.approx(answered(previous["belief"], previous["action"], direction)), line


# --- the model, by hand ---------------------------------------------------------------

VOICE_ONLY = """
name: three
items:
  - {id: a, words: [apple]}
  - {id: b, words: [banana]}
  - {id: c, words: [cherry]}
modalities:
  nod: {p_nod: 0.5, reliability: 0.9, p_unprompted: 0.02, window_s: 5}
"""
# a "look"-like question: the person may read a question about b as one about a or c
LOOKISH = [[0.8, 0.2, 0.0], [0.1, 0.8, 0.1], [0.0, 0.2, 0.8]]


def look_like(matrix) -> CompiledFeedback:
    """A hand-made question kind: only its interpretation matrix matters to the nod model."""
    matrix = np.asarray(matrix, dtype=float)
    return CompiledFeedback("look", -1.0, 1.0, matrix, tuple(f"look {j}?" for j in range(len(matrix))))


@pytest.fixture(scope="module")
def nod_model(deixis_nod):
    registry = build_registry([deixis_nod], entry_points=False)
    model = compile_model(Domain.model_validate(yaml.safe_load(VOICE_ONLY)), registry=registry)
    plugin = model.registry.get("modality", "nod")
    config = plugin.Config.model_validate(model.domain.modalities["nod"])
    compiled = plugin.compile(config, CompileContext(model.world, {"look": look_like(LOOKISH)}))
    return model, compiled


def test_the_nod_model_by_hand(deixis_nod, nod_model):
    _, nod = nod_model
    asked_b = StepContext(Question("look", 1), 1.0)
    # r = Pr(i_d | about b) = (0.1, 0.8, 0.1); Pr(nod) = 0.5 (r·0.9 + (1 − r)·0.1)
    assert nod.likelihood([deixis_nod.nod("yes")], asked_b) == pytest.approx([0.09, 0.37, 0.09])
    assert nod.likelihood([deixis_nod.nod("no")], asked_b) == pytest.approx([0.41, 0.13, 0.41])
    assert nod.likelihood([], asked_b) == pytest.approx([0.5, 0.5, 0.5])
    # the last head gesture of a step is the answer
    assert nod.likelihood([deixis_nod.nod("no"), deixis_nod.nod("yes")], asked_b) == pytest.approx([0.09, 0.37, 0.09])


@pytest.mark.parametrize(
    "ctx",
    [StepContext(), StepContext(Question("look", 1), 5.0), StepContext(Question("point", 1), 1.0)],
    ids=["nothing-asked", "question-older-than-window", "kind-without-interpretation"],
)
def test_with_no_question_pending_a_nod_carries_no_evidence(deixis_nod, nod_model, ctx):
    _, nod = nod_model
    assert nod.likelihood([deixis_nod.nod("yes")], ctx) == pytest.approx([0.01, 0.01, 0.01])
    assert nod.likelihood([deixis_nod.nod("no")], ctx) == pytest.approx([0.01, 0.01, 0.01])
    assert nod.likelihood([], ctx) == pytest.approx([0.98, 0.98, 0.98])


def test_a_nod_with_a_bad_direction_is_refused(deixis_nod, nod_model):
    from dialog.observation import Observation

    _, nod = nod_model
    with pytest.raises(ValueError, match="'yes' or 'no', not 'maybe'"):
        nod.likelihood([Observation("nod", {"direction": "maybe"})], StepContext())
    with pytest.raises(ValueError, match="'yes' or 'no'"):
        deixis_nod.nod("maybe")


def test_the_chat_commands_take_no_arguments(nod_model):
    model, _ = nod_model
    observations = parse_turn("/nod apple /shake", model.commands, model.world)
    assert [(o.kind, dict(o.data)) for o in observations] == [
        ("speech", {"words": ["apple"]}),
        ("nod", {"direction": "yes"}),
        ("nod", {"direction": "no"}),
    ]


def test_sampling_matches_the_likelihood(deixis_nod, nod_model):
    _, nod = nod_model
    rng = np.random.default_rng(7)
    asked_b = StepContext(Question("look", 1), 1.0)
    draws = [nod.sample(0, asked_b, rng) for _ in range(20000)]
    freq = {d: np.mean([bool(s) and s[0].data["direction"] == d for s in draws]) for d in ("yes", "no")}
    # a person who wants a, asked about b: Pr(nod) = 0.09, Pr(shake) = 0.41
    assert freq["yes"] == pytest.approx(0.09, abs=0.01)
    assert freq["no"] == pytest.approx(0.41, abs=0.015)


@pytest.mark.parametrize(
    ("kind", "since"),
    [(0, 1.0), (-1, 1.0), (1, 1.0), (0, 9.0)],
    ids=[
        "asked-with-look",
        "nothing-asked",
        "kind-without-interpretation",
        "question-older-than-window",
    ],
)
def test_the_batch_sampler_draws_what_sample_then_likelihood_draws(nod_model, kind, since):
    _, nod = nod_model
    m = 20000
    batch = BatchContext(("look", "point"), np.full(m, kind), np.ones(m, dtype=int), np.full(m, since))
    items = np.zeros(m, dtype=int)  # the person wants a; the question (if any) is about b
    fast = nod.sample_likelihoods(items, batch, np.random.default_rng(1))
    # the framework's default: a loop over sample and likelihood
    slow = super(type(nod), nod).sample_likelihoods(items, batch, np.random.default_rng(2))
    assert fast.shape == slow.shape == (m, 3)
    fast_rows, fast_counts = np.unique(fast, axis=0, return_counts=True)
    slow_rows, slow_counts = np.unique(slow, axis=0, return_counts=True)
    assert np.allclose(fast_rows, slow_rows)
    assert np.allclose(fast_counts / m, slow_counts / m, atol=0.015)


# --- an installed plugin on a shipped domain, with no file copied ------------------------------------


def test_modalities_adds_an_installed_modality_to_a_shipped_domain(site):
    """``--modalities`` names the plugin's modality beside the domain's: it gets its default options."""
    result = deixis("script", "pvd", "--modalities", "language,response,nod", "--json", "the glass", "/nod", site=site)
    assert result.returncode == 0, result.stderr
    first, second = (json.loads(line) for line in result.stdout.splitlines())
    assert first["action"]["kind"] == "highlight"  # the nod answers questions: asking pays
    asked = first["action"]["item"]
    assert second["action"] == {"kind": "pick", "item": asked}  # a nod says yes to it


def test_a_command_of_an_installed_but_unused_modality_says_how_to_use_it(site):
    result = deixis("script", "pvd", "the glass", "/nod", site=site)
    assert result.returncode == 1
    assert (
        "/nod is a command of modality 'nod', installed but not used here: add it with --modalities "
        "(with the domain's others) or a modalities.nod section in the domain" in result.stdout
    )


def test_an_installed_modality_with_required_options_says_which(build):
    from dialog.model import ModelError, default_config

    class Needs(Modality):
        name = "needy"
        reads = ("needy",)

        class Config(BaseModel):
            level: int

    with pytest.raises(
        ModelError, match=r"modality 'needy' needs options \(level\): give it a modalities.needy section"
    ):
        default_config(Needs(), "needy")


# --- the simulated person's nods ---------------------------------------------------------------


def nod_answers(deixis_nod, nod_model, **person):
    """``Nod.behaviour`` for VOICE_ONLY's model with the person's options changed, started on item 1."""
    model, _ = nod_model
    config = deixis_nod.NodConfig.model_validate({"person": person})
    compiled = deixis_nod.CompiledNod(config, CompileContext(model.world, {"look": look_like(LOOKISH)}))
    model = dataclasses.replace(model, feedback={"look": look_like(LOOKISH)})  # its look lasts 1.0 s
    behaviour = model.registry.get("modality", "nod").behaviour(compiled, model)
    behaviour.start_trial(1, 0.0, np.random.default_rng(0))
    return behaviour


def test_the_person_nods_once_per_question_for_its_reading(deixis_nod, nod_model):
    from dialog.actions import Action

    person = nod_answers(deixis_nod, nod_model, p_answer=1.0, p_right=1.0, reaction_s=0.25)
    person.robot_acted(Action("look", 0), 2.0, 1)  # asked about a, read as about b: the item it wants
    person.robot_acted(Action("wait"), 3.0, None)  # nothing to answer
    person.robot_acted(Action("look", 1), 4.0, 2)  # read as about c
    assert person.next_time() == pytest.approx(3.25)  # 2.0 + the question's 1.0 s + 0.25 s
    made = person.observations(10.0)
    assert [(o.time, o.data["direction"], o.source) for o in made] == [(3.25, "yes", "sim"), (5.25, "no", "sim")]
    assert person.observations(20.0) == [] and person.next_time() == float("inf")


def test_the_persons_nods_are_right_and_given_as_often_as_its_options_say(deixis_nod, nod_model):
    from dialog.actions import Action

    n, p_answer, p_right = 4000, 0.7, 0.8
    person = nod_answers(deixis_nod, nod_model, p_answer=p_answer, p_right=p_right)
    for k in range(n):
        person.robot_acted(Action("look", 1), float(k), 1)  # read as about the item it wants
    made = person.observations(float(n + 2))
    yes = sum(o.data["direction"] == "yes" for o in made)
    for count, total, p in ((len(made), n, p_answer), (yes, len(made), p_right)):
        assert abs(count - total * p) <= 4 * np.sqrt(total * p * (1 - p))  # four binomial SDs


def test_nods_as_answers_in_a_study_on_a_shipped_domain(site):
    """``deixis study fetch --modalities``: with nods the only answers the robot hears, always-ask's
    questions are answered, so it is right more often than when it hears no answer at all."""

    def study(modalities: str) -> dict:
        args = ("study", "fetch", "--conditions", "always-ask", "--trials", "36", "--modalities", modalities, "--json")
        result = deixis(*args, site=site)
        assert result.returncode == 0, result.stderr
        rows = json.loads(result.stdout)
        assert {row["modalities"] == modalities.split(",") for row in rows} == {True}
        return {row["layout"]: row for row in rows}

    nods, deaf = study("language,gesture,nod"), study("language,gesture")
    assert nods["ambiguous"]["accuracy"] > deaf["ambiguous"]["accuracy"]
    assert nods["ambiguous"]["mean_questions"] < deaf["ambiguous"]["mean_questions"]  # a shake moves it on


def test_a_nod_ends_the_listening_window_as_a_spoken_answer_does(nod_model):
    """A question's listening window closes at its answer: a nod is one (its kind answers questions)."""
    from dialog.actions import Action
    from dialog.observation import Observation
    from dialog.sensors import Sensors
    from dialog.turns import Floor, TurnRules

    model, _ = nod_model
    rules = TurnRules.of(model, Sensors.streaming(model))
    assert rules.answer_kinds == {"nod"}
    # the domain has no question kind: a look-like one of 1 s with a 2 s window, by hand
    rules = dataclasses.replace(rules, question_s={"look": 1.0}, listen_s={"look": 2.0})
    floor = Floor(rules, started=0.0, timed_from_start=True)
    floor.acted(Action("look", 1), 0.0)
    assert floor.listening and floor.busy_until == pytest.approx(3.0)
    floor.heard([Observation("nod", {"direction": "yes"}, time=1.5)], 1.5, model.world)
    assert not floor.listening and floor.busy_until == pytest.approx(1.5)
