"""The shipped kitchen (chapter 3's 70-item pantry): it validates and compiles, its committed counts and
held-out recipes fit it, its words allow the study's requests, and ``deixis study kitchen``'s JSON."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dialog.belief import Belief
from dialog.commands import main
from dialog.domain import load_domain
from dialog.filter import BeliefFilter
from dialog.model import compile_model
from dialog.observation import speech
from dialog.sim.kitchen_study import (
    LANGUAGES,
    MODELS,
    SIZES,
    KitchenStudy,
    clusters,
    held_out_sequences,
    run_kitchen_study,
)


@pytest.fixture(scope="module")
def kitchen():
    return compile_model(load_domain("kitchen"))


@pytest.fixture(scope="module")
def study():
    return KitchenStudy.build()


def test_the_kitchen_validates_and_compiles(capsys, kitchen):
    assert main(["validate", "kitchen"]) == 0
    assert capsys.readouterr().out == "kitchen: ok: domain 'kitchen', 70 items, layouts: pantry\n"
    assert kitchen.world.n == 70 and kitchen.domain.transition.name == "bigram"
    assert set(kitchen.modalities) == {"language", "response", "gesture"} and set(kitchen.feedback) == {
        "point",
        "speak",
    }


def test_the_kitchen_has_the_ambiguity_of_a_kitchen(kitchen):
    holders = {w: [i.id for i in kitchen.world.items if w in i.words] for w in ("sugar", "flour", "pepper", "oil")}
    assert len(holders["sugar"]) == 3 and len(holders["flour"]) == 2
    assert len(holders["pepper"]) >= 3 and len(holders["oil"]) >= 2


def test_a_request_after_flour_and_sugar_starts_from_the_bigram_not_uniform(kitchen):
    ids = kitchen.item_ids
    history = [ids.index("flour"), ids.index("white_sugar")]
    prior = kitchen.transition.prior(history)
    assert prior.sum() == pytest.approx(1.0) and (prior > 0).all()
    # the bigram after white sugar: eggs and butter far above the 1/70 of a uniform prior
    assert prior[ids.index("butter")] > 5 / 70 and prior[ids.index("eggs")] > 5 / 70
    assert kitchen.transition.describe_prior(history) == "bigram after white_sugar"
    # typing "the butter" then: the belief starts from the prior and butter wins
    filt = BeliefFilter(kitchen, Belief.from_probs(ids, prior))
    assert ids[filt.step([speech(["the", "butter"])]).belief.argmax] == "butter"


def test_the_held_out_recipes_are_item_sequences_of_the_kitchen(kitchen):
    sequences = held_out_sequences(kitchen.domain)
    assert len(sequences) > 1000 and all(0 <= i < 70 for s in sequences for i in s)
    assert sum(map(len, sequences)) > 5000


def test_every_item_has_an_unambiguous_request_that_the_words_alone_single_out(study):
    filt = study.filters[None]
    for i, words in enumerate(study.unambiguous):
        assert words, study.world.item_ids[i]
        filt.belief = Belief.uniform(study.world.item_ids)
        log = filt.step([speech(list(words))]).belief.log
        assert log[i] > np.delete(log, i).max(), (study.world.item_ids[i], words)


def test_ambiguous_words_are_shared(study):
    world = study.world
    for words in study.ambiguous:
        for w in words:
            assert sum(w in item.words for item in world.items) >= 2
    assert ("sugar",) == study.ambiguous[world.item_ids.index("white_sugar")][:1]
    assert study.ambiguous[world.item_ids.index("butter")] == ()  # nothing else is butter


def test_clusters_are_neighbours_that_a_gesture_covers(study):
    world = study.world
    for d in (3, 5, 10):
        cs = clusters(world, d)
        assert all(len(c) == d and c[0] == centre for centre, c in enumerate(cs))
        for i in range(world.n):
            assert study.containing[d][i] and all(i in cs[c] for c in study.containing[d][i])
    assert study.sigma[3] < study.sigma[5] < study.sigma[10]
    # a 3-cluster on a shelf is an item and its two neighbours 16 cm apart
    ids = world.item_ids
    assert {ids[i] for i in clusters(world, 3)[ids.index("brown_sugar")]} == {
        "white_sugar",
        "brown_sugar",
        "powdered_sugar",
    }


def test_the_study_runs_every_cell_on_the_same_requests(study):
    cells = run_kitchen_study(60, seed=3, study=study)
    assert [(c.model, c.d, c.language) for c in cells] == [
        (m, d, lang) for m in MODELS for d in SIZES for lang in LANGUAGES
    ]
    for c in cells:
        assert 0 <= c.correct <= c.trials and c.ci95[0] <= c.accuracy <= c.ci95[1]
        assert c.trials == 60 if c.language != "ambiguous" else 0 < c.trials <= 60
    again = run_kitchen_study(60, seed=3, study=study)
    assert [c.correct for c in again] == [c.correct for c in cells]


def test_study_kitchen_json(capsys):
    assert main(["study", "kitchen", "--trials", "25", "--seed", "1", "--json"]) == 0
    cells = json.loads(capsys.readouterr().out)
    assert len(cells) == 4 * 4 * 3
    assert {c["model"] for c in cells} == set(MODELS) and {c["language"] for c in cells} == set(LANGUAGES)
    assert {c["d"] for c in cells} == {3, 5, 10, None}
    for c in cells:
        assert {"model", "d", "language", "accuracy", "accuracy_ci95", "trials"} <= set(c)
        assert c["accuracy"] == pytest.approx(c["correct"] / c["trials"])
        low, high = c["accuracy_ci95"]
        assert low <= c["accuracy"] <= high and 0 < c["thesis_accuracy"] < 1
    gesture_only = {(c["model"], c["d"]): c for c in cells if c["language"] == "absent"}
    assert gesture_only[("bigram", 3)]["thesis_accuracy"] == pytest.approx(0.4274)


def test_study_kitchen_refuses_options_that_do_not_apply(capsys):
    assert main(["study", "kitchen", "--conditions", "bigram"]) == 1
    assert "no --conditions" in capsys.readouterr().err
    assert main(["study", "kitchen", "--workers", "2"]) == 1
    assert "runs in this process" in capsys.readouterr().err


def test_study_kitchen_markdown_and_plot(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    plot = tmp_path / "kitchen.png"
    assert main(["study", "kitchen", "--trials", "20", "--markdown", "--plot", str(plot)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("Generated with `deixis study kitchen --seed 0 --trials 20`")
    assert "**(a) gesture without language**" in out and "| model | d = 3 | d = 5 | d = 10 | no gesture |" in out
    assert plot.stat().st_size > 10_000
