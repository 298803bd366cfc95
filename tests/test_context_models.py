"""The context transitions (``unigram``, ``bigram``, ``trigram``): priors between requests, the time
update within one, and the counts file's refusals at validation and at compile time."""

from __future__ import annotations

import os
from types import SimpleNamespace

import numpy as np
import pytest

import plugins.context_models as context_models
from dialog.commands import main
from dialog.domain import DomainError, load_domain
from dialog.model import ModelError, compile_model
from dialog.ngram import CountsError, NgramCounts, NgramModel
from dialog.transition import trial_prior
from plugins.transitions import StaticTransition, StickyTransition

ITEMS = ["flour", "sugar", "butter"]
DOMAIN = """\
name: bakery
items:
  - {id: flour, words: [flour]}
  - {id: sugar, words: [sugar]}
  - {id: butter, words: [butter]}
transition: {name: NAME, counts: COUNTS, within: WITHIN}
"""
TRANSITION_LINE = 6  # the line of transition: above


def domain_text(name="bigram", counts="bakery.counts.json", within="static") -> str:
    return DOMAIN.replace("NAME", name).replace("COUNTS", counts).replace("WITHIN", within)


def bakery_counts(domain="bakery", items=ITEMS) -> NgramCounts:
    # flour sugar butter twice, sugar flour once
    return NgramCounts.from_sequences([[0, 1, 2], [0, 1, 2], [1, 0]], domain, items)


@pytest.fixture
def folder(tmp_path, monkeypatch):
    """A domain folder: relative counts paths resolve in ``tmp_path`` for every domain, one built in code
    (no folder of its own) too."""
    monkeypatch.setattr(context_models, "domain_folder", lambda domain: tmp_path)
    bakery_counts().write(tmp_path / "bakery.counts.json")
    return tmp_path


def bakery(folder, **kwargs):
    path = folder / "bakery.yaml"
    path.write_text(domain_text(**kwargs))
    return compile_model(load_domain(path))


def test_each_order_predicts_from_its_history(folder):
    estimate = NgramModel.estimate(bakery_counts())
    flour, sugar = 0, 1
    unigram = bakery(folder, name="unigram").transition
    bigram = bakery(folder, name="bigram").transition
    trigram = bakery(folder, name="trigram").transition
    assert unigram.prior([flour, sugar]) == pytest.approx(estimate.unigram)
    assert bigram.prior([]) == pytest.approx(estimate.unigram)  # the first request: the unigram prior
    assert bigram.prior([sugar, flour]) == pytest.approx(estimate.bigram[flour])
    assert trigram.prior([sugar]) == pytest.approx(estimate.bigram[sugar])
    assert trigram.prior([flour, sugar]) == pytest.approx(estimate.trigram_row(flour, sugar))
    # after flour, sugar comes twice out of three: far from uniform
    assert bigram.prior([flour]).argmax() == sugar and bigram.prior([flour])[sugar] > 0.6


def test_describe_prior(folder):
    bigram = bakery(folder, name="bigram").transition
    assert bigram.describe_prior([]) == "unigram (bigram, no item handed over yet)"
    assert bigram.describe_prior([0, 1]) == "bigram after sugar"
    trigram = bakery(folder, name="trigram").transition
    assert trigram.describe_prior([2, 0, 1]) == "trigram after flour, sugar"
    assert trigram.describe_prior([1]) == "bigram after sugar"
    assert bakery(folder, name="unigram").transition.describe_prior([1]) == "unigram"


def test_within_a_request_static_or_sticky(folder):
    static = bakery(folder).transition
    probs = np.array([0.7, 0.2, 0.1])
    assert static.identity and static.predict(probs) is probs
    sticky = bakery(folder, within="sticky").transition
    assert not sticky.identity
    # eq. 3.7 with c = 0.9995: 0.9995 * 0.7 + 0.00025 * (0.2 + 0.1)
    assert sticky.predict(probs)[0] == pytest.approx(0.9995 * 0.7 + 0.00025 * 0.3)


def test_trial_prior_is_the_models_belief_or_uniform(folder):
    model = bakery(folder)
    belief = trial_prior(model.transition, model.item_ids, [0])
    assert belief.probs == pytest.approx(model.transition.prior([0]))
    for plain in (StaticTransition(), StickyTransition(0.9, 3)):
        assert plain.prior([0, 1]) is None and plain.describe_prior([0]) == "uniform"
        assert trial_prior(plain, ITEMS, [0, 1]).probs == pytest.approx([1 / 3] * 3)


def validate(capsys, path) -> list[str]:
    assert main(["validate", str(path)]) == 1
    return capsys.readouterr().out.splitlines()


@pytest.mark.parametrize(
    ("counts", "message"),
    [
        ("/etc/bakery.counts.json", "'/etc/bakery.counts.json' is an absolute path"),
        ("../bakery.counts.json", "'../bakery.counts.json' leaves the domain's folder ('..')"),
        ("data/../../bakery.counts.json", "leaves the domain's folder"),
        ("C:/counts.json", "is an absolute path"),
    ],
)
def test_a_path_that_leaves_the_folder_is_refused(folder, capsys, counts, message):
    path = folder / "bakery.yaml"
    path.write_text(domain_text(counts=counts))
    (line,) = validate(capsys, path)
    assert line.startswith(f"{path}:{TRANSITION_LINE}: transition.counts: ") and message in line


def test_a_symlink_out_of_the_folder_is_refused(folder, tmp_path_factory, capsys):
    outside = tmp_path_factory.mktemp("elsewhere") / "bakery.counts.json"
    bakery_counts().write(outside)
    os.symlink(outside, folder / "linked.json")
    path = folder / "bakery.yaml"
    path.write_text(domain_text(counts="linked.json"))
    (line,) = validate(capsys, path)
    assert f"{path}:{TRANSITION_LINE}: transition.counts: 'linked.json' resolves to" in line
    assert "outside the domain's folder" in line


def test_a_missing_counts_file_is_refused(folder, capsys):
    path = folder / "bakery.yaml"
    path.write_text(domain_text(counts="nothing.json"))
    (line,) = validate(capsys, path)
    assert line.startswith(f"{path}:{TRANSITION_LINE}: transition.counts: no counts file ")
    assert "deixis context fit" in line


def test_counts_from_another_domain_are_refused(folder, capsys):
    bakery_counts(domain="kitchen", items=["salt", "pepper", "butter"]).write(folder / "kitchen.counts.json")
    path = folder / "bakery.yaml"
    path.write_text(domain_text(counts="kitchen.counts.json"))
    (line,) = validate(capsys, path)
    assert line == (
        f"{path}:{TRANSITION_LINE}: transition.counts: kitchen.counts.json: the counts were made for domain "
        "'kitchen', not 'bakery': re-run `deixis context fit`"
    )
    bakery_counts(items=["flour", "sugar", "eggs"]).write(folder / "other.counts.json")
    path.write_text(domain_text(counts="other.counts.json"))
    (line,) = validate(capsys, path)
    assert (
        "the counts were made for other items (no counts for butter; counts for items the domain lacks: eggs)" in line
    )


def test_compiling_refuses_the_same_with_a_model_error(folder):
    import yaml

    from dialog.domain import Domain

    domain = Domain.model_validate(yaml.safe_load(domain_text(counts="nothing.json")))
    with pytest.raises(ModelError, match=r"^transition\.counts: no counts file"):
        compile_model(domain)


def test_the_folder_is_the_domains_own_when_the_loader_records_it(tmp_path):
    bakery_counts().write(tmp_path / "bakery.counts.json")
    domain = SimpleNamespace(folder=tmp_path, name="bakery", item_ids=ITEMS)
    config = context_models.ContextConfig(counts="bakery.counts.json")
    path, counts = context_models.load_counts(domain, config)
    assert path == (tmp_path / "bakery.counts.json").resolve() and counts.items == tuple(ITEMS)
    with pytest.raises(CountsError, match="no counts file"):
        context_models.load_counts(SimpleNamespace(folder=tmp_path / "empty", name="bakery", item_ids=ITEMS), config)


def test_the_context_models_are_registered():
    from dialog.registry import build_registry

    registry = build_registry(entry_points=False)
    assert {"unigram", "bigram", "trigram", "static", "sticky"} <= set(registry.names("transition"))


def test_a_domain_s_counts_are_found_beside_its_own_file(tmp_path):
    """A relative counts path starts at the domain file's folder, wherever that is."""
    import shutil

    from dialog.domain import load_domain
    from domains import DIRECTORY

    shutil.copy(DIRECTORY / "kitchen.yaml", tmp_path / "kitchen.yaml")
    with pytest.raises(DomainError, match=rf"transition.counts: no counts file {tmp_path}/kitchen.counts.json"):
        load_domain(tmp_path / "kitchen.yaml")
    shutil.copy(DIRECTORY / "kitchen.counts.json", tmp_path / "kitchen.counts.json")
    assert load_domain(tmp_path / "kitchen.yaml").folder == str(tmp_path.resolve())


def test_a_log_of_a_domain_kept_outside_domains_replays_and_fits(tmp_path, capsys, monkeypatch):
    """The session header records the domain's folder: replay and fit find its counts there, from any folder;
    without them, one line names the file and what to do, and --json's top level carries the error."""
    import json

    from dialog.commands.run import run_headless
    from dialog.session.setup import SessionSettings

    folder = tmp_path / "bench"
    folder.mkdir()
    (folder / "bakery.yaml").write_text(domain_text())
    bakery_counts().write(folder / "bakery.counts.json")
    turns = tmp_path / "turns.txt"
    turns.write_text("flour\nyes\nsugar\nyes\n")
    log = tmp_path / "log.jsonl"
    monkeypatch.chdir(folder)
    settings = SessionSettings("bakery.yaml", inputs=[f"text:{turns}"], trials=2, rate_hz=40, seed=3)
    assert run_headless(settings, log=str(log)) == 0
    lines = log.read_text().splitlines()
    header = json.loads(lines[0])
    assert (header["domain_file"], header["domain_folder"]) == ("bakery.yaml", str(folder.resolve()))
    monkeypatch.chdir(tmp_path)  # not the session's folder
    capsys.readouterr()
    assert main(["replay", str(log)]) == 0
    assert main(["fit", str(log), "--holdout", "0", "-o", str(folder / "fitted.yaml")]) == 0
    assert main(["fit", str(log), "--holdout", "0", "--domain", str(folder / "bakery.yaml"), "-o", "f.yaml"]) == 1
    assert "the fitted domain's relative paths start at its own folder" in capsys.readouterr().err  # no counts here
    before = (folder / "bakery.yaml").read_text()
    assert main(["fit", str(log), "-o", str(folder / "bakery.yaml")]) == 1  # the session's file, wherever run from
    assert "is the domain file the logs were made with" in capsys.readouterr().err
    assert (folder / "bakery.yaml").read_text() == before

    (folder / "bakery.counts.json").unlink()
    assert main(["replay", str(log), "--json"]) == 1
    result = json.loads(capsys.readouterr().out)
    assert result["error"] == result["sessions"][0]["error"] and not result["ok"]
    assert f"transition.counts: no counts file {folder.resolve() / 'bakery.counts.json'} " in result["error"]
    assert (
        f"the session's domain was in {folder.resolve()}: put the counts file the session used there"
        in (result["error"])
    )
    assert main(["fit", str(log), "-o", str(folder / "fitted.yaml")]) == 1
    assert capsys.readouterr().err.count("\n") == 1
    older = {key: value for key, value in header.items() if key != "domain_folder"}  # a log made before the folder
    log.write_text("\n".join([json.dumps(older), *lines[1:]]) + "\n")
    assert main(["replay", str(log)]) == 1
    assert "(an older log): the shipped domains' is used" in capsys.readouterr().err
